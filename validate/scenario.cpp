#include "validate/scenario.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <toml++/toml.h>

#include "model/errors.h"
#include "model/file_io.h"
#include "model/toml_text.h"
#include "validate/builtin_scenarios.h"

namespace hoverlab::validate {
namespace {

int LineOf(const toml::node& node) { return static_cast<int>(node.source().begin.line); }

// Reads one TOML table strictly: every key must be consumed by a Get* call,
// and Finish() rejects whatever is left with the key's own line.
class TableReader {
 public:
  TableReader(const toml::table& table, std::string file, std::string prefix)
      : table_(table), file_(std::move(file)), prefix_(std::move(prefix)) {}

  std::string Key(const std::string& key) const {
    return prefix_.empty() ? key : prefix_ + "." + key;
  }
  [[noreturn]] void Fail(const toml::node& node, const std::string& key, const std::string& what) const {
    throw InputError(file_, LineOf(node), Key(key), what);
  }
  [[noreturn]] void FailHere(const std::string& key, const std::string& what) const {
    throw InputError(file_, LineOf(table_), Key(key), what);
  }

  const toml::node* Find(const std::string& key) {
    used_.insert(key);
    return table_.get(key);
  }

  std::optional<double> Number(const std::string& key) {
    const toml::node* node = Find(key);
    if (node == nullptr) return std::nullopt;
    if (auto v = node->value<double>(); v && (node->is_floating_point() || node->is_integer())) {
      if (!std::isfinite(*v)) Fail(*node, key, "must be a finite number");
      return *v;
    }
    Fail(*node, key, "must be a number");
  }
  double Number(const std::string& key, double fallback, double min, double max) {
    const toml::node* node = table_.get(key);
    const auto v = Number(key);
    if (!v) return fallback;
    if (*v < min || *v > max) {
      Fail(*node, key, "must be within [" + Fmt(min) + ", " + Fmt(max) + "], got " + Fmt(*v));
    }
    return *v;
  }
  bool Bool(const std::string& key, bool fallback) {
    const toml::node* node = Find(key);
    if (node == nullptr) return fallback;
    if (!node->is_boolean()) Fail(*node, key, "must be true or false");
    return *node->value<bool>();
  }
  std::optional<std::string> String(const std::string& key) {
    const toml::node* node = Find(key);
    if (node == nullptr) return std::nullopt;
    if (!node->is_string()) Fail(*node, key, "must be a string");
    return *node->value<std::string>();
  }
  std::optional<std::vector<double>> Numbers(const std::string& key) {
    const toml::node* node = Find(key);
    if (node == nullptr) return std::nullopt;
    const toml::array* array = node->as_array();
    if (array == nullptr) Fail(*node, key, "must be an array of numbers");
    std::vector<double> out;
    for (const toml::node& element : *array) {
      auto v = element.value<double>();
      if (!v || !(element.is_floating_point() || element.is_integer()) || !std::isfinite(*v)) {
        Fail(element, key, "must be an array of finite numbers");
      }
      out.push_back(*v);
    }
    return out;
  }
  Eigen::Vector3d Vector3(const std::string& key, const Eigen::Vector3d& fallback) {
    const toml::node* node = table_.get(key);
    const auto v = Numbers(key);
    if (!v) return fallback;
    if (v->size() != 3) Fail(*node, key, "must have 3 elements (x, y, z), got " + std::to_string(v->size()));
    return Eigen::Vector3d((*v)[0], (*v)[1], (*v)[2]);
  }
  std::optional<std::vector<std::string>> Strings(const std::string& key) {
    const toml::node* node = Find(key);
    if (node == nullptr) return std::nullopt;
    const toml::array* array = node->as_array();
    if (array == nullptr) Fail(*node, key, "must be an array of strings");
    std::vector<std::string> out;
    for (const toml::node& element : *array) {
      if (!element.is_string()) Fail(element, key, "must be an array of strings");
      out.push_back(*element.value<std::string>());
    }
    return out;
  }
  const toml::table* Table(const std::string& key) {
    const toml::node* node = Find(key);
    if (node == nullptr) return nullptr;
    if (!node->is_table()) Fail(*node, key, "must be a table");
    return node->as_table();
  }
  const toml::array* TableArray(const std::string& key) {
    const toml::node* node = Find(key);
    if (node == nullptr) return nullptr;
    if (!node->is_array_of_tables()) Fail(*node, key, "must be an array of tables ([[" + key + "]])");
    return node->as_array();
  }

