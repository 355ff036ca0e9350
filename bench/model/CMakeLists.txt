# SPDX-License-Identifier: Apache-2.0
# Benchmarks of plumb::model (every *_bench.cpp in this folder, one executable).
file(GLOB PLUMB_MODEL_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
if(PLUMB_MODEL_BENCH_SOURCES)
  add_executable(plumb_model_bench ${PLUMB_MODEL_BENCH_SOURCES})
  target_link_libraries(plumb_model_bench PRIVATE plumb::model Eigen3::Eigen benchmark::benchmark
                                                  benchmark::benchmark_main plumb::warnings)
endif()
