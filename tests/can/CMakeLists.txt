# SPDX-License-Identifier: Apache-2.0
# CAN tests: CiA 410 / J1939 / candump codecs with literal frames, the CAN buses over a
# socketpair against the CAN simulator, and candump capture replay against goldens.
include_guard(GLOBAL)  # also added from tests/poller/CMakeLists.txt
find_package(Threads REQUIRED)
plumb_add_gtest(plumb_can_tests
  SOURCES can_codec_test.cpp can_bus_test.cpp candump_replay_test.cpp
  LIBS plumb::drivers plumb::poller Threads::Threads)

# plumbd's bus wiring (CAN and GPIO keys, the injected GPIO opener, Runtime) and the CAN end
# to end test over the real plumbsim, plumbd and plumbctl binaries (tests/support).
if(TARGET plumb::daemon)
  plumb_add_gtest(plumb_can_daemon_tests
    SOURCES bus_wiring_test.cpp can_e2e_test.cpp sim_can_bus_test.cpp
    LIBS plumb::daemon plumb::sim plumb::storage nlohmann_json::nlohmann_json Threads::Threads
         plumb::test_support)
  target_compile_definitions(plumb_can_daemon_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                             PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                             PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>")
  add_dependencies(plumb_can_daemon_tests plumbd plumbsim plumbctl)
endif()
