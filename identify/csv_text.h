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

}  // namespace hoverlab::identify
