// SPDX-License-Identifier: Apache-2.0
// Test-only copy of the paper's eqs. 4-8 AS PRINTED: proves they give wrong angles on TV1 and
// that the product (solve_attitude) does not implement them (docs/geodesy.md errata 6-9).
#include <gtest/gtest.h>

#include <cmath>

#include "geometry_test_util.hpp"
#include "plumb/model/attitude.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

struct Printed {
  double beta_deg;
  double gamma_deg;
};

// Eqs. 4-8 literally, with only erratum 6 applied (alpha from the differences P2 - P1), as
// docs/geodesy.md describes: Rz(alpha) not transposed, the "-U'" of eq. 5, Ry(beta) and Rx(gamma)
// not transposed, gamma = atan(U'/E') (eq. 8's subscript read as P3).
Printed printed_equations(const std::vector<Observation>& o) {
  const Vec3 x1 = polar_to_neu(o[0].hz_deg, o[0].v_deg, o[0].s_m, 0.0);
  const Vec3 x2 = polar_to_neu(o[1].hz_deg, o[1].v_deg, o[1].s_m, 0.0);
  const Vec3 x3 = polar_to_neu(o[2].hz_deg, o[2].v_deg, o[2].s_m, 0.0);
  const Vec3 d2{x2[0] - x1[0], x2[1] - x1[1], x2[2] - x1[2]};
  const Vec3 d3{x3[0] - x1[0], x3[1] - x1[1], x3[2] - x1[2]};
  const double a = std::atan(d2[1] / d2[0]);  // eq. 4
  auto rz = [a](const Vec3& v) {
    return Vec3{std::cos(a) * v[0] - std::sin(a) * v[1], std::sin(a) * v[0] + std::cos(a) * v[1],
                v[2]};
  };
  const Vec3 pt2 = rz(Vec3{d2[0], d2[1], -d2[2]});  // eq. 5
  const double b = std::atan(pt2[2] / pt2[0]);
  const Vec3 pt3 = rz(d3);  // eq. 6
  const Vec3 pt3p{std::cos(b) * pt3[0] + std::sin(b) * pt3[2], pt3[1],
                  -std::sin(b) * pt3[0] + std::cos(b) * pt3[2]};  // eq. 7, Ry(beta)
  const double g = std::atan(pt3p[2] / pt3p[1]);                  // eq. 8
  return {units::rad_to_deg(b), units::rad_to_deg(g)};
}

TEST(GeometryPrintedEquations, GiveTheWrongTv1Angles) {
  const auto obs = testing::tv1_observations();
  const Printed p = printed_equations(obs);
  EXPECT_NEAR(p.beta_deg, -2.398948165, 1e-6);
  EXPECT_NEAR(p.gamma_deg, -3.153206573, 1e-6);

  auto product = solve_attitude(testing::reduced(obs), 0.0);
  ASSERT_TRUE(product);
  EXPECT_GT(std::fabs(product->attitude.beta_deg - p.beta_deg), 1.0);
  EXPECT_GT(std::fabs(product->attitude.gamma_deg - p.gamma_deg), 1.0);
}

}  // namespace
}  // namespace plumb::model
