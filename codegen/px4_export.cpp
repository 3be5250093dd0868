#include "codegen/px4_export.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <utility>

#include "common/errors.h"
#include "common/file_io.h"
#include "firmware/hl_controller.h"

namespace hoverlab::codegen {
namespace {

// PX4 supports this many rotors in its control allocator (ActuatorEffectivenessRotors).
constexpr int kPx4MaxRotors = 12;

const char* const kPx4 = "PX4";

std::string Text(double v) { return StackNumber(v); }

// A documented range of a PX4 parameter (the parameter definitions of PX4's mc_att_control,
// mc_rate_control and mc_pos_control modules).
using Range = StackRange;

// FLU effectiveness column i (per newton of rotor thrust: thrust, tau_x, tau_y, tau_z) to PX4's
// FRD rotor: tau = p x (0, 0, T) gives tau_x = p_y T, tau_y = -p_x T in FLU; FRD flips y and z.
// The height of a rotor does not enter the torque of a vertical thrust, so it is not in the
// effectiveness: PZ is written 0 (it changes nothing in PX4's allocation of upward rotors).
std::vector<Px4Rotor> RotorsOf(const GainsFile& g) {
  if (g.effectiveness.size() != static_cast<size_t>(HL_NUM_VIRTUAL)) {
    throw InputError(g.path, 0, "vehicle.effectiveness",
                     "is missing: the rotor geometry PX4 needs comes from it (re-run hoverlab design)");
  }
  if (g.rotor_count < 1 || g.rotor_count > kPx4MaxRotors) {
    throw InputError(g.path, 0, "vehicle.rotor_count",
                     "is " + std::to_string(g.rotor_count) + ": PX4's control allocator takes 1 to " +
                         std::to_string(kPx4MaxRotors) + " rotors");
  }
  std::vector<Px4Rotor> rotors(static_cast<size_t>(g.rotor_count));
  for (int i = 0; i < g.rotor_count; ++i) {
    const size_t c = static_cast<size_t>(i);
    if (std::abs(g.effectiveness[0][c] - 1.0) > 1e-9) {
      throw InputError(g.path, 0, "vehicle.effectiveness[0][" + std::to_string(i) + "]",
                       "is " + Text(g.effectiveness[0][c]) +
                           ": the rotor's thrust is not vertical, which the exported PX4 geometry (upward rotors) "
                           "cannot express");
    }
    Px4Rotor& r = rotors[c];
    r.px = -g.effectiveness[2][c];
    r.py = -g.effectiveness[1][c];
    r.pz = 0.0;
    r.km = -g.effectiveness[3][c];  // FLU yaw torque per newton, negative for CCW; PX4: KM > 0 for CCW
  }
  return rotors;
}

// PX4's thrust model: thrust = CT (f u^2 + (1 - f) u), u the actuator output in [0, 1]
// (FitThrustModel with origin 0 and full output 1). Returns f (THR_MDL_FAC, clamped to [0, 1])
// and sets CT.
double FitPx4ThrustModel(const GainsFile& g, std::vector<Px4Rotor>& rotors, double& residual) {
  const ThrustModelFit fit = FitThrustModel(g, 0.0, 1.0, Range{0.0, 1.0});
  for (size_t i = 0; i < rotors.size(); ++i) rotors[i].ct = fit.full_thrust_n[i];
  residual = fit.residual;
  return fit.f;
}

// One attitude axis as PX4's cascade: rate_sp = P_att e; torque = K (P e_rate + I int e_rate) with
// e_rate = rate_sp - rate, in the allocator's normalised torque (physical = normalised / scale).
// Our axis is torque = kp e + ki int e - kd rate (derivative on the measured rate), so K P = kd
// scale and K I = (ki / P_att) scale; for a constant setpoint I int e_rate is ki int e plus
// (ki / P_att) e, so the cascade is exact when P_att is a root of kd P^2 - kp P + ki = 0 (real
// zeros) and otherwise grows the proportional action, least at the P_att CascadeOf picks (noted
// in the file).
struct AxisNames {
  const char* axis;        // "roll"
  const char* attitude_p;  // MC_ROLL_P
  const char* rate;        // MC_ROLLRATE (suffixes _P _I _D _FF _K)
  const char* int_limit;   // MC_RR_INT_LIM
  Range attitude_range, rate_p_range;
};

void ExportAxis(const GainsFile& g, const ControllerGains& c, const AxisNames& n, double scale,
                StackRangeCheck& check, Px4Export& out) {
  const CascadeAxis a = CascadeOf(g, c, n.axis, scale, kPx4, n.attitude_range);
  check(n.attitude_p, a.attitude_p, n.attitude_range,
        std::string(a.exact ? "a root of kd P^2 - kp P + ki" : "kp / kd") + " of " + a.key);
  // K scales P, I and D: it brings P into PX4's range when the normalised kd falls outside it.
  double p = std::clamp(a.rate_p, std::max(n.rate_p_range.min, 1e-300), n.rate_p_range.max);
  const double k = a.rate_p / p;
  const std::string rate(n.rate);
  check(rate + "_K", k, Range{0.01, 5.0}, "the factor that brings " + rate + "_P into its range");
  out.parameters.push_back({std::string(n.attitude_p), a.attitude_p, false});
  out.parameters.push_back({rate + "_P", p, false});
  out.parameters.push_back({rate + "_I", a.rate_i / k, false});
  out.parameters.push_back({rate + "_D", 0.0, false});
  out.parameters.push_back({rate + "_FF", 0.0, false});
  out.parameters.push_back({rate + "_K", k, false});
  out.parameters.push_back({std::string(n.int_limit), a.integrator_limit, false});
  if (a.rate_i > 0) out.notes.push_back(CascadeNote(a, kPx4, n.attitude_p));
}

}  // namespace

Px4Allocation Px4AllocationOf(const std::vector<Px4Rotor>& rotors) {
  const Eigen::Index n = static_cast<Eigen::Index>(rotors.size());
  HOVERLAB_CHECK(n > 0, "at least one rotor");
  Px4Allocation a;
  a.effectiveness = Eigen::MatrixXd::Zero(6, n);
  const Eigen::Vector3d axis(0, 0, -1);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Px4Rotor& r = rotors[static_cast<size_t>(i)];
    const Eigen::Vector3d p(r.px, r.py, r.pz);
    a.effectiveness.block<3, 1>(0, i) = r.ct * p.cross(axis) - r.ct * r.km * axis;
    a.effectiveness.block<3, 1>(3, i) = r.ct * axis;
  }
  a.mix = a.effectiveness.completeOrthogonalDecomposition().pseudoInverse();
  const double roll2 = a.mix.col(0).squaredNorm(), pitch2 = a.mix.col(1).squaredNorm();
  a.scale(0) = a.scale(1) = std::sqrt(std::max(roll2, pitch2) / (static_cast<double>(n) / 2.0));
  a.scale(2) = a.mix.col(2).maxCoeff();
  double sum = 0;
  int nonzero = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double norm = a.mix.block(i, 3, 1, 3).norm();
    sum += norm;
    nonzero += norm > 1e-12 ? 1 : 0;
  }
  const double thrust = nonzero > 0 ? sum / nonzero : 1.0;
  a.scale(3) = a.scale(4) = a.scale(5) = thrust;
  return a;
}

