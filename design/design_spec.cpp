#include "design/design_spec.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "common/errors.h"
#include "common/file_io.h"
#include "common/toml_text.h"
#include "model/state_names.h"

namespace hoverlab::design {
namespace {

const std::vector<std::string> kAxes = {"roll", "pitch", "yaw", "z"};
const std::vector<std::string>& kStates = model::RigidBodyStateNames();
const std::vector<std::string>& kInputs = model::VirtualInputNames();

int LineOf(const toml::node& node, int fallback) {
  const int line = static_cast<int>(node.source().begin.line);
  return line > 0 ? line : fallback;
}

bool Contains(const std::vector<std::string>& list, const std::string& value) {
  return std::find(list.begin(), list.end(), value) != list.end();
}

std::string Join(const std::vector<std::string>& list) {
  std::string out;
  for (const auto& s : list) out += (out.empty() ? "" : ", ") + s;
  return out;
}

class SpecParser {
 public:
  explicit SpecParser(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const std::string& key, const toml::node& node, int fallback,
                         const std::string& message) const {
    throw InputError(file_, LineOf(node, fallback), key, message);
  }

  // Rejects keys of `table` that are not in `allowed`.
  void CheckKeys(const toml::table& table, const std::string& prefix,
                 const std::vector<std::string>& allowed) const {
    for (const auto& [key, node] : table) {
      const std::string name(key.str());
      if (!Contains(allowed, name)) {
        const int line = static_cast<int>(key.source().begin.line);
        throw InputError(file_, line > 0 ? line : LineOf(node, LineOf(table, 0)),
                         prefix.empty() ? name : prefix + "." + name,
                         "unknown key (allowed: " + Join(allowed) + ")");
      }
    }
  }

  const toml::table& TableAt(const toml::node& node, const std::string& key) const {
    const auto* table = node.as_table();
    if (!table) Fail(key, node, 0, "must be a table");
    return *table;
  }

  // A number (integer or float) that must be positive and finite.
  double Positive(const toml::node& node, const std::string& key) const {
    std::optional<double> v;
    if (auto f = node.value<double>()) v = *f;
    if (!v) Fail(key, node, 0, "must be a number");
    if (!(*v > 0) || !std::isfinite(*v)) {
      std::ostringstream os;
      os << "must be a positive finite number, got " << *v;
      Fail(key, node, 0, os.str());
    }
    return *v;
  }

  // Positive() plus lo <= value <= hi, the range in words.
  double InRange(const toml::node& node, const std::string& key, double lo, double hi,
                 const char* unit) const {
    const double v = Positive(node, key);
    if (!(v >= lo && v <= hi)) {
      std::ostringstream os;
      os << "must be from " << lo << " to " << hi << " " << unit << ", got " << v;
      Fail(key, node, 0, os.str());
    }
    return v;
  }

  AxisTargetSpec Axis(const toml::table& table, const std::string& prefix, bool pid) const {
    std::vector<std::string> allowed = {"damping_ratio", "natural_frequency_rad_s",
                                        "derivative_filter_rad_s"};
    if (pid) allowed.push_back("extra_pole_rad_s");
    CheckKeys(table, prefix, allowed);
    AxisTargetSpec out;
    for (const auto& [key, node] : table) {
      const std::string name(key.str());
      const std::string full = prefix + "." + name;
      // Frequencies beyond 1e6 rad/s are far above any loop's Nyquist frequency.
      const double v = name == "damping_ratio" ? Positive(node, full) : InRange(node, full, 1e-6, 1e6, "rad/s");
      if (name == "damping_ratio") {
        if (!(v < 1)) Fail(full, node, 0, "damping ratio must be in (0, 1) for a complex pair");
        out.damping_ratio = v;
      } else if (name == "natural_frequency_rad_s") {
        out.natural_frequency_rad_s = v;
      } else if (name == "derivative_filter_rad_s") {
        out.derivative_filter_rad_s = v;
      } else {
        out.extra_pole_rad_s = v;
      }
    }
    return out;
  }

  std::map<std::string, AxisTargetSpec> Axes(const toml::node& node, const std::string& prefix,
                                             bool pid) const {
    const auto& table = TableAt(node, prefix);
    CheckKeys(table, prefix, kAxes);
    std::map<std::string, AxisTargetSpec> out;
    for (const auto& [key, child] : table) {
      const std::string name(key.str());
      out[name] = Axis(TableAt(child, prefix + "." + name), prefix + "." + name, pid);
    }
    return out;
  }

