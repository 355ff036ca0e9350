# SPDX-License-Identifier: Apache-2.0
# Poller overhead: CPU time per scheduled poll vs Bus::poll called directly, queue throughput.
add_executable(plumb_poller_bench poller_bench.cpp)
target_link_libraries(plumb_poller_bench PRIVATE plumb::poller plumb::drivers benchmark::benchmark
                                                 benchmark::benchmark_main plumb::warnings)