Px4Export ExportPx4(const GainsFile& g, const std::string& controller) {
  const ControllerGains& c = StackController(g, controller, kPx4);
  Px4Export out;
  out.rotors = RotorsOf(g);
  const double thr_mdl_fac = FitPx4ThrustModel(g, out.rotors, out.thrust_model_residual);
  out.allocation = Px4AllocationOf(out.rotors);
  const Eigen::Matrix<double, 6, 1>& s = out.allocation.scale;
  for (int j = 0; j < 3; ++j) {
    if (!(s(j) > 0) || !std::isfinite(s(j))) {
      throw InputError(g.path, 0, "vehicle.effectiveness",
                       "PX4's allocator has no authority on axis " + std::to_string(j) + " for this geometry");
    }
  }
  out.parameters.push_back({"CA_AIRFRAME", 0, true});  // multicopter
  out.parameters.push_back({"CA_ROTOR_COUNT", static_cast<double>(g.rotor_count), true});
  for (size_t i = 0; i < out.rotors.size(); ++i) {
    const std::string p = "CA_ROTOR" + std::to_string(i) + "_";
    const Px4Rotor& r = out.rotors[i];
    for (const auto& [suffix, value] : {std::pair<const char*, double>{"PX", r.px}, {"PY", r.py}, {"PZ", r.pz},
                                        {"AX", 0.0}, {"AY", 0.0}, {"AZ", -1.0}, {"CT", r.ct}, {"KM", r.km}}) {
      out.parameters.push_back({p + suffix, value, false});
    }
  }
  StackRangeCheck check(g, kPx4);
  check("THR_MDL_FAC", thr_mdl_fac, Range{0.0, 1.0}, "the thrust curve's shape");
  out.parameters.push_back({"THR_MDL_FAC", thr_mdl_fac, false});
  const double hover = g.hover_thrust_n * s(5);
  check("MPC_THR_HOVER", hover, Range{0.1, 0.8}, "the hover thrust over the allocator's thrust scale");
  out.parameters.push_back({"MPC_THR_HOVER", hover, false});
  ExportAxis(g, c, {"roll", "MC_ROLL_P", "MC_ROLLRATE", "MC_RR_INT_LIM", {0.0, 12.0}, {0.01, 0.5}}, s(0), check, out);
  ExportAxis(g, c, {"pitch", "MC_PITCH_P", "MC_PITCHRATE", "MC_PR_INT_LIM", {0.0, 12.0}, {0.01, 0.6}}, s(1), check,
             out);
  ExportAxis(g, c, {"yaw", "MC_YAW_P", "MC_YAWRATE", "MC_YR_INT_LIM", {0.0, 5.0}, {0.0, 0.6}}, s(2), check, out);
  check.Refuse();
  // PX4 low-passes the yaw torque setpoint (default 2 Hz, 12.6 rad/s) against vibration from rotor
  // acceleration; the designed yaw loop has no such filter, and its lag sits within a factor of a
  // few of the yaw pair (3 rad/s on plus-quad), where the design has no phase to spare for it.
  out.parameters.push_back({"MC_YAW_TQ_CUTOFF", 0.0, false});
  out.notes.push_back("THR_MDL_FAC fits the thrust curve to within " + StackPercent(out.thrust_model_residual) +
                      " of CT (PX4's model has no thrust at zero output; the curve starts at the idle command)");
  out.notes.push_back("PWM_MAIN_MIN/MAX (or the DShot range) must map actuator output 0..1 to the motor commands "
                      "0..1 of the thrust curve: the ESC calibration the throttle map was measured with");
  out.notes.push_back("MC_YAW_TQ_CUTOFF = 0 (PX4's yaw torque low-pass off): the exported yaw loop was designed "
                      "without it; if yaw vibration needs it, set it and fly hoverlab validate --stack px4 again");
  out.notes.push_back("not set (left to the vehicle's defaults): the gyro filter IMU_GYRO_CUTOFF (the exported "
                      "controller filters the rate at " + Text(StackAxis(g, c, "roll", kPx4).derivative_filter_rad_s) +
                      " rad/s), MC_*RATE_MAX, the position controller (MPC_*)");
  return out;
}

