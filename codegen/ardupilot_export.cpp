#include "codegen/ardupilot_export.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include "common/errors.h"
#include "firmware/hl_controller.h"

namespace hoverlab::codegen {
namespace {

const char* const kArduPilot = "ArduPilot";

// ArduPilot's ranges (the @Range of each parameter's definition: AC_AttitudeControl.cpp,
// AC_AttitudeControl_Multi.cpp, AP_Motors_Thrust_Linearization.cpp; MOT_SPIN_MIN/MAX give
// @Values low..high; MOT_THST_HOVER is clamped to [AP_MOTORS_THST_HOVER_MIN, _MAX] in
// AP_MotorsMulticopter.h).
constexpr StackRange kAngleP{3.0, 12.0};
constexpr StackRange kSpinMin{0.0, 0.3};
constexpr StackRange kSpinMax{0.9, 1.0};
constexpr StackRange kExpo{-1.0, 1.0};
constexpr StackRange kThrustHover{0.125, 0.6875};
constexpr StackRange kImax{0.0, 1.0};
// SRV_Channel::k_motor1: SERVOn_FUNCTION of Motor1 (Motor2 is 34, ...).
constexpr int kMotor1Function = 33;
constexpr double kMatchDegrees = 22.5;

double Wrap180(double deg) {
  while (deg > 180.0) deg -= 360.0;
  while (deg <= -180.0) deg += 360.0;
  return deg;
}

// Per rotor: direction in degrees clockwise from the nose (FRD, ArduPilot's convention) and spin.
struct RotorLayout {
  double angle_deg;
  bool ccw;
};

std::vector<RotorLayout> LayoutOf(const GainsFile& g) {
  if (g.effectiveness.size() != static_cast<size_t>(HL_NUM_VIRTUAL)) {
    throw InputError(g.path, 0, "vehicle.effectiveness",
                     "is missing: the rotor geometry ArduPilot's frame is matched to comes from it (re-run hoverlab "
                     "design)");
  }
  if (g.rotor_count != 4) {
    throw InputError(g.path, 0, "vehicle.rotor_count",
                     "is " + std::to_string(g.rotor_count) +
                         ": the ArduPilot export writes quad frames (FRAME_CLASS 1) only");
  }
  std::vector<RotorLayout> layout;
  for (size_t i = 0; i < 4; ++i) {
    const std::string key = "vehicle.effectiveness[0][" + std::to_string(i) + "]";
    if (std::abs(g.effectiveness[0][i] - 1.0) > 1e-9) {
      throw InputError(g.path, 0, key, "is " + StackNumber(g.effectiveness[0][i]) +
                                           ": the rotor's thrust is not vertical, which ArduPilot's quad frames "
                                           "cannot express");
    }
    const double x = -g.effectiveness[2][i], y_left = g.effectiveness[1][i];
    if (std::hypot(x, y_left) == 0 || g.effectiveness[3][i] == 0) {
      throw InputError(g.path, 0, "vehicle.effectiveness",
                       "rotor " + std::to_string(i) + " has no arm or no yaw torque: no ArduPilot frame matches it");
    }
    // FRD y is right: the angle clockwise from the nose is atan2(-y_left, x).
    layout.push_back({std::atan2(-y_left, x) * 180.0 / M_PI, g.effectiveness[3][i] < 0});
  }
  return layout;
}

// The ArduPilot motor each rotor plays in `frame`, or an empty vector when it does not match.
std::vector<int> Match(const std::vector<RotorLayout>& layout, const ArduPilotFrame& frame) {
  std::vector<int> motor_of_rotor;
  std::vector<bool> taken(frame.motors.size(), false);
  for (const RotorLayout& r : layout) {
    int found = -1;
    for (size_t j = 0; j < frame.motors.size(); ++j) {
      const ArduPilotMotor& m = frame.motors[j];
      if (!taken[j] && (m.yaw_factor > 0) == r.ccw && std::abs(Wrap180(r.angle_deg - m.angle_deg)) < kMatchDegrees) {
        found = static_cast<int>(j);
      }
    }
    if (found < 0) return {};
    taken[static_cast<size_t>(found)] = true;
    motor_of_rotor.push_back(found);
  }
  return motor_of_rotor;
}

// AP_MotorsMatrix::add_motor's factors, then normalise_rpy_factors: each axis scaled so that its
// largest magnitude is 0.5.
Eigen::MatrixXd FactorsOf(const ArduPilotFrame& frame, const std::vector<int>& motor_of_rotor) {
  Eigen::MatrixXd f(static_cast<Eigen::Index>(motor_of_rotor.size()), 3);
  for (size_t i = 0; i < motor_of_rotor.size(); ++i) {
    const ArduPilotMotor& m = frame.motors[static_cast<size_t>(motor_of_rotor[i])];
    const double a = m.angle_deg * M_PI / 180.0;
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    f(r, 0) = std::cos(a + M_PI / 2.0);
    f(r, 1) = std::cos(a);
    f(r, 2) = m.yaw_factor;
  }
  for (Eigen::Index j = 0; j < 3; ++j) {
    const double largest = f.col(j).cwiseAbs().maxCoeff();
    if (largest > 0) f.col(j) *= 0.5 / largest;
  }
  return f;
}

void CheckDecoupled(const GainsFile& g, const ArduPilotMixer& m) {
  static const char* const kAxes[] = {"roll", "pitch", "yaw"};
  for (int j = 0; j < 3; ++j) {
    const double diagonal = m.torque(j, j);
    if (!(diagonal > 0)) {
      throw InputError(g.path, 0, "vehicle.effectiveness",
                       std::string("ArduPilot's ") + m.frame->name + " mixer gives no positive " + kAxes[j] +
                           " torque on this geometry");
    }
    for (int k = 0; k < 3; ++k) {
      if (k != j && std::abs(m.torque(k, j)) > kArduPilotCouplingTolerance * diagonal) {
        throw InputError(g.path, 0, "vehicle.effectiveness",
                         std::string("ArduPilot's ") + m.frame->name + " mixer couples " + kAxes[j] + " into " +
                             kAxes[k] + " on this geometry (" + StackNumber(m.torque(k, j) / diagonal) +
                             " of the torque): the layout is not symmetric enough for a built-in frame");
      }
    }
  }
}

// MOT_SPIN_MIN: where the thrust curve reaches zero thrust (ArduPilot's model has none below it),
// from a quadratic T = a u^2 + b u + c through all knots, its root at or below the first knot;
// 0 when the fitted curve has none there.
double ZeroThrustCommand(const GainsFile& g) {
  std::vector<double> u, t;
  double first = 1.0;
  for (size_t i = 0; i < static_cast<size_t>(g.rotor_count); ++i) {
    u.insert(u.end(), g.curve_command[i].begin(), g.curve_command[i].end());
    t.insert(t.end(), g.curve_thrust_n[i].begin(), g.curve_thrust_n[i].end());
    if (!g.curve_command[i].empty()) first = std::min(first, g.curve_command[i].front());
  }
  Eigen::MatrixXd M(static_cast<Eigen::Index>(u.size()), 3);
  Eigen::VectorXd y(static_cast<Eigen::Index>(u.size()));
  for (size_t k = 0; k < u.size(); ++k) {
    const Eigen::Index r = static_cast<Eigen::Index>(k);
    M(r, 0) = u[k] * u[k];
    M(r, 1) = u[k];
    M(r, 2) = 1.0;
    y(r) = t[k];
  }
  const Eigen::Vector3d abc = M.colPivHouseholderQr().solve(y);
  std::vector<double> roots;
  if (std::abs(abc(0)) < 1e-12 * (std::abs(abc(1)) + std::abs(abc(2)))) {
    if (abc(1) != 0) roots.push_back(-abc(2) / abc(1));
  } else {
    const double disc = abc(1) * abc(1) - 4 * abc(0) * abc(2);
    if (disc >= 0) {
      roots.push_back((-abc(1) + std::sqrt(disc)) / (2 * abc(0)));
      roots.push_back((-abc(1) - std::sqrt(disc)) / (2 * abc(0)));
    }
  }
  double best = 0.0;
  for (double r : roots) {
    if (std::isfinite(r) && r <= first + 1e-12 && r > best) best = r;
  }
  return best;
}

double LastCommand(const GainsFile& g) {
  double last = 0;
  for (size_t i = 0; i < static_cast<size_t>(g.rotor_count); ++i) {
    if (!g.curve_command[i].empty()) last = std::max(last, g.curve_command[i].back());
  }
  return std::min(last, 1.0);
}

struct AxisNames {
  const char* axis;   // "roll"
  const char* angle;  // ATC_ANG_RLL_P
  const char* rate;   // ATC_RAT_RLL (suffixes _P _I _D _FF _IMAX _FLTE _FLTD)
  StackRange rate_p, rate_i, flte, fltd;
};

void ExportAxis(const GainsFile& g, const ControllerGains& c, const AxisNames& n, double scale,
                StackRangeCheck& check, ArduPilotExport& out) {
  const CascadeAxis a = CascadeOf(g, c, n.axis, scale, kArduPilot, kAngleP);
  const std::string rate(n.rate);
  check(n.angle, a.attitude_p, kAngleP,
        std::string(a.exact ? "a root of kd P^2 - kp P + ki" : "kp / kd") + " of " + a.key);
  check(rate + "_P", a.rate_p, n.rate_p, "kd of " + a.key + " over the mixer's torque scale");
  if (a.rate_i != 0) {  // 0 turns the integrator off (the PD); the documented range is for a running I
    check(rate + "_I", a.rate_i, n.rate_i, "ki / " + std::string(n.angle) + " of " + a.key);
  }
  check(rate + "_IMAX", a.integrator_limit, kImax, "integrator_limit of " + a.key);
  check(rate + "_FLTE", a.rate_filter_hz, n.flte, "derivative_filter_rad_s of " + a.key);
  check(rate + "_FLTD", a.rate_filter_hz, n.fltd, "derivative_filter_rad_s of " + a.key);
  out.parameters.push_back({n.angle, a.attitude_p, false});
  out.parameters.push_back({rate + "_P", a.rate_p, false});
  out.parameters.push_back({rate + "_I", a.rate_i, false});
  out.parameters.push_back({rate + "_D", 0.0, false});
  out.parameters.push_back({rate + "_FF", 0.0, false});
  out.parameters.push_back({rate + "_IMAX", a.integrator_limit, false});
  out.parameters.push_back({rate + "_FLTE", a.rate_filter_hz, false});
  out.parameters.push_back({rate + "_FLTD", a.rate_filter_hz, false});
  if (a.rate_i > 0) out.notes.push_back(CascadeNote(a, kArduPilot, n.angle));
}

void ExportMotors(const GainsFile& g, StackRangeCheck& check, ArduPilotExport& out) {
  out.spin_min = ZeroThrustCommand(g);
  out.spin_max = LastCommand(g);
  check("MOT_SPIN_MIN", out.spin_min, kSpinMin, "the command of zero thrust on the curve");
  check("MOT_SPIN_MAX", out.spin_max, kSpinMax, "the last command of the thrust curve");
  check.Refuse();  // the thrust fit below is on this command range
  const ThrustModelFit fit = FitThrustModel(g, out.spin_min, out.spin_max, kExpo);
  out.expo = fit.f;
  out.full_thrust_n = fit.full_thrust_n;
  out.thrust_model_residual = fit.residual;
  double full = 0;
  for (double t : out.full_thrust_n) full += t;
  out.thrust_hover = g.hover_thrust_n / full;
  check("MOT_THST_EXPO", out.expo, kExpo, "the thrust curve's shape");
  check("MOT_THST_HOVER", out.thrust_hover, kThrustHover,
        "the hover thrust over the rotors' thrust at MOT_SPIN_MAX");
  out.parameters.push_back({"MOT_SPIN_ARM", out.spin_min, false});
  out.parameters.push_back({"MOT_SPIN_MIN", out.spin_min, false});
  out.parameters.push_back({"MOT_SPIN_MAX", out.spin_max, false});
  out.parameters.push_back({"MOT_THST_EXPO", out.expo, false});
  out.parameters.push_back({"MOT_THST_HOVER", out.thrust_hover, false});
}

void AddNotes(const GainsFile& g, const ControllerGains& c, ArduPilotExport& out) {
  out.notes.push_back(std::string("frame ") + out.mixer.frame->name + ": hoverlab rotor i is on output i+1, its "
                      "SERVOi_FUNCTION the ArduPilot motor it plays (33 = Motor1)");
  out.notes.push_back("MOT_SPIN_MIN..MAX and MOT_THST_EXPO fit the thrust curve to within " +
                      StackPercent(out.thrust_model_residual) + " of the thrust at MOT_SPIN_MAX; MOT_SPIN_ARM is set "
                      "to MOT_SPIN_MIN (ArduPilot requires it no higher)");
  out.notes.push_back("MOT_PWM_MIN/MAX (or the DShot range) must map ArduPilot's output 0..1 to the motor commands "
                      "0..1 of the thrust curve; battery-voltage compensation (MOT_BAT_VOLT_MAX) is assumed off, "
                      "since the curve is for one voltage");
  out.notes.push_back("the attitude P (ATC_ANG_*_P, per axis above for a PID) holds for small errors only: ArduPilot's "
                      "angle loop is a square-root controller with acceleration limits (ATC_ACCEL_*_MAX) and input "
                      "shaping (ATC_INPUT_TC)");
  out.notes.push_back("not set (left to the vehicle's defaults): the gyro filter INS_GYRO_FILTER (the exported "
                      "controller filters the rate at " +
                      StackNumber(StackAxis(g, c, "roll", kArduPilot).derivative_filter_rad_s) +
                      " rad/s, written as ATC_RAT_*_FLTE), ATC_RAT_*_FLTT, ATC_ACCEL_*, ATC_RATE_*_MAX, "
                      "MOT_HOVER_LEARN, the position controller (PSC_*)");
}

}  // namespace

const std::vector<ArduPilotFrame>& ArduPilotQuadFrames() {
  static const std::vector<ArduPilotFrame> frames = {
      {0, "PLUS", {{{90, 1}, {-90, 1}, {0, -1}, {180, -1}}}},
      {1, "X", {{{45, 1}, {-135, 1}, {-45, -1}, {135, -1}}}},
      {3, "H", {{{45, -1}, {-135, -1}, {-45, 1}, {135, 1}}}},
      {6, "PLUSREV", {{{90, -1}, {-90, -1}, {0, 1}, {180, 1}}}},
  };
  return frames;
}

ArduPilotMixer ArduPilotMixerOf(const GainsFile& g, const std::vector<double>& full_thrust_n) {
  const std::vector<RotorLayout> layout = LayoutOf(g);
  HOVERLAB_CHECK(full_thrust_n.size() == layout.size(), "one full thrust per rotor");
  ArduPilotMixer m;
  for (const ArduPilotFrame& frame : ArduPilotQuadFrames()) {
    m.motor_of_rotor = Match(layout, frame);
    if (!m.motor_of_rotor.empty()) {
      m.frame = &frame;
      break;
    }
  }
  if (m.frame == nullptr) {
    throw InputError(g.path, 0, "vehicle.effectiveness",
                     "the rotor directions and spins match none of ArduPilot's quad frames (FRAME_TYPE 0 PLUS, 1 X, "
                     "3 H, 6 PLUSREV)");
  }
  m.factors = FactorsOf(*m.frame, m.motor_of_rotor);
  for (Eigen::Index j = 0; j < 3; ++j) {
    Eigen::Vector3d flu = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < layout.size(); ++i) {
      const double thrust = full_thrust_n[i] * m.factors(static_cast<Eigen::Index>(i), j);
      for (int a = 0; a < 3; ++a) flu(a) += g.effectiveness[static_cast<size_t>(a + 1)][i] * thrust;
    }
    m.torque.col(j) = Eigen::Vector3d(flu(0), -flu(1), -flu(2));  // FLU -> FRD
  }
  CheckDecoupled(g, m);
  return m;
}

