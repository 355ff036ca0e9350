// SPDX-License-Identifier: Apache-2.0
// Tests of plumb::Result: values, typed errors, void results, moves.
#include "plumb/result.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace {

enum class DevErr { timeout, crc };

plumb::Result<int> parse_positive(int v) {
  if (v <= 0) return plumb::fail(plumb::Errc::invalid_argument, "not positive");
  return v * 2;
}

TEST(Result, CarriesValueOrError) {
  auto ok = parse_positive(21);
  ASSERT_TRUE(ok.has_value());
  EXPECT_EQ(*ok, 42);
  auto bad = parse_positive(-1);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, plumb::Errc::invalid_argument);
  EXPECT_EQ(bad.error().message, "not positive");
  EXPECT_EQ(bad.value_or(7), 7);
}

TEST(Result, CustomErrorType) {
  plumb::Result<double, plumb::BasicError<DevErr>> r = plumb::fail(DevErr::crc, "bad crc");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, DevErr::crc);
  plumb::Result<double, plumb::BasicError<DevErr>> v = 1.5;
  EXPECT_DOUBLE_EQ(*v, 1.5);
}

TEST(Result, VoidAndMoveOnly) {
  plumb::Status s;
  EXPECT_TRUE(s);
  plumb::Status e = plumb::fail(plumb::Errc::io_error, "EIO");
  EXPECT_FALSE(e);
  EXPECT_STREQ(plumb::to_string(e.error().code), "io_error");

  plumb::Result<std::unique_ptr<int>> p = std::make_unique<int>(5);
  std::unique_ptr<int> owned = std::move(p).value();
  EXPECT_EQ(*owned, 5);
}

TEST(ResultDeathTest, WrongAccessAborts) {
  auto bad = parse_positive(0);
  EXPECT_DEATH((void)bad.value(), "");
}

}  // namespace
