// Thrust-stand logs (docs/identify.md): the CSV that Tyto Robotics /
// RCbenchmark software writes, and a plain CSV with SI column names.
//
// The reader recognises columns by name and unit, converts every value to SI
// once, here, and ignores every other column:
//   time     "Time (s)" | "Time (ms)" | time_s                     -> s
//   command  "ESC signal (us)" (also "µs") | esc_signal_us        -> normalised
//            by the PWM range of StandLogOptions; command (already 0..1)
//   speed    "Motor Optical Speed (RPM)" (preferred when both are present) |
//            "Motor Electrical Speed (RPM)" | speed_rad_s | speed_rpm -> rad/s
//   thrust   "Thrust (kgf)" | "(gf)" | "(N)" | thrust_n                -> N
//   torque   "Torque (N·m)" (also N*m, Nm, N.m) | torque_n_m         -> N*m
// A UTF-8 byte-order mark is skipped; fields may be quoted; blank lines and
// lines that start with '#' (comments: what the stand software never writes,
// so a file can say where it came from) are skipped; the first other line is
// the header. Throws InputError naming the file, the line and the column for:
// an empty file, a missing time, command or speed column (thrust and torque
// too when the options require them), a recognised quantity in a unit it does
// not know, a column given twice, a cell that is not a finite number or lies
// beyond what any stand measures (1e5 rad/s, 1e5 N, 1e4 N*m, 1e7 s), time
// that goes backwards, and fewer than two data rows.
#pragma once

#include <string>
#include <vector>

namespace hoverlab::identify {

struct StandLogOptions {
  double pwm_min_us = 1000.0;  // ESC signal that is command 0
  double pwm_max_us = 2000.0;  // ESC signal that is command 1
  bool require_thrust = true;
  bool require_torque = true;
};

// One recognised column: its 1-based position and its header text.
struct StandColumn {
  int index = 0;  // 0: not in the file
  std::string header;
};

struct StandLog {
  std::string path;    // as given, for messages
  std::string sha256;  // of the file's bytes (ReadStandLog; empty from ParseStandLog)
  std::vector<int> line;  // 1-based line of each row in the file
  std::vector<double> time_s, command, speed_rad_s, thrust_n, torque_n_m;  // thrust/torque empty if absent
  StandColumn time, command_column, speed, thrust, torque;
  std::string format;  // "rcbenchmark" (units in the headers) or "si"

  int rows() const { return static_cast<int>(time_s.size()); }
};

// Parses the text of a log; `path` names it in messages. Throws InputError.
StandLog ParseStandLog(const std::string& text, const std::string& path, const StandLogOptions& options);

// Reads and parses the file at `path` (a directory or a missing file is an
// InputError naming it) and records the SHA-256 of its bytes.
StandLog ReadStandLog(const std::string& path, const StandLogOptions& options);

}  // namespace hoverlab::identify