ArduPilotExport ExportArduPilot(const GainsFile& g, const std::string& controller) {
  const ControllerGains& c = StackController(g, controller, kArduPilot);
  ArduPilotExport out;
  LayoutOf(g);  // the geometry's refusals come before the thrust curve's
  StackRangeCheck check(g, kArduPilot);
  ExportMotors(g, check, out);
  const std::vector<StackParameter> motors = std::move(out.parameters);
  out.parameters.clear();
  out.mixer = ArduPilotMixerOf(g, out.full_thrust_n);
  out.parameters.push_back({"FRAME_CLASS", 1, true});
  out.parameters.push_back({"FRAME_TYPE", static_cast<double>(out.mixer.frame->frame_type), true});
  for (size_t i = 0; i < out.mixer.motor_of_rotor.size(); ++i) {
    out.parameters.push_back({"SERVO" + std::to_string(i + 1) + "_FUNCTION",
                              static_cast<double>(kMotor1Function + out.mixer.motor_of_rotor[i]), true});
  }
  out.parameters.insert(out.parameters.end(), motors.begin(), motors.end());
  for (int j = 0; j < 3; ++j) out.scale(j) = 1.0 / out.mixer.torque(j, j);
  ExportAxis(g, c, {"roll", "ATC_ANG_RLL_P", "ATC_RAT_RLL", {0.01, 0.5}, {0.01, 2.0}, {0, 100}, {5, 100}}, out.scale(0),
             check, out);
  ExportAxis(g, c, {"pitch", "ATC_ANG_PIT_P", "ATC_RAT_PIT", {0.01, 0.5}, {0.01, 2.0}, {0, 100}, {5, 100}},
             out.scale(1), check, out);
  ExportAxis(g, c, {"yaw", "ATC_ANG_YAW_P", "ATC_RAT_YAW", {0.1, 2.5}, {0.01, 1.0}, {0, 20}, {5, 50}}, out.scale(2),
             check, out);
  check.Refuse();
  AddNotes(g, c, out);
  return out;
}

