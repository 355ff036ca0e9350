// SPDX-License-Identifier: Apache-2.0
// A small CSV reader for plumbctl's input files (see csv.hpp).
#include "csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "plumb/csv_records.hpp"

namespace plumbctl {

plumb::Result<CsvTable> parse_csv(std::string_view text, std::string_view name) {
  CsvTable table;
  table.path = std::string(name);
  bool have_header = false;
  plumb::CsvRecords records(text);
  plumb::CsvRecord record;
  while (records.next(record)) {
    CsvRow row{record.line, std::move(record.cells), std::move(record.columns)};
    const std::size_t line_no = row.line;
    if (!have_header) {
      for (const auto& c : row.cells) table.header.push_back(plumb::ascii_lower(c));
      table.header_line = line_no;
      have_header = true;
      for (std::size_t k = 0; k < table.header.size(); ++k) {
        if (table.header[k].empty()) {
          return plumb::fail(plumb::Errc::parse_error,
                             fmt::format("{}:{}:{}: empty column name in the header", table.path,
                                         line_no, row.columns[k]));
        }
      }
      continue;
    }
    table.rows.push_back(std::move(row));
  }
  if (const auto& err = records.error()) {
    return plumb::fail(plumb::Errc::parse_error, fmt::format("{}:{}:{}: {}", table.path, err->line,
                                                             err->column, err->message));
  }
  if (!have_header) {
    return plumb::fail(plumb::Errc::parse_error,
                       fmt::format("{}: no header line (the file is empty)", table.path));
  }
  return table;
}

plumb::Result<CsvTable> read_csv_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return plumb::fail(plumb::Errc::io_error,
                       fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  }
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) {
    return plumb::fail(plumb::Errc::io_error, fmt::format("{}: read error", path));
  }
  return parse_csv(buf.str(), path);
}

std::optional<std::size_t> find_column(const CsvTable& table, std::string_view name) {
  const std::string want = plumb::ascii_lower(name);
  for (std::size_t k = 0; k < table.header.size(); ++k) {
    if (table.header[k] == want) return k;
  }
  return std::nullopt;
}

plumb::Result<std::size_t> require_column(const CsvTable& table,
                                          std::initializer_list<std::string_view> names) {
  std::string list;
  for (auto n : names) {
    if (auto k = find_column(table, n)) return *k;
    list += list.empty() ? "" : " or ";
    list += fmt::format("'{}'", n);
  }
  return plumb::fail(plumb::Errc::parse_error, fmt::format("{}:{}: the header has no column {}",
                                                           table.path, table.header_line, list));
}

std::string cell_location(const CsvTable& table, const CsvRow& row, std::size_t col) {
  const std::size_t c = col < row.columns.size() ? row.columns[col] : 1;
  return fmt::format("{}:{}:{}", table.path, row.line, c);
}

plumb::Result<std::string> cell_text(const CsvTable& table, const CsvRow& row, std::size_t col) {
  const std::string& colname = col < table.header.size() ? table.header[col] : "?";
  if (col >= row.cells.size() || row.cells[col].empty()) {
    return plumb::fail(
        plumb::Errc::parse_error,
        fmt::format("{}: column '{}': missing value", cell_location(table, row, col), colname));
  }
  return row.cells[col];
}

plumb::Result<double> cell_double(const CsvTable& table, const CsvRow& row, std::size_t col) {
  auto text = cell_text(table, row, col);
  if (!text) return plumb::unexpected(std::move(text).error());
  const std::string& s = *text;
  double v = 0.0;
  const char* first = s.data();
  if (!s.empty() && s.front() == '+') ++first;  // from_chars rejects a leading '+'
  const auto [ptr, ec] = std::from_chars(first, s.data() + s.size(), v);
  if (ec != std::errc{} || ptr != s.data() + s.size() || !std::isfinite(v)) {
    return plumb::fail(plumb::Errc::parse_error,
                       fmt::format("{}: column '{}': expected a number, got '{}'",
                                   cell_location(table, row, col), table.header[col], s));
  }
  return v;
}

}  // namespace plumbctl
