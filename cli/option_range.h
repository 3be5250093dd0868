// Range checks for numeric command-line options, applied where the number
// enters: a CLI11 validator runs on the option's text before it is converted,
// so a bad value is a usage error (exit 2) whose message names the option and
// states the accepted range in words, e.g.
//   --rate: must be a number from 1 to 100000 Hz, is 0
// NaN, Inf, trailing garbage and (for integers) anything but plain decimal
// digits are refused too; CLI11's own Range lets NaN through and prints
// PositiveNumber's range with 309 digits.
#pragma once

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace hoverlab::cli {

inline std::string RangeNumberText(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

// A finite number x with lo <= x <= hi (or lo < x <= hi when `lower_open`).
// `unit` follows the numbers in the message ("Hz", "s", "" for none).
inline CLI::Validator NumberIn(double lo, double hi, const std::string& unit, bool lower_open = false) {
  const std::string suffix = unit.empty() ? "" : " " + unit;
  const std::string range = lower_open ? "above " + RangeNumberText(lo) + " and at most " +
                                             RangeNumberText(hi) + suffix
                                       : "from " + RangeNumberText(lo) + " to " + RangeNumberText(hi) + suffix;
  auto check = [lo, hi, lower_open, range](std::string& text) -> std::string {
    errno = 0;
    char* end = nullptr;
    const double x = std::strtod(text.c_str(), &end);
    const bool parsed = !text.empty() && end == text.c_str() + text.size() && errno != ERANGE;
    const bool inside = std::isfinite(x) && (lower_open ? x > lo : x >= lo) && x <= hi;
    if (parsed && inside) return {};
    return "must be a number " + range + ", is '" + text + "'";
  };
  return CLI::Validator(check, "number " + range);
}

// A plain decimal integer (no exponent, no leading zeros, no base prefix)
// with lo <= x <= hi.
inline CLI::Validator IntegerIn(long long lo, long long hi, const std::string& unit = "") {
  const std::string suffix = unit.empty() ? "" : " " + unit;
  const std::string range = "from " + std::to_string(lo) + " to " + std::to_string(hi) + suffix;
  auto check = [lo, hi, range](std::string& text) -> std::string {
    const size_t start = !text.empty() && (text[0] == '-' || text[0] == '+') ? 1 : 0;
    bool plain = text.size() > start && text.find_first_not_of("0123456789", start) == std::string::npos &&
                 !(text[start] == '0' && text.size() > start + 1);
    long long x = 0;
    if (plain) {
      errno = 0;
      x = std::strtoll(text.c_str(), nullptr, 10);
      plain = errno != ERANGE;
    }
    if (plain && x >= lo && x <= hi) return {};
    return "must be an integer " + range + ", is '" + text + "'";
  };
  return CLI::Validator(check, "integer " + range);
}

}  // namespace hoverlab::cli
