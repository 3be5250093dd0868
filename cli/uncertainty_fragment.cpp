#include "cli/uncertainty_fragment.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/errors.h"
#include "model/airframe.h"

namespace hoverlab::cli {
namespace {

// A TOML basic string of printable ASCII: other bytes become '?'.
std::string TomlString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else {
      out += (c >= 0x20 && c < 0x7F) ? c : '?';
    }
  }
  return out + "\"";
}

}  // namespace

double RelativeStdOf95(double value, double lo, double hi) {
  HOVERLAB_CHECK(std::isfinite(value) && std::isfinite(lo) && std::isfinite(hi) && value != 0 && lo <= hi,
                 "a finite non-zero estimate with a finite 95 % interval");
  return (hi - lo) / 2 / 1.96 / std::abs(value);
}

std::string UncertaintyTable(const std::string& key, double rel_std, const std::string& source) {
  char number[40];
  std::snprintf(number, sizeof number, "%.3g", rel_std);
  std::ostringstream table;
  table << "[uncertainty." << key << "]\nrel_std = " << number << "\nsource = " << TomlString(source) << "\n";
  if (rel_std <= model::kMaxRelativeStd) return table.str();
  std::ostringstream out;
  out << "# " << key << ": a relative standard deviation of " << number << " is above the "
      << model::kMaxRelativeStd << " an airframe file accepts (the measurement is too poor for a Monte Carlo "
      << "to draw from); left as a comment:\n";
  std::istringstream lines(table.str());
  for (std::string line; std::getline(lines, line);) out << "# " << line << "\n";
  return out.str();
}

}  // namespace hoverlab::cli
