// Thrust-stand CSV reader (identify/stand_log.h). Units are converted once,
// where a cell is parsed: the rest of identify/ sees SI only.
#include "identify/stand_log.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <numbers>
#include <optional>

#include "common/errors.h"
#include "common/file_io.h"
#include "identify/csv_text.h"

namespace hoverlab::identify {
namespace {

enum class Quantity { kTime, kCommand, kSpeed, kThrust, kTorque };

// A recognised column: which quantity, the factor to SI, and for the command
// whether it is an ESC pulse width (normalised by the PWM range) or a 0..1 value.
struct ColumnKind {
  Quantity quantity;
  double to_si = 1.0;
  bool pulse_width = false;
  int preference = 0;  // higher wins when two columns carry the same quantity (optical over electrical speed)
};

[[noreturn]] void UnknownUnit(const std::string& path, int header_line, int index, const std::string& header,
                              const char* quantity, const std::string& unit, const char* known) {
  throw InputError(path, header_line, "",
                   ColumnLabel(index, header) + ": " + quantity + " in unit '" + unit + "', which is not one of " +
                       known + " (docs/identify.md)");
}

// Name "Thrust (kgf)" -> quantity thrust, factor g0. nullopt for a column the
// fits do not use (voltage, current, vibration, ...). Throws on a known
// quantity in an unknown unit.
std::optional<ColumnKind> Recognise(const std::string& path, int header_line, int index, const std::string& header) {
  constexpr double kG0 = 9.80665;  // standard gravity: kgf and gf are mass units times g0
  constexpr double kRpm = 2.0 * std::numbers::pi / 60.0;
  const std::string lower = Lower(header);
  // Plain SI names (no unit in parentheses).
  if (lower == "time_s") return ColumnKind{Quantity::kTime};
  if (lower == "command") return ColumnKind{Quantity::kCommand};
  if (lower == "esc_signal_us") return ColumnKind{Quantity::kCommand, 1.0, true};
  if (lower == "speed_rad_s") return ColumnKind{Quantity::kSpeed};
  if (lower == "speed_rpm") return ColumnKind{Quantity::kSpeed, kRpm};
  if (lower == "thrust_n") return ColumnKind{Quantity::kThrust};
  if (lower == "torque_n_m") return ColumnKind{Quantity::kTorque};
  // RCbenchmark: "Name (unit)".
  const size_t open = header.rfind('(');
  if (open == std::string::npos || header.back() != ')') {
    for (const char* q : {"time", "thrust", "torque", "esc signal", "motor optical speed", "motor electrical speed"}) {
      if (lower == q) throw InputError(path, header_line, "", ColumnLabel(index, header) + ": no unit in the column name");
    }
    return std::nullopt;
  }
  const std::string name = Lower(Trim(header.substr(0, open)));
  const std::string unit = NormalUnit(header.substr(open + 1, header.size() - open - 2));
  if (name == "time") {
    if (unit == "s") return ColumnKind{Quantity::kTime};
    if (unit == "ms") return ColumnKind{Quantity::kTime, 1e-3};
    UnknownUnit(path, header_line, index, header, "time", unit, "s, ms");
  }
  if (name == "esc signal") {
    if (unit == "us") return ColumnKind{Quantity::kCommand, 1.0, true};
    UnknownUnit(path, header_line, index, header, "ESC signal", unit, "us (µs)");
  }
  if (name == "motor optical speed" || name == "motor electrical speed") {
    const int preference = name == "motor optical speed" ? 1 : 0;
    if (unit == "rpm") return ColumnKind{Quantity::kSpeed, kRpm, false, preference};
    if (unit == "rad/s") return ColumnKind{Quantity::kSpeed, 1.0, false, preference};
    UnknownUnit(path, header_line, index, header, "speed", unit, "RPM, rad/s");
  }
  if (name == "thrust") {
    if (unit == "n") return ColumnKind{Quantity::kThrust};
    if (unit == "kgf") return ColumnKind{Quantity::kThrust, kG0};
    if (unit == "gf") return ColumnKind{Quantity::kThrust, 1e-3 * kG0};
    UnknownUnit(path, header_line, index, header, "thrust", unit, "N, kgf, gf");
  }
  if (name == "torque") {
    if (unit == "n*m" || unit == "nm" || unit == "n.m") return ColumnKind{Quantity::kTorque};
    UnknownUnit(path, header_line, index, header, "torque", unit, "N*m (N·m, Nm)");
  }
  return std::nullopt;
}

struct Binding {
  ColumnKind kind;
  StandColumn column;
};

StandColumn* Slot(StandLog& log, Quantity q) {
  switch (q) {
    case Quantity::kTime: return &log.time;
    case Quantity::kCommand: return &log.command_column;
    case Quantity::kSpeed: return &log.speed;
    case Quantity::kThrust: return &log.thrust;
    case Quantity::kTorque: return &log.torque;
  }
  return nullptr;
}

// Reads the header row into `log`'s columns; returns the binding of each
// quantity, indexed by Quantity.
std::vector<std::optional<Binding>> ReadHeader(const std::string& line, int header_line, const std::string& path,
                                               StandLog& log, const StandLogOptions& options) {
  std::vector<std::optional<Binding>> bound(5);
  const std::vector<std::string> cells = SplitCsv(line);
  bool units_in_names = false;
  for (size_t c = 0; c < cells.size(); ++c) {
    const int index = static_cast<int>(c) + 1;
    const std::optional<ColumnKind> kind = Recognise(path, header_line, index, cells[c]);
    if (!kind) continue;
    units_in_names |= cells[c].find('(') != std::string::npos;
    std::optional<Binding>& slot = bound[static_cast<size_t>(kind->quantity)];
    if (slot && slot->kind.preference == kind->preference) {
      throw InputError(path, header_line, "",
                       ColumnLabel(index, cells[c]) + ": the same quantity as " +
                           ColumnLabel(slot->column.index, slot->column.header) + ": give it once");
    }
    if (!slot || kind->preference > slot->kind.preference) slot = Binding{*kind, StandColumn{index, cells[c]}};
  }
  log.format = units_in_names ? "rcbenchmark" : "si";
  const char* names[] = {"time (\"Time (s)\" or time_s)", "command (\"ESC signal (µs)\", esc_signal_us or command)",
                         "speed (\"Motor Optical Speed (RPM)\", \"Motor Electrical Speed (RPM)\" or speed_rad_s)",
                         "thrust (\"Thrust (N)\", \"(kgf)\", \"(gf)\" or thrust_n)",
                         "torque (\"Torque (N·m)\" or torque_n_m)"};
  const bool required[] = {true, true, true, options.require_thrust, options.require_torque};
  for (size_t q = 0; q < 5; ++q) {
    if (bound[q]) *Slot(log, static_cast<Quantity>(q)) = bound[q]->column;
    if (!bound[q] && required[q]) {
      throw InputError(path, header_line, "",
                       "column " + std::to_string(cells.size() + 1) + " (past the last of " +
                           std::to_string(cells.size()) + "): no " + names[q] + " column in the header");
    }
  }
  return bound;
}

double ParseCell(const std::string& cell, const std::string& path, int line, const StandColumn& column) {
  return ParseNumber(cell, path, line, column.index, column.header);
}

// Bounds far outside any stand (a unit slip by 10^3 and more, a corrupt
// cell), so that nothing downstream squares a number into overflow.
void CheckRange(Quantity q, double v, const std::string& path, int line, const StandColumn& column) {
  struct Bound {
    double limit;
    const char* text;
  };
  static const Bound kBounds[] = {{1e7, "1e7 s"}, {100.0, "100 (normalised command)"}, {1e5, "1e5 rad/s"},
                                  {1e5, "1e5 N"}, {1e4, "1e4 N*m"}};
  const Bound& b = kBounds[static_cast<size_t>(q)];
  if (std::abs(v) > b.limit) {
    throw InputError(path, line, "",
                     ColumnLabel(column.index, column.header) + ": " + std::to_string(v) +
                         " (in SI) is beyond the plausible " + b.text + " of a thrust stand");
  }
}

}  // namespace

StandLog ParseStandLog(const std::string& text, const std::string& path, const StandLogOptions& options) {
  HOVERLAB_CHECK(options.pwm_max_us > options.pwm_min_us, "the PWM range is increasing");
  StandLog log;
  log.path = path;
  std::vector<std::optional<Binding>> bound;
  const int line_count = ForEachCsvLine(text, [&](const std::string& line, int line_number) {
    if (bound.empty()) {
      bound = ReadHeader(line, line_number, path, log, options);
      return;
    }
    const std::vector<std::string> cells = SplitCsv(line);
    std::vector<double> values(5, 0.0);
    for (size_t q = 0; q < 5; ++q) {
      if (!bound[q]) continue;
      const Binding& b = *bound[q];
      if (static_cast<size_t>(b.column.index) > cells.size()) {
        throw InputError(path, line_number, "",
                         ColumnLabel(b.column.index, b.column.header) + ": the row has only " +
                             std::to_string(cells.size()) + " cells");
      }
      double v = ParseCell(cells[static_cast<size_t>(b.column.index) - 1], path, line_number, b.column) * b.kind.to_si;
      if (b.kind.pulse_width) v = (v - options.pwm_min_us) / (options.pwm_max_us - options.pwm_min_us);
      CheckRange(static_cast<Quantity>(q), v, path, line_number, b.column);
      values[q] = v;
    }
    if (!log.time_s.empty() && values[0] < log.time_s.back()) {
      throw InputError(path, line_number, "",
                       ColumnLabel(log.time.index, log.time.header) + ": time goes backwards (" +
                           std::to_string(values[0]) + " s after " + std::to_string(log.time_s.back()) +
                           " s on line " + std::to_string(log.line.back()) + ")");
    }
    log.line.push_back(line_number);
    log.time_s.push_back(values[0]);
    log.command.push_back(values[1]);
    log.speed_rad_s.push_back(values[2]);
    if (bound[3]) log.thrust_n.push_back(values[3]);
    if (bound[4]) log.torque_n_m.push_back(values[4]);
  });
  CheckLogHasRows(path, line_count, !bound.empty(), log.rows());
  return log;
}

StandLog ReadStandLog(const std::string& path, const StandLogOptions& options) {
  const std::string bytes = ReadFile(path);
  StandLog log = ParseStandLog(bytes, path, options);
  log.sha256 = Sha256Hex(bytes);
  return log;
}

}  // namespace hoverlab::identify
