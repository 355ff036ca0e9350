// SPDX-License-Identifier: Apache-2.0
// The CSV record splitter shared by plumbctl's CSV reader and the observation CSV
// (plumb/csv_records.hpp, docs/calibration.md §7 "Observation CSV").
#include "plumb/csv_records.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace plumb {
namespace {

std::vector<CsvRecord> all_of(CsvRecords& r) {
  std::vector<CsvRecord> out;
  CsvRecord rec;
  while (r.next(rec)) out.push_back(rec);
  return out;
}

TEST(CsvRecords, QuotesBlanksCommentsLineEndsAndTheByteOrderMark) {
  // BOM, CRLF, CR, LF; a comment and a blank line; a quoted cell with "" and a comma inside.
  CsvRecords r("\xEF\xBB\xBFprism , hz\r\n# note\r\n\r  \nP1,\"a \"\"b\"\", c\"  \nP2,\t7\t");
  const auto recs = all_of(r);
  EXPECT_FALSE(r.error());
  ASSERT_EQ(recs.size(), 3u);
  EXPECT_EQ(recs[0].line, 1u);
  EXPECT_EQ(recs[0].cells, (std::vector<std::string>{"prism", "hz"}));
  EXPECT_EQ(recs[0].columns, (std::vector<std::size_t>{1, 9}));
  EXPECT_EQ(recs[1].line, 5u);
  EXPECT_EQ(recs[1].cells, (std::vector<std::string>{"P1", "a \"b\", c"}));
  EXPECT_EQ(recs[1].columns, (std::vector<std::size_t>{1, 4}));
  EXPECT_EQ(recs[2].line, 6u);
  EXPECT_EQ(recs[2].cells, (std::vector<std::string>{"P2", "7"}));
  EXPECT_EQ(recs[2].columns, (std::vector<std::size_t>{1, 5}));
}

TEST(CsvRecords, SyntaxErrorsNameLineAndColumnAfterTheRecordsBefore) {
  CsvRecords open_quote("a,b\n1,  \"x\n");
  CsvRecord rec;
  ASSERT_TRUE(open_quote.next(rec));  // the header comes first
  EXPECT_FALSE(open_quote.next(rec));
  ASSERT_TRUE(open_quote.error());
  EXPECT_EQ(open_quote.error()->line, 2u);
  EXPECT_EQ(open_quote.error()->column, 5u);
  EXPECT_EQ(open_quote.error()->message, "unterminated quoted cell");
  EXPECT_FALSE(open_quote.next(rec)) << "no record after an error";

  CsvRecords after_quote("\"x\" y,b\n");
  EXPECT_FALSE(after_quote.next(rec));
  ASSERT_TRUE(after_quote.error());
  EXPECT_EQ(after_quote.error()->line, 1u);
  EXPECT_EQ(after_quote.error()->column, 5u);
  EXPECT_EQ(after_quote.error()->message, "text after a quoted cell");
}

TEST(CsvRecords, TrimAndLower) {
  EXPECT_EQ(trim_blanks(" \t a b \t"), "a b");
  EXPECT_EQ(trim_blanks(" \t "), "");
  EXPECT_EQ(ascii_lower("Hz_DEG"), "hz_deg");
}

}  // namespace
}  // namespace plumb
