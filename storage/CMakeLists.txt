# SPDX-License-Identifier: Apache-2.0
# plumb::storage: the SQLite database (schema, writer thread, readers, retention, faults).
find_package(SQLite3 REQUIRED)
file(GLOB PLUMB_STORAGE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_storage STATIC ${PLUMB_STORAGE_SOURCES})
add_library(plumb::storage ALIAS plumb_storage)
target_include_directories(plumb_storage PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# sqlite3.h appears in the public headers (RAII handles), so SQLite is PUBLIC.
target_link_libraries(plumb_storage PUBLIC plumb::core SQLite::SQLite3
                      PRIVATE spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json plumb::warnings)
target_compile_features(plumb_storage PUBLIC cxx_std_20)
find_package(Threads REQUIRED)
target_link_libraries(plumb_storage PUBLIC Threads::Threads)
