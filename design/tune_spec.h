// The tuning specification: what `hoverlab tune` optimises, over which plant
// samples, under which constraints, with which solver options. The file
// format (TOML) and every default are documented in docs/tune-spec.md; the
// shipped default is design/specs/tune-default.toml.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace hoverlab::design {

// The four loops of the firmware's pid_axes controller, in this order.
inline constexpr std::array<const char*, 4> kTuneAxisNames = {"roll", "pitch", "yaw", "z"};

struct GainBounds {
  double kp_min = 0, kp_max = 1e6;   // SI units of gains.json
  double ki_min = 0, ki_max = 1e6;
  double kd_min = 0, kd_max = 1e6;
  double filter_min_rad_s = 10, filter_max_rad_s = 2000;  // when the filter is tuned
};

// Bryson maxima (the LQ weights) and the initial deviation whose second
// moment Sigma0 = diag(initial^2) the cost averages over.
struct AxisWeights {
  double max_measured = 0;     // rad or m
  double max_rate = 0;         // rad/s or m/s
  double max_integral = 0;     // rad*s or m*s (weight on the integrator state)
  double max_output = 0;       // N*m or N; 0 = input_fraction x the hover headroom
  double initial_measured = 0; // rad or m
  double initial_rate = 0;     // rad/s or m/s
};

struct TuneAxisSpec {
  std::string name;             // roll, pitch, yaw, z
  bool enabled = true;          // tuned (false: left out of the problem)
  GainBounds bounds;
  AxisWeights weights;
};

struct SampleSpread {
  int count = 8;                // nominal + (count - 1) deterministic corners
  double mass = 0.10;           // relative half-ranges: +-10 %
  double inertia = 0.15;
  double thrust_coefficient = 0.10;
  double motor_time_constant = 0.30;
};

struct Maneuver {
  std::string name;             // e.g. "roll_step_30deg"
  std::string axis;             // roll, pitch, yaw, z
  double step = 0;              // rad or m
};

struct PeakCommandConstraint {
  bool enabled = true;
  double command_min = 0.05;    // normalised motor command
  double command_max = 0.95;
  double horizon_s = 1.5;
  double ks_sharpness = 2000;   // Kreisselmeier-Steinhauser rho, 1/command
  std::vector<Maneuver> maneuvers;  // default: 30 deg roll step, 1 m altitude step
};

struct DecayConstraint {
  bool enabled = true;
  double radius = 0.998;        // every closed-loop |z| <= radius (every sample, axis)
  double trace_bound = 1e10;    // smooth surrogate: trace(X_r) <= trace_bound (tune_problem.h)
};

// Margin floors (docs/tune-spec.md, tune_problem.h): loop at a time at each
// virtual input, on every plant sample. The three floors are enforced as one
// balanced disk margin, the largest of min_disk_margin and the disk margins
// that guarantee the gain and phase floors (DiskMarginForFloors, analysis.h);
// a floor of 0 asks nothing. The same floors bind the LQR weight tuning.
struct MarginConstraint {
  bool enabled = false;
  double min_disk_margin = 0.6;       // alpha of the balanced disk, [0, 2)
  double min_gain_margin_db = 6;      // both sides: increase and decrease
  double min_phase_margin_deg = 45;
  int grid_points = 400;              // log-spaced, omega_min_rad_s .. pi / dt
  double omega_min_rad_s = 0.05;
  double ks_sharpness = 1000;         // Kreisselmeier-Steinhauser rho on ln|S - T|
  // After Ipopt the exact margins (analysis.h) must meet every floor within
  // this relative tolerance (the smooth constraint is taken on a grid).
  double verify_tolerance = 1e-3;
};

// LQR weight tuning (`hoverlab tune --controller lqr`, tune_lqr.h): the
// Bryson maxima are the defaults of `hoverlab design` times exp(log-scale).
struct LqrWeightTuning {
  double log_scale_bound = 3;          // |log-scale| <= this (a factor e^3 = 20 either way)
  double finite_difference_step = 1e-4;  // central differences in the log-scales
};

struct FixedPointTarget {
  std::string format = "none";  // none, q15, q31
  double full_scale = 0;        // |gain| < full_scale; step full_scale / 2^(15|31)
};

struct IpoptSettings {
  double tol = 1e-6;
  double acceptable_tol = 1e-4;
  int max_iter = 300;
  int print_level = 0;
  double constraint_violation_tol = 1e-6;
  // L-BFGS pairs kept; Ipopt's default 6 stalled on dji-f450 (300 iterations
  // without converging), 50 converges in ~75 (measured).
  int limited_memory_max_history = 50;
};

struct TuneSpec {
  std::string source;           // file name, for messages
  double loop_rate_hz = 500;
  bool integral = true;         // PID (true) or PD (ki = 0, no integrator state)
  bool tune_derivative_filter = false;
  double derivative_filter_rad_s = 300;  // fixed value, or the warm start when tuned
  bool motor_lag = true;
  bool computation_delay = true;
  std::string aggregate = "mean";  // mean or worst (over the plant samples)
  double input_fraction = 0.5;  // Bryson input maxima: this fraction of the hover headroom
  std::array<TuneAxisSpec, 4> axes;
  SampleSpread samples;
  DecayConstraint decay;
  PeakCommandConstraint peak_command;
  MarginConstraint margins;
  LqrWeightTuning lqr_weights;
  FixedPointTarget fixed_point;
  IpoptSettings ipopt;
  // Warm start when no pole-placement PID is given: the largest natural
  // frequency (rad/s) tried for the stabilising initial guess.
  double warm_start_max_bandwidth_rad_s = 40;
};

// Defaults of docs/tune-spec.md (what design/specs/tune-default.toml states).
TuneSpec DefaultTuneSpec();

// Reads a spec file; keys not given keep their defaults. Throws InputError
// naming the file, the line and the dotted key for an unknown key, a wrong
// type or a value out of range.
TuneSpec LoadTuneSpec(const std::string& path);
TuneSpec ParseTuneSpec(const std::string& text, const std::string& name_for_messages);

}  // namespace hoverlab::design
