# SPDX-License-Identifier: Apache-2.0
# plumb::core: shared vocabulary (Result, time stamps, units, readings), header-only, plus the
# one formatter and parser of times as text (time_text.hpp; fmt for the text) and the CSV
# record splitter of the CSV readers (csv_records.hpp).
add_library(plumb_core STATIC src/time_text.cpp src/csv_records.cpp)
add_library(plumb::core ALIAS plumb_core)
target_include_directories(plumb_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(plumb_core PUBLIC cxx_std_20)
set_target_properties(plumb_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(plumb_core PRIVATE fmt::fmt plumb::warnings)
