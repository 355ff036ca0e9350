# SPDX-License-Identifier: Apache-2.0
# plumb::storage: the SQLite database (schema, writer thread, readers, retention, faults).
find_package(SQLite3 REQUIRED)

# plumb::storage_types: the plain value types that cross storage's API (types.hpp: samples,
# events, calibrations, ...) and the stored names of event kinds and history sources. No
# SQLite: plumb::protocol carries these types without linking the database code.
add_library(plumb_storage_types STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/names.cpp)
add_library(plumb::storage_types ALIAS plumb_storage_types)
# (types.hpp sits with the other storage headers: this target's users include only it.)
target_include_directories(plumb_storage_types PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_storage_types PUBLIC plumb::core PRIVATE plumb::warnings)
target_compile_features(plumb_storage_types PUBLIC cxx_std_20)

file(GLOB PLUMB_STORAGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM PLUMB_STORAGE_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/names.cpp)
add_library(plumb_storage STATIC ${PLUMB_STORAGE_SOURCES})
add_library(plumb::storage ALIAS plumb_storage)
target_include_directories(plumb_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# sqlite3.h appears in the public headers (RAII handles), so SQLite is PUBLIC.
target_link_libraries(plumb_storage PUBLIC plumb::core plumb::storage_types SQLite::SQLite3
                      PRIVATE spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json plumb::warnings)
target_compile_features(plumb_storage PUBLIC cxx_std_20)
find_package(Threads REQUIRED)
target_link_libraries(plumb_storage PUBLIC Threads::Threads)
