// SPDX-License-Identifier: Apache-2.0
// Benchmark: applying a calibration to one reading (ApplyPlan::apply, apply.hpp), additive vs
// mounting model, asin vs atan sensors, against trivial baselines, in the same run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

#include "plumb/model/apply.hpp"

namespace {

namespace pm = plumb::model;

// 1024 readings within +-3 deg (a tower platform), cycled so no value is a constant.
const std::vector<double>& readings() {
  static const std::vector<double> r = [] {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    std::vector<double> v(2048);
    for (double& x : v) x = u(rng);
    return v;
  }();
  return r;
}

// Table 1 calibration of docs/geodesy.md: additive +0.0978 / -0.2199; the mounting fit
// (plumbctl calib solve examples/calib/table1.csv): yaw -1.407, k_x -0.0606, k_y -0.1984.
pm::ApplyPlan make_plan(pm::SensorType type, pm::CalibrationModelKind model) {
  pm::SensorSetup s;
  s.type = type;
  s.mapping = {{pm::DeviceAxis::y, true}, {pm::DeviceAxis::x, false}};  // a rotated device
  s.calibration.model = model;
  s.calibration.pitch_correction_deg = 0.0978;
  s.calibration.roll_correction_deg = -0.2199;
  s.calibration.yaw_deg = -1.407;
  s.calibration.offset_x_deg = -0.0606;
  s.calibration.offset_y_deg = -0.1984;
  s.platform_yaw_deg = 90.0;
  s.bracket = pm::BracketOffset{0.05, -0.02, 0.5};
  s.tower_x_azimuth_deg = 30.0;
  return pm::ApplyPlan::make(s).value();
}

void run_apply(benchmark::State& state, pm::SensorType type, pm::CalibrationModelKind model) {
  const pm::ApplyPlan plan = make_plan(type, model);
  const auto& r = readings();
  std::size_t i = 0;
  for (auto _ : state) {
    const pm::TowerTilt t = plan.apply(r[i], r[i + 1], std::nullopt);
    benchmark::DoNotOptimize(t);
    i = (i + 2) & 2047u;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

void BM_Apply_Additive_Asin(benchmark::State& s) {
  run_apply(s, pm::SensorType::asin_type, pm::CalibrationModelKind::additive);
}
void BM_Apply_Mounting_Asin(benchmark::State& s) {
  run_apply(s, pm::SensorType::asin_type, pm::CalibrationModelKind::mounting);
}
void BM_Apply_Additive_Atan(benchmark::State& s) {
  run_apply(s, pm::SensorType::atan_type, pm::CalibrationModelKind::additive);
}
void BM_Apply_Mounting_Atan(benchmark::State& s) {
  run_apply(s, pm::SensorType::atan_type, pm::CalibrationModelKind::mounting);
}

// Baseline 1: the trivial correction (add two constants), same loop and data.
void BM_Baseline_AddConstants(benchmark::State& state) {
  const auto& r = readings();
  const double kb = 0.0978, kg = -0.2199;
  std::size_t i = 0;
  for (auto _ : state) {
    double x = r[i] + kb, y = r[i + 1] + kg;
    benchmark::DoNotOptimize(x);
    benchmark::DoNotOptimize(y);
    i = (i + 2) & 2047u;
  }
}

// Baseline 2: the transcendental floor of any tilt output: two sines, two arcsines, one
// atan2 and a sqrt (what apply() must do at least once per reading).
void BM_Baseline_TrigFloor(benchmark::State& state) {
  const auto& r = readings();
  constexpr double kRad = 3.14159265358979323846 / 180.0;
  std::size_t i = 0;
  for (auto _ : state) {
    const double sx = std::sin(r[i] * kRad), sy = std::sin(r[i + 1] * kRad);
    double xt = std::asin(sx), yt = std::asin(sy);
    double dir = std::atan2(sy, sx) + std::sqrt(1.0 - sx * sx - sy * sy);
    benchmark::DoNotOptimize(xt);
    benchmark::DoNotOptimize(yt);
    benchmark::DoNotOptimize(dir);
    i = (i + 2) & 2047u;
  }
}

// One-off cost the daemon pays per sensor at start-up.
void BM_PlanMake(benchmark::State& state) {
  for (auto _ : state) {
    auto p = make_plan(pm::SensorType::asin_type, pm::CalibrationModelKind::mounting);
    benchmark::DoNotOptimize(p);
  }
}

BENCHMARK(BM_Baseline_AddConstants);
BENCHMARK(BM_Baseline_TrigFloor);
BENCHMARK(BM_Apply_Additive_Asin);
BENCHMARK(BM_Apply_Mounting_Asin);
BENCHMARK(BM_Apply_Additive_Atan);
BENCHMARK(BM_Apply_Mounting_Atan);
BENCHMARK(BM_PlanMake);

}  // namespace
