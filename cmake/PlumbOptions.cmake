# SPDX-License-Identifier: Apache-2.0
# Project-wide compile flags: warnings (fatal with PLUMB_WERROR) and sanitizers.
add_library(plumb_warnings INTERFACE)
add_library(plumb::warnings ALIAS plumb_warnings)
target_compile_options(plumb_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
                       -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
if(PLUMB_WERROR)
  target_compile_options(plumb_warnings INTERFACE -Werror)
endif()

if(PLUMB_SANITIZE)
  # -O1 -g1 after the build type's flags: faster to build on CI's 2 cores, still with file and
  # line in every sanitizer report.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -O1 -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

# plumb_add_gtest(NAME SOURCES... LIBS...): a GoogleTest executable registered with ctest.
function(plumb_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock GTest::gtest_main
                                        plumb::warnings)
  target_compile_definitions(${name} PRIVATE
    PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PLUMB_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()
