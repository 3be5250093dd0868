// gains.json -> an ArduPilot (ArduCopter) parameter file, `hoverlab export ardupilot`.
//
// What is exported and how each number is converted is in docs/flight-stacks.md. In short: the
// rotor layout and spin directions are matched to one of ArduPilot's quad frames
// (FRAME_CLASS 1, FRAME_TYPE 0 PLUS, 1 X, 3 H, 6 PLUSREV; the motor definitions of
// AP_MotorsMatrix::setup_quad_matrix), hoverlab's rotor i is given the output function of the
// ArduPilot motor it plays (SERVOi_FUNCTION), the thrust curve becomes MOT_SPIN_MIN/MAX and
// MOT_THST_EXPO (Thrust_Linearization), the hover thrust MOT_THST_HOVER, and a per-axis PD or PID
// (pid_axes) becomes ArduPilot's attitude P -> rate PID cascade through the mixer's
// normalisation (AP_MotorsMatrix::normalise_rpy_factors: largest factor 0.5 per axis), which
// this file reproduces (ArduPilotMixerOf).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/stack_export.h"

namespace hoverlab::codegen {

// One motor of an ArduPilot frame as AP_MotorsMatrix defines it: its direction from the centre,
// degrees clockwise from the nose seen from above, and its yaw factor (+1 turning CCW seen from
// above, -1 CW: AP_MOTORS_MATRIX_YAW_FACTOR_CCW / _CW). Its raw roll factor is
// cos(angle + 90 deg), its pitch factor cos(angle).
struct ArduPilotMotor {
  double angle_deg;
  int yaw_factor;
};

struct ArduPilotFrame {
  int frame_type;    // FRAME_TYPE (with FRAME_CLASS 1, quad)
  const char* name;  // ArduPilot's frame type string
  std::array<ArduPilotMotor, 4> motors;  // Motor1..Motor4
};

// The quad frames the export can match: PLUS, X, H and PLUSREV.
const std::vector<ArduPilotFrame>& ArduPilotQuadFrames();

// A frame matched to a vehicle. factors are the normalised roll, pitch and yaw factors of each
// hoverlab rotor (rows, rotor order); torque column j is the body torque in ArduPilot's FRD axes
// (N*m) of a unit input on axis j (roll, pitch, yaw), each rotor's thrust changing by
// full_thrust_n[i] * factor: ArduPilot's mixer adds input * factor to the thrust level, which
// MOT_THST_EXPO linearises, so the torque is linear in the input.
struct ArduPilotMixer {
  const ArduPilotFrame* frame = nullptr;
  std::vector<int> motor_of_rotor;  // 0 = Motor1
  Eigen::MatrixXd factors;          // N x 3
  Eigen::Matrix3d torque = Eigen::Matrix3d::Zero();
};

// Matches vehicle.effectiveness (FLU) to the first frame of ArduPilotQuadFrames whose motors lie
// within 22.5 degrees of the rotors' directions with the same spin. Throws InputError (key
// vehicle.rotor_count or vehicle.effectiveness) when no frame matches, or when the matched mixer
// couples axes on this geometry (an off-diagonal torque above kArduPilotCouplingTolerance of the
// diagonal).
ArduPilotMixer ArduPilotMixerOf(const GainsFile& g, const std::vector<double>& full_thrust_n);

// Relative cross-axis torque the matched mixer may produce (rounding only: ArduPilot's quad
// frames decouple any layout symmetric about both body axes).
inline constexpr double kArduPilotCouplingTolerance = 1e-6;

struct ArduPilotExport {
  ArduPilotMixer mixer;
  double spin_min = 0, spin_max = 1, expo = 0, thrust_hover = 0;
  double thrust_model_residual = 0;           // max |fit - curve| / full thrust
  std::vector<double> full_thrust_n;          // per rotor, at MOT_SPIN_MAX
  Eigen::Vector3d scale = Eigen::Vector3d::Zero();  // normalised input per N*m: 1 / torque(j, j)
  std::vector<StackParameter> parameters;     // in file order
  std::vector<std::string> notes;             // written as # comments
};

// Converts `controller` ("pd" or "pid", a pid_axes controller of `gains`) to ArduPilot's
// parameters. Throws InputError naming the gains file and the key or the parameter when the
// vehicle or the controller cannot be expressed (not a quad of a matching frame, a tilted rotor,
// a controller of another type, a value outside ArduPilot's documented range).
ArduPilotExport ExportArduPilot(const GainsFile& gains, const std::string& controller);

// The .param file: '#' header lines, then one "NAME,VALUE" line per parameter.
std::string ArduPilotParameterFile(const GainsFile& gains, const std::string& controller,
                                   const ArduPilotExport& out);

// The parameters of a .param file ('#' comments, blank lines, "NAME,VALUE"); integer is set for
// values written without a fraction or exponent. Throws InputError (file, line, name) on a
// malformed line.
std::vector<StackParameter> ParseArduPilotParameterFile(const std::string& path, const std::string& text);

}  // namespace hoverlab::codegen
