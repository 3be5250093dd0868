#include "codegen/stack_export.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/errors.h"
#include "common/file_io.h"

namespace hoverlab::codegen {

std::string StackNumber(double v) {
  if (v == 0) v = 0;  // "-0" would read as a sign in the file
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.9g", v);
  return buffer;
}

std::string StackPercent(double fraction) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g %%", 100.0 * fraction);
  return buffer;
}

void StackRangeCheck::operator()(const std::string& name, double value, StackRange r, const std::string& why) {
  if (value >= r.min && value <= r.max) return;
  outside_.push_back({name, "would be " + StackNumber(value) + ", outside " + stack_ + "'s documented range [" +
                                StackNumber(r.min) + ", " + StackNumber(r.max) + "] (" + why + ")"});
}

void StackRangeCheck::Refuse() const {
  if (outside_.empty()) return;
  std::string message = outside_.front().text;
  for (size_t i = 1; i < outside_.size(); ++i) {
    message += (i == 1 ? "; also outside theirs: " : "; ") + outside_[i].name + " " + outside_[i].text;
  }
  throw InputError(gains_.path, 0, outside_.front().name,
                   message + ": this vehicle and controller cannot be expressed in " + stack_);
}

const ControllerGains& StackController(const GainsFile& g, const std::string& name, const std::string& stack) {
  for (const ControllerGains& c : g.controllers) {
    if (c.name != name) continue;
    if (c.type != "pid_axes") {
      throw InputError(g.path, 0, "controllers." + name,
                       "is a " + c.type + " controller: " + stack +
                           "'s attitude and rate controllers take a per-axis PD or PID (export pd or pid)");
    }
    return c;
  }
  throw InputError(g.path, 0, "controllers." + name, "not in the gains file (export pd or pid)");
}

const PidAxisGains& StackAxis(const GainsFile& g, const ControllerGains& c, const std::string& axis,
                              const std::string& stack) {
  for (const PidAxisGains& a : c.axes) {
    if (a.name == axis) return a;
  }
  throw InputError(g.path, 0, "controllers." + c.name + ".axes." + axis,
                   "missing: " + stack + " needs roll, pitch and yaw");
}

CascadeAxis CascadeOf(const GainsFile& g, const ControllerGains& c, const std::string& axis, double torque_scale,
                      const std::string& stack, StackRange attitude_range) {
  const PidAxisGains& a = StackAxis(g, c, axis, stack);
  CascadeAxis out;
  out.key = "controllers." + c.name + ".axes." + axis;
  if (!(a.kd > 0) || !(a.kp > 0)) {
    throw InputError(g.path, 0, out.key + ".kd",
                     stack + "'s cascade (attitude P -> rate PID) needs kp > 0 and kd > 0 (here kp " +
                         StackNumber(a.kp) + ", kd " + StackNumber(a.kd) + ")");
  }
  // The roots of kd P^2 - kp P + ki, the PID's zeros: the larger without cancellation, the
  // smaller from their product ki / kd.
  const double discriminant = a.kp * a.kp - 4 * a.kd * a.ki;
  const auto in_range = [&](double p) { return p > 0 && p >= attitude_range.min && p <= attitude_range.max; };
  out.real_zeros = discriminant >= 0;
  if (discriminant >= 0) {
    const double larger = (a.kp + std::sqrt(discriminant)) / (2 * a.kd);
    const double smaller = a.ki / (a.kd * larger);
    if (in_range(larger)) {
      out.attitude_p = larger;
      out.exact = true;
    } else if (in_range(smaller)) {
      out.attitude_p = smaller;
      out.exact = true;
    }
  }
  if (!out.exact) {
    // kd and ki kept, kp' = kd P + ki / P. Its error is smallest at the larger root (real
    // zeros) or at sqrt(ki / kd) (complex zeros: kp' = 2 sqrt(kd ki), the double zero) and grows
    // monotonically from there towards kp / kd, the earlier approximation (error ki kd / kp^2).
    // The point of that interval in the range nearest the best one: never a larger error than
    // kp / kd, never a vehicle refused at kp / kd accepted (a PD's interval is the point kp / kd).
    const double ratio = a.kp / a.kd;
    const double best = discriminant >= 0 ? (a.kp + std::sqrt(discriminant)) / (2 * a.kd) : std::sqrt(a.ki / a.kd);
    const double lo = std::max(std::min(best, ratio), attitude_range.min);
    const double hi = std::min(std::max(best, ratio), attitude_range.max);
    out.attitude_p = lo <= hi ? std::clamp(best, lo, hi) : ratio;
  }
  out.rate_p = a.kd * torque_scale;
  out.rate_i = a.ki / out.attitude_p * torque_scale;
  out.integrator_limit = a.integrator_limit * torque_scale;
  out.proportional_growth = out.exact ? 0.0 : (a.kd * out.attitude_p + a.ki / out.attitude_p) / a.kp - 1;
  out.rate_filter_hz = a.derivative_filter_rad_s / (2.0 * M_PI);
  return out;
}

