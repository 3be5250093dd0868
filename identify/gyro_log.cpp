// Gyro CSV reader (identify/gyro_log.h).
#include "identify/gyro_log.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/errors.h"
#include "common/file_io.h"
#include "identify/csv_text.h"

namespace hoverlab::identify {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Column kind: -1 time, 0..2 gyro axis, -2 ignored; `to_si` its factor.
int Recognise(const std::string& path, int header_line, int index, const std::string& header, double* to_si) {
  *to_si = 1.0;
  const std::string lower = Lower(header);
  if (lower == "time_s") return -1;
  for (int a = 0; a < 3; ++a) {
    if (lower == std::string("gyro_") + "xyz"[a] + "_rad_s") return a;
  }
  const size_t open = header.rfind('(');
  if (open == std::string::npos || header.back() != ')') return -2;
  const std::string name = Lower(Trim(header.substr(0, open)));
  const std::string unit = NormalUnit(header.substr(open + 1, header.size() - open - 2));
  int kind = -2;
  if (name == "time") kind = -1;
  for (int a = 0; a < 3; ++a) {
    if (name == std::string("gyro ") + "xyz"[a]) kind = a;
  }
  if (kind == -2) return kind;
  if (kind == -1 && (unit == "s" || unit == "ms")) {
    *to_si = unit == "ms" ? 1e-3 : 1.0;
  } else if (kind >= 0 && (unit == "rad/s" || unit == "deg/s")) {
    *to_si = unit == "deg/s" ? kDeg : 1.0;
  } else {
    throw InputError(path, header_line, "",
                     ColumnLabel(index, header) + ": unit '" + unit + "' is not one of " +
                         (kind == -1 ? "s, ms" : "rad/s, deg/s") + " (docs/identify.md)");
  }
  return kind;
}

struct Header {
  int time = 0;
  double time_to_si = 1.0;
  std::array<double, 3> rate_to_si{1.0, 1.0, 1.0};
};

Header ReadHeader(const std::string& line, int header_line, const std::string& path, GyroLog& log) {
  Header h;
  std::string time_header;
  const std::vector<std::string> cells = SplitCsv(line);
  for (size_t c = 0; c < cells.size(); ++c) {
    const int index = static_cast<int>(c) + 1;
    double to_si = 1.0;
    const int kind = Recognise(path, header_line, index, cells[c], &to_si);
    if (kind == -2) continue;
    int& slot = kind == -1 ? h.time : log.column[static_cast<size_t>(kind)];
    const std::string& first = kind == -1 ? time_header : log.header[static_cast<size_t>(kind)];
    if (slot != 0) {
      throw InputError(path, header_line, "",
                       ColumnLabel(index, cells[c]) + ": the same quantity as " + ColumnLabel(slot, first) +
                           ": give it once");
    }
    slot = index;
    if (kind == -1) {
      time_header = cells[c];
      h.time_to_si = to_si;
    } else {
      log.header[static_cast<size_t>(kind)] = cells[c];
      h.rate_to_si[static_cast<size_t>(kind)] = to_si;
    }
  }
  const std::string past = "column " + std::to_string(cells.size() + 1) + " (past the last of " +
                           std::to_string(cells.size()) + "): ";
  if (h.time == 0) throw InputError(path, header_line, "", past + "no time column (\"Time (s)\" or time_s)");
  if (std::all_of(log.column.begin(), log.column.end(), [](int c) { return c == 0; })) {
    throw InputError(path, header_line, "",
                     past + "no gyro column (\"Gyro X (rad/s)\", \"(deg/s)\", or gyro_x_rad_s; likewise y, z)");
  }
  return h;
}

}  // namespace

GyroLog ParseGyroLog(const std::string& text, const std::string& path) {
  GyroLog log;
  log.path = path;
  bool have_header = false;
  Header h;
  std::string time_header;
  const int line_count = ForEachCsvLine(text, [&](const std::string& line, int line_number) {
    const std::vector<std::string> cells = SplitCsv(line);
    if (!have_header) {
      h = ReadHeader(line, line_number, path, log);
      time_header = cells[static_cast<size_t>(h.time) - 1];
      have_header = true;
      return;
    }
    const auto cell = [&](int index, const std::string& header) {
      if (static_cast<size_t>(index) > cells.size()) {
        throw InputError(path, line_number, "",
                         ColumnLabel(index, header) + ": the row has only " + std::to_string(cells.size()) + " cells");
      }
      const double v = ParseNumber(cells[static_cast<size_t>(index) - 1], path, line_number, index, header);
      if (std::abs(v) > 1e7) {
        throw InputError(path, line_number, "", ColumnLabel(index, header) + ": beyond any gyro log (|value| > 1e7)");
      }
      return v;
    };
    const double t = cell(h.time, time_header) * h.time_to_si;
    if (!log.time_s.empty() && t <= log.time_s.back()) {
      throw InputError(path, line_number, "",
                       ColumnLabel(h.time, time_header) + ": time does not increase (" + std::to_string(t) +
                           " s after " + std::to_string(log.time_s.back()) + " s on line " +
                           std::to_string(log.line.back()) + ")");
    }
    log.time_s.push_back(t);
    log.line.push_back(line_number);
    for (size_t a = 0; a < 3; ++a) {
      if (log.column[a] != 0) log.rate_rad_s[a].push_back(cell(log.column[a], log.header[a]) * h.rate_to_si[a]);
    }
  });
  CheckLogHasRows(path, line_count, have_header, log.rows());
  return log;
}

GyroLog ReadGyroLog(const std::string& path) {
  const std::string bytes = ReadFile(path);
  GyroLog log = ParseGyroLog(bytes, path);
  log.sha256 = Sha256Hex(bytes);
  return log;
}

}  // namespace hoverlab::identify
