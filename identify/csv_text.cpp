// CSV text helpers of the bench-log readers (identify/csv_text.h).
#include "identify/csv_text.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>

#include "common/errors.h"

namespace hoverlab::identify {

std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  std::string out = s.substr(b, e - b);
  if (out.size() >= 2 && out.front() == '"' && out.back() == '"') out = out.substr(1, out.size() - 2);
  return out;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The unit as written, spaces removed, lower case, and the Unicode spellings
// the stand software uses turned into ASCII: the middle dot of N·m into '*',
// the micro sign and Greek mu of µs into 'u'.
std::string NormalUnit(const std::string& unit) {
  std::string s;
  for (size_t i = 0; i < unit.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(unit[i]);
    if (c == 0xC2 && i + 1 < unit.size() && static_cast<unsigned char>(unit[i + 1]) == 0xB7) {
      s += '*', ++i;
    } else if ((c == 0xC2 && i + 1 < unit.size() && static_cast<unsigned char>(unit[i + 1]) == 0xB5) ||
               (c == 0xCE && i + 1 < unit.size() && static_cast<unsigned char>(unit[i + 1]) == 0xBC)) {
      s += 'u', ++i;
    } else if (!std::isspace(c)) {
      s += static_cast<char>(std::tolower(c));
    }
  }
  return s;
}

std::string ColumnLabel(int index, const std::string& header) {
  return "column " + std::to_string(index) + " (" + header + ")";
}

// Splits one CSV line at commas outside double quotes (RCbenchmark quotes
// nothing, but a spreadsheet re-save may).
std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells(1);
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == ',' && !quoted) {
      cells.emplace_back();
    } else {
      cells.back() += c;
    }
  }
  for (std::string& cell : cells) cell = Trim(cell);
  return cells;
}

double ParseNumber(const std::string& cell, const std::string& path, int line, int index, const std::string& header) {
  double value = 0.0;
  const char* begin = cell.data();
  const char* end = begin + cell.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (cell.empty() || ec != std::errc() || ptr != end || !std::isfinite(value)) {
    const std::string shown = cell.size() > 40 ? cell.substr(0, 40) + "..." : cell;
    throw InputError(path, line, "", ColumnLabel(index, header) + ": '" + shown + "' is not a finite number");
  }
  return value;
}

void CheckLogHasRows(const std::string& path, int line_count, bool have_header, int rows) {
  if (!have_header) {
    throw InputError(path, std::max(line_count, 1), "",
                     "column 1: no header and no data (empty, or only blank lines and comments)");
  }
  if (rows < 2) {
    throw InputError(path, line_count, "",
                     "column 1: " + std::to_string(rows) + " data row(s) after the header; a log needs at least 2");
  }
}

}  // namespace hoverlab::identify
