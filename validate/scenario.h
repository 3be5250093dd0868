// A validation scenario: initial condition, setpoint schedule, disturbances,
// the effects that "Investigations in the Control of a Four-Rotor Aerial
// Robot" blames for its hardware failure, Monte Carlo spreads
// and crash limits. Read from validate/scenarios/NAME.toml (docs/scenarios.md).
//
// Every key is checked: an unknown key, a wrong type or an out-of-range value
// throws InputError(file, line, dotted key) with the line taken from the TOML
// source region. Units are SI and stated in the key names (_s, _m, _rad).
// Frames as docs/architecture.md: world ENU (z up), body FLU, Euler ZYX.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "model/airframe.h"

namespace hoverlab::validate {

// The vehicle's state at t = 0.
struct InitialCondition {
  Eigen::Vector3d position_m = Eigen::Vector3d(0, 0, 10);
  Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d euler_rad = Eigen::Vector3d::Zero();      // roll, pitch, yaw
  Eigen::Vector3d body_rates_rad_s = Eigen::Vector3d::Zero();
  // Rotor speeds at t = 0: at the hover trim (in flight) or stopped (on the ground).
  bool motors_at_hover = true;
};

// From time_s on, the firmware is asked to hold these (unset = unchanged).
struct SetpointChange {
  double time_s = 0;
  std::optional<double> x_m, y_m, z_m, roll_rad, pitch_rad, yaw_rad;
};

// External loads on the vehicle over [start_s, start_s + duration_s).
struct Disturbance {
  enum class Kind { kTorqueImpulse, kGust };
  Kind kind = Kind::kTorqueImpulse;
  double start_s = 0;
  double duration_s = 0;
  Eigen::Vector3d torque_body_n_m = Eigen::Vector3d::Zero();  // torque_impulse
  Eigen::Vector3d force_world_n = Eigen::Vector3d::Zero();    // gust
};

struct SensorNoise {
  bool enabled = false;
  double angle_std_rad = 0;        // white noise on roll, pitch, yaw
  double rate_std_rad_s = 0;       // white noise on p, q, r
  double position_std_m = 0;
  double velocity_std_m_s = 0;
  Eigen::Vector3d angle_bias_rad = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_bias_rad_s = Eigen::Vector3d::Zero();
  unsigned long long seed = 1;     // noise stream (Monte Carlo mixes in the run index)
};

// Motor commands reach the motors this much later than the one-sample
// computation delay every run has (rounded to whole loop periods).
struct OutputDelay {
  bool enabled = false;
  double delay_s = 0;
};

// Motor commands are rounded to `steps` levels over [0, 1] (1000 = PWM 1000-2000 us).
struct Quantization {
  bool enabled = false;
  int steps = 1000;
};

// Command -> rotor speed. Disabled: the exact inverse of the thrust curve the
// firmware uses (a perfectly calibrated ESC). Enabled: the airframe's
// throttle map with its dead band, each motor's speed scaled by speed_scale
// (ESC calibration error, the "wrong RPM-to-PWM gains" of "Investigations in
// the Control of a Four-Rotor Aerial Robot").
struct ThrottleMapEffect {
  bool enabled = false;
  std::vector<double> speed_scale;  // per motor; empty = all 1
};

// The simulated vehicle differs from the design model by these factors.
struct ParameterError {
  bool enabled = false;
  double mass_scale = 1, inertia_scale = 1, thrust_coefficient_scale = 1,
         drag_coefficient_scale = 1, motor_time_constant_scale = 1;
};

// Wiring faults (the flip on take-off of "My Quadcopter"), for any rotor count:
//  swap = [a, b]        the commands for motors a and b trade places (two
//                       signal leads swapped); needs N >= max(a, b);
//  motor_order = [...]  a full permutation: command i drives motor
//                       motor_order[i]; exactly N entries, or the run is
//                       refused (CheckScenarioForRotorCount);
//  failed_motor = k     motor k gives no thrust (commanded speed 0);
//  reversed_spin = [...] those motors turn the wrong way (two ESC phases
//                       swapped): the reaction torque changes sign and the
//                       propeller, now running backwards, pushes down with
//                       reversed_thrust_fraction of its normal thrust.
// Motor numbers are 1-based in the file, 0-based here. A motor number above
// the airframe's rotor count is refused, never ignored.
struct MotorWiring {
  bool enabled = false;
  std::vector<int> motor_order;     // empty = identity
  std::vector<int> swap;            // empty, or two distinct motors
  std::optional<int> failed_motor;
  std::vector<int> reversed_spin;
  double reversed_thrust_fraction = 0.5;
  // Where each key was read (line 0: not in a file), for the rotor-count check.
  int motor_order_line = 0, swap_line = 0, failed_motor_line = 0, reversed_spin_line = 0;
};

struct Effects {
  SensorNoise sensor_noise;
  OutputDelay output_delay;
  Quantization quantization;
  ThrottleMapEffect throttle_map;
  ParameterError parameter_error;
  MotorWiring motor_wiring;
};

// Relative standard deviations of the Monte Carlo draws about the design
// model (normal, clipped at 3 sigma), and the largest extra output delay
// (uniform in [0, delay_max_s]).
//
// Mass and inertia: the spread is the airframe's [uncertainty] entry when it
// has one (and use_airframe_uncertainty holds), else the scenario's
// [monte_carlo] key, else the default below. Per-rotor k_T, k_Q and time
// constant: the spread below is always the scenario's (or the default), the
// difference between one rotor and the next, drawn per rotor; the airframe's
// entry is how well the rotors' common value was measured, drawn once per
// vehicle for all rotors (rotor_common_rel_std), on top (SpreadForAirframe
// in monte_carlo.h; docs/monte-carlo.md, "Which spreads"). `source` says which,
// per model::UncertainParameter: "default", "scenario NAME [monte_carlo]" or
// "airframe FILE: SOURCE TEXT".
// The per-rotor parameters whose common value an airframe can state the
// uncertainty of: k_T, k_Q, motor time constant (model::UncertainParameter
// kThrustCoefficient + i).
inline constexpr int kRotorCommonCount = 3;

struct MonteCarloSpread {
  double mass_rel_std = 0.05;
  std::array<double, 3> inertia_rel_std = {0.10, 0.10, 0.10};  // Ixx, Iyy, Izz
  double thrust_coefficient_rel_std = 0.05;
  double drag_coefficient_rel_std = 0.10;
  double motor_time_constant_rel_std = 0.20;
  double delay_max_s = 0.004;
  // A run "recovers" when it does not diverge and every stepped output ends
  // inside this fraction of its step and stays there (the settling band of
  // validate/metrics.h widened from 2 %). 10 % of pi/4 is 0.079 rad (4.5 deg).
  // The strict 2 % band is reported beside it as "settled" (docs/scenarios.md
  // explains why a controller without integral action on an axis cannot meet
  // 2 % under a per-rotor k_T spread).
  double success_band_fraction = 0.10;
  // false: the scenario's spreads are used even where the airframe states
  // an uncertainty (a stress test that must not shrink on a measured vehicle).
  bool use_airframe_uncertainty = true;
  std::array<std::string, model::kUncertainParameterCount> source = {
      "default", "default", "default", "default", "default", "default", "default"};
  // The airframe's measured uncertainty of the rotors' common k_T, k_Q and
  // time constant (in that order), one draw per vehicle applied to every
  // rotor; 0 and source "none" when the airframe states none.
  std::array<double, kRotorCommonCount> rotor_common_rel_std = {0, 0, 0};
  std::array<std::string, kRotorCommonCount> rotor_common_source = {"none", "none", "none"};
};

// The relative spread of one parameter (a reference into `spread`).
double& RelativeStd(MonteCarloSpread& spread, model::UncertainParameter parameter);
double RelativeStd(const MonteCarloSpread& spread, model::UncertainParameter parameter);

struct CrashLimits {
  double max_tilt_rad = 1.5707963267948966;  // angle between body z and world z
  double max_impact_speed_m_s = 2.0;          // vertical speed at ground contact
};

struct Scenario {
  std::string name;
  std::string description;
  std::string file;                 // where it was read from, for messages
  double duration_s = 5;
  InitialCondition initial;
  std::vector<SetpointChange> setpoints;   // sorted by time
  std::vector<Disturbance> disturbances;
  Effects effects;
  MonteCarloSpread monte_carlo;
  CrashLimits crash;
  std::vector<std::string> outputs = {"roll", "pitch", "yaw", "z"};  // outputs with metrics
  // false: attitude mode for every controller: the x/y setpoints follow the
  // measured position, so LQR's position feedback does not fight an attitude
  // step (PD and PID have no position loop at all).
  bool position_hold = true;
  // A fault demonstration (e.g. a wrong motor order): every controller is
  // expected to crash; verdicts do not count it against a controller.
  bool expect_crash = false;
  double max_step_s = 0.001;        // RK4 step bound; the step is loop period / n
};

// Parses scenario TOML text. Throws InputError(file, line, key).
Scenario ParseScenario(const std::string& text, const std::string& file);

// Reads a scenario file.
Scenario LoadScenario(const std::string& path);

// The scenarios shipped in validate/scenarios/ (compiled into the library),
// in a fixed order.
std::vector<std::string> BuiltinScenarioNames();

// Refuses a scenario that cannot mean what it says on a vehicle with
// `rotor_count` rotors: a motor_order without exactly that many entries, a
// swap, failed_motor or reversed_spin naming a motor above it. Throws
// InputError(scenario file, line, key) with the accepted range.
void CheckScenarioForRotorCount(const Scenario& scenario, int rotor_count);

// The rotor each motor command drives (motor_order, or swap, or identity).
// Call CheckScenarioForRotorCount first.
std::vector<int> CommandToRotor(const MotorWiring& wiring, int rotor_count);

// The wiring fault in words ("commands for motors 1 and 2 swapped; ..."),
// empty when the wiring is correct.
std::string DescribeWiring(const MotorWiring& wiring);

// The names the shipped scenarios had in hoverlab 0.1, which named the paper
// each one reproduces rather than what it does. They are accepted, with a
// warning, through the 0.2 releases and removed in 0.3.
struct ScenarioAlias {
  const char* old_name;  // "seed001-recovery"
  const char* name;      // "recovery-45deg"
};
const std::vector<ScenarioAlias>& ScenarioAliases();

// The shipped scenario's current name when `name` is one of the old names
// above, otherwise `name` unchanged (also for paths and unknown names).
std::string CurrentScenarioName(const std::string& name);

// The warning for an old name ("scenario \"seed001-recovery\" is now called
// ..."), empty when `name` is not one.
std::string ScenarioAliasWarning(const std::string& name);

// A shipped scenario by name (an old name resolves to its scenario, whose
// `name` is the current one), or a path to a .toml file. Throws InputError
// listing the known names when neither matches.
Scenario FindScenario(const std::string& name_or_path);

}  // namespace hoverlab::validate
