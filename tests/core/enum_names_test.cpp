// SPDX-License-Identifier: Apache-2.0
// Tests of plumb::EnumName tables (enum_names.hpp): names both ways, the fallback for a value
// a table does not list, exact matching, and use in constant expressions.
#include "plumb/enum_names.hpp"

#include <gtest/gtest.h>

#include <string>
#include <string_view>

namespace {

enum class Colour { red, green, blue, ultraviolet };

constexpr plumb::EnumName<Colour> kColourNames[] = {
    {Colour::red, "red"},
    {Colour::green, "green"},
    {Colour::blue, "blue"},
};

TEST(EnumNames, NameOfEachListedValue) {
  EXPECT_STREQ(plumb::name_of(kColourNames, Colour::red, "?"), "red");
  EXPECT_STREQ(plumb::name_of(kColourNames, Colour::green, "?"), "green");
  EXPECT_STREQ(plumb::name_of(kColourNames, Colour::blue, "?"), "blue");
}

TEST(EnumNames, FallbackForAValueNotListed) {
  EXPECT_STREQ(plumb::name_of(kColourNames, Colour::ultraviolet, "unknown"), "unknown");
  EXPECT_STREQ(plumb::name_of(kColourNames, static_cast<Colour>(200), "?"), "?");
}

TEST(EnumNames, FromNameRoundTripsEveryEntry) {
  for (const auto& entry : kColourNames) {
    const auto v = plumb::from_name(kColourNames, entry.name);
    ASSERT_TRUE(v.has_value()) << entry.name;
    EXPECT_EQ(*v, entry.value);
  }
}

TEST(EnumNames, FromNameIsExact) {
  EXPECT_FALSE(plumb::from_name(kColourNames, "Red"));
  EXPECT_FALSE(plumb::from_name(kColourNames, "red "));
  EXPECT_FALSE(plumb::from_name(kColourNames, ""));
  EXPECT_FALSE(plumb::from_name(kColourNames, "ultraviolet"));
  const std::string owned = "blue";  // a std::string converts to the string_view parameter
  EXPECT_EQ(plumb::from_name(kColourNames, owned), Colour::blue);
  EXPECT_EQ(plumb::from_name(kColourNames, std::string_view("greenish").substr(0, 5)),
            Colour::green);
}

TEST(EnumNames, FirstEntryWinsWhenANameRepeats) {
  // Two values may share a text (alarm units: tilt and disagreement are both "deg"):
  // from_name then gives the first.
  constexpr plumb::EnumName<Colour> kShared[] = {{Colour::red, "warm"}, {Colour::blue, "warm"}};
  EXPECT_EQ(plumb::from_name(kShared, "warm"), Colour::red);
  EXPECT_STREQ(plumb::name_of(kShared, Colour::blue, "?"), "warm");
}

// Both look-ups work at compile time (result.hpp's and driver.hpp's to_string are constexpr).
static_assert(std::string_view(plumb::name_of(kColourNames, Colour::blue, "?")) == "blue");
static_assert(plumb::from_name(kColourNames, "green") == Colour::green);
static_assert(!plumb::from_name(kColourNames, "purple").has_value());

}  // namespace
