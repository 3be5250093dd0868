#include "validate/scenario.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <toml++/toml.h>

#include "common/errors.h"
#include "common/file_io.h"
#include "common/toml_text.h"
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
    // 1-based motor numbers, returned 0-based.
    const auto motors = [&r, t](const std::string& key, int& line) {
      std::vector<int> out;
      const toml::node* node = t->get(key);
      if (auto values = r.Numbers(key)) {
        line = LineOf(*node);
        for (double v : *values) {
          // Range first: casting a double beyond int's range is undefined behaviour.
          if (v != std::floor(v) || v < 1 || v > 64) {
            r.Fail(*node, key, "must list motor numbers 1..N (1-based integers)");
          }
          out.push_back(static_cast<int>(v) - 1);
        }
      }
      return out;
    };
    w.motor_order = motors("motor_order", w.motor_order_line);
    if (!w.motor_order.empty()) {
      const toml::node* node = t->get("motor_order");
      std::vector<int> seen = w.motor_order;
      std::sort(seen.begin(), seen.end());
      for (std::size_t i = 0; i < seen.size(); ++i) {
        if (seen[i] != static_cast<int>(i)) {
          r.Fail(*node, "motor_order",
                 std::adjacent_find(seen.begin(), seen.end()) != seen.end()
                     ? "must be a permutation of 1..N: a motor appears twice"
                     : "must be a permutation of 1..N (1-based motor numbers)");
        }
      }
    }
    w.swap = motors("swap", w.swap_line);
    if (w.swap_line > 0) {
      const toml::node* node = t->get("swap");
      if (w.swap.size() != 2 || w.swap[0] == w.swap[1]) {
        r.Fail(*node, "swap", "must name two different motors, e.g. swap = [1, 2]");
      }
      if (!w.motor_order.empty()) r.Fail(*node, "swap", "give either swap or motor_order, not both");
    }
    if (const toml::node* node = t->get("failed_motor")) {
      const auto v = r.Number("failed_motor");
      if (!node->is_integer() || *v < 1 || *v > 64) {
        r.Fail(*node, "failed_motor", "must be a motor number 1..N (a 1-based integer)");
      }
      w.failed_motor = static_cast<int>(*v) - 1;
      w.failed_motor_line = LineOf(*node);
    }
    w.reversed_spin = motors("reversed_spin", w.reversed_spin_line);
    w.reversed_thrust_fraction = r.Number("reversed_thrust_fraction", 0.5, 0, 1);
    r.Finish();
  }
  in.Finish();
}

}  // namespace

namespace {

// [monte_carlo]: every spread the table sets is marked as the scenario's.
void ReadMonteCarlo(const toml::table& table, const std::string& file, const std::string& name, MonteCarloSpread& m) {
  using model::UncertainParameter;
  TableReader r(table, file, "monte_carlo");
  const std::string source = "scenario " + name + " [monte_carlo]";
  const auto spread = [&](const char* key, std::initializer_list<UncertainParameter> parameters) {
    if (table.get(key) == nullptr) {
      r.Find(key);  // known, absent: the default stays
      return;
    }
    const double value = r.Number(key, 0, 0, model::kMaxRelativeStd);
    for (UncertainParameter p : parameters) {
      RelativeStd(m, p) = value;
      m.source[static_cast<std::size_t>(p)] = source;
    }
  };
  spread("mass_rel_std", {UncertainParameter::kMass});
  spread("inertia_rel_std",
         {UncertainParameter::kInertiaX, UncertainParameter::kInertiaY, UncertainParameter::kInertiaZ});
  spread("thrust_coefficient_rel_std", {UncertainParameter::kThrustCoefficient});
  spread("drag_coefficient_rel_std", {UncertainParameter::kDragCoefficient});
  spread("motor_time_constant_rel_std", {UncertainParameter::kMotorTimeConstant});
  m.delay_max_s = r.Number("delay_max_s", m.delay_max_s, 0, 0.1);
  m.success_band_fraction = r.Number("success_band_fraction", m.success_band_fraction, 0.001, 1);
  m.use_airframe_uncertainty = r.Bool("use_airframe_uncertainty", m.use_airframe_uncertainty);
  r.Finish();
}

}  // namespace

namespace {
template <typename Spread>
auto& RelativeStdOf(Spread& spread, model::UncertainParameter parameter) {
  using model::UncertainParameter;
  switch (parameter) {
    case UncertainParameter::kMass: return spread.mass_rel_std;
    case UncertainParameter::kInertiaX: return spread.inertia_rel_std[0];
    case UncertainParameter::kInertiaY: return spread.inertia_rel_std[1];
    case UncertainParameter::kInertiaZ: return spread.inertia_rel_std[2];
    case UncertainParameter::kThrustCoefficient: return spread.thrust_coefficient_rel_std;
    case UncertainParameter::kDragCoefficient: return spread.drag_coefficient_rel_std;
    case UncertainParameter::kMotorTimeConstant: return spread.motor_time_constant_rel_std;
  }
  throw InternalError("parameter", __FILE__, __LINE__, "one of model::UncertainParameter");
}
}  // namespace

