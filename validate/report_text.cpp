#include "validate/report_text.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace hoverlab::validate::report {

std::string Fmt(double v, int digits) {
  if (!std::isfinite(v)) return "—";
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

std::string ColourOf(const std::string& controller, std::size_t index) {
  if (controller == "pd") return "#0072B2";
  if (controller == "pid") return "#E69F00";
  if (controller == "lqr") return "#009E73";
  static const char* kOthers[] = {"#CC79A7", "#D55E00", "#56B4E9", "#F0E442", "#000000"};
  return kOthers[index % 5];
}

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace hoverlab::validate::report
