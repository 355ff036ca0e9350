# SPDX-License-Identifier: Apache-2.0
# plumbd: the daemon's wiring (library plumb::daemon, shared with the tests) and its main.
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
file(GLOB PLUMB_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_daemon STATIC ${PLUMB_DAEMON_SOURCES})
add_library(plumb::daemon ALIAS plumb_daemon)
target_include_directories(plumb_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_daemon PUBLIC plumb::core plumb::config plumb::model plumb::poller
                      plumb::storage plumb::protocol plumb::drivers plumb::uplink
                      spdlog::spdlog
                      PRIVATE PkgConfig::SYSTEMD nlohmann_json::nlohmann_json fmt::fmt
                      plumb::warnings)
target_compile_features(plumb_daemon PUBLIC cxx_std_20)

add_executable(plumbd main.cpp)
target_link_libraries(plumbd PRIVATE plumb::daemon CLI11::CLI11 fmt::fmt plumb::warnings)
install(TARGETS plumbd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
