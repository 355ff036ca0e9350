# SPDX-License-Identifier: Apache-2.0
# plumb::config: plumbd's TOML configuration (toml++), validated against the drivers' presets.
find_path(TOMLPP_INCLUDE_DIR toml++/toml.h REQUIRED)
# The annotated example is also the embedded default: compile its text in.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/plumbd.example.toml PLUMB_DEFAULT_CONFIG_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS plumbd.example.toml)
configure_file(embedded_default.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/embedded_default.cpp @ONLY)

add_library(plumb_config STATIC src/config.cpp src/toml_reader.cpp src/tower_reader.cpp
            src/bus_reader.cpp src/sensor_reader.cpp src/settings_reader.cpp src/cross_check.cpp
            src/alarm_config.cpp src/uplink_config.cpp
            src/problems.cpp src/suggest.cpp src/device_check.cpp src/bus_capacity.cpp
            ${CMAKE_CURRENT_BINARY_DIR}/embedded_default.cpp)
add_library(plumb::config ALIAS plumb_config)
target_include_directories(plumb_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${TOMLPP_INCLUDE_DIR})
target_link_libraries(plumb_config PUBLIC plumb::core plumb::drivers plumb::alarms
                      PRIVATE fmt::fmt plumb::warnings)
target_compile_features(plumb_config PUBLIC cxx_std_20)
# Installed as /etc/plumb/plumbd.toml by systemd/install.cmake, beside the unit naming it.
