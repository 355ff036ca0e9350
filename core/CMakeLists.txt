# SPDX-License-Identifier: Apache-2.0
# plumb::core: header-only shared vocabulary (Result, time stamps, units, readings).
add_library(plumb_core INTERFACE)
add_library(plumb::core ALIAS plumb_core)
target_include_directories(plumb_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(plumb_core INTERFACE cxx_std_20)
