# SPDX-License-Identifier: Apache-2.0
# Bus-rate benchmark of plumb::drivers against plumbsim (results in bench/README.md).
if(TARGET plumb::drivers AND TARGET plumb::sim)
  add_executable(plumb_drivers_bus_rate bus_rate.cpp)
  target_link_libraries(plumb_drivers_bus_rate PRIVATE plumb::drivers plumb::sim PkgConfig::MODBUS
                        fmt::fmt spdlog::spdlog plumb::warnings)
endif()
