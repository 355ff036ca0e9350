# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::uplink: the logic units, and the real plumbd against the real mosquitto.
plumb_add_gtest(plumb_uplink_tests SOURCES stream_test.cpp stream_hold_test.cpp backoff_test.cpp payload_test.cpp
                config_test.cpp LIBS plumb::uplink plumb::config nlohmann_json::nlohmann_json)
# The example payloads the unit test writes, against the JSON Schema of docs/uplink.md.
add_test(NAME uplink.payload_schema
         COMMAND ${CMAKE_COMMAND} -E env python3 ${CMAKE_CURRENT_SOURCE_DIR}/validate_payloads.py
                 ${PROJECT_SOURCE_DIR}/docs/uplink.schema.json
                 ${CMAKE_CURRENT_BINARY_DIR}/uplink_payload_examples.txt --min 10)
set_tests_properties(uplink.payload_schema PROPERTIES DEPENDS
                     "UplinkPayload.ExamplesForTheSchemaCheck" WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

plumb_add_gtest(plumb_uplink_broker_tests SOURCES broker_test.cpp fake_broker_test.cpp protocol_rate_test.cpp
                gap_event_test.cpp client_cert_test.cpp
                LIBS plumb::core plumb::storage nlohmann_json::nlohmann_json fmt::fmt plumb::test_support)
target_compile_definitions(plumb_uplink_broker_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>")
add_dependencies(plumb_uplink_broker_tests plumbd plumbsim plumbctl)

# The real plumbd with LD_PRELOAD shims: a getaddrinfo slow for one name (the broker's name
# resolved off the main loop), the wall clock stepped back (samples stamped after it sent).
add_library(plumb_slow_resolver_shim MODULE slow_resolver_shim.cpp)
target_link_libraries(plumb_slow_resolver_shim PRIVATE ${CMAKE_DL_LIBS} plumb::warnings)
plumb_add_gtest(plumb_uplink_shim_tests SOURCES slow_resolve_test.cpp clock_step_uplink_test.cpp
                LIBS plumb::core nlohmann_json::nlohmann_json fmt::fmt plumb::test_support)
target_compile_definitions(plumb_uplink_shim_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMB_SLOW_RESOLVER_SHIM="$<TARGET_FILE:plumb_slow_resolver_shim>"
                           PLUMB_CLOCK_SHIFT_SHIM="$<TARGET_FILE:plumb_clock_shift_shim>")
add_dependencies(plumb_uplink_shim_tests plumbd plumbsim plumb_slow_resolver_shim
                 plumb_clock_shift_shim)

# The issue's outage spans (20 s publishing, 30 s down) against the real mosquitto.
plumb_add_gtest(plumb_uplink_outage_tests SOURCES outage_span_test.cpp
                LIBS plumb::core nlohmann_json::nlohmann_json fmt::fmt plumb::test_support)
target_compile_definitions(plumb_uplink_outage_tests PRIVATE PLUMBD_PATH="$<TARGET_FILE:plumbd>"
                           PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMBCTL_PATH="$<TARGET_FILE:plumbctl>")
add_dependencies(plumb_uplink_outage_tests plumbd plumbsim plumbctl)
