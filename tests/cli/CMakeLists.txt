# SPDX-License-Identifier: Apache-2.0
# Tests of plumbctl: its support code and the real binary run as a child process.
file(GLOB PLUMB_CLI_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
plumb_add_gtest(plumb_cli_tests SOURCES ${PLUMB_CLI_TEST_SOURCES}
                LIBS plumb::cli_support plumb::core plumb::test_support)
target_compile_definitions(plumb_cli_tests PRIVATE PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>")
add_dependencies(plumb_cli_tests plumbctl)
# The daemon system test (daemon_cli_test.cpp) runs plumbsim and plumbd behind plumbctl.
target_link_libraries(plumb_cli_tests PRIVATE plumb::storage plumb::model nlohmann_json::nlohmann_json)
target_compile_definitions(plumb_cli_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMB_SCENARIO="${PROJECT_SOURCE_DIR}/sim/scenarios/tower3.json"
                           PLUMB_TABLE1_CSV="${PROJECT_SOURCE_DIR}/examples/calib/table1.csv")
add_dependencies(plumb_cli_tests plumbd plumbsim)
