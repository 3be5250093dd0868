// CSV text helpers shared by the bench-log readers (identify/stand_log.h,
// identify/gyro_log.h): cells, header units and the messages that name a
// column.
#pragma once

#include <string>
#include <vector>

namespace hoverlab::identify {

// Without surrounding white space and one pair of surrounding double quotes.
std::string Trim(const std::string& s);

std::string Lower(std::string s);

// The unit as written, spaces removed, lower case, and the Unicode spellings
// the stand software uses turned into ASCII: the middle dot of N·m into '*',
// the micro sign and Greek mu of µs into 'u'.
std::string NormalUnit(const std::string& unit);

// "column 3 (Thrust (N))": how every message names a column (1-based).
std::string ColumnLabel(int index, const std::string& header);

// One CSV line split at commas outside double quotes (the stand software
// quotes nothing, but a spreadsheet re-save may); cells trimmed.
std::vector<std::string> SplitCsv(const std::string& line);

// The cell as a finite number; InputError naming the file, the line and the
// column otherwise.
double ParseNumber(const std::string& cell, const std::string& path, int line, int index, const std::string& header);

// The checks both readers make once every line is read: a header was found (else "no header and
// no data") and at least 2 data rows follow it; InputError naming the file and the last line
// otherwise. `line_count` is what ForEachCsvLine returned.
void CheckLogHasRows(const std::string& path, int line_count, bool have_header, int rows);

// Calls row(line, line_number) for every line of `text` that is neither blank nor a '#' comment,
// after a UTF-8 byte-order mark and without a trailing '\r'; line numbers count from 1. Returns
// the number of lines read (for a message about an empty log).
template <class Row>
int ForEachCsvLine(const std::string& text, Row row) {
  size_t pos = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;  // UTF-8 byte-order mark
  int line_number = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string trimmed = Trim(line);
    if (trimmed.empty() || trimmed.front() == '#') continue;  // blank, or a comment (docs/identify.md)
    row(line, line_number);
  }
  return line_number;
}

}  // namespace hoverlab::identify
