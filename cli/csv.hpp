// SPDX-License-Identifier: Apache-2.0
// A small CSV reader for plumbctl's input files, with file:line:column in every error.
//
// Accepts a header line, comma-separated cells, optional double quotes around a cell ("" is a
// quote inside), blank lines and lines starting with '#' (comments), CR/LF/CRLF endings and a
// UTF-8 byte-order mark. Cells are trimmed of surrounding blanks.
#pragma once

#include <cstddef>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "plumb/result.hpp"

namespace plumbctl {

struct CsvRow {
  std::size_t line = 0;  // 1-based line number in the file
  std::vector<std::string> cells;
  std::vector<std::size_t> columns;  // 1-based character column where each cell starts
};

struct CsvTable {
  std::string path;                 // as given, for messages
  std::vector<std::string> header;  // lower-cased, trimmed column names
  std::size_t header_line = 0;
  std::vector<CsvRow> rows;
};

// Parses CSV text; `name` is used in error messages ("NAME:LINE:COL: ...").
plumb::Result<CsvTable> parse_csv(std::string_view text, std::string_view name);

// Reads and parses a file; errors name the file (and line/column for syntax errors).
plumb::Result<CsvTable> read_csv_file(const std::string& path);

// Index of a header column (case-insensitive), if present.
std::optional<std::size_t> find_column(const CsvTable& table, std::string_view name);

// The first present column among `names`; an error naming the file and all names if none.
plumb::Result<std::size_t> require_column(const CsvTable& table,
                                          std::initializer_list<std::string_view> names);

// "FILE:LINE:COL: " prefix for a cell (column 1 when the row is short).
std::string cell_location(const CsvTable& table, const CsvRow& row, std::size_t col);

// A cell parsed as a finite double; error "FILE:LINE:COL: column 'NAME': expected a number,
// got 'TEXT'" (or "missing value").
plumb::Result<double> cell_double(const CsvTable& table, const CsvRow& row, std::size_t col);

// A cell as text; error when the row has no such cell or it is empty.
plumb::Result<std::string> cell_text(const CsvTable& table, const CsvRow& row, std::size_t col);

}  // namespace plumbctl
