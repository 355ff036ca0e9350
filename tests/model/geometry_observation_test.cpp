// SPDX-License-Identifier: Apache-2.0
// Tests of observation reduction (face II, averaging, Hz wrap-around) and eq. 3.
#include <gtest/gtest.h>

#include "geometry_test_util.hpp"
#include "plumb/model/geometry.hpp"
#include "plumb/units.hpp"

namespace plumb::model {
namespace {

TEST(GeometryObservation, AngleUnits) {
  EXPECT_DOUBLE_EQ(angle_to_deg(100.0, AngleUnit::gon), 90.0);
  EXPECT_DOUBLE_EQ(angle_to_deg(12.5, AngleUnit::deg), 12.5);
  EXPECT_NEAR(angle_to_deg(12.3045, AngleUnit::dms), 12.5125, 1e-12);
}

TEST(GeometryObservation, Eq3Axes) {
  // conventions §2: E is 90 deg clockwise from N; V is a zenith angle; A = Hz + omega.
  const Vec3 n = polar_to_neu(0.0, 90.0, 10.0, 0.0);
  const Vec3 e = polar_to_neu(90.0, 90.0, 10.0, 0.0);
  const Vec3 up = polar_to_neu(123.0, 0.0, 10.0, 0.0);
  const Vec3 e_by_omega = polar_to_neu(60.0, 90.0, 10.0, 30.0);
  EXPECT_NEAR(n[0], 10.0, 1e-12);
  EXPECT_NEAR(n[1], 0.0, 1e-12);
  EXPECT_NEAR(e[1], 10.0, 1e-12);
  EXPECT_NEAR(up[2], 10.0, 1e-12);
  EXPECT_NEAR(e_by_omega[1], 10.0, 1e-12);
}

TEST(GeometryObservation, PolarRoundTrip) {
  for (Face f : {Face::one, Face::two}) {
    const Vec3 x{-3.2, 7.1, 1.4};
    const Observation o = neu_to_polar(x, 20.0, f, "P1");
    EXPECT_EQ(o.v_deg >= 180.0, f == Face::two);
    auto red = reduce_observations(std::vector<Observation>{o});
    ASSERT_TRUE(red);
    const Vec3 back = polar_to_neu((*red)[0].hz_deg, (*red)[0].v_deg, (*red)[0].s_m, 20.0);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], x[i], 1e-12);
  }
}

TEST(GeometryObservation, FaceTwoIsReducedToFaceOne) {
  auto face1 = testing::tv1_observations();
  std::vector<Observation> face2 = face1;
  for (auto& o : face2) {
    o.hz_deg = units::wrap_360_deg(o.hz_deg + 180.0);
    o.v_deg = 360.0 - o.v_deg;
  }
  auto r1 = reduce_observations(face1);
  auto r2 = reduce_observations(face2);
  ASSERT_TRUE(r1 && r2);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR((*r2)[i].hz_deg, (*r1)[i].hz_deg, 1e-12);
    EXPECT_NEAR((*r2)[i].v_deg, (*r1)[i].v_deg, 1e-12);
    EXPECT_EQ((*r2)[i].n_face2, 1);
    EXPECT_EQ((*r2)[i].n_face1, 0);
  }
}

TEST(GeometryObservation, AveragingAcrossTheZeroOfTheCircle) {
  // Face I at 359.9990 deg, face II at 180.0030 deg (= 0.0030 face I): mean 0.0010, not 180.
  std::vector<Observation> obs = {{"P1", 359.9990, 90.0010, 10.000, std::nullopt},
                                  {"P1", 180.0030, 270.0010, 10.002, std::nullopt}};
  auto red = reduce_observations(obs);
  ASSERT_TRUE(red);
  ASSERT_EQ(red->size(), 1u);
  const auto& r = (*red)[0];
  EXPECT_NEAR(r.hz_deg, 0.0010, 1e-9);
  EXPECT_NEAR(r.v_deg, 90.0, 1e-9);  // (90.0010 + (360 - 270.0010)) / 2
  EXPECT_NEAR(r.s_m, 10.001, 1e-12);
  EXPECT_NEAR(r.hz_spread_deg, 0.0040, 1e-9);
  EXPECT_EQ(r.count(), 2);
  // Mean below zero wraps to just under 360.
  obs = {{"P1", 359.9950, 90.0, 10.0, std::nullopt}, {"P1", 0.0010, 90.0, 10.0, std::nullopt}};
  red = reduce_observations(obs);
  ASSERT_TRUE(red);
  EXPECT_NEAR((*red)[0].hz_deg, 359.9980, 1e-9);
}

TEST(GeometryObservation, IndexErrorCancelsInTheTwoFaceMean) {
  // Zenith 88 deg with an index error of +10": face I reads 88 + 10", face II 272 + 10".
  const double ie = units::arcsec_to_deg(10.0);
  std::vector<Observation> obs = {{"P1", 10.0, 88.0 + ie, 10.0, std::nullopt},
                                  {"P1", 190.0, 272.0 + ie, 10.0, std::nullopt}};
  auto red = reduce_observations(obs);
  ASSERT_TRUE(red);
  EXPECT_NEAR((*red)[0].v_deg, 88.0, 1e-12);
}

TEST(GeometryObservation, OrderAndTime) {
  std::vector<Observation> obs = {{"P2", 10.0, 90.0, 10.0, 1000},
                                  {"P1", 11.0, 90.0, 10.0, std::nullopt},
                                  {"P2", 10.0, 90.0, 10.0, 3000}};
  auto red = reduce_observations(obs);
  ASSERT_TRUE(red);
  ASSERT_EQ(red->size(), 2u);
  EXPECT_EQ((*red)[0].prism, "P2");
  EXPECT_EQ((*red)[1].prism, "P1");
  EXPECT_EQ((*red)[0].utc_ns, 2000);
  EXPECT_FALSE((*red)[1].utc_ns);
}

}  // namespace
}  // namespace plumb::model