  void Finish() const {
    for (const auto& [key, node] : table_) {
      if (used_.count(std::string(key.str())) == 0) {
        const int line = key.source().begin.line > 0 ? static_cast<int>(key.source().begin.line)
                                                     : LineOf(node);
        throw InputError(file_, line, Key(std::string(key.str())), "unknown key");
      }
    }
  }

  const std::string& file() const { return file_; }

 private:
  static std::string Fmt(double v) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.6g", v);
    return buffer;
  }
  const toml::table& table_;
  std::string file_;
  std::string prefix_;
  std::set<std::string> used_;
};

constexpr double kBig = 1e9;

InitialCondition ReadInitial(TableReader& in) {
  InitialCondition out;
  out.position_m = in.Vector3("position_m", out.position_m);
  out.velocity_m_s = in.Vector3("velocity_m_s", out.velocity_m_s);
  out.euler_rad.x() = in.Number("roll_rad", 0, -3.2, 3.2);
  out.euler_rad.y() = in.Number("pitch_rad", 0, -1.58, 1.58);
  out.euler_rad.z() = in.Number("yaw_rad", 0, -3.2, 3.2);
  out.body_rates_rad_s = in.Vector3("body_rates_rad_s", out.body_rates_rad_s);
  if (auto motors = in.String("motors")) {
    if (*motors == "hover") {
      out.motors_at_hover = true;
    } else if (*motors == "stopped") {
      out.motors_at_hover = false;
    } else {
      in.FailHere("motors", "must be \"hover\" or \"stopped\", got \"" + *motors + "\"");
    }
  }
  in.Finish();
  return out;
}

SetpointChange ReadSetpoint(TableReader& in) {
  SetpointChange out;
  out.time_s = in.Number("time_s", 0, 0, kBig);
  out.x_m = in.Number("x_m");
  out.y_m = in.Number("y_m");
  out.z_m = in.Number("z_m");
  out.roll_rad = in.Number("roll_rad");
  out.pitch_rad = in.Number("pitch_rad");
  out.yaw_rad = in.Number("yaw_rad");
  in.Finish();
  return out;
}

Disturbance ReadDisturbance(TableReader& in) {
  Disturbance out;
  const auto kind = in.String("kind");
  if (!kind) in.FailHere("kind", "is required: \"torque_impulse\" or \"gust\"");
  if (*kind == "torque_impulse") {
    out.kind = Disturbance::Kind::kTorqueImpulse;
    out.torque_body_n_m = in.Vector3("torque_body_n_m", out.torque_body_n_m);
  } else if (*kind == "gust") {
    out.kind = Disturbance::Kind::kGust;
    out.force_world_n = in.Vector3("force_world_n", out.force_world_n);
  } else {
    in.FailHere("kind", "must be \"torque_impulse\" or \"gust\", got \"" + *kind + "\"");
  }
  out.start_s = in.Number("start_s", 0, 0, kBig);
  out.duration_s = in.Number("duration_s", 0, 0, kBig);
  in.Finish();
  return out;
}

void ReadEffects(const toml::table& table, const std::string& file, Effects& out, int rotor_hint) {
  (void)rotor_hint;
  TableReader in(table, file, "effects");
  if (const toml::table* t = in.Table("sensor_noise")) {
    TableReader r(*t, file, "effects.sensor_noise");
    SensorNoise& s = out.sensor_noise;
    s.enabled = r.Bool("enabled", true);
    s.angle_std_rad = r.Number("angle_std_rad", 0, 0, 1);
    s.rate_std_rad_s = r.Number("rate_std_rad_s", 0, 0, 10);
    s.position_std_m = r.Number("position_std_m", 0, 0, 100);
    s.velocity_std_m_s = r.Number("velocity_std_m_s", 0, 0, 100);
    s.angle_bias_rad = r.Vector3("angle_bias_rad", s.angle_bias_rad);
    s.rate_bias_rad_s = r.Vector3("rate_bias_rad_s", s.rate_bias_rad_s);
    s.seed = static_cast<unsigned long long>(r.Number("seed", 1, 0, 9.007199254740992e15));
    r.Finish();
  }
  if (const toml::table* t = in.Table("output_delay")) {
    TableReader r(*t, file, "effects.output_delay");
    out.output_delay.enabled = r.Bool("enabled", true);
    out.output_delay.delay_s = r.Number("delay_s", 0, 0, 1);
    r.Finish();
  }
  if (const toml::table* t = in.Table("quantization")) {
    TableReader r(*t, file, "effects.quantization");
    out.quantization.enabled = r.Bool("enabled", true);
    out.quantization.steps = static_cast<int>(r.Number("steps", 1000, 2, 1 << 20));
    r.Finish();
  }
  if (const toml::table* t = in.Table("throttle_map")) {
    TableReader r(*t, file, "effects.throttle_map");
    out.throttle_map.enabled = r.Bool("enabled", true);
    const toml::node* node = t->get("speed_scale");
    if (auto v = r.Numbers("speed_scale")) {
      for (double s : *v) {
        if (s <= 0 || s > 2) r.Fail(*node, "speed_scale", "entries must be within (0, 2]");
      }
      out.throttle_map.speed_scale = *v;
    }
    r.Finish();
  }
  if (const toml::table* t = in.Table("parameter_error")) {
    TableReader r(*t, file, "effects.parameter_error");
    ParameterError& p = out.parameter_error;
    p.enabled = r.Bool("enabled", true);
    p.mass_scale = r.Number("mass_scale", 1, 0.1, 10);
    p.inertia_scale = r.Number("inertia_scale", 1, 0.1, 10);
    p.thrust_coefficient_scale = r.Number("thrust_coefficient_scale", 1, 0.1, 10);
    p.drag_coefficient_scale = r.Number("drag_coefficient_scale", 1, 0.1, 10);
    p.motor_time_constant_scale = r.Number("motor_time_constant_scale", 1, 0.0, 100);
    r.Finish();
  }
  if (const toml::table* t = in.Table("motor_wiring")) {
    TableReader r(*t, file, "effects.motor_wiring");
    MotorWiring& w = out.motor_wiring;
    w.enabled = r.Bool("enabled", true);
    const toml::node* order_node = t->get("motor_order");
    if (auto order = r.Numbers("motor_order")) {
      std::vector<int> seen;
      for (double v : *order) {
        // Range first: casting a double beyond int's range is undefined behaviour.
        if (v != std::floor(v) || v < 1 || v > static_cast<double>(order->size())) {
          r.Fail(*order_node, "motor_order", "must be a permutation of 1..N (1-based motor numbers)");
        }
        w.motor_order.push_back(static_cast<int>(v) - 1);
      }
      seen = w.motor_order;
      std::sort(seen.begin(), seen.end());
      if (std::adjacent_find(seen.begin(), seen.end()) != seen.end()) {
        r.Fail(*order_node, "motor_order", "must be a permutation of 1..N: a motor appears twice");
      }
    }
    const toml::node* spin_node = t->get("reversed_spin");
    if (auto spins = r.Numbers("reversed_spin")) {
      for (double v : *spins) {
        if (v != std::floor(v) || v < 1 || v > 64) r.Fail(*spin_node, "reversed_spin", "must list 1-based motor numbers");
        w.reversed_spin.push_back(static_cast<int>(v) - 1);
      }
    }
    w.reversed_thrust_fraction = r.Number("reversed_thrust_fraction", 0.5, 0, 1);
    r.Finish();
  }
  in.Finish();
}

}  // namespace

