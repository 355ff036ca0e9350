# SPDX-License-Identifier: Apache-2.0
# Storage benchmark driver (ingest rate, history query latency, bytes per row); results in
# bench/README.md. Large spans are outside CI: run by hand with --days.
add_executable(plumb_storage_bench storage_bench.cpp)
target_link_libraries(plumb_storage_bench PRIVATE plumb::storage spdlog::spdlog plumb::warnings)

# Reader::latest before/after on a large time-clustered database (bench/README.md).
add_executable(plumb_latest_bench latest_bench.cpp)
target_link_libraries(plumb_latest_bench PRIVATE plumb::storage spdlog::spdlog plumb::warnings)
