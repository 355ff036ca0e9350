# SPDX-License-Identifier: Apache-2.0
# What the tests share (plumb::test_support): the scratch directory, child processes, the
# raw socket client and one-request client, waiting for a condition, the plumbsim + plumbd
# rig and the calibration rig, and the plumbd.toml pieces of the system tests.
add_library(plumb_test_support STATIC temp_dir.cpp raw_conn.cpp tower_toml.cpp)
add_library(plumb::test_support ALIAS plumb_test_support)
target_include_directories(plumb_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(plumb_test_support PUBLIC nlohmann_json::nlohmann_json
                      PRIVATE plumb::warnings)
# The rig starts the real programs: whoever links it builds after them.
if(TARGET plumbd AND TARGET plumbsim AND TARGET plumbctl)
  target_sources(plumb_test_support PRIVATE rig.cpp calib_rig.cpp)
  target_compile_definitions(plumb_test_support PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                             PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                             PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>")
  add_dependencies(plumb_test_support plumbd plumbsim plumbctl)
endif()
