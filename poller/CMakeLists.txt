# SPDX-License-Identifier: Apache-2.0
# plumb::poller: one BusPoller per bus (schedule, deadlines, states, power cycling, queues).
find_package(Threads REQUIRED)
add_library(plumb_poller STATIC src/bus_poller.cpp src/names.cpp src/output_group.cpp
            src/power_cycle.cpp src/sensor_state.cpp src/validation.cpp)
add_library(plumb::poller ALIAS plumb_poller)
target_include_directories(plumb_poller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(plumb_poller PUBLIC plumb::core plumb::drivers Threads::Threads
                      PRIVATE fmt::fmt spdlog::spdlog plumb::warnings)
target_compile_features(plumb_poller PUBLIC cxx_std_20)
