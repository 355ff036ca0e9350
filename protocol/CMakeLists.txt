# SPDX-License-Identifier: Apache-2.0
# plumb::protocol: plumbd's local socket protocol, shared by both ends (plumbd and plumbctl,
# as chronyd and chronyc share candm.h): the version, method names, error codes, the request
# and reply types with their framing, and the calibration document with its parameter names
# (docs/protocol.md). Pure functions over text: no I/O, no threads, nothing of the daemon.
# The request carries storage's value types (plumb/storage/types.hpp: the calibration to
# store) and validates event kinds by storage's names: plumb::storage_types, which holds
# those without the database code.
file(GLOB PLUMB_PROTOCOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_protocol STATIC ${PLUMB_PROTOCOL_SOURCES})
add_library(plumb::protocol ALIAS plumb_protocol)
target_include_directories(plumb_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_protocol PUBLIC plumb::core plumb::model plumb::storage_types
                      PRIVATE nlohmann_json::nlohmann_json fmt::fmt plumb::warnings)
target_compile_features(plumb_protocol PUBLIC cxx_std_20)
