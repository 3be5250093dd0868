// gains.json (docs/gains-format.md) as read by codegen and the runtime-config
// builders: the vehicle data the firmware needs and every controller of a type
// the firmware runs ("pid_axes", "state_feedback", "state_feedback_predictor").
//
// ParseGains checks everything before anything is built: dimensions, names,
// and that every number used is finite. It throws InputError naming the file
// and the dotted key ("controllers.lqr.K[1][6]") of the first bad entry.
#pragma once

#include <string>
#include <vector>

namespace hoverlab::codegen {

struct PidAxisGains {
  std::string name;      // "roll", "pitch", "yaw", "z", ...
  std::string measured;  // state name
  std::string rate;      // state name used for the derivative
  std::string output;    // virtual input name
  double kp = 0, ki = 0, kd = 0;
  double derivative_filter_rad_s = 0;
  double integrator_limit = 0;
  double output_limit = 0;
};

struct ControllerGains {
  std::string name;  // key in "controllers"
  std::string type;  // "pid_axes" or "state_feedback"
  // pid_axes
  std::vector<PidAxisGains> axes;
  bool tilt_compensation = false;
  // state_feedback
  std::vector<double> u_trim;                // 4
  std::vector<std::vector<double>> K;        // 4 x 12
  std::vector<std::string> integral_outputs; // state names
  std::vector<std::vector<double>> Ki;       // 4 x integral count
  std::vector<double> integrator_limit;      // integral count
  // "state_feedback_predictor" (read as type "state_feedback" with predictor = true): the
  // rotor-thrust predictor and previous-command feedback of docs/gains-format.md.
  bool predictor = false;
  bool previous_command = false;                   // one-sample delay: K_previous_command used
  std::vector<double> rotor_lag_decay;             // N, in [0, 1)
  std::vector<std::vector<double>> K_rotor_thrust; // 4 x N
  std::vector<std::vector<double>> K_previous_command;  // 4 x 4 (empty rows without delay)
};

struct GainsFile {
  std::string path;
  std::string sha256;           // of the file's bytes
  std::string hoverlab_version; // of the producer
  std::string airframe_sha256;
  std::string airframe_name;
  std::string airframe_file;
  double loop_rate_hz = 0;
  double mass_kg = 0;
  double gravity_m_s2 = 0;
  double hover_thrust_n = 0;
  int rotor_count = 0;
  std::vector<std::vector<double>> allocation;     // N x 4
  std::vector<std::vector<double>> effectiveness;  // 4 x N
  std::vector<double> rotor_thrust_min_n, rotor_thrust_max_n;
  std::vector<std::vector<double>> curve_thrust_n, curve_command;  // N x M
  std::vector<ControllerGains> controllers;       // in file order
  std::vector<std::string> skipped_controllers;   // other types (not run by the firmware)
};

// Parses the bytes of a gains.json; `path` is used in messages and provenance.
GainsFile ParseGains(const std::string& path, const std::string& bytes);
// Reads and parses a file.
GainsFile LoadGains(const std::string& path);

// Index of a state name in docs/architecture.md order, -1 if unknown.
int StateIndex(const std::string& name);
// Index of a virtual input name (thrust, tau_x, tau_y, tau_z), -1 if unknown.
int VirtualIndex(const std::string& name);

}  // namespace hoverlab::codegen
