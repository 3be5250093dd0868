// Tune spec loader (tune_spec.h, docs/tune-spec.md).
#include "design/tune_spec.h"

#include <cmath>
#include <set>
#include <sstream>
#include <toml++/toml.h>

#include "design/design_spec.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/toml_text.h"

namespace hoverlab::design {
namespace {

class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  // Rejects keys of `table` outside `allowed` (a typo must not be ignored).
  void OnlyKeys(const toml::table& table, const std::string& prefix,
                const std::set<std::string>& allowed) const {
    for (const auto& [key, node] : table) {
      const std::string name(key.str());
      if (!allowed.count(name)) {
        throw InputError(file_, Line(node), Join(prefix, name), "unknown key");
      }
    }
  }

  void Number(const toml::table& table, const std::string& prefix, const char* key, double& out,
              double min, double max, bool min_exclusive = false) const {
    const toml::node* node = table.get(key);
    if (!node) return;
    std::optional<double> value = node->value<double>();
    if (!node->is_number() || !value) {
      throw InputError(file_, Line(*node), Join(prefix, key), "expected a number");
    }
    const bool below = min_exclusive ? !(*value > min) : !(*value >= min);
    if (!std::isfinite(*value) || below || !(*value <= max)) {
      std::ostringstream message;
      message << "value " << *value << " outside " << (min_exclusive ? "(" : "[") << min << ", "
              << max << "]";
      throw InputError(file_, Line(*node), Join(prefix, key), message.str());
    }
    out = *value;
  }

  void Integer(const toml::table& table, const std::string& prefix, const char* key, int& out,
               int min, int max) const {
    const toml::node* node = table.get(key);
    if (!node) return;
    if (!node->is_integer()) {
      throw InputError(file_, Line(*node), Join(prefix, key), "expected an integer");
    }
    const int64_t value = *node->value<int64_t>();
    if (value < min || value > max) {
      throw InputError(file_, Line(*node), Join(prefix, key),
                       "value " + std::to_string(value) + " outside [" + std::to_string(min) +
                           ", " + std::to_string(max) + "]");
    }
    out = static_cast<int>(value);
  }

  void Bool(const toml::table& table, const std::string& prefix, const char* key,
            bool& out) const {
    const toml::node* node = table.get(key);
    if (!node) return;
    if (!node->is_boolean()) {
      throw InputError(file_, Line(*node), Join(prefix, key), "expected true or false");
    }
    out = *node->value<bool>();
  }

  void Choice(const toml::table& table, const std::string& prefix, const char* key,
              std::string& out, const std::set<std::string>& allowed) const {
    const toml::node* node = table.get(key);
    if (!node) return;
    if (!node->is_string()) {
      throw InputError(file_, Line(*node), Join(prefix, key), "expected a string");
    }
    const std::string value = *node->value<std::string>();
    if (!allowed.count(value)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw InputError(file_, Line(*node), Join(prefix, key),
                       "'" + value + "' is not one of " + list);
    }
    out = value;
  }

  const toml::table* Table(const toml::table& table, const std::string& prefix,
                           const char* key) const {
    const toml::node* node = table.get(key);
    if (!node) return nullptr;
    if (!node->is_table()) {
      throw InputError(file_, Line(*node), Join(prefix, key), "expected a table");
    }
    return node->as_table();
  }