std::string CascadeNote(const CascadeAxis& a, const std::string& stack, const std::string& attitude_p) {
  const std::string axis = a.key.substr(a.key.rfind('.') + 1);
  if (a.exact) {
    return axis + ": the PID's zeros are real, so " + stack + "'s cascade is exact: " + attitude_p +
           " is the root of kd P^2 - kp P + ki = 0 in its range (the larger when both are)";
  }
  return axis + ": " + stack + " integrates the rate error, not the angle error, and " +
         (a.real_zeros ? "no root of kd P^2 - kp P + ki = 0 lies in " + attitude_p + "'s range"
                       : std::string("the PID's zeros are complex (kp^2 < 4 kd ki)")) +
         ", so no " + attitude_p + " makes the cascade equal to it; kd and ki are kept and " + attitude_p + " = " +
         StackNumber(a.attitude_p) + " is the one in range of least proportional error: for a constant setpoint it adds " +
         StackPercent(a.proportional_growth) + " to the proportional action of the exported PID";
}

ThrustModelFit FitThrustModel(const GainsFile& g, double origin, double full_command, StackRange f_range) {
  HOVERLAB_CHECK(full_command > origin, "thrust model: full command above the origin");
  const size_t n = static_cast<size_t>(g.rotor_count);
  HOVERLAB_CHECK(g.curve_command.size() >= n && g.curve_thrust_n.size() >= n, "thrust curve per rotor");
  const auto relative = [&](double u) { return (u - origin) / (full_command - origin); };
  ThrustModelFit fit;
  fit.full_thrust_n.resize(n);
  double num = 0, den = 0;
  for (size_t i = 0; i < n; ++i) {
    const std::vector<double>& u = g.curve_command[i];
    const std::vector<double>& t = g.curve_thrust_n[i];
    Eigen::MatrixXd M(static_cast<Eigen::Index>(u.size()), 2);
    Eigen::VectorXd y(static_cast<Eigen::Index>(u.size()));
    for (size_t k = 0; k < u.size(); ++k) {
      const double s = relative(u[k]);
      M(static_cast<Eigen::Index>(k), 0) = s * s;
      M(static_cast<Eigen::Index>(k), 1) = s;
      y(static_cast<Eigen::Index>(k)) = t[k];
    }
    const Eigen::Vector2d ab = M.colPivHouseholderQr().solve(y);
    fit.full_thrust_n[i] = ab(0) + ab(1);
    if (!(fit.full_thrust_n[i] > 0) || !std::isfinite(fit.full_thrust_n[i])) {
      throw InputError(g.path, 0, "vehicle.thrust_curve",
                       "rotor " + std::to_string(i) + ": no positive thrust at full output fits the thrust curve");
    }
    for (size_t k = 0; k < u.size(); ++k) {
      const double s = relative(u[k]);
      const double basis = s * s - s;
      num += (t[k] / fit.full_thrust_n[i] - s) * basis;
      den += basis * basis;
    }
  }
  fit.f = den > 0 ? std::clamp(num / den, f_range.min, f_range.max) : 0.0;
  for (size_t i = 0; i < n; ++i) {
    for (size_t k = 0; k < g.curve_command[i].size(); ++k) {
      const double s = relative(g.curve_command[i][k]);
      const double model = fit.full_thrust_n[i] * (fit.f * s * s + (1 - fit.f) * s);
      fit.residual = std::max(fit.residual, std::abs(model - g.curve_thrust_n[i][k]) / fit.full_thrust_n[i]);
    }
  }
  return fit;
}

std::string ExportMarker(const std::string& stack) { return "Written by hoverlab export " + stack; }

std::string ExportHeader(const GainsFile& g, const std::string& controller, const std::string& stack,
                         const std::string& comment, const std::vector<std::string>& notes) {
  std::ostringstream f;
  f << comment << " " << ExportMarker(stack) << ", hoverlab_version " << Version() << "\n"
    << comment << " From " << g.path << " (sha256 " << g.sha256 << "), controller '" << controller << "'\n"
    << comment << " Airframe " << g.airframe_name << " (" << g.airframe_file << ", sha256 " << g.airframe_sha256
    << ")\n"
    << comment << " Conversion: docs/flight-stacks.md\n";
  for (const std::string& note : notes) f << comment << " Note: " << note << "\n";
  return f.str();
}

}  // namespace hoverlab::codegen