std::string Px4ParameterFile(const GainsFile& g, const std::string& controller, const Px4Export& out) {
  std::ostringstream f;
  f << "# Onboard parameters for Vehicle 1\n"
    << "#\n"
    << "# Stack: PX4 Pro\n"
    << "# Vehicle: Multi-Rotor\n"
    << ExportHeader(g, controller, "px4", "#", out.notes);
  f << "#\n# Vehicle-Id Component-Id Name Value Type\n";
  for (const Px4Parameter& p : out.parameters) {
    f << "1\t1\t" << p.name << "\t";
    if (p.integer) {
      f << static_cast<long long>(std::llround(p.value)) << "\t6\n";
    } else {
      f << Text(p.value) << "\t9\n";
    }
  }
  return f.str();
}

std::vector<Px4Parameter> ParsePx4ParameterFile(const std::string& path, const std::string& text) {
  std::vector<Px4Parameter> parameters;
  ForEachParameterLine(text, [&](const std::string& line, int number) {
    std::istringstream fields(line);
    std::string vehicle, component, name, value, type;
    if (!std::getline(fields, vehicle, '\t') || !std::getline(fields, component, '\t') ||
        !std::getline(fields, name, '\t') || !std::getline(fields, value, '\t') || !std::getline(fields, type)) {
      throw InputError(path, number, "", "expected VEHICLE<TAB>COMPONENT<TAB>NAME<TAB>VALUE<TAB>TYPE");
    }
    Px4Parameter p;
    p.name = name;
    p.integer = type == "6";
    if (type != "6" && type != "9") throw InputError(path, number, name, "type must be 6 (int32) or 9 (real32)");
    char* end = nullptr;
    p.value = std::strtod(value.c_str(), &end);
    if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(p.value)) {
      throw InputError(path, number, name, "value '" + value + "' is not a finite number");
    }
    parameters.push_back(p);
  });
  return parameters;
}

}  // namespace hoverlab::codegen