  static int Line(const toml::node& node) {
    return static_cast<int>(node.source().begin.line);
  }
  static std::string Join(const std::string& prefix, const std::string& key) {
    return prefix.empty() ? key : prefix + "." + key;
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

void ReadAxis(const Reader& r, const toml::table& t, const std::string& prefix,
              TuneAxisSpec& axis) {
  r.OnlyKeys(t, prefix,
             {"enabled", "kp_min", "kp_max", "ki_min", "ki_max", "kd_min", "kd_max",
              "filter_min_rad_s", "filter_max_rad_s", "max_measured", "max_rate",
              "max_integral", "max_output", "initial_measured", "initial_rate"});
  r.Bool(t, prefix, "enabled", axis.enabled);
  GainBounds& b = axis.bounds;
  r.Number(t, prefix, "kp_min", b.kp_min, 0, 1e9);
  r.Number(t, prefix, "kp_max", b.kp_max, 0, 1e9, true);
  r.Number(t, prefix, "ki_min", b.ki_min, 0, 1e9);
  r.Number(t, prefix, "ki_max", b.ki_max, 0, 1e9);
  r.Number(t, prefix, "kd_min", b.kd_min, 0, 1e9);
  r.Number(t, prefix, "kd_max", b.kd_max, 0, 1e9, true);
  r.Number(t, prefix, "filter_min_rad_s", b.filter_min_rad_s, 0, 1e6, true);
  r.Number(t, prefix, "filter_max_rad_s", b.filter_max_rad_s, 0, 1e6, true);
  AxisWeights& w = axis.weights;
  r.Number(t, prefix, "max_measured", w.max_measured, 0, 1e6, true);
  r.Number(t, prefix, "max_rate", w.max_rate, 0, 1e6, true);
  r.Number(t, prefix, "max_integral", w.max_integral, 0, 1e6, true);
  r.Number(t, prefix, "max_output", w.max_output, 0, 1e6);
  r.Number(t, prefix, "initial_measured", w.initial_measured, 0, 1e6);
  r.Number(t, prefix, "initial_rate", w.initial_rate, 0, 1e6);
  auto check_order = [&](double lo, double hi, const char* key) {
    if (lo > hi) {
      throw InputError(r.file(), Reader::Line(*t.get(key)), prefix + "." + key,
                       "lower bound above upper bound");
    }
  };
  if (t.get("kp_max")) check_order(b.kp_min, b.kp_max, "kp_max");
  if (t.get("ki_max")) check_order(b.ki_min, b.ki_max, "ki_max");
  if (t.get("kd_max")) check_order(b.kd_min, b.kd_max, "kd_max");
  if (t.get("filter_max_rad_s")) check_order(b.filter_min_rad_s, b.filter_max_rad_s, "filter_max_rad_s");
}

// [samples]: how many plant samples and their relative half-ranges.
void ReadSamples(const Reader& r, const toml::table& t, SampleSpread& samples) {
  r.OnlyKeys(t, "samples",
             {"count", "mass", "inertia", "thrust_coefficient", "motor_time_constant"});
  r.Integer(t, "samples", "count", samples.count, 1, 256);
  r.Number(t, "samples", "mass", samples.mass, 0, 0.9);
  r.Number(t, "samples", "inertia", samples.inertia, 0, 0.9);
  r.Number(t, "samples", "thrust_coefficient", samples.thrust_coefficient, 0, 0.9);
  r.Number(t, "samples", "motor_time_constant", samples.motor_time_constant, 0, 0.9);
}

// [decay]: the decay-radius constraint.
void ReadDecay(const Reader& r, const toml::table& t, DecayConstraint& decay) {
  r.OnlyKeys(t, "decay", {"enabled", "radius", "trace_bound"});
  r.Number(t, "decay", "trace_bound", decay.trace_bound, 1, 1e12, true);
  r.Bool(t, "decay", "enabled", decay.enabled);
  r.Number(t, "decay", "radius", decay.radius, 0, 1, true);
}

// peak_command.maneuvers: an array of { name, axis, step } tables, which
// replaces the default manoeuvres.
void ReadManeuvers(const Reader& r, const toml::node& node, PeakCommandConstraint& p) {
  const toml::array* list = node.as_array();
  if (!list) throw InputError(r.file(), Reader::Line(node), "peak_command.maneuvers",
                              "expected an array of tables");
  p.maneuvers.clear();
  for (std::size_t i = 0; i < list->size(); ++i) {
    const std::string prefix = "peak_command.maneuvers[" + std::to_string(i) + "]";
    const toml::table* m = list->get(i)->as_table();
    if (!m) throw InputError(r.file(), Reader::Line(*list->get(i)), prefix, "expected a table");
    r.OnlyKeys(*m, prefix, {"name", "axis", "step"});
    Maneuver maneuver;
    maneuver.name = "maneuver_" + std::to_string(i);
    if (const toml::node* name = m->get("name"); name && name->is_string())
      maneuver.name = *name->value<std::string>();
    maneuver.axis = "";
    r.Choice(*m, prefix, "axis", maneuver.axis, {"roll", "pitch", "yaw", "z"});
    if (maneuver.axis.empty()) {
      throw InputError(r.file(), Reader::Line(*m), prefix + ".axis", "missing");
    }
    maneuver.step = std::nan("");
    r.Number(*m, prefix, "step", maneuver.step, -100, 100);
    if (!std::isfinite(maneuver.step)) {
      throw InputError(r.file(), Reader::Line(*m), prefix + ".step", "missing");
    }
    p.maneuvers.push_back(maneuver);
  }
}

// [peak_command]: the command bounds of the manoeuvres and their KS aggregate.
void ReadPeakCommand(const Reader& r, const toml::table& t, PeakCommandConstraint& p) {
  r.OnlyKeys(t, "peak_command",
             {"enabled", "command_min", "command_max", "horizon_s", "ks_sharpness",
              "maneuvers"});
  r.Bool(t, "peak_command", "enabled", p.enabled);
  r.Number(t, "peak_command", "command_min", p.command_min, 0, 1);
  r.Number(t, "peak_command", "command_max", p.command_max, 0, 1);
  r.Number(t, "peak_command", "horizon_s", p.horizon_s, 0, 60, true);
  r.Number(t, "peak_command", "ks_sharpness", p.ks_sharpness, 1, 1e6);
  if (p.command_min >= p.command_max) {
    throw InputError(r.file(), Reader::Line(t), "peak_command.command_max",
                     "command_max must exceed command_min");
  }
  if (const toml::node* node = t.get("maneuvers")) ReadManeuvers(r, *node, p);
}

// [margins]: the disk, gain and phase margin floors and their frequency grid.
void ReadMargins(const Reader& r, const toml::table& t, MarginConstraint& m) {
  r.OnlyKeys(t, "margins",
             {"enabled", "min_disk_margin", "min_gain_margin_db", "min_phase_margin_deg",
              "grid_points", "omega_min_rad_s", "ks_sharpness", "verify_tolerance"});
  r.Bool(t, "margins", "enabled", m.enabled);
  // A balanced disk margin is below 2; 2 dB of gain margin needs 0.23, 89 deg of phase 1.97.
  r.Number(t, "margins", "min_disk_margin", m.min_disk_margin, 0, 1.99);
  r.Number(t, "margins", "min_gain_margin_db", m.min_gain_margin_db, 0, 40);
  r.Number(t, "margins", "min_phase_margin_deg", m.min_phase_margin_deg, 0, 89);
  r.Integer(t, "margins", "grid_points", m.grid_points, 20, 100000);
  r.Number(t, "margins", "omega_min_rad_s", m.omega_min_rad_s, 0, 1e4, true);
  r.Number(t, "margins", "ks_sharpness", m.ks_sharpness, 1, 1e6);
  r.Number(t, "margins", "verify_tolerance", m.verify_tolerance, 0, 0.5);
}

}  // namespace

TuneSpec DefaultTuneSpec() {
  TuneSpec spec;
  for (std::size_t a = 0; a < spec.axes.size(); ++a) spec.axes[a].name = kTuneAxisNames[a];
  // Bryson maxima, the same rule the LQR design uses (design/bryson.h).
  // Maxima as the LQR defaults of design/hover_design.h (roll, pitch 0.2 rad;
  // yaw 0.3 rad; rates 2 rad/s; z 0.2 m; vz 0.5 m/s; integrals 0.2 m*s (z),
  // 0.3 rad*s (yaw); roll and pitch, which that LQI does not integrate, 0.2 rad*s).
  for (int a : {0, 1}) spec.axes[a].weights = {0.2, 2.0, 0.2, 0.0, 0.2, 0.0};
  spec.axes[2].weights = {0.3, 2.0, 0.3, 0.0, 0.3, 0.0};
  spec.axes[3].weights = {0.2, 0.5, 0.2, 0.0, 0.5, 0.0};
  spec.peak_command.maneuvers = {{"roll_step_30deg", "roll", 30.0 * M_PI / 180.0},
                                 {"altitude_step_1m", "z", 1.0}};
  return spec;
}

TuneSpec ParseTuneSpec(const std::string& text, const std::string& name_for_messages) {
  TuneSpec spec = DefaultTuneSpec();
  spec.source = name_for_messages;
  CheckTomlText(text, name_for_messages, "tune spec");  // toml++ 3.3 has undefined behaviour on some text
  toml::table root;
  try {
    root = toml::parse(text, name_for_messages);
  } catch (const toml::parse_error& e) {
    throw InputError(name_for_messages, static_cast<int>(e.source().begin.line), "",
                     std::string(e.description()));
  }
  const Reader r(name_for_messages);
  r.OnlyKeys(root, "",
             {"loop_rate_hz", "integral", "tune_derivative_filter", "derivative_filter_rad_s",
              "motor_lag", "computation_delay", "aggregate", "warm_start_max_bandwidth_rad_s",
              "input_fraction",
              "axes", "samples", "decay", "peak_command", "margins", "lqr_weights", "fixed_point", "ipopt"});
  r.Number(root, "", "loop_rate_hz", spec.loop_rate_hz, kMinLoopRateHz, kMaxLoopRateHz);
  r.Bool(root, "", "integral", spec.integral);
  r.Bool(root, "", "tune_derivative_filter", spec.tune_derivative_filter);
  r.Number(root, "", "derivative_filter_rad_s", spec.derivative_filter_rad_s, 0, 1e6, true);
  r.Bool(root, "", "motor_lag", spec.motor_lag);
  r.Bool(root, "", "computation_delay", spec.computation_delay);
  r.Choice(root, "", "aggregate", spec.aggregate, {"mean", "worst"});
  r.Number(root, "", "input_fraction", spec.input_fraction, 0, 1, true);
  r.Number(root, "", "warm_start_max_bandwidth_rad_s", spec.warm_start_max_bandwidth_rad_s, 0,
           1e5, true);
  if (const toml::table* axes = r.Table(root, "", "axes")) {
    r.OnlyKeys(*axes, "axes", {"roll", "pitch", "yaw", "z"});
    for (auto& axis : spec.axes) {
      if (const toml::table* t = r.Table(*axes, "axes", axis.name.c_str())) {
        ReadAxis(r, *t, "axes." + axis.name, axis);
      }
    }
  }
  if (const toml::table* t = r.Table(root, "", "samples")) ReadSamples(r, *t, spec.samples);
  if (const toml::table* t = r.Table(root, "", "decay")) ReadDecay(r, *t, spec.decay);
  if (const toml::table* t = r.Table(root, "", "peak_command")) ReadPeakCommand(r, *t, spec.peak_command);
  if (const toml::table* t = r.Table(root, "", "margins")) ReadMargins(r, *t, spec.margins);
  if (const toml::table* t = r.Table(root, "", "lqr_weights")) {
    r.OnlyKeys(*t, "lqr_weights", {"log_scale_bound", "finite_difference_step"});
    r.Number(*t, "lqr_weights", "log_scale_bound", spec.lqr_weights.log_scale_bound, 0, 10, true);
    r.Number(*t, "lqr_weights", "finite_difference_step", spec.lqr_weights.finite_difference_step, 0, 0.1, true);
  }
  if (const toml::table* t = r.Table(root, "", "fixed_point")) {
    r.OnlyKeys(*t, "fixed_point", {"format", "full_scale"});
    r.Choice(*t, "fixed_point", "format", spec.fixed_point.format, {"none", "q15", "q31"});
    r.Number(*t, "fixed_point", "full_scale", spec.fixed_point.full_scale, 0, 1e9);
    if (spec.fixed_point.format != "none" && !(spec.fixed_point.full_scale > 0)) {
      throw InputError(r.file(), Reader::Line(*t), "fixed_point.full_scale",
                       "a fixed-point target needs full_scale > 0");
    }
  }
  if (const toml::table* t = r.Table(root, "", "ipopt")) {
    r.OnlyKeys(*t, "ipopt",
               {"tol", "acceptable_tol", "max_iter", "print_level", "constraint_violation_tol",
                "limited_memory_max_history"});
    r.Integer(*t, "ipopt", "limited_memory_max_history", spec.ipopt.limited_memory_max_history, 1,
              1000);
    r.Number(*t, "ipopt", "tol", spec.ipopt.tol, 0, 1, true);
    r.Number(*t, "ipopt", "acceptable_tol", spec.ipopt.acceptable_tol, 0, 1, true);
    r.Integer(*t, "ipopt", "max_iter", spec.ipopt.max_iter, 0, 100000);
    r.Integer(*t, "ipopt", "print_level", spec.ipopt.print_level, 0, 12);
    r.Number(*t, "ipopt", "constraint_violation_tol", spec.ipopt.constraint_violation_tol, 0, 1,
             true);
  }
  return spec;
}

TuneSpec LoadTuneSpec(const std::string& path) { return ParseTuneSpec(ReadFile(path), path); }

}  // namespace hoverlab::design