std::string ArduPilotParameterFile(const GainsFile& g, const std::string& controller, const ArduPilotExport& out) {
  std::ostringstream f;
  f << "# ArduCopter parameters (load with Mission Planner: Config > Full Parameter List > Load from file)\n"
    << ExportHeader(g, controller, "ardupilot", "#", out.notes);
  for (const StackParameter& p : out.parameters) {
    f << p.name << ",";
    if (p.integer) {
      f << static_cast<long long>(std::llround(p.value)) << "\n";
    } else {
      f << StackNumber(p.value) << "\n";
    }
  }
  return f.str();
}

std::vector<StackParameter> ParseArduPilotParameterFile(const std::string& path, const std::string& text) {
  std::vector<StackParameter> parameters;
  ForEachParameterLine(text, [&](const std::string& line, int number) {
    const size_t comma = line.find(',');
    if (comma == std::string::npos) throw InputError(path, number, "", "expected NAME,VALUE");
    StackParameter p;
    p.name = line.substr(0, comma);
    const std::string value = line.substr(comma + 1);
    // ArduPilot's names are at most 16 characters of A-Z, 0-9 and _ (AP_MAX_NAME_SIZE).
    const bool name_ok = !p.name.empty() && p.name.size() <= 16 &&
                         std::all_of(p.name.begin(), p.name.end(), [](unsigned char ch) {
                           return std::isupper(ch) || std::isdigit(ch) || ch == '_';
                         });
    if (!name_ok) throw InputError(path, number, p.name, "is not an ArduPilot parameter name (A-Z, 0-9, _, <= 16)");
    char* end = nullptr;
    p.value = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(p.value)) {
      throw InputError(path, number, p.name, "value '" + value + "' is not a finite number");
    }
    p.integer = value.find_first_of(".eE") == std::string::npos;
    parameters.push_back(p);
  });
  return parameters;
}

}  // namespace hoverlab::codegen
