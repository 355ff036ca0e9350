# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::model (one executable; every *_test.cpp in this folder).
file(GLOB PLUMB_MODEL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
plumb_add_gtest(plumb_model_tests SOURCES ${PLUMB_MODEL_TEST_SOURCES}
                LIBS plumb::model Eigen3::Eigen)
