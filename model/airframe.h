// The vehicle description every stage works from, in SI units.
//
// Frames (docs/architecture.md): body FLU (x forward, y left, z up), world ENU.
// Positions are body-frame coordinates relative to the airframe's reference
// point (usually the geometric centre); the centre of mass may be off it.
// Spin is seen from above: +1 counter-clockwise, -1 clockwise. A CCW rotor
// produces a negative (clockwise) yaw reaction torque on the body
// ("My Quadcopter", eq. 19-21): tau_z,i = -spin_i * k_drag_i * w_i^2.
//
// An Airframe is produced by LoadAirframe (airframe_loader.h), which converts
// units once, validates every value and collects plausibility warnings.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace hoverlab::model {

struct Rotor {
  std::string name;                  // "m1" ... unless the file names them
  Eigen::Vector3d position_m;        // body FLU, relative to the reference point
  int spin = 1;                      // +1 CCW, -1 CW (seen from above)
  double thrust_coefficient = 0;     // k_T: thrust = k_T w^2, N/(rad/s)^2
  double drag_coefficient = 0;       // k_Q: |yaw torque| = k_Q w^2, N*m/(rad/s)^2
  double inertia_kg_m2 = 0;          // rotor + propeller about the spin axis
  double time_constant_s = 0;        // first-order motor lag; 0 = instantaneous
  double speed_min_rad_s = 0;        // slowest speed when armed
  double speed_max_rad_s = 0;        // fastest speed (full throttle)
};

// Normalised motor command in [0, 1] -> rotor speed (rad/s), monotone
// piecewise-linear through (command[k], speed[k]). A linear map
// speed = C_r * throttle% + b (eq. 15 of
// "Modelling and PID control system integration for quadcopter DJIF450 attitude stabilization")
// is stored as its two end points. Commands below dead_band give zero speed (motor stopped).
struct ThrottleMap {
  std::vector<double> command;       // strictly increasing, within [0, 1]
  std::vector<double> speed_rad_s;   // strictly increasing
  double dead_band = 0;              // commands below this give speed 0

  double SpeedAt(double command) const;      // clamps to the table's ends
  double CommandFor(double speed_rad_s) const;  // inverse; clamps
};

// y(x) by linear interpolation through the samples (xs[k], ys[k]), xs
// strictly increasing; clamped to ys.front() / ys.back() outside the table.
// The throttle map and the thrust curve of gains.json are such tables.
// InternalError unless xs and ys have the same size, two or more.
double Interpolate(const std::vector<double>& xs, const std::vector<double>& ys, double x);

struct MassProperties {
  double mass_kg = 0;
  Eigen::Vector3d center_of_mass_m = Eigen::Vector3d::Zero();  // from the reference point
  Eigen::Matrix3d inertia_kg_m2 = Eigen::Matrix3d::Zero();     // about the CoM, body axes
  std::string inertia_source;        // "tensor", "components", "bifilar", "compound_pendulum", ...
};

struct Warning {
  std::string key;                   // dotted key the warning is about
  std::string message;
};

// How well the file's author knows a parameter ([uncertainty] of
// docs/airframe-format.md): one relative standard deviation, and where it
// came from in the author's words (empty when the file does not say).
struct StatedUncertainty {
  double rel_std = 0;   // standard deviation / value, in [0, kMaxRelativeStd]
  std::string source;   // free text, e.g. the log files and their sha256
  int line = 0;         // of the entry in the file (0: not from a file)
};

// The parameters an airframe may state an uncertainty for, in this order;
// kUncertaintyKeys are their keys under [uncertainty].
enum class UncertainParameter {
  kMass, kInertiaX, kInertiaY, kInertiaZ, kThrustCoefficient, kDragCoefficient, kMotorTimeConstant
};
inline constexpr int kUncertainParameterCount = 7;
inline constexpr std::array<const char*, kUncertainParameterCount> kUncertaintyKeys = {
    "mass", "inertia_x", "inertia_y", "inertia_z", "thrust_coefficient", "drag_coefficient", "motor_time_constant"};
// Largest relative standard deviation the file may state. A Monte Carlo
// draws 1 + rel_std z with z normal clipped at 3 sigma: at 0.3 the smallest
// draw is 0.1 of nominal; beyond it the draws would need a floor that
// changes the distribution. Also the scenario's [monte_carlo] bound.
inline constexpr double kMaxRelativeStd = 0.3;

// One optional entry per UncertainParameter (index = the enum's value).
using ParameterUncertainty = std::array<std::optional<StatedUncertainty>, kUncertainParameterCount>;

struct Airframe {
  std::string name;
  std::string source_path;
  std::string sha256;                // of the file's bytes
  MassProperties mass;
  std::vector<Rotor> rotors;
  ThrottleMap throttle_map;
  Eigen::Vector3d linear_drag_n_s_m = Eigen::Vector3d::Zero();  // body-frame, per axis
  double gravity_m_s2 = 9.80665;
  std::vector<Warning> warnings;
  ParameterUncertainty uncertainty;  // [uncertainty]; empty entries: not stated

  int rotor_count() const { return static_cast<int>(rotors.size()); }
};

}  // namespace hoverlab::model
