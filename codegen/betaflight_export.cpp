#include "codegen/betaflight_export.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "common/errors.h"
#include "firmware/hl_controller.h"

namespace hoverlab::codegen {
namespace {

const char* const kBetaflight = "Betaflight";
constexpr int kMaxMotors = 8;  // MAX_SUPPORTED_MOTORS of the full (not quad-only) builds
constexpr double kDegPerRad = 180.0 / M_PI;
// angle_p_gain's range is checked on the rounded setting (Rounded), so any positive root of the
// cascade's attitude P is taken here (CascadeOf).
constexpr StackRange kAnyAttitudeP{0.0, 1e300};

void CheckGeometry(const GainsFile& g) {
  if (g.effectiveness.size() != static_cast<size_t>(HL_NUM_VIRTUAL)) {
    throw InputError(g.path, 0, "vehicle.effectiveness",
                     "is missing: the motor mix Betaflight needs comes from it (re-run hoverlab design)");
  }
  if (g.rotor_count < 1 || g.rotor_count > kMaxMotors) {
    throw InputError(g.path, 0, "vehicle.rotor_count",
                     "is " + std::to_string(g.rotor_count) + ": Betaflight mixes 1 to " + std::to_string(kMaxMotors) +
                         " motors");
  }
  for (size_t i = 0; i < static_cast<size_t>(g.rotor_count); ++i) {
    if (std::abs(g.effectiveness[0][i] - 1.0) > 1e-9) {
      throw InputError(g.path, 0, "vehicle.effectiveness[0][" + std::to_string(i) + "]",
                       "is " + StackNumber(g.effectiveness[0][i]) +
                           ": the rotor's thrust is not vertical, which a Betaflight motor mix cannot express");
    }
  }
}

// The custom mix: roll factor y / max|y| (a left rotor rolls right-wing-down, Betaflight's positive
// roll), pitch -x / max|x| (a rear rotor pitches nose-down, Betaflight's positive pitch), and the
// effective yaw factor tau_z / max|tau_z| (FLU z, nose left), written negated because
// yaw_motors_reversed OFF makes Betaflight negate the yaw PID sum.
std::vector<std::array<double, 4>> MixOf(const GainsFile& g) {
  const size_t n = static_cast<size_t>(g.rotor_count);
  double max_y = 0, max_x = 0, max_z = 0;
  for (size_t i = 0; i < n; ++i) {
    max_y = std::max(max_y, std::abs(g.effectiveness[1][i]));
    max_x = std::max(max_x, std::abs(g.effectiveness[2][i]));
    max_z = std::max(max_z, std::abs(g.effectiveness[3][i]));
  }
  if (!(max_y > 0) || !(max_x > 0) || !(max_z > 0)) {
    throw InputError(g.path, 0, "vehicle.effectiveness", "has no roll, pitch or yaw authority: no motor mix for it");
  }
  std::vector<std::array<double, 4>> mix(n);
  for (size_t i = 0; i < n; ++i) {
    // FLU tau_y = -x T: effectiveness[2] = -x, so -x / max|x| = effectiveness[2] / max.
    mix[i] = {1.0, g.effectiveness[1][i] / max_y, g.effectiveness[2][i] / max_x, -g.effectiveness[3][i] / max_z};
  }
  return mix;
}

// Betaflight's built-in quad tables (flight/mixer_init.c: mixerQuadX, mixerQuadP).
struct BuiltInMixer {
  const char* name;
  std::array<std::array<double, 4>, 4> rows;
};
const BuiltInMixer kBuiltIn[] = {
    {"QUADX", {{{1, -1, 1, -1}, {1, -1, -1, 1}, {1, 1, 1, 1}, {1, 1, -1, -1}}}},
    {"QUADP", {{{1, 0, 1, -1}, {1, -1, 0, 1}, {1, 1, 0, 1}, {1, 0, -1, -1}}}},
};

// Uses a built-in table when the custom rows (yaw_motors_reversed OFF) are exactly it, or are it
// with the yaw column negated (then yaw_motors_reversed ON): nothing to paste into mmix, and it
// works on quad-only builds.
void UseBuiltInTable(BetaflightExport& out) {
  if (out.mix.size() != 4) return;
  for (const BuiltInMixer& table : kBuiltIn) {
    for (const double yaw_sign : {1.0, -1.0}) {
      bool same = true;
      for (size_t i = 0; i < 4 && same; ++i) {
        for (size_t k = 0; k < 4 && same; ++k) {
          const double mine = k == 3 ? yaw_sign * out.mix[i][k] : out.mix[i][k];
          same = std::abs(mine - table.rows[i][k]) < 1e-12;
        }
      }
      if (!same) continue;
      out.mixer = table.name;
      out.yaw_motors_reversed = yaw_sign < 0;
      for (size_t i = 0; i < 4; ++i) out.mix[i] = table.rows[i];
      return;
    }
  }
}

// The command where rotor i gives `thrust` on its (piecewise-linear) curve, and the slope there.
void HoverPoint(const GainsFile& g, size_t i, double thrust, double& command, double& slope) {
  const std::vector<double>& u = g.curve_command[i];
  const std::vector<double>& t = g.curve_thrust_n[i];
  for (size_t k = 0; k + 1 < u.size(); ++k) {
    if (thrust >= t[k] && thrust <= t[k + 1] && t[k + 1] > t[k]) {
      slope = (t[k + 1] - t[k]) / (u[k + 1] - u[k]);
      command = u[k] + (thrust - t[k]) / slope;
      return;
    }
  }
  throw InputError(g.path, 0, "vehicle.thrust_curve",
                   "rotor " + std::to_string(i) + ": its hover thrust " + StackNumber(thrust) +
                       " N is not on its thrust curve, so Betaflight's gains (the curve's slope at hover) cannot be "
                       "derived");
}

// Column j: FLU torque of one PID-sum unit on axis j. Betaflight's motor output is
// low + range (mix + throttle) with low at motor_idle; with the thrust curve's command u the
// fraction of the full motor range, u = idle + (1 - idle)(mix + throttle), so a PID sum s moves
// rotor i's command by (1 - idle) s factor_i / PID_MIXER_SCALING and its thrust by slope_i times that.
void TorqueOf(const GainsFile& g, BetaflightExport& out) {
  const size_t n = static_cast<size_t>(g.rotor_count);
  for (Eigen::Index j = 0; j < 3; ++j) {
    for (size_t i = 0; i < n; ++i) {
      const double yaw = out.yaw_motors_reversed ? out.mix[i][3] : -out.mix[i][3];
      const double factor = j == 2 ? yaw : out.mix[i][static_cast<size_t>(j + 1)];
      const double thrust = out.hover_slope[i] * (1.0 - out.motor_idle) * factor / kBetaflightPidMixerScaling;
      for (Eigen::Index a = 0; a < 3; ++a) {
        out.torque(a, j) += g.effectiveness[static_cast<size_t>(a + 1)][i] * thrust;
      }
    }
  }
  static const char* const kAxes[] = {"roll", "pitch", "yaw"};
  for (int j = 0; j < 3; ++j) {
    const double diagonal = out.torque(j, j);
    for (int k = 0; k < 3; ++k) {
      if (k != j && std::abs(out.torque(k, j)) > kBetaflightCouplingTolerance * diagonal) {
        throw InputError(g.path, 0, "vehicle.effectiveness",
                         std::string("the motor mix couples ") + kAxes[j] + " into " + kAxes[k] +
                             " on this geometry (" + StackNumber(out.torque(k, j) / diagonal) +
                             " of the torque at hover): Betaflight's per-axis PIDs cannot express it");
      }
    }
  }
}

void ExportMotors(const GainsFile& g, StackRangeCheck& check, BetaflightExport& out) {
  const size_t n = static_cast<size_t>(g.rotor_count);
  double first = 1.0;
  for (size_t i = 0; i < n; ++i) {
    if (!g.curve_command[i].empty()) first = std::min(first, g.curve_command[i].front());
  }
  const double idle_setting = std::round(first * 10000.0);
  check("motor_idle", idle_setting, StackRange{0, kBetaflightMotorIdleMax},
        "the first command of the thrust curve, in 0.01 %");
  out.motor_idle = idle_setting / 10000.0;
  out.hover_command.resize(n);
  out.hover_slope.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double share = g.allocation.size() == n ? g.allocation[i][0] : 1.0 / static_cast<double>(n);
    HoverPoint(g, i, share * g.hover_thrust_n, out.hover_command[i], out.hover_slope[i]);
  }
  out.mix = MixOf(g);
  UseBuiltInTable(out);
  TorqueOf(g, out);
  out.settings.push_back({"yaw_motors_reversed", out.yaw_motors_reversed ? 1.0 : 0.0, true});
  out.settings.push_back({"motor_idle", idle_setting, true});
}

// A gain rounded to Betaflight's integer; refuses 0 for a nonzero target (the term would be off)
// and values above the range; notes rounding above 1 %.
double Rounded(const std::string& name, double target, int max, const std::string& why, StackRangeCheck& check,
               BetaflightExport& out) {
  const double value = std::round(target);
  check(name, value, StackRange{target > 0 ? 1.0 : 0.0, static_cast<double>(max)},
        why + ", " + StackNumber(target) + " before rounding to an integer");
  if (target > 0 && std::abs(value - target) > 0.01 * target) {
    out.notes.push_back(name + " = " + StackNumber(value) + " is " + StackNumber(target) + " rounded (" +
                        StackPercent(std::abs(value - target) / target) + ")");
  }
  return value;
}

void ExportAxis(const GainsFile& g, const ControllerGains& c, const std::string& axis, int j, StackRangeCheck& check,
                BetaflightExport& out) {
  const CascadeAxis a = CascadeOf(g, c, axis, 1.0 / out.torque(j, j), kBetaflight, kAnyAttitudeP);
  // P term = PTERM_SCALE p (deg/s error), so p = rate_p (PID sum per rad/s) / (PTERM_SCALE 180/pi); I likewise.
  const double p = Rounded("p_" + axis, a.rate_p / (kBetaflightPTermScale * kDegPerRad), kBetaflightPidGainMax,
                           "kd of " + a.key + " in PID-sum units per deg/s over PTERM_SCALE", check, out);
  const double i = Rounded("i_" + axis, a.rate_i / (kBetaflightITermScale * kDegPerRad), kBetaflightPidGainMax,
                           "ki / the attitude P of " + a.key + " over ITERM_SCALE", check, out);
  out.settings.push_back({"p_" + axis, p, true});
  out.settings.push_back({"i_" + axis, i, true});
  out.settings.push_back({"d_" + axis, 0, true});
  out.settings.push_back({"f_" + axis, 0, true});
  if (axis != "yaw") out.settings.push_back({"d_max_" + axis, 0, true});
  if (a.rate_i > 0) out.notes.push_back(CascadeNote(a, kBetaflight, "the attitude P"));
}

// angle_p_gain: one value for roll and pitch (rate setpoint deg/s = angle error deg * value / 10).
void ExportAngleGain(const GainsFile& g, const ControllerGains& c, StackRangeCheck& check, BetaflightExport& out) {
  const CascadeAxis roll = CascadeOf(g, c, "roll", 1.0, kBetaflight, kAnyAttitudeP);
  const CascadeAxis pitch = CascadeOf(g, c, "pitch", 1.0, kBetaflight, kAnyAttitudeP);
  const double mean = 0.5 * (roll.attitude_p + pitch.attitude_p);
  const double value = Rounded("angle_p_gain", 10.0 * mean, kBetaflightAngleGainMax,
                               "10 times the attitude P of roll and pitch (one gain for both)", check, out);
  out.settings.push_back({"angle_p_gain", value, true});
  const double spread = std::abs(roll.attitude_p - pitch.attitude_p) / mean;
  if (spread > 0.01) {
    out.notes.push_back("angle_p_gain is the mean of roll's and pitch's attitude P (" + StackNumber(roll.attitude_p) +
                        " and " + StackNumber(pitch.attitude_p) + " 1/s): Betaflight has one angle gain");
  }
}

void AddNotes(BetaflightExport& out) {
  out.notes.push_back(out.mixer == "CUSTOM"
                          ? "hoverlab rotor i is Betaflight motor i+1 (its motor output and resource); the custom mix "
                            "needs a firmware with custom mixers (not a quad-only build)"
                          : "hoverlab rotor i is Betaflight motor i+1 of its built-in " + out.mixer + " table");
  out.notes.push_back("the thrust curve's command 0..1 must be the DShot range (motor_output_limit 100, "
                      "dyn_idle_min_rpm 0): motor_idle is its first command; gains are exact at hover, where the "
                      "curve's slope was taken (thrust_linear 0)");
  out.notes.push_back("setting names as in Betaflight's source of August 2026 (cli/settings.c); older releases "
                      "may name some differently");
  out.notes.push_back("yaw: Betaflight's angle mode holds no heading, so kp/kd of yaw is not exported; yaw flies "
                      "its rate PID");
  out.notes.push_back("not derived (left to the vehicle's defaults): the gyro and D-term filters, TPA (tpa_rate, "
                      "tpa_breakpoint), anti-gravity, I-term relax and windup (iterm_windup, pidsum_limit), "
                      "feedforward smoothing, yaw_lowpass_hz, rates (the stick-to-rate curve)");
}

}  // namespace

