# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::sim (scenario maths, device encoders, scenario files).
plumb_add_gtest(plumb_sim_tests SOURCES sim_test.cpp lean_test.cpp LIBS plumb::sim)
# The calibration rig against model/'s attitude computation and GSI parser (two
# independent implementations), so it links plumb::model too.
plumb_add_gtest(plumb_sim_calib_rig_tests SOURCES calib_rig_test.cpp
                LIBS plumb::sim plumb::model nlohmann_json::nlohmann_json)
target_compile_definitions(plumb_sim_calib_rig_tests PRIVATE
                           PLUMB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