Scenario ParseScenario(const std::string& text, const std::string& file) {
  CheckTomlText(text, file, "scenario");  // toml++ 3.3 has undefined behaviour on some text
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    throw InputError(file, static_cast<int>(e.source().begin.line), "",
                     "TOML syntax: " + std::string(e.description()));
  }
  Scenario out;
  out.file = file;
  TableReader in(root, file, "");
  const auto name = in.String("name");
  if (!name || name->empty()) in.FailHere("name", "is required (the name --scenario selects)");
  out.name = *name;
  out.description = in.String("description").value_or("");
  out.duration_s = in.Number("duration_s", 5, 0.01, 3600);
  out.max_step_s = in.Number("max_step_s", out.max_step_s, 1e-6, 0.1);
  if (auto outputs = in.Strings("outputs")) {
    static const std::set<std::string> kKnown = {"roll", "pitch", "yaw", "z"};
    for (const auto& o : *outputs) {
      if (kKnown.count(o) == 0) in.FailHere("outputs", "unknown output \"" + o + "\" (roll, pitch, yaw, z)");
    }
    out.outputs = *outputs;
  }
  out.position_hold = in.Bool("position_hold", true);
  out.expect_crash = in.Bool("expect_crash", false);
  if (const toml::table* t = in.Table("initial")) {
    TableReader r(*t, file, "initial");
    out.initial = ReadInitial(r);
  }
  if (const toml::array* a = in.TableArray("setpoint")) {
    int i = 0;
    for (const toml::node& node : *a) {
      TableReader r(*node.as_table(), file, "setpoint[" + std::to_string(i++) + "]");
      out.setpoints.push_back(ReadSetpoint(r));
    }
    std::stable_sort(out.setpoints.begin(), out.setpoints.end(),
                     [](const SetpointChange& a, const SetpointChange& b) { return a.time_s < b.time_s; });
  }
  if (const toml::array* a = in.TableArray("disturbance")) {
    int i = 0;
    for (const toml::node& node : *a) {
      TableReader r(*node.as_table(), file, "disturbance[" + std::to_string(i++) + "]");
      out.disturbances.push_back(ReadDisturbance(r));
    }
  }
  if (const toml::table* t = in.Table("effects")) ReadEffects(*t, file, out.effects, 0);
  if (const toml::table* t = in.Table("monte_carlo")) {
    TableReader r(*t, file, "monte_carlo");
    MonteCarloSpread& m = out.monte_carlo;
    m.mass_rel_std = r.Number("mass_rel_std", m.mass_rel_std, 0, 0.3);
    m.inertia_rel_std = r.Number("inertia_rel_std", m.inertia_rel_std, 0, 0.3);
    m.thrust_coefficient_rel_std = r.Number("thrust_coefficient_rel_std", m.thrust_coefficient_rel_std, 0, 0.3);
    m.drag_coefficient_rel_std = r.Number("drag_coefficient_rel_std", m.drag_coefficient_rel_std, 0, 0.3);
    m.motor_time_constant_rel_std = r.Number("motor_time_constant_rel_std", m.motor_time_constant_rel_std, 0, 0.3);
    m.delay_max_s = r.Number("delay_max_s", m.delay_max_s, 0, 0.1);
    m.success_band_fraction = r.Number("success_band_fraction", m.success_band_fraction, 0.001, 1);
    r.Finish();
  }
  if (const toml::table* t = in.Table("crash")) {
    TableReader r(*t, file, "crash");
    out.crash.max_tilt_rad = r.Number("max_tilt_rad", out.crash.max_tilt_rad, 0.01, 3.1416);
    out.crash.max_impact_speed_m_s = r.Number("max_impact_speed_m_s", out.crash.max_impact_speed_m_s, 0, 100);
    r.Finish();
  }
  in.Finish();
  return out;
}