BetaflightExport ExportBetaflight(const GainsFile& g, const std::string& controller) {
  const ControllerGains& c = StackController(g, controller, kBetaflight);
  CheckGeometry(g);
  BetaflightExport out;
  StackRangeCheck check(g, kBetaflight);
  ExportMotors(g, check, out);
  ExportAxis(g, c, "roll", 0, check, out);
  ExportAxis(g, c, "pitch", 1, check, out);
  ExportAxis(g, c, "yaw", 2, check, out);
  ExportAngleGain(g, c, check, out);
  check.Refuse();
  AddNotes(out);
  return out;
}

std::string BetaflightCliFile(const GainsFile& g, const std::string& controller, const BetaflightExport& out) {
  std::ostringstream f;
  f << "# Betaflight CLI commands (paste into the Configurator's CLI tab; `save` reboots)\n"
    << ExportHeader(g, controller, "betaflight", "#", out.notes) << "mixer " << out.mixer << "\n";
  if (out.mixer == "CUSTOM") f << "mmix reset\n";
  for (size_t i = 0; out.mixer == "CUSTOM" && i < out.mix.size(); ++i) {
    f << "mmix " << i;
    for (double v : out.mix[i]) f << " " << StackNumber(v);
    f << "\n";
  }
  for (const StackParameter& s : out.settings) {
    f << "set " << s.name << " = ";
    if (s.name == "yaw_motors_reversed") {
      f << (s.value != 0 ? "ON" : "OFF") << "\n";
    } else {
      f << static_cast<long long>(std::llround(s.value)) << "\n";
    }
  }
  f << "save\n";
  return f.str();
}

