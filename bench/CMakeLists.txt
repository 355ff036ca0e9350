# SPDX-License-Identifier: Apache-2.0
# Benchmarks (Google Benchmark and small driver programs); results in bench/README.md.
foreach(dir model drivers storage poller daemon socket)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
