# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::drivers: codecs with literal frames, presets, and drivers against plumbsim.
plumb_add_gtest(plumb_drivers_codec_tests
  SOURCES modbus_codec_test.cpp bcd_codec_test.cpp presets_test.cpp registry_test.cpp
          baud_constant_test.cpp
  LIBS plumb::drivers)
if(TARGET plumb::sim)
  plumb_add_gtest(plumb_drivers_sim_tests SOURCES driver_sim_test.cpp
    LIBS plumb::drivers plumb::sim plumb::poller plumb::test_support)
endif()
plumb_add_gtest(plumb_drivers_replay_tests SOURCES replay_test.cpp LIBS plumb::drivers fmt::fmt)
add_custom_target(plumb_update_goldens
  COMMAND ${CMAKE_COMMAND} -E env PLUMB_UPDATE_GOLDENS=1 $<TARGET_FILE:plumb_drivers_replay_tests>
  DEPENDS plumb_drivers_replay_tests
  COMMENT "Rebuilding tests/captures/*.golden from the current decoders")
if(TARGET plumbctl AND TARGET plumbsim)
  add_test(NAME drivers.probe_cli
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/probe_cli_test.sh $<TARGET_FILE:plumbsim>
                   $<TARGET_FILE:plumbctl>)
  set_tests_properties(drivers.probe_cli PROPERTIES TIMEOUT 60)
endif()
