# SPDX-License-Identifier: Apache-2.0
# Socket request latency driver (plumbsim + in-process Runtime and SocketServer); results in
# bench/README.md.
add_executable(plumb_socket_bench socket_bench.cpp)
target_link_libraries(plumb_socket_bench PRIVATE plumb::daemon plumb::storage plumb::config
                      spdlog::spdlog fmt::fmt plumb::warnings)
target_compile_definitions(plumb_socket_bench PRIVATE PLUMBSIM_PATH="$<TARGET_FILE:plumbsim>"
                           PLUMB_SCENARIO="${PROJECT_SOURCE_DIR}/sim/scenarios/tower3.json")
add_dependencies(plumb_socket_bench plumbsim)
