# SPDX-License-Identifier: Apache-2.0
# plumb::plot: the figures of `plumbctl plot` (docs/plots.md): a data model (series, bands,
# markers, axes with units) and two back-ends, PLplot files (PNG with the cairo driver, SVG
# with PLplot's own) and a terminal text chart. PLplot is a required dependency (Debian
# libplplot-dev, plplot-driver-cairo; scripts/install-deps).
pkg_check_modules(PLPLOT IMPORTED_TARGET plplot)
if(NOT PLPLOT_FOUND)
  message(FATAL_ERROR "plot/: PLplot not found by pkg-config (module 'plplot'): install the "
                      "Debian packages libplplot-dev and plplot-driver-cairo (scripts/install-deps)")
endif()
# PLplot loads its devices from this directory (compiled into libplplot; PLPLOT_DRV_DIR
# overrides it at run time). PNG needs the cairo driver's pngcairo, SVG PLplot's svg.
pkg_get_variable(PLUMB_PLPLOT_DRV_DIR plplot drvdir)
foreach(info cairo:pngcairo svg:svg)
  string(REPLACE ":" ";" pair ${info})
  list(GET pair 0 driver)
  list(GET pair 1 device)
  set(file "${PLUMB_PLPLOT_DRV_DIR}/${driver}.driver_info")
  if(EXISTS ${file})
    file(STRINGS ${file} lines REGEX "^${device}:")
  else()
    set(lines "")
  endif()
  if(lines STREQUAL "")
    message(FATAL_ERROR "plot/: PLplot's '${device}' device is missing from "
                        "${PLUMB_PLPLOT_DRV_DIR} (install plplot-driver-cairo and libplplot17)")
  endif()
endforeach()
message(STATUS "plot/: PLplot ${PLPLOT_VERSION}, devices pngcairo and svg in ${PLUMB_PLPLOT_DRV_DIR}")

file(GLOB PLUMB_PLOT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_plot STATIC ${PLUMB_PLOT_SOURCES})
add_library(plumb::plot ALIAS plumb_plot)
target_include_directories(plumb_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(plumb_plot PRIVATE PLUMB_PLPLOT_DRV_DIR="${PLUMB_PLPLOT_DRV_DIR}")
target_link_libraries(plumb_plot PUBLIC plumb::core PRIVATE PkgConfig::PLPLOT fmt::fmt
                      spdlog::spdlog plumb::warnings)
target_compile_features(plumb_plot PUBLIC cxx_std_20)
