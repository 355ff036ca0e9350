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

namespace plumbctl {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// Splits one line into cells; returns an error message (empty if fine).
std::string split_line(std::string_view line, CsvRow& row) {
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (true) {
    // Skip leading blanks of the cell.
    while (i < n && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start_col = i + 1;
    std::string cell;
    if (i < n && line[i] == '"') {
      ++i;
      bool closed = false;
      while (i < n) {
        if (line[i] == '"') {
          if (i + 1 < n && line[i + 1] == '"') {
            cell.push_back('"');
            i += 2;
          } else {
            ++i;
            closed = true;
            break;
          }
        } else {
          cell.push_back(line[i++]);
        }
      }
      if (!closed) return fmt::format("{}: unterminated quoted cell", start_col);
      while (i < n && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i < n && line[i] != ',') return fmt::format("{}: text after a quoted cell", i + 1);
    } else {
      const std::size_t end = line.find(',', i);
      const std::size_t stop = end == std::string_view::npos ? n : end;
      cell = std::string(trim(line.substr(i, stop - i)));
      i = stop;
    }
    row.cells.push_back(std::move(cell));
    row.columns.push_back(start_col);
    if (i >= n) break;
    ++i;  // the comma
  }
  return {};
}

}  // namespace

plumb::Result<CsvTable> parse_csv(std::string_view text, std::string_view name) {
  CsvTable table;
  table.path = std::string(name);
  if (text.size() >= 3 && text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);

  std::size_t line_no = 0;
  std::size_t pos = 0;
  bool have_header = false;
  while (pos <= text.size()) {
    if (pos == text.size()) break;
    std::size_t eol = text.find_first_of("\r\n", pos);
    std::string_view line =
        text.substr(pos, eol == std::string_view::npos ? text.size() - pos : eol - pos);
    ++line_no;
    if (eol == std::string_view::npos) {
      pos = text.size();
    } else {
      pos = eol + 1;
      if (text[eol] == '\r' && pos < text.size() && text[pos] == '\n') ++pos;  // CRLF
    }
    const std::string_view content = trim(line);
    if (content.empty() || content.front() == '#') continue;

    CsvRow row;
    row.line = line_no;
    if (std::string err = split_line(line, row); !err.empty()) {
      return plumb::fail(plumb::Errc::parse_error,
                         fmt::format("{}:{}:{}", table.path, line_no, err));
    }
    if (!have_header) {
      for (const auto& c : row.cells) table.header.push_back(lower(c));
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
  const std::string want = lower(name);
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
