// SPDX-License-Identifier: Apache-2.0
// Benchmarks of one attitude solve: the corrected three-prism method vs the weighted
// least-squares rigid-body fit (figures in bench/README.md).
#include <benchmark/benchmark.h>

#include <vector>

#include "plumb/model/attitude.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/model/precision.hpp"
#include "plumb/model/rigid_fit.hpp"

namespace {

namespace pm = plumb::model;

// docs/geodesy.md TV1 (rounded inputs).
const std::vector<pm::Observation> kTv1 = {
    {"P1", 9.84113176, 92.01533623, 9.952512246, std::nullopt},
    {"P2", 10.23072649, 91.9543393, 10.14019569, std::nullopt},
    {"P3", 10.92995574, 92.01892062, 9.885319695, std::nullopt},
};
const std::vector<pm::LayoutPoint> kLayout = {
    {"P1", {0.0, 0.0, 0.0}}, {"P2", {0.2, 0.0, 0.0}}, {"P3", {0.0, 0.2, 0.0}}};

std::vector<pm::ReducedObservation> reduced_tv1() { return *pm::reduce_observations(kTv1); }

// Corrected eqs. 4-9 on ready N-E-U points.
void BM_ThreePrism_Points(benchmark::State& state) {
  const auto r = reduced_tv1();
  const pm::Vec3 x1 = pm::polar_to_neu(r[0].hz_deg, r[0].v_deg, r[0].s_m, 0.0);
  const pm::Vec3 x2 = pm::polar_to_neu(r[1].hz_deg, r[1].v_deg, r[1].s_m, 0.0);
  const pm::Vec3 x3 = pm::polar_to_neu(r[2].hz_deg, r[2].v_deg, r[2].s_m, 0.0);
  for (auto _ : state) {
    auto s = pm::solve_three_prisms(x1, x2, x3);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ThreePrism_Points);

// The paper method from reduced observations (eq. 3, eqs. 4-9, the spacing checks).
void BM_ThreePrism_Observations(benchmark::State& state) {
  const auto r = reduced_tv1();
  for (auto _ : state) {
    auto s = pm::solve_attitude(r, 0.0);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ThreePrism_Observations);

// The paper method plus its first-order sigma (18 extra solves, central differences).
void BM_ThreePrism_WithSigma(benchmark::State& state) {
  const auto r = reduced_tv1();
  for (auto _ : state) {
    auto s = pm::solve_attitude(r, 0.0);
    auto p = pm::propagate_first_order(r, 0.0);
    benchmark::DoNotOptimize(s);
    benchmark::DoNotOptimize(p);
  }
}
BENCHMARK(BM_ThreePrism_WithSigma);

// Weighted least squares with the same three prisms (Kabsch start, Gauss-Newton, covariance,
// residuals, layout check).
void BM_LeastSquares_3(benchmark::State& state) {
  const auto r = reduced_tv1();
  for (auto _ : state) {
    auto f = pm::fit_rigid(r, kLayout, 0.0);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_LeastSquares_3);

// Least squares with N prisms on a simulated platform.
void BM_LeastSquares_N(benchmark::State& state) {
  const auto n = static_cast<int>(state.range(0));
  std::vector<pm::LayoutPoint> layout = kLayout;
  for (int k = 3; k < n; ++k) {
    layout.push_back({"P" + std::to_string(k + 1), {0.05 * k, 0.2 + 0.03 * k, 0.01 * (k % 2)}});
  }
  const pm::Attitude truth{30.0, -1.2, 0.5, true};
  const auto obs = pm::simulate_observations(truth, {9.8, 1.7, -0.35}, layout, 0.0, pm::Face::one);
  const auto r = *pm::reduce_observations(obs);
  for (auto _ : state) {
    auto f = pm::fit_rigid(r, layout, 0.0);
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_LeastSquares_N)->Arg(3)->Arg(6)->Arg(12);

}  // namespace
