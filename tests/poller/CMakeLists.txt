# SPDX-License-Identifier: Apache-2.0
# Tests of plumb::poller: scheduling, states, power cycling and queues on a scripted bus, and
# the poller over the real Modbus driver against a pseudo-terminal responder.
find_package(Threads REQUIRED)
plumb_add_gtest(plumb_poller_tests
  SOURCES poller_schedule_test.cpp poller_state_test.cpp poller_power_queue_test.cpp
          poller_modbus_pty_test.cpp gpio_test.cpp
  LIBS plumb::poller plumb::drivers PkgConfig::MODBUS Threads::Threads)

# tests/CMakeLists.txt walks a fixed list of folders that has no "can": the CAN tests are
# added from here until that list gains it (tests/can/CMakeLists.txt has a global include
# guard and this uses its own binary dir, so adding "can" to the list later is harmless).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/../can/CMakeLists.txt)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../can ${PROJECT_BINARY_DIR}/tests/can-via-poller)
endif()
