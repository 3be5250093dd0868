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
  p.first_row = first;
  p.last_row = last;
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
    for (int i = p.first_row; i <= p.last_row; ++i) {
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

// One spinning point as the coefficient fits see it: x = mean w^2, y = mean
// load (tared, sign fixed), and the sample (co)variances of its rows.
struct Point {
  double x = 0, y = 0, var_x = 0, var_y = 0, cov_xy = 0;
  int m = 0;
  int log = 0;
};

Point PointOf(const StandLog& log, const SettledPoint& p, const std::vector<double>& load, double tare, double sign,
              int log_index) {
  Point out;
  out.m = p.last_row - p.first_row + 1;
  out.log = log_index;
  const auto x_at = [&](int i) { return log.speed_rad_s[static_cast<size_t>(i)] * log.speed_rad_s[static_cast<size_t>(i)]; };
  const auto y_at = [&](int i) { return sign * (load[static_cast<size_t>(i)] - tare); };
  for (int i = p.first_row; i <= p.last_row; ++i) out.x += x_at(i) / out.m, out.y += y_at(i) / out.m;
  if (out.m < 2) return out;
  for (int i = p.first_row; i <= p.last_row; ++i) {  // two passes: w^2 is ~1e6 and its spread ~1e3
    const double dx = x_at(i) - out.x, dy = y_at(i) - out.y;
    out.var_x += dx * dx / (out.m - 1), out.var_y += dy * dy / (out.m - 1), out.cov_xy += dx * dy / (out.m - 1);
  }
  return out;
}

// y = k x through zero (identify/sweep_fit.h): weighted by each point's own
// variance when every point has one, else OLS with HC3. The tare of each log
// enters the variance through dk/dtare_j.
Estimate FitCoefficient(const std::vector<Point>& points, const std::vector<double>& tare_variance,
                        const std::string& unit, bool* weighted, double* rms, double* max_abs) {
  const auto n = static_cast<Eigen::Index>(points.size());
  Eigen::MatrixXd X(n, 1);
  Eigen::VectorXd Y(n);
  for (Eigen::Index i = 0; i < n; ++i) X(i, 0) = points[static_cast<size_t>(i)].x, Y(i) = points[static_cast<size_t>(i)].y;
  const LinearFit ols = FitLinear(X, Y);
  HOVERLAB_CHECK(!ols.rank_deficient, "spinning points have a non-zero speed");
  double k = ols.coefficients(0), variance = ols.covariance(0, 0);
  Eigen::VectorXd v(n);  // variance of each point about the curve
  *weighted = true;
  for (int pass = 0; pass < 2 && *weighted; ++pass) {  // the weights depend on k: one refinement
    for (Eigen::Index i = 0; i < n; ++i) {
      const Point& p = points[static_cast<size_t>(i)];
      v(i) = (p.var_y + k * k * p.var_x - 2 * k * p.cov_xy) / p.m;
      if (p.m < 2 || !(v(i) > 0)) *weighted = false;
    }
    if (!*weighted) break;
    const Eigen::VectorXd scale = v.cwiseSqrt().cwiseInverse();
    k = FitLinear(scale.asDiagonal() * X, scale.asDiagonal() * Y).coefficients(0);
  }
  Eigen::VectorXd dk_dy(n);  // the fit is linear in y: k = sum dk_dy_i y_i
  if (*weighted) {
    const double information = (X.col(0).array().square() / v.array()).sum();
    const double chi2 = ((Y - k * X.col(0)).array().square() / v.array()).sum();
    variance = 1.0 / information * std::max(1.0, chi2 / static_cast<double>(n - 1));
    dk_dy = (X.col(0).array() / v.array()) / information;
  } else {
    k = ols.coefficients(0);
    dk_dy = X.col(0) / X.squaredNorm();
  }
  std::vector<double> dk_dtare(tare_variance.size(), 0.0);  // a tare shifts every y of its log
  for (Eigen::Index i = 0; i < n; ++i) dk_dtare[static_cast<size_t>(points[static_cast<size_t>(i)].log)] -= dk_dy(i);
  for (size_t j = 0; j < tare_variance.size(); ++j) variance += dk_dtare[j] * dk_dtare[j] * tare_variance[j];
  const Eigen::VectorXd residuals = Y - k * X.col(0);
  *rms = std::sqrt(residuals.squaredNorm() / static_cast<double>(n));
  *max_abs = residuals.cwiseAbs().maxCoeff();
  return WithInterval(k, std::sqrt(variance), static_cast<int>(n - 1), unit);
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
    // The motor starts somewhere after the last stopped command and by the
    // first spinning one: midway is the best the sweep can say. Needed only
    // when the linear map does not already reach zero speed by then.
    const double start = 0.5 * (stopped_below + first_spinning);
    if (map.slope.value * start + map.intercept.value > 0.0) map.dead_band = start;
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

namespace {

// The coefficient fits' inputs, gathered log by log.
struct FitInputs {
  std::vector<Point> thrust, torque;
  std::vector<double> thrust_tare_variance, torque_tare_variance;
};

// Settled points of log `j`, tared and with the mounting's sign removed, into
// `fit` (all points) and `in` (the spinning ones, for the coefficients).
void AddLog(const StandLog& log, int j, const SweepOptions& options, SweepFit& fit, FitInputs& in) {
  HOVERLAB_CHECK(!log.thrust_n.empty() && !log.torque_n_m.empty(), "a sweep log has thrust and torque");
  std::vector<SettledPoint> points = SettledPoints(log, options);
  const Tare tare = TareOf(log, points);
  if (tare.samples == 0) {
    fit.notes.push_back(log.path + ": no settled point with the motor stopped, so no tare: thrust and torque are "
                                   "taken as zero at rest as logged");
  }
  in.thrust_tare_variance.push_back(tare.thrust_variance);
  in.torque_tare_variance.push_back(tare.torque_variance);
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
  const double thrust_sign = thrust_sum < 0 ? -1.0 : 1.0, torque_sign = torque_sum < 0 ? -1.0 : 1.0;
  for (SettledPoint& p : points) {
    p.thrust_n *= thrust_sign;
    p.torque_n_m *= torque_sign;
    if (!p.stopped) {
      in.thrust.push_back(PointOf(log, p, log.thrust_n, tare.thrust, thrust_sign, j));
      in.torque.push_back(PointOf(log, p, log.torque_n_m, tare.torque, torque_sign, j));
      fit.max_thrust_n = std::max(fit.max_thrust_n, p.thrust_n);
      fit.max_torque_n_m = std::max(fit.max_torque_n_m, p.torque_n_m);
      fit.speed_max_measured_rad_s = std::max(fit.speed_max_measured_rad_s, p.speed_rad_s);
    }
    fit.points.push_back(p);
  }
}

}  // namespace

SweepFit FitSweep(const std::vector<StandLog>& logs, const SweepOptions& options) {
  HOVERLAB_CHECK(!logs.empty(), "at least one log");
  HOVERLAB_CHECK(options.min_points >= 2, "a through-zero fit with an interval needs two points");
  SweepFit fit;
  FitInputs in;
  for (size_t j = 0; j < logs.size(); ++j) AddLog(logs[j], static_cast<int>(j), options, fit, in);
  fit.spinning_points = static_cast<int>(in.thrust.size());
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
  bool torque_weighted = false;
  fit.thrust_coefficient = FitCoefficient(in.thrust, in.thrust_tare_variance, "N/(rad/s)^2", &fit.weighted,
                                          &fit.thrust_rms_residual_n, &fit.thrust_max_residual_n);
  fit.drag_coefficient = FitCoefficient(in.torque, in.torque_tare_variance, "N*m/(rad/s)^2", &torque_weighted,
                                        &fit.torque_rms_residual_n_m, &fit.torque_max_residual_n_m);
  fit.weighted = fit.weighted && torque_weighted;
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
