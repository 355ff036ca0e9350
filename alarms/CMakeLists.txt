# SPDX-License-Identifier: Apache-2.0
# plumb::alarms: the alarm evaluation of issue 14 (docs/alarms.md): the quantities of each
# kind, smoothing, hysteresis, persistence and the state machine. Pure: no I/O, no logging,
# no clock of its own (every call takes explicit timestamps), so it is tested in virtual time.
file(GLOB PLUMB_ALARMS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(plumb_alarms STATIC ${PLUMB_ALARMS_SOURCES})
add_library(plumb::alarms ALIAS plumb_alarms)
target_include_directories(plumb_alarms PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_alarms PUBLIC plumb::core PRIVATE plumb::warnings)
target_compile_features(plumb_alarms PUBLIC cxx_std_20)
