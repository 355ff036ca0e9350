// SPDX-License-Identifier: Apache-2.0
// The records of CSV text, as plumbctl's input files and the observation CSV
// (docs/calibration.md §7 "Observation CSV") write them: a header line like any other record,
// comma-separated cells, optional double quotes around a cell ("" is a quote inside), blank
// lines and lines starting with '#' skipped, CR/LF/CRLF endings, an optional UTF-8
// byte-order mark. Cells are trimmed of surrounding blanks (spaces, tabs). What the records
// mean is the reader's: this only splits them.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace plumb {

// `s` without the blanks (spaces, tabs) at either end.
std::string_view trim_blanks(std::string_view s);

// `s` in ASCII lower case.
std::string ascii_lower(std::string_view s);

struct CsvRecord {
  std::size_t line = 0;  // 1-based line number in the text
  std::vector<std::string> cells;
  std::vector<std::size_t> columns;  // 1-based character column where each cell starts
};

struct CsvSyntaxError {
  std::size_t line = 0;    // 1-based
  std::size_t column = 0;  // 1-based
  std::string message;     // "unterminated quoted cell", "text after a quoted cell"
};

// Reads the records one at a time, so that a reader checks each (its header first) before a
// later line's syntax error is seen.
class CsvRecords {
 public:
  // `text` must outlive the reader; a leading byte-order mark is skipped.
  explicit CsvRecords(std::string_view text);
  // The next record into `out`; false at the end of the text or at a syntax error (error()).
  bool next(CsvRecord& out);
  [[nodiscard]] const std::optional<CsvSyntaxError>& error() const { return error_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_no_ = 0;
  std::optional<CsvSyntaxError> error_;
};

}  // namespace plumb
