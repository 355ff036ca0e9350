# SPDX-License-Identifier: Apache-2.0
# plumb::sim (the simulated tower over pseudo-terminals) and the plumbsim program.
find_package(Threads REQUIRED)
add_library(plumb_sim STATIC src/scenario.cpp src/devices.cpp src/sim_bus.cpp src/sim_bus_answer.cpp
            src/sim_tower.cpp src/scenario_json.cpp src/sim_can_bus.cpp src/calibration_rig.cpp
            src/gsi_writer.cpp src/rig_truth.cpp)
add_library(plumb::sim ALIAS plumb_sim)
target_include_directories(plumb_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# plumb::drivers for the CAN segment only (CanChannel, CanSensorSim, which encodes its frames
# itself); the serial devices keep their own encoders.
target_link_libraries(plumb_sim PUBLIC plumb::core plumb::drivers Threads::Threads
                      PRIVATE fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json plumb::warnings)
target_compile_features(plumb_sim PUBLIC cxx_std_20)

add_executable(plumbsim src/main.cpp)
target_link_libraries(plumbsim PRIVATE plumb::sim CLI11::CLI11 fmt::fmt spdlog::spdlog
                      nlohmann_json::nlohmann_json plumb::warnings)
install(TARGETS plumbsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