Scenario LoadScenario(const std::string& path) { return ParseScenario(ReadFile(path), path); }

std::vector<std::string> BuiltinScenarioNames() {
  // The seeds' tests first, in seed order, then the rest alphabetically.
  static const std::vector<std::string> kFirst = {"seed001-recovery", "seed002-takeoff", "seed003-steps",
                                                  "disturbance", "hover-noise"};
  std::vector<std::string> names;
  for (const auto& n : kFirst) {
    for (const BuiltinScenario& s : BuiltinScenarios()) {
      if (n == s.name) names.push_back(n);
    }
  }
  for (const BuiltinScenario& s : BuiltinScenarios()) {
    if (std::find(kFirst.begin(), kFirst.end(), s.name) == kFirst.end()) names.emplace_back(s.name);
  }
  return names;
}

Scenario FindScenario(const std::string& name_or_path) {
  for (const BuiltinScenario& s : BuiltinScenarios()) {
    if (name_or_path == s.name) return ParseScenario(s.text, s.file);
  }
  const bool looks_like_path = name_or_path.find('/') != std::string::npos ||
                               (name_or_path.size() > 5 &&
                                name_or_path.compare(name_or_path.size() - 5, 5, ".toml") == 0);
  if (looks_like_path) return LoadScenario(name_or_path);
  std::string known;
  for (const auto& n : BuiltinScenarioNames()) known += (known.empty() ? "" : ", ") + n;
  throw InputError("", 0, "--scenario", "unknown scenario \"" + name_or_path + "\"; known: " + known);
}

}  // namespace hoverlab::validate
