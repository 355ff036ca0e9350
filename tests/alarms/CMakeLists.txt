# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::alarms (one executable; every *_test.cpp here), all in virtual time.
file(GLOB PLUMB_ALARMS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
plumb_add_gtest(plumb_alarms_tests SOURCES ${PLUMB_ALARMS_TEST_SOURCES} LIBS plumb::alarms)
