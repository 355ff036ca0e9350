// SPDX-License-Identifier: Apache-2.0
// The one time formatter and parser (plumb/time_text.hpp, docs/conventions.md §8).
#include "plumb/time_text.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <ctime>
#include <string>

#include "plumb/time.hpp"

namespace {

using plumb::kNsPerS;

constexpr std::int64_t kNow = 1'797'543'600LL * kNsPerS;  // 2026-12-17T21:40:00Z

// Sets TZ for one test and restores the previous value.
class ScopedTz {
 public:
  explicit ScopedTz(const char* tz) {
    if (const char* old = std::getenv("TZ")) old_ = old, had_ = true;
    ::setenv("TZ", tz, 1);
    ::tzset();
  }
  ~ScopedTz() {
    if (had_) {
      ::setenv("TZ", old_.c_str(), 1);
    } else {
      ::unsetenv("TZ");
    }
    ::tzset();
  }
  ScopedTz(const ScopedTz&) = delete;
  ScopedTz& operator=(const ScopedTz&) = delete;

 private:
  std::string old_;
  bool had_ = false;
};

std::int64_t parsed(const std::string& text, bool local = false) {
  auto r = plumb::parse_time(text, kNow, local);
  EXPECT_TRUE(r) << text << ": " << (r ? "" : r.error().message);
  return r ? *r : 0;
}

std::string error_of(const std::string& text, bool local = false) {
  auto r = plumb::parse_time(text, kNow, local);
  EXPECT_FALSE(r) << text << " was accepted";
  return r ? std::string() : r.error().message;
}

TEST(TimeText, FormatsRfc3339UtcWithMilliseconds) {
  EXPECT_EQ(plumb::format_rfc3339_utc_ms(kNow), "2026-12-17T21:40:00.000Z");
  EXPECT_EQ(plumb::format_rfc3339_utc_ms(kNow + 123'456'789), "2026-12-17T21:40:00.123Z");
  EXPECT_EQ(plumb::format_rfc3339_utc_ms(0), "1970-01-01T00:00:00.000Z");
  // Before 1970 the fraction is still the part of the second after the printed one.
  EXPECT_EQ(plumb::format_rfc3339_utc_ms(-1), "1969-12-31T23:59:59.999Z");
  EXPECT_EQ(plumb::format_rfc3339_utc_ms(-kNsPerS), "1969-12-31T23:59:59.000Z");
}

TEST(TimeText, LeapYears) {
  // 2028-02-29 exists, 2027-02-29 does not, 2100 is no leap year, 2000 was.
  EXPECT_EQ(plumb::format_rfc3339_utc_ms(parsed("2028-02-29T12:00:00Z")),
            "2028-02-29T12:00:00.000Z");
  EXPECT_EQ(parsed("2028-03-01") - parsed("2028-02-28"), 2 * 86'400 * kNsPerS);
  EXPECT_EQ(parsed("2027-03-01") - parsed("2027-02-28"), 86'400 * kNsPerS);
  EXPECT_NE(error_of("2027-02-29").find("has no day 29"), std::string::npos);
  EXPECT_NE(error_of("2100-02-29").find("has no day 29"), std::string::npos);
  EXPECT_EQ(plumb::format_table_utc(parsed("2000-02-29 23:59:59")), "2000-02-29 23:59:59Z");
  EXPECT_EQ(plumb::format_compact_utc(parsed("2024-12-31T23:59:59Z")), "20241231T235959Z");
}

TEST(TimeText, TableFormatsRoundTrip) {
  EXPECT_EQ(plumb::format_table_utc(kNow + 999'000'000), "2026-12-17 21:40:00Z");
  for (const std::int64_t t : {kNow, kNow + 123 * plumb::kNsPerMs, std::int64_t{0}}) {
    EXPECT_EQ(parsed(plumb::format_rfc3339_utc_ms(t)), t);
    EXPECT_EQ(parsed(plumb::format_table_utc(t)), t - t % kNsPerS);
  }
}

TEST(TimeText, LocalTimeWithOffset) {
  {
    ScopedTz tz("America/New_York");
    EXPECT_EQ(plumb::format_local_with_offset(kNow), "2026-12-17 16:40:00-05:00");
    // Summer: daylight saving time.
    EXPECT_EQ(plumb::format_local_with_offset(parsed("2026-07-01T12:00:00Z")),
              "2026-07-01 08:00:00-04:00");
    EXPECT_EQ(parsed("2026-12-17 16:40", true), kNow);
    EXPECT_EQ(parsed("2026-07-01 08:00:00", true), parsed("2026-07-01T12:00:00Z"));
    // Without --local a time without zone is UTC whatever TZ says.
    EXPECT_EQ(parsed("2026-12-17 21:40:00"), kNow);
    // What --local prints is read back exactly.
    EXPECT_EQ(parsed(plumb::format_local_with_offset(kNow)), kNow);
  }
  {
    ScopedTz tz("Asia/Kolkata");
    EXPECT_EQ(plumb::format_local_with_offset(kNow), "2026-12-18 03:10:00+05:30");
    EXPECT_EQ(parsed("2026-12-18 03:10", true), kNow);
  }
}

TEST(TimeText, Offsets) {
  EXPECT_EQ(parsed("2026-12-18T03:10:00+05:30"), kNow);
  EXPECT_EQ(parsed("2026-12-18T03:10:00+0530"), kNow);
  EXPECT_EQ(parsed("2026-12-17T16:40:00-05:00"), kNow);
  EXPECT_EQ(parsed("2026-12-17T16:40-05"), kNow);
  EXPECT_EQ(parsed("2026-12-17 21:40:00z"), kNow);
  EXPECT_NE(error_of("2026-12-17T21:40:00+24:00").find("offset"), std::string::npos);
  EXPECT_NE(error_of("2026-12-17+01:00").find("needs a time of day"), std::string::npos);
}

TEST(TimeText, FractionalSeconds) {
  EXPECT_EQ(parsed("2026-12-17T21:40:00.5Z"), kNow + 500'000'000);
  EXPECT_EQ(parsed("2026-12-17T21:40:00.123456789Z"), kNow + 123'456'789);
  EXPECT_EQ(parsed("2026-12-17 21:40:00,250"), kNow + 250'000'000);
  // Digits beyond nanoseconds are dropped, not rounded.
  EXPECT_EQ(parsed("2026-12-17T21:40:00.0000000019Z"), kNow + 1);
  EXPECT_NE(error_of("2026-12-17T21:40:00.Z").find("digits after the decimal point"),
            std::string::npos);
}

TEST(TimeText, DateAndMinuteForms) {
  EXPECT_EQ(parsed("2026-12-17"), kNow - (21 * 3600 + 40 * 60) * kNsPerS);
  EXPECT_EQ(parsed("2026-12-17 21:40"), kNow);
  EXPECT_EQ(parsed("2026-12-17T21:40"), kNow);
  EXPECT_EQ(parsed("2026-12-17 21:40:00"), kNow);
}

TEST(TimeText, NowAndRelative) {
  EXPECT_EQ(parsed("now"), kNow);
  EXPECT_EQ(parsed("-90s"), kNow - 90 * kNsPerS);
  EXPECT_EQ(parsed("-15m"), kNow - 15 * 60 * kNsPerS);
  EXPECT_EQ(parsed("-12h"), kNow - 12 * 3600 * kNsPerS);
  EXPECT_EQ(parsed("-30d"), kNow - 30 * 86'400 * kNsPerS);
  EXPECT_EQ(parsed("-2w"), kNow - 14 * 86'400 * kNsPerS);
  EXPECT_EQ(parsed("-1h30m"), kNow - 5400 * kNsPerS);
  EXPECT_EQ(parsed("+5m"), kNow + 300 * kNsPerS);
  EXPECT_EQ(parsed("now-10m"), kNow - 600 * kNsPerS);
  EXPECT_EQ(parsed("now+1d"), kNow + 86'400 * kNsPerS);
}

TEST(TimeText, BadInputNamesTheTextAndTheForms) {
  const std::string e = error_of("yesterday-ish");
  EXPECT_NE(e.find("'yesterday-ish'"), std::string::npos) << e;
  EXPECT_NE(e.find("RFC 3339"), std::string::npos) << e;
  EXPECT_NE(error_of("2026-13-01").find("month 13"), std::string::npos);
  EXPECT_NE(error_of("2026-12-32").find("no day 32"), std::string::npos);
  EXPECT_NE(error_of("2026-12-17 24:00").find("hour 24"), std::string::npos);
  EXPECT_NE(error_of("2026-12-17 21:60").find("minute 60"), std::string::npos);
  EXPECT_NE(error_of("2026-12-17 21:40:61").find("second 61"), std::string::npos);
  EXPECT_NE(error_of("2026-12-17 21:40:00 UTC").find("unexpected ' UTC'"), std::string::npos);
  EXPECT_NE(error_of("-15").find("no unit"), std::string::npos);
  EXPECT_NE(error_of("-15y").find("unknown unit 'y'"), std::string::npos);
  EXPECT_NE(error_of("-").find("without an amount"), std::string::npos);
  EXPECT_NE(error_of("-999999999999d").find("too large"), std::string::npos);
  EXPECT_NE(error_of("").find("empty"), std::string::npos);
  EXPECT_NE(error_of("26-12-17").find("YYYY-MM-DD"), std::string::npos);
}

}  // namespace
