// SPDX-License-Identifier: Apache-2.0
// The configured bracket-to-tower offset reaches the pipeline: corrected tilt shifts by the
// surveyed offset (docs/conventions.md §6, model/apply.hpp step 4) and tower values say
// whether the offset is known.
#include <gtest/gtest.h>

#include <string>

#include "plumb/daemon/pipeline.hpp"
#include "two_level_config.hpp"

namespace {

using plumb::daemon::Pipeline;
using plumb::daemon::test::reading;

using plumb::daemon::test::config_text;

Pipeline pipeline(const std::string& extra1, const std::string& extra2) {
  auto cfg = plumb::config::parse(config_text(extra1, extra2), "t.toml");
  EXPECT_TRUE(cfg) << cfg.error().message();
  auto p = Pipeline::create(*cfg, {});
  EXPECT_TRUE(p) << p.error().message;
  return std::move(*p);
}

const std::string kOffset = "bracket_offset_x_deg = 0.05\nbracket_offset_y_deg = -0.03\n";

TEST(BracketOffset, ShiftsTheCorrectedTiltOfAStraightSensor) {
  auto without = pipeline("", "");
  auto with = pipeline("", kOffset);
  const auto a = without.process(reading("s2", 0.1, 0.2, 1));
  const auto b = with.process(reading("s2", 0.1, 0.2, 1));
  ASSERT_TRUE(a.corrected && b.corrected);
  EXPECT_NEAR(a.corrected->xt_deg, 0.1, 1e-9);
  EXPECT_NEAR(a.corrected->yt_deg, 0.2, 1e-9);
  // By hand (python): u_T,h = (sin 0.1 + sin 0.05, sin 0.2 + sin -0.03) deg, X_T = asin(u_x).
  EXPECT_NEAR(b.corrected->xt_deg, 0.150000114232, 1e-9);
  EXPECT_NEAR(b.corrected->yt_deg, 0.169999844645, 1e-9);
  // The raw values are stored unchanged.
  EXPECT_DOUBLE_EQ(b.x_deg, 0.1);
  EXPECT_DOUBLE_EQ(b.y_deg, 0.2);
}

TEST(BracketOffset, IsInPlatformAxesAndTheYawCorrectionRotatesIt) {
  // s1 is turned 90 deg: its platform's N_PT lies along y_T, so b_x shifts Y_T and b_y
  // shifts X_T with the opposite sign (u_T,h = R2(90) (u_P,h + sin b)).
  auto with = pipeline(kOffset, "");
  const auto s = with.process(reading("s1", 0.1, 0.2, 1));  // X = -0.2, Y = 0.1
  ASSERT_TRUE(s.corrected);
  EXPECT_NEAR(s.corrected->xt_deg, -0.069999968015, 1e-9);
  EXPECT_NEAR(s.corrected->yt_deg, -0.149999771536, 1e-9);
  // A yaw correction of 1 deg rotates the platform's horizontal up vector by R2(1 deg).
  auto yawed = pipeline("", kOffset + "bracket_yaw_correction_deg = 1.0\n");
  const auto t = yawed.process(reading("s2", 0.1, 0.2, 1));
  ASSERT_TRUE(t.corrected);
  EXPECT_NEAR(t.corrected->xt_deg, 0.147010356441, 1e-9);
  EXPECT_NEAR(t.corrected->yt_deg, 0.172591824436, 1e-9);
}

TEST(BracketOffset, TowerValuesSayWhetherEveryLevelsOffsetIsKnown) {
  const std::int64_t s = 1'000'000'000;
  auto feed = [&](Pipeline& p) {
    (void)p.process(reading("s1", 0.0, 0.0, 1 * s));
    (void)p.process(reading("s2", 0.0, 0.0, 1 * s));
    return p.tower(plumb::mono_time(2 * s), plumb::Nanos(5 * s));
  };
  auto none = pipeline("", "");
  auto one = pipeline("", kOffset);
  auto both = pipeline(kOffset, kOffset);
  const auto a = feed(none);
  const auto b = feed(one);
  const auto c = feed(both);
  ASSERT_TRUE(a && b && c);
  EXPECT_FALSE(a->bracket_offset_known);
  EXPECT_FALSE(b->bracket_offset_known);  // one level's offset unknown: the tower's too
  EXPECT_TRUE(c->bracket_offset_known);
  // A level tilted by its bracket offset moves the tower's top (L2 X_T = 0.05 deg > 0: +x_T
  // end up, the axis leans towards -x_T).
  EXPECT_NEAR(a->top.dx_t_m, 0.0, 1e-12);
  EXPECT_LT(b->top.dx_t_m, -1e-3);
}

}  // namespace
