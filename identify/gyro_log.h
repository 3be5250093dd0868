// Gyro logs of a pendulum swing (docs/identify.md, "Pendulum"): time and one
// or more body rates, in a CSV with SI names (time_s, gyro_x_rad_s,
// gyro_y_rad_s, gyro_z_rad_s) or with units in the names ("Time (s)" or
// "(ms)", "Gyro X (rad/s)" or "(deg/s)", likewise Y and Z). Units are
// converted once, here; other columns are ignored; a UTF-8 byte-order mark,
// blank lines and '#' comment lines are skipped. Throws InputError naming
// the file, the line and the column for: an empty file, no time or no gyro
// column, an unknown unit, a column given twice, a cell that is not a finite
// number, time that does not increase, and fewer than two data rows.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace hoverlab::identify {

struct GyroLog {
  std::string path;
  std::string sha256;  // of the file's bytes (ReadGyroLog)
  std::vector<int> line;
  std::vector<double> time_s;
  std::array<std::vector<double>, 3> rate_rad_s;  // x, y, z; empty when the axis is not in the file
  std::array<int, 3> column{};                    // 1-based column of each axis, 0 when absent
  std::array<std::string, 3> header;

  int rows() const { return static_cast<int>(time_s.size()); }
};

GyroLog ParseGyroLog(const std::string& text, const std::string& path);
GyroLog ReadGyroLog(const std::string& path);

}  // namespace hoverlab::identify
