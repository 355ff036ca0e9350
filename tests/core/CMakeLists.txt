# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::core: the vocabulary, enum name tables, times as text and the CSV record
# splitter.
plumb_add_gtest(plumb_core_tests SOURCES result_test.cpp units_test.cpp time_text_test.cpp
                enum_names_test.cpp
                csv_records_test.cpp
                LIBS plumb::core)

# Result<T> must compile with clang 14 (no <expected>): a syntax-only check of its test.
find_program(PLUMB_CLANG14 NAMES clang++-14)
if(PLUMB_CLANG14)
  add_test(NAME core.result_compiles_with_clang14
           COMMAND ${PLUMB_CLANG14} -std=c++20 -fsyntax-only -Wall -Wextra -Wpedantic -Werror
                   -I${PROJECT_SOURCE_DIR}/core/include
                   ${CMAKE_CURRENT_SOURCE_DIR}/result_test.cpp)
else()
  message(STATUS "clang++-14 not found: the clang 14 compile check of Result is skipped")
endif()