  std::map<std::string, double> Maxima(const toml::node& node, const std::string& prefix,
                                       const std::vector<std::string>& allowed) const {
    const auto& table = TableAt(node, prefix);
    CheckKeys(table, prefix, allowed);
    std::map<std::string, double> out;
    for (const auto& [key, child] : table) {
      const std::string name(key.str());
      // Bryson weights are 1 / max^2: beyond 1e-6 .. 1e6 (SI) they lose every digit of the others.
      out[name] = InRange(child, prefix + "." + name, 1e-6, 1e6, "(SI units of the entry)");
    }
    return out;
  }

  LqrSpec Lqr(const toml::node& node) const {
    const auto& table = TableAt(node, "lqr");
    CheckKeys(table, "lqr", {"loops", "integral_outputs", "max_deviation", "max_input",
                             "max_integral", "input_fraction"});
    LqrSpec out;
    for (const auto& [key, child] : table) {
      const std::string name(key.str());
      const std::string full = "lqr." + name;
      if (name == "loops") {
        const auto s = child.value<std::string>();
        if (!s) Fail(full, child, 0, "must be a string");
        if (*s == "attitude_altitude") out.loops = LqrLoops::kAttitudeAltitude;
        else if (*s == "full_hover") out.loops = LqrLoops::kFullHover;
        else Fail(full, child, 0, "must be \"attitude_altitude\" or \"full_hover\", got \"" + *s + "\"");
      } else if (name == "integral_outputs") {
        const auto* array = child.as_array();
        if (!array) Fail(full, child, 0, "must be an array of state names");
        std::vector<std::string> outputs;
        for (const auto& element : *array) {
          const auto s = element.value<std::string>();
          if (!s || !Contains(kStates, *s))
            Fail(full, element, LineOf(child, 0), "entries must be state names (" + Join(kStates) + ")");
          if (Contains(outputs, *s)) Fail(full, element, LineOf(child, 0), "\"" + *s + "\" listed twice");
          outputs.push_back(*s);
        }
        if (outputs.size() > 4) Fail(full, child, 0, "at most 4 integral outputs (one per virtual input)");
        out.integral_outputs = outputs;
      } else if (name == "max_deviation") {
        out.max_deviation = Maxima(child, full, kStates);
      } else if (name == "max_input") {
        out.max_input = Maxima(child, full, kInputs);
      } else if (name == "max_integral") {
        out.max_integral = Maxima(child, full, kStates);
      } else {
        const double v = Positive(child, full);
        if (v > 1) Fail(full, child, 0, "must be in (0, 1]");
        out.input_fraction = v;
      }
    }
    return out;
  }

  DesignSpec Parse(const std::string& text) const {
    CheckTomlText(text, file_, "design spec");  // toml++ 3.3 has undefined behaviour on some text
    toml::table root;
    try {
      root = toml::parse(text, file_);
    } catch (const toml::parse_error& error) {
      throw InputError(file_, std::max(1, static_cast<int>(error.source().begin.line)), "",
                       std::string(error.description()));
    }
    CheckKeys(root, "", {"loop_rate_hz", "computation_delay_samples", "pd", "pid", "lqr"});
    DesignSpec spec;
    spec.source = file_;
    for (const auto& [key, node] : root) {
      const std::string name(key.str());
      if (name == "loop_rate_hz") {
        const double v = Positive(node, name);
        if (!(v >= kMinLoopRateHz && v <= kMaxLoopRateHz)) {
          std::ostringstream os;
          os << "must be from " << kMinLoopRateHz << " to " << kMaxLoopRateHz << " Hz, got " << v;
          Fail(name, node, 0, os.str());
        }
        spec.loop_rate_hz = v;
      } else if (name == "computation_delay_samples") {
        const auto v = node.value_exact<int64_t>();
        if (!v || (*v != 0 && *v != 1)) Fail(name, node, 0, "must be the integer 0 or 1");
        spec.computation_delay_samples = static_cast<int>(*v);
      } else if (name == "pd") {
        spec.pd = Axes(node, "pd", false);
      } else if (name == "pid") {
        spec.pid = Axes(node, "pid", true);
      } else {
        spec.lqr = Lqr(node);
      }
    }
    return spec;
  }

 private:
  std::string file_;
};

}  // namespace

DesignSpec ParseDesignSpec(const std::string& text, const std::string& name_for_messages) {
  return SpecParser(name_for_messages).Parse(text);
}

DesignSpec LoadDesignSpec(const std::string& path) {
  return ParseDesignSpec(ReadFile(path), path);
}

}  // namespace hoverlab::design
