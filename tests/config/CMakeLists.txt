# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::config: the embedded default, every error class with its line and key.
plumb_add_gtest(plumb_config_tests SOURCES config_test.cpp bracket_offset_test.cpp temperature_test.cpp tower_base_test.cpp
                calibration_test.cpp power_fail_test.cpp alarm_config_test.cpp
                check_errors_test.cpp LIBS plumb::config plumb::test_support)
