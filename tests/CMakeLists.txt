# SPDX-License-Identifier: Apache-2.0
# Test suite: one subfolder per library folder, each adding its own gtest executables, and
# support/ (plumb::test_support), what they share.
add_subdirectory(support)
foreach(dir core model alarms drivers storage protocol poller config uplink sim daemon cli plot
            packaging)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
