# SPDX-License-Identifier: Apache-2.0
# Tests of plumbd: wiring units, the pipeline, and the real binaries end to end.
file(GLOB PLUMB_DAEMON_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
list(REMOVE_ITEM PLUMB_DAEMON_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/calib_e2e_test.cpp)
# Operator-facing behaviour of the real plumbd (status exits 0/1/2, a 150,007-row export, alarms.ack
# waiting for its commit, alarms added by a reload): an executable of their own, so that they
# run beside the others.
set(PLUMB_DAEMON_OPS_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/status_degraded_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/status_exit_e2e_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/export_bulk_test.cpp ${CMAKE_CURRENT_SOURCE_DIR}/alarm_ack_commit_test.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/alarm_reload_test.cpp)
list(REMOVE_ITEM PLUMB_DAEMON_TEST_SOURCES ${PLUMB_DAEMON_OPS_TEST_SOURCES})
plumb_add_gtest(plumb_daemon_ops_tests SOURCES ${PLUMB_DAEMON_OPS_TEST_SOURCES} LIBS plumb::daemon plumb::test_support)
target_compile_definitions(plumb_daemon_ops_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>")
add_dependencies(plumb_daemon_ops_tests plumbd plumbsim plumbctl)
plumb_add_gtest(plumb_daemon_tests SOURCES ${PLUMB_DAEMON_TEST_SOURCES} LIBS plumb::daemon plumb::test_support)
target_compile_definitions(plumb_daemon_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>"
                           PLUMB_SCENARIO="${PROJECT_SOURCE_DIR}/sim/scenarios/tower3.json")
add_dependencies(plumb_daemon_tests plumbd plumbsim plumbctl plumb_clock_shift_shim
                 plumb_clock_unsync_shim)
# g++ 12 with -fsanitize=address reports a false -Wmaybe-uninitialized inside libstdc++'s
# std::regex (std::function in _State, instantiated by times_cli_test.cpp's patterns); the
# warning is off for that one file, the rest of the tree keeps it as an error.
set_source_files_properties(times_cli_test.cpp PROPERTIES COMPILE_OPTIONS
                            -Wno-maybe-uninitialized)

# LD_PRELOAD shim that shifts the wall clock of the real plumbd (clock_step_test.cpp).
add_library(plumb_clock_shift_shim MODULE clock_shift_shim.cpp)
target_link_libraries(plumb_clock_shift_shim PRIVATE ${CMAKE_DL_LIBS} plumb::warnings)
target_compile_definitions(plumb_daemon_tests PRIVATE
                           PLUMB_CLOCK_SHIFT_SHIM="$<TARGET_FILE:plumb_clock_shift_shim>")
# LD_PRELOAD shim whose adjtimex reports the clock (un)synchronised (clock_sync_test.cpp).
add_library(plumb_clock_unsync_shim MODULE clock_unsync_shim.cpp)
target_link_libraries(plumb_clock_unsync_shim PRIVATE plumb::warnings)
target_compile_definitions(plumb_daemon_tests PRIVATE
                           PLUMB_CLOCK_UNSYNC_SHIM="$<TARGET_FILE:plumb_clock_unsync_shim>")

# The field calibration of issue 11 end to end (plumbsim's rig, plumbd, plumbctl): its own
# executable, a long real-time test (14 positions, about a minute).
plumb_add_gtest(plumb_calib_e2e_tests SOURCES calib_e2e_test.cpp LIBS plumb::daemon plumb::test_support)
target_compile_definitions(plumb_calib_e2e_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>"
                           PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(plumb_calib_e2e_tests plumbd plumbsim plumbctl)

# Installation: `cmake --install` into a temporary DESTDIR, and systemd-analyze on the unit.
set(PLUMB_INSTALL_TEST_ARGS ${PROJECT_BINARY_DIR} ${CMAKE_INSTALL_PREFIX} ${CMAKE_INSTALL_FULL_BINDIR}
    ${CMAKE_INSTALL_FULL_SYSCONFDIR} ${CMAKE_INSTALL_FULL_DOCDIR})
add_test(NAME install.tree COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PLUMB_INSTALL_TEST_ARGS})
add_test(NAME install.systemd_unit
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/systemd_unit_test.sh ${PLUMB_INSTALL_TEST_ARGS})
set_tests_properties(install.tree install.systemd_unit PROPERTIES TIMEOUT 300)
set_tests_properties(install.systemd_unit PROPERTIES SKIP_RETURN_CODE 77)
