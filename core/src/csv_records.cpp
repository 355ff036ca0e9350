// SPDX-License-Identifier: Apache-2.0
#include "plumb/csv_records.hpp"

#include <cctype>

namespace plumb {
namespace {

bool blank(char c) { return c == ' ' || c == '\t'; }

// Splits one line into `out`'s cells and columns; an error's column and message, or nullopt.
std::optional<CsvSyntaxError> split_line(std::string_view line, CsvRecord& out) {
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (true) {
    while (i < n && blank(line[i])) ++i;  // leading blanks of the cell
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
      if (!closed) return CsvSyntaxError{out.line, start_col, "unterminated quoted cell"};
      while (i < n && blank(line[i])) ++i;
      if (i < n && line[i] != ',')
        return CsvSyntaxError{out.line, i + 1, "text after a quoted cell"};
    } else {
      const std::size_t end = line.find(',', i);
      const std::size_t stop = end == std::string_view::npos ? n : end;
      cell = std::string(trim_blanks(line.substr(i, stop - i)));
      i = stop;
    }
    out.cells.push_back(std::move(cell));
    out.columns.push_back(start_col);
    if (i >= n) break;
    ++i;  // the comma
  }
  return std::nullopt;
}

}  // namespace

std::string_view trim_blanks(std::string_view s) {
  while (!s.empty() && blank(s.front())) s.remove_prefix(1);
  while (!s.empty() && blank(s.back())) s.remove_suffix(1);
  return s;
}

std::string ascii_lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

CsvRecords::CsvRecords(std::string_view text) : text_(text) {
  if (text_.substr(0, 3) == "\xEF\xBB\xBF") text_.remove_prefix(3);
}

bool CsvRecords::next(CsvRecord& out) {
  if (error_) return false;
  while (pos_ < text_.size()) {
    const std::size_t eol = text_.find_first_of("\r\n", pos_);
    const std::string_view line =
        text_.substr(pos_, eol == std::string_view::npos ? text_.size() - pos_ : eol - pos_);
    ++line_no_;
    if (eol == std::string_view::npos) {
      pos_ = text_.size();
    } else {
      pos_ = eol + 1;
      if (text_[eol] == '\r' && pos_ < text_.size() && text_[pos_] == '\n') ++pos_;  // CRLF
    }
    const std::string_view content = trim_blanks(line);
    if (content.empty() || content.front() == '#') continue;
    out = CsvRecord{};
    out.line = line_no_;
    error_ = split_line(line, out);
    return !error_;
  }
  return false;
}

}  // namespace plumb
