# SPDX-License-Identifier: Apache-2.0
# plumb::drivers: the driver seam, Modbus RTU (libmodbus) and Bewis/RION BCD bus drivers.
if(NOT TARGET PkgConfig::MODBUS)
  # GLOBAL: bench/drivers links libmodbus directly for its minimal reference loop.
  pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus)
endif()
if(NOT TARGET PkgConfig::GPIOD)
  pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)  # 1.6 (docs/devices.md §6)
endif()
file(GLOB PLUMB_DRIVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_drivers STATIC ${PLUMB_DRIVERS_SOURCES})
add_library(plumb::drivers ALIAS plumb_drivers)
target_include_directories(plumb_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_drivers PUBLIC plumb::core
                      PRIVATE PkgConfig::MODBUS PkgConfig::GPIOD fmt::fmt spdlog::spdlog plumb::warnings)
target_compile_features(plumb_drivers PUBLIC cxx_std_20)
