// Sweep fit: settled points, tare, k_T and k_Q through zero, throttle map
// (identify/sweep_fit.h).
#include "identify/sweep_fit.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "common/errors.h"

namespace hoverlab::identify {
namespace {

constexpr double kSlowestSpinningRadS = 1.0;
constexpr double kSameCommand = 1e-6;  // normalised; an ESC signal is logged in whole microseconds (1e-3)

std::string CommandLabel(const StandLog& log) {
  return "column " + std::to_string(log.command_column.index) + " (" + log.command_column.header + ")";
}

struct Accumulator {
  int n = 0;
  double speed = 0, thrust = 0, torque = 0, thrust2 = 0, torque2 = 0;
};

SettledPoint Close(const StandLog& log, const Accumulator& a, int first, int last) {
  SettledPoint p;
  p.file = log.path;
  p.first_line = log.line[static_cast<size_t>(first)];
  p.last_line = log.line[static_cast<size_t>(last)];
  p.samples = a.n;
  p.command = log.command[static_cast<size_t>(last)];
  p.speed_rad_s = a.speed / a.n;
  p.thrust_n = a.thrust / a.n;
  p.torque_n_m = a.torque / a.n;
  return p;
}

// Sum of squared deviations of the settled rows of each stopped point, for
// the tare's standard error.
struct Tare {
  double thrust = 0, torque = 0;
  double thrust_variance = 0, torque_variance = 0;  // of the mean
  int samples = 0;
};

Tare TareOf(const StandLog& log, const std::vector<SettledPoint>& points) {
  Tare t;
  double ss_thrust = 0, ss_torque = 0;
  std::vector<double> thrusts, torques;
  for (const SettledPoint& p : points) {
    if (!p.stopped) continue;
    for (int i = 0; i < log.rows(); ++i) {
      if (log.line[static_cast<size_t>(i)] < p.first_line || log.line[static_cast<size_t>(i)] > p.last_line) continue;
      thrusts.push_back(log.thrust_n.empty() ? 0.0 : log.thrust_n[static_cast<size_t>(i)]);
      torques.push_back(log.torque_n_m.empty() ? 0.0 : log.torque_n_m[static_cast<size_t>(i)]);
    }
  }
  t.samples = static_cast<int>(thrusts.size());
  if (t.samples == 0) return t;
  for (size_t i = 0; i < thrusts.size(); ++i) t.thrust += thrusts[i] / t.samples, t.torque += torques[i] / t.samples;
  for (size_t i = 0; i < thrusts.size(); ++i) {
    ss_thrust += (thrusts[i] - t.thrust) * (thrusts[i] - t.thrust);
    ss_torque += (torques[i] - t.torque) * (torques[i] - t.torque);
  }
  if (t.samples >= 2) {
    t.thrust_variance = ss_thrust / (t.samples - 1) / t.samples;
    t.torque_variance = ss_torque / (t.samples - 1) / t.samples;
  }
  return t;
}

// Through-zero fit y = k x with x = w^2; the tare of each log enters the
// variance: dk/dtare_j = -sum_{i in j} x_i / sum x^2.
Estimate FitThroughZero(const std::vector<double>& x, const std::vector<double>& y, const std::vector<int>& log_of,
                        const std::vector<double>& tare_variance, const std::string& unit, double* rms,
                        double* max_abs) {
  Eigen::MatrixXd X(static_cast<Eigen::Index>(x.size()), 1);
  Eigen::VectorXd Y(static_cast<Eigen::Index>(y.size()));
  for (size_t i = 0; i < x.size(); ++i) X(static_cast<Eigen::Index>(i), 0) = x[i], Y(static_cast<Eigen::Index>(i)) = y[i];
  const LinearFit fit = FitLinear(X, Y);
  HOVERLAB_CHECK(!fit.rank_deficient, "spinning points have a non-zero speed");
  double sum_x2 = X.squaredNorm();
  std::vector<double> sum_x_of_log(tare_variance.size(), 0.0);
  for (size_t i = 0; i < x.size(); ++i) sum_x_of_log[static_cast<size_t>(log_of[i])] += x[i];
  double variance = fit.covariance(0, 0);
  for (size_t j = 0; j < tare_variance.size(); ++j) {
    variance += (sum_x_of_log[j] / sum_x2) * (sum_x_of_log[j] / sum_x2) * tare_variance[j];
  }
  *rms = fit.rms_residual;
  *max_abs = fit.residuals.cwiseAbs().maxCoeff();
  return WithInterval(fit.coefficients(0), std::sqrt(variance), fit.dof, unit);
}

// Mean speed per distinct command of the spinning points, by command.
std::map<double, std::pair<double, const SettledPoint*>> ByCommand(const std::vector<SettledPoint>& points) {
  std::map<double, std::vector<const SettledPoint*>> groups;
  for (const SettledPoint& p : points) {
    if (!p.stopped) groups[std::round(p.command * 1e4) / 1e4].push_back(&p);
  }
  std::map<double, std::pair<double, const SettledPoint*>> out;
  for (const auto& [c, members] : groups) {
    double w = 0;
    for (const SettledPoint* p : members) w += p->speed_rad_s / static_cast<double>(members.size());
    out[c] = {w, members.back()};
  }
  return out;
}

// Saturation: the speed gained by the last command step of the sweep is
// under a quarter of what the median step below it gives per unit command.
void CheckSaturation(const std::vector<SettledPoint>& points, const StandLog& first_log) {
  const auto by_command = ByCommand(points);
  if (by_command.size() < 3) return;
  std::vector<double> c, w;
  const SettledPoint* top = nullptr;
  for (const auto& [command, entry] : by_command) c.push_back(command), w.push_back(entry.first), top = entry.second;
  std::vector<double> slopes;
  for (size_t k = 1; k + 1 < c.size(); ++k) slopes.push_back((w[k] - w[k - 1]) / (c[k] - c[k - 1]));
  std::nth_element(slopes.begin(), slopes.begin() + static_cast<long>(slopes.size() / 2), slopes.end());
  const double median = slopes[slopes.size() / 2];
  const size_t n = c.size();
  const double last = (w[n - 1] - w[n - 2]) / (c[n - 1] - c[n - 2]);
  if (median > 0 && last < 0.25 * median) {
    throw InputError(top->file, top->last_line, "",
                     CommandLabel(first_log) + ": the speed saturates: from command " + std::to_string(c[n - 2]) +
                         " to " + std::to_string(c[n - 1]) + " it rises " + std::to_string(w[n - 1] - w[n - 2]) +
                         " rad/s, under a quarter of the sweep's median rate; the throttle map and speed_max cannot "
                         "be fitted from saturated points (supply voltage or ESC limit): end the sweep below it");
  }
}

ThrottleMapFit FitThrottleMap(const std::vector<SettledPoint>& points, const StandLog& first_log) {
  ThrottleMapFit map;
  const auto by_command = ByCommand(points);
  std::vector<double> c, w;
  for (const SettledPoint& p : points) {
    if (!p.stopped) c.push_back(p.command), w.push_back(p.speed_rad_s);
  }
  Eigen::MatrixXd X(static_cast<Eigen::Index>(c.size()), 2);
  Eigen::VectorXd Y(static_cast<Eigen::Index>(c.size()));
  for (size_t i = 0; i < c.size(); ++i) {
    X(static_cast<Eigen::Index>(i), 0) = c[i];
    X(static_cast<Eigen::Index>(i), 1) = 1.0;
    Y(static_cast<Eigen::Index>(i)) = w[i];
  }
  const LinearFit fit = FitLinear(X, Y);
  if (fit.rank_deficient || by_command.size() < 2) {
    throw InputError(first_log.path, first_log.line.front(), "",
                     CommandLabel(first_log) + ": every spinning point is at one command: the throttle map needs "
                                               "points at two commands at least");
  }
  map.slope = WithInterval(fit.coefficients(0), std::sqrt(fit.covariance(0, 0)), fit.dof, "rad/s");
  map.intercept = WithInterval(fit.coefficients(1), std::sqrt(fit.covariance(1, 1)), fit.dof, "rad/s");
  map.rms_residual_rad_s = fit.rms_residual;
  map.max_residual_rad_s = fit.residuals.cwiseAbs().maxCoeff();
  const double first_spinning = by_command.begin()->first;
  double stopped_below = -1.0;
  for (const SettledPoint& p : points) {
    if (p.stopped && p.command < first_spinning) stopped_below = std::max(stopped_below, p.command);
  }
  if (stopped_below >= 0.0) {
    map.table_command.push_back(stopped_below);
    map.table_speed_rad_s.push_back(0.0);
    // The linear map would already stop the motor there when its zero lies above it.
    if (map.slope.value * stopped_below + map.intercept.value > 0.0) map.dead_band = stopped_below;
  }
  for (const auto& [command, entry] : by_command) {
    if (!map.table_speed_rad_s.empty() && entry.first <= map.table_speed_rad_s.back()) map.table_increasing = false;
    map.table_command.push_back(command);
    map.table_speed_rad_s.push_back(entry.first);
  }
  return map;
}

}  // namespace

std::vector<SettledPoint> SettledPoints(const StandLog& log, const SweepOptions& options) {
  std::vector<SettledPoint> points;
  double other_command_time = log.time_s.front();  // time of the last row at another command
  Accumulator acc;
  int first = -1;
  for (int i = 0; i < log.rows(); ++i) {
    const size_t k = static_cast<size_t>(i);
    const bool changed = i > 0 && std::abs(log.command[k] - log.command[k - 1]) > kSameCommand;
    if (changed) {
      if (acc.n > 0) points.push_back(Close(log, acc, first, i - 1));
      acc = Accumulator{};
      other_command_time = log.time_s[k - 1];
    }
    if (log.time_s[k] - other_command_time < options.settle_s) continue;
    if (acc.n == 0) first = i;
    ++acc.n;
    acc.speed += log.speed_rad_s[k];
    acc.thrust += log.thrust_n.empty() ? 0.0 : log.thrust_n[k];
    acc.torque += log.torque_n_m.empty() ? 0.0 : log.torque_n_m[k];
  }
  if (acc.n > 0) points.push_back(Close(log, acc, first, log.rows() - 1));
  double fastest = 0.0;
  for (const SettledPoint& p : points) fastest = std::max(fastest, std::abs(p.speed_rad_s));
  // 1 rad/s (10 rpm) is below any propeller's useful speed: the floor keeps a
  // log that never spins from counting noise as a point.
  const double stopped = std::max(options.stopped_fraction * fastest, kSlowestSpinningRadS);
  for (SettledPoint& p : points) p.stopped = std::abs(p.speed_rad_s) <= stopped;
  return points;
}

SweepFit FitSweep(const std::vector<StandLog>& logs, const SweepOptions& options) {
  HOVERLAB_CHECK(!logs.empty(), "at least one log");
  HOVERLAB_CHECK(options.min_points >= 2, "a through-zero fit with an interval needs two points");
  SweepFit fit;
  std::vector<double> x, thrust, torque, thrust_tare_var, torque_tare_var;
  std::vector<int> log_of;
  for (size_t j = 0; j < logs.size(); ++j) {
    const StandLog& log = logs[j];
    HOVERLAB_CHECK(!log.thrust_n.empty() && !log.torque_n_m.empty(), "a sweep log has thrust and torque");
    std::vector<SettledPoint> points = SettledPoints(log, options);
    const Tare tare = TareOf(log, points);
    if (tare.samples == 0) {
      fit.notes.push_back(log.path + ": no settled point with the motor stopped, so no tare: thrust and torque are "
                                     "taken as zero at rest as logged");
    }
    thrust_tare_var.push_back(tare.thrust_variance);
    torque_tare_var.push_back(tare.torque_variance);
    double thrust_sum = 0, torque_sum = 0;
    for (SettledPoint& p : points) {
      if (p.command < -1e-9 || p.command > 1.0 + 1e-9) {
        throw InputError(log.path, p.last_line, "",
                         CommandLabel(log) + ": command " + std::to_string(p.command) +
                             " (normalised) is outside 0..1: give the ESC's range with --pwm-range");
      }
      p.thrust_n -= tare.thrust;
      p.torque_n_m -= tare.torque;
      if (!p.stopped) thrust_sum += p.thrust_n, torque_sum += p.torque_n_m;
    }
    // The sign of a load cell's reading is the stand's mounting (pusher or tractor, spin direction).
    if (thrust_sum < 0) fit.notes.push_back(log.path + ": thrust reads negative; its magnitude is fitted");
    for (SettledPoint& p : points) {
      if (thrust_sum < 0) p.thrust_n = -p.thrust_n;
      if (torque_sum < 0) p.torque_n_m = -p.torque_n_m;
      if (!p.stopped) {
        x.push_back(p.speed_rad_s * p.speed_rad_s);
        thrust.push_back(p.thrust_n);
        torque.push_back(p.torque_n_m);
        log_of.push_back(static_cast<int>(j));
        fit.max_thrust_n = std::max(fit.max_thrust_n, p.thrust_n);
        fit.max_torque_n_m = std::max(fit.max_torque_n_m, p.torque_n_m);
        fit.speed_max_measured_rad_s = std::max(fit.speed_max_measured_rad_s, p.speed_rad_s);
      }
      fit.points.push_back(p);
    }
  }
  fit.spinning_points = static_cast<int>(x.size());
  if (fit.spinning_points < options.min_points) {
    const StandLog& log = logs.front();
    const int line = fit.points.empty() ? log.line.back() : fit.points.back().last_line;
    throw InputError(fit.points.empty() ? log.path : fit.points.back().file, line, "",
                     CommandLabel(log) + ": " + std::to_string(fit.spinning_points) +
                         " settled point(s) with the motor spinning in all sweep logs; the fit needs at least " +
                         std::to_string(options.min_points) +
                         ": hold each command for longer than the settling time (--settle, " +
                         std::to_string(options.settle_s) + " s)");
  }
  CheckSaturation(fit.points, logs.front());
  fit.thrust_coefficient = FitThroughZero(x, thrust, log_of, thrust_tare_var, "N/(rad/s)^2",
                                          &fit.thrust_rms_residual_n, &fit.thrust_max_residual_n);
  fit.drag_coefficient = FitThroughZero(x, torque, log_of, torque_tare_var, "N*m/(rad/s)^2",
                                        &fit.torque_rms_residual_n_m, &fit.torque_max_residual_n_m);
  for (const Estimate* e : {&fit.thrust_coefficient, &fit.drag_coefficient}) {
    if (e->lo <= 0.0) {
      const StandLog& log = logs.front();
      throw InputError(log.path, log.line.front(), "",
                       CommandLabel(log) + ": " + (e == &fit.thrust_coefficient ? "thrust" : "torque") +
                           " does not grow with the square of the speed (95 % interval of the coefficient [" +
                           std::to_string(e->lo) + ", " + std::to_string(e->hi) + "] reaches 0)");
    }
  }
  fit.throttle_map = FitThrottleMap(fit.points, logs.front());
  return fit;
}

}  // namespace hoverlab::identify
