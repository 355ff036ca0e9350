// SPDX-License-Identifier: Apache-2.0
// Tests of plumbctl's CSV reader: quoting, comments, line endings and located errors.
#include "csv.hpp"

#include <gtest/gtest.h>

namespace {

TEST(Csv, ParsesHeaderRowsCommentsAndEndings) {
  const std::string text =
      "\xEF\xBB\xBF# comment\r\nPrism, HZ_deg ,v_deg\r\n\r\nP1,1.5,\"9\"\"0\"\nP2 , 2 ,3\rP3,4,5";
  auto t = plumbctl::parse_csv(text, "obs.csv");
  ASSERT_TRUE(t) << t.error().message;
  ASSERT_EQ(t->header.size(), 3u);
  EXPECT_EQ(t->header[1], "hz_deg");
  EXPECT_EQ(t->header_line, 2u);
  ASSERT_EQ(t->rows.size(), 3u);
  EXPECT_EQ(t->rows[0].line, 4u);
  EXPECT_EQ(t->rows[0].cells[2], "9\"0");
  EXPECT_EQ(t->rows[1].cells[0], "P2");
  EXPECT_EQ(t->rows[1].columns[1], 6u);
  EXPECT_EQ(t->rows[2].line, 6u);  // a lone CR ends a line too
  EXPECT_EQ(plumbctl::find_column(*t, "V_DEG"), 2u);
  EXPECT_FALSE(plumbctl::find_column(*t, "s_m"));
}

TEST(Csv, NumberErrorsNameFileLineColumnAndColumnName) {
  auto t = plumbctl::parse_csv("prism,hz_deg\nP1,12.5\nP2,1x\nP3,\n", "f.csv");
  ASSERT_TRUE(t);
  auto ok = plumbctl::cell_double(*t, t->rows[0], 1);
  ASSERT_TRUE(ok);
  EXPECT_DOUBLE_EQ(*ok, 12.5);
  auto bad = plumbctl::cell_double(*t, t->rows[1], 1);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "f.csv:3:4: column 'hz_deg': expected a number, got '1x'");
  auto missing = plumbctl::cell_double(*t, t->rows[2], 1);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().message, "f.csv:4:4: column 'hz_deg': missing value");
  EXPECT_FALSE(plumbctl::cell_double(*t, t->rows[0], 5));
}

TEST(Csv, RejectsNanAndInfAndUnterminatedQuotes) {
  auto t = plumbctl::parse_csv("a\nnan\ninf\n+2\n", "x");
  ASSERT_TRUE(t);
  EXPECT_FALSE(plumbctl::cell_double(*t, t->rows[0], 0));
  EXPECT_FALSE(plumbctl::cell_double(*t, t->rows[1], 0));
  EXPECT_DOUBLE_EQ(*plumbctl::cell_double(*t, t->rows[2], 0), 2.0);
  auto q = plumbctl::parse_csv("a,b\n\"open,1\n", "q.csv");
  ASSERT_FALSE(q);
  EXPECT_EQ(q.error().message, "q.csv:2:1: unterminated quoted cell");
  auto empty = plumbctl::parse_csv("# only a comment\n", "e.csv");
  ASSERT_FALSE(empty);
  auto rc = plumbctl::require_column(*t, {"hz_deg", "hz"});
  ASSERT_FALSE(rc);
  EXPECT_EQ(rc.error().message, "x:1: the header has no column 'hz_deg' or 'hz'");
}

TEST(Csv, MissingFileIsAnIoError) {
  auto r = plumbctl::read_csv_file("/nonexistent/plumb.csv");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, plumb::Errc::io_error);
}

}  // namespace
