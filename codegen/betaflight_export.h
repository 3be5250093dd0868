// gains.json -> Betaflight CLI commands, `hoverlab export betaflight`.
//
// What is exported and how each number is converted is in docs/flight-stacks.md. In short: the
// rotor geometry becomes Betaflight's QUADX or QUADP table when it is one, else a custom motor mix
// (`mixer CUSTOM`, `mmix`), the thrust curve's first
// command the idle (`motor_idle`), and a per-axis PD or PID (pid_axes) Betaflight's rate PID
// (`p_roll`, `i_roll`, `d_roll`, `f_roll`, ...) and angle-mode gain (`angle_p_gain`), through the
// fixed scalings of Betaflight's flight/pid.h (PTERM_SCALE, ITERM_SCALE; gyro in deg/s) and
// flight/mixer.c (PID sum / PID_MIXER_SCALING into the motor mix). Betaflight does not linearise
// thrust, so the torque of a PID-sum unit is the thrust curve's slope at hover: the rate gains are
// exact at hover, for small signals. What cannot be derived (filters, TPA, anti-gravity, I-term
// relax) is listed in the file rather than guessed.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/stack_export.h"

namespace hoverlab::codegen {

// Betaflight's constants (flight/pid.h, flight/mixer.c, drivers/dshot.c), as read from its source:
// the P, I, D and F terms are the integer gain times these, on errors in deg/s.
inline constexpr double kBetaflightPTermScale = 0.032029;
inline constexpr double kBetaflightITermScale = 0.244381;
inline constexpr double kBetaflightDTermScale = 0.000529;
inline constexpr double kBetaflightPidMixerScaling = 1000.0;  // PID sum -> motor mix
inline constexpr int kBetaflightPidGainMax = 250;              // PID_GAIN_MAX: p_, i_, d_ range 0..250
inline constexpr int kBetaflightAngleGainMax = 200;            // angle_p_gain range 0..200, gain = value / 10
inline constexpr int kBetaflightMotorIdleMax = 2000;           // motor_idle range 0..2000, in 0.01 %

// Relative cross-axis torque the exported mix may produce (rounding only).
inline constexpr double kBetaflightCouplingTolerance = 1e-6;

struct BetaflightExport {
  // The mix, rotor order: throttle, roll, pitch, yaw factors as Betaflight holds them; it negates
  // the yaw column unless yaw_motors_reversed. `mixer` is QUADX or QUADP when the rows are exactly
  // that built-in table (the vehicle is numbered and spins as Betaflight assumes, or with every
  // spin reversed: yaw_motors_reversed ON), else CUSTOM, written as mmix lines.
  std::vector<std::array<double, 4>> mix;
  std::string mixer = "CUSTOM";
  bool yaw_motors_reversed = false;
  double motor_idle = 0;               // fraction of the motor range (motor_idle / 10000)
  std::vector<double> hover_command;   // per rotor, on the thrust curve
  std::vector<double> hover_slope;     // dT/du at hover (N per unit command)
  // Column j: body torque (FLU, N*m) of one PID-sum unit on Betaflight axis j (roll, pitch, yaw),
  // whose positive senses are FLU's (derived from its QUADX table in docs/flight-stacks.md).
  Eigen::Matrix3d torque = Eigen::Matrix3d::Zero();
  std::vector<StackParameter> settings;  // "set NAME = VALUE", in file order (integers)
  std::vector<std::string> notes;
};

// Converts `controller` ("pd" or "pid") to Betaflight's settings. Throws InputError naming the
// gains file and the key or the setting when it cannot be expressed (a tilted rotor, more than 8
// rotors, no hover on the thrust curve, a gain that rounds to 0 or above its range, a controller of
// another type).
BetaflightExport ExportBetaflight(const GainsFile& gains, const std::string& controller);

// The CLI text: '#' header lines, `mixer QUADX|QUADP`, or `mixer CUSTOM`, `mmix reset` and one
// `mmix` per rotor, then the `set` lines and `save`.
std::string BetaflightCliFile(const GainsFile& gains, const std::string& controller, const BetaflightExport& out);

// The commands of such a file read back: every "set NAME = VALUE" (integer values) and every
// "mmix I THROTTLE ROLL PITCH YAW" (in order); other commands (mixer, mmix reset, save) are
// checked by name. Throws InputError (file, line) on anything else.
struct BetaflightCli {
  std::vector<StackParameter> settings;
  std::vector<std::array<double, 4>> mix;
  std::string mixer;  // the argument of `mixer`
};
BetaflightCli ParseBetaflightCliFile(const std::string& path, const std::string& text);

}  // namespace hoverlab::codegen
