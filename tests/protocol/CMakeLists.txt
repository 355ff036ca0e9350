# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::protocol: the socket protocol's pure functions (no socket, no daemon).
file(GLOB PLUMB_PROTOCOL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
plumb_add_gtest(plumb_protocol_tests SOURCES ${PLUMB_PROTOCOL_TEST_SOURCES}
                LIBS plumb::protocol nlohmann_json::nlohmann_json)