double& RelativeStd(MonteCarloSpread& spread, model::UncertainParameter parameter) {
  return RelativeStdOf(spread, parameter);
}
double RelativeStd(const MonteCarloSpread& spread, model::UncertainParameter parameter) {
  return RelativeStdOf(spread, parameter);
}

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
  if (const toml::table* t = in.Table("monte_carlo")) ReadMonteCarlo(*t, file, out.name, out.monte_carlo);
  if (const toml::table* t = in.Table("crash")) {
    TableReader r(*t, file, "crash");
    out.crash.max_tilt_rad = r.Number("max_tilt_rad", out.crash.max_tilt_rad, 0.01, 3.1416);
    out.crash.max_impact_speed_m_s = r.Number("max_impact_speed_m_s", out.crash.max_impact_speed_m_s, 0, 100);
    r.Finish();
  }
  in.Finish();
  return out;
}

void CheckScenarioForRotorCount(const Scenario& scenario, int rotor_count) {
  const MotorWiring& w = scenario.effects.motor_wiring;
  if (!w.enabled) return;
  const std::string n = std::to_string(rotor_count);
  const auto fail = [&](int line, const std::string& key, const std::string& what) {
    throw InputError(scenario.file, line, "effects.motor_wiring." + key,
                     what + " (scenario \"" + scenario.name + "\", airframe with " + n + " rotors)");
  };
  if (!w.motor_order.empty() && static_cast<int>(w.motor_order.size()) != rotor_count) {
    fail(w.motor_order_line, "motor_order",
         "has " + std::to_string(w.motor_order.size()) + " entries; it must be a permutation of all " + n +
             " motors 1.." + n + " (or use swap = [a, b] for two motors on any rotor count)");
  }
  for (int m : w.swap) {
    if (m >= rotor_count) fail(w.swap_line, "swap", "names motor " + std::to_string(m + 1) + "; motors are 1.." + n);
  }
  if (w.failed_motor && *w.failed_motor >= rotor_count) {
    fail(w.failed_motor_line, "failed_motor", "is motor " + std::to_string(*w.failed_motor + 1) + "; motors are 1.." + n);
  }
  for (int m : w.reversed_spin) {
    if (m >= rotor_count) {
      fail(w.reversed_spin_line, "reversed_spin", "names motor " + std::to_string(m + 1) + "; motors are 1.." + n);
    }
  }
}

std::vector<int> CommandToRotor(const MotorWiring& w, int rotor_count) {
  std::vector<int> order(static_cast<std::size_t>(rotor_count));
  for (int i = 0; i < rotor_count; ++i) order[static_cast<std::size_t>(i)] = i;
  if (!w.enabled) return order;
  if (static_cast<int>(w.motor_order.size()) == rotor_count) return w.motor_order;
  if (w.swap.size() == 2) std::swap(order[static_cast<std::size_t>(w.swap[0])], order[static_cast<std::size_t>(w.swap[1])]);
  return order;
}

std::string DescribeWiring(const MotorWiring& w) {
  if (!w.enabled) return "";
  std::vector<std::string> parts;
  const auto list = [](const std::vector<int>& motors) {
    std::string out;
    for (std::size_t i = 0; i < motors.size(); ++i) out += (i ? ", " : "") + std::to_string(motors[i] + 1);
    return out;
  };
  if (w.swap.size() == 2) {
    parts.push_back("the commands for motors " + std::to_string(w.swap[0] + 1) + " and " +
                    std::to_string(w.swap[1] + 1) + " are swapped");
  }
  if (!w.motor_order.empty()) parts.push_back("motor commands 1.." + std::to_string(w.motor_order.size()) +
                                              " drive motors " + list(w.motor_order));
  if (w.failed_motor) parts.push_back("motor " + std::to_string(*w.failed_motor + 1) + " has failed (no thrust)");
  if (!w.reversed_spin.empty()) {
    char fraction[32];
    std::snprintf(fraction, sizeof fraction, "%.0f %%", 100 * w.reversed_thrust_fraction);
    parts.push_back("motor(s) " + list(w.reversed_spin) + " spin backwards (" + fraction + " thrust, downwards)");
  }
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) out += (i ? "; " : "") + parts[i];
  return out.empty() ? out : "Wiring fault: " + out + ".";
}

Scenario LoadScenario(const std::string& path) { return ParseScenario(ReadFile(path), path); }

std::vector<std::string> BuiltinScenarioNames() {
  // The papers' tests first, then the rest alphabetically.
  static const std::vector<std::string> kFirst = {"recovery-45deg", "takeoff-1m", "attitude-altitude-steps",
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

const std::vector<ScenarioAlias>& ScenarioAliases() {
  static const std::vector<ScenarioAlias> kAliases = {
      {"seed001-recovery", "recovery-45deg"},
      {"seed002-takeoff", "takeoff-1m"},
      {"seed003-steps", "attitude-altitude-steps"},
  };
  return kAliases;
}

std::string CurrentScenarioName(const std::string& name) {
  for (const ScenarioAlias& a : ScenarioAliases()) {
    if (name == a.old_name) return a.name;
  }
  return name;
}

std::string ScenarioAliasWarning(const std::string& name) {
  const std::string current = CurrentScenarioName(name);
  if (current == name) return "";
  return "scenario \"" + name + "\" is now called \"" + current +
         "\"; the old name is accepted through hoverlab 0.2 and removed in 0.3";
}

Scenario FindScenario(const std::string& name_or_path) {
  const std::string name = CurrentScenarioName(name_or_path);
  for (const BuiltinScenario& s : BuiltinScenarios()) {
    if (name == s.name) return ParseScenario(s.text, s.file);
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
