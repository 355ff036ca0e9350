# SPDX-License-Identifier: Apache-2.0
# plumb::model: geometry, precision and calibration maths, observation-file parsers and the
# field-session computation. Depends on Eigen and (privately, header-only) nlohmann-json for
# the session table's JSON form: no I/O, no logging, no globals, so the daemon, plumbctl and
# the tests share it.
file(GLOB PLUMB_MODEL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_model STATIC ${PLUMB_MODEL_SOURCES})
add_library(plumb::model ALIAS plumb_model)
target_include_directories(plumb_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_model PUBLIC plumb::core PRIVATE Eigen3::Eigen nlohmann_json::nlohmann_json plumb::warnings)
target_compile_features(plumb_model PUBLIC cxx_std_20)
