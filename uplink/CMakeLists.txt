# SPDX-License-Identifier: Apache-2.0
# plumb::uplink: the MQTT uplink's payloads, topics, cursor/backlog and back-off logic, and the
# libmosquitto session (docs/uplink.md). The daemon's glue is daemon/src/uplink_*.cpp.
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
file(GLOB PLUMB_UPLINK_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_uplink STATIC ${PLUMB_UPLINK_SOURCES})
add_library(plumb::uplink ALIAS plumb_uplink)
target_include_directories(plumb_uplink PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_uplink PUBLIC plumb::core plumb::storage
                      PRIVATE PkgConfig::MOSQUITTO nlohmann_json::nlohmann_json fmt::fmt
                      spdlog::spdlog plumb::warnings)
target_compile_features(plumb_uplink PUBLIC cxx_std_20)