BetaflightCli ParseBetaflightCliFile(const std::string& path, const std::string& text) {
  BetaflightCli cli;
  ForEachParameterLine(text, [&](const std::string& line, int number) {
    std::istringstream words(line);
    std::string command;
    words >> command;
    if (command == "set") {
      std::string name, equals, value;
      if (!(words >> name >> equals >> value) || equals != "=") {
        throw InputError(path, number, "", "expected set NAME = VALUE");
      }
      StackParameter s{name, 0, true};
      if (value == "ON" || value == "OFF") {
        s.value = value == "ON" ? 1 : 0;
      } else {
        char* end = nullptr;
        const long long v = std::strtoll(value.c_str(), &end, 10);
        if (end != value.c_str() + value.size()) throw InputError(path, number, name, "'" + value + "' is not an integer");
        s.value = static_cast<double>(v);
      }
      cli.settings.push_back(s);
    } else if (command == "mmix") {
      std::string first;
      words >> first;
      if (first == "reset") return;
      std::array<double, 4> row{};
      for (double& v : row) {
        if (!(words >> v) || !std::isfinite(v)) throw InputError(path, number, "mmix " + first, "expected 4 factors");
      }
      if (first != std::to_string(cli.mix.size())) throw InputError(path, number, "mmix " + first, "out of order");
      cli.mix.push_back(row);
    } else if (command == "mixer") {
      words >> cli.mixer;
    } else if (command != "save") {
      throw InputError(path, number, command, "is not a command hoverlab export writes");
    }
  });
  return cli;
}

}  // namespace hoverlab::codegen
