// Damped-sine fit of a pendulum swing (identify/pendulum_fit.h).
#include "identify/pendulum_fit.h"

#include <unsupported/Eigen/NonLinearOptimization>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/errors.h"
#include "identify/csv_text.h"

namespace hoverlab::identify {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Residuals model - g for p = (a, b, sigma, omega, c); analytic Jacobian.
struct DampedSine {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;

  Eigen::VectorXd tau, g;

  int inputs() const { return 5; }
  int values() const { return static_cast<int>(tau.size()); }
  int operator()(const Eigen::VectorXd& p, Eigen::VectorXd& f) const {
    for (Eigen::Index i = 0; i < tau.size(); ++i) {
      const double e = std::exp(-p(2) * tau(i));
      f(i) = e * (p(0) * std::sin(p(3) * tau(i)) + p(1) * std::cos(p(3) * tau(i))) + p(4) - g(i);
    }
    return 0;
  }
  int df(const Eigen::VectorXd& p, Eigen::MatrixXd& J) const {
    for (Eigen::Index i = 0; i < tau.size(); ++i) {
      const double t = tau(i), e = std::exp(-p(2) * t), s = std::sin(p(3) * t), c = std::cos(p(3) * t);
      J(i, 0) = e * s;
      J(i, 1) = e * c;
      J(i, 2) = -t * e * (p(0) * s + p(1) * c);
      J(i, 3) = t * e * (p(0) * c - p(1) * s);
      J(i, 4) = 1.0;
    }
    return 0;
  }
};

int LargestSwing(const GyroLog& log) {
  int best = -1;
  double best_var = -1.0;
  for (int a = 0; a < 3; ++a) {
    const std::vector<double>& r = log.rate_rad_s[static_cast<size_t>(a)];
    if (r.empty()) continue;
    double mean = 0, var = 0;
    for (double v : r) mean += v / static_cast<double>(r.size());
    for (double v : r) var += (v - mean) * (v - mean);
    if (var > best_var) best = a, best_var = var;
  }
  return best;
}

// Times of sign changes of g - mean, counted only after |g - mean| has gone
// past a third of its rms on the other side (noise near zero does not count).
std::vector<double> Crossings(const Eigen::VectorXd& tau, const Eigen::VectorXd& g) {
  const double mean = g.mean();
  const double rms = std::sqrt((g.array() - mean).square().mean());
  std::vector<double> out;
  int state = 0;
  for (Eigen::Index i = 0; i < g.size(); ++i) {
    const double d = g(i) - mean;
    const int now = d > rms / 3 ? 1 : (d < -rms / 3 ? -1 : 0);
    if (now != 0 && state != 0 && now != state) out.push_back(tau(i));
    if (now != 0) state = now;
  }
  return out;
}

[[noreturn]] void Refuse(const GyroLog& log, int axis, int line, const std::string& message) {
  throw InputError(log.path, line, "",
                   ColumnLabel(log.column[static_cast<size_t>(axis)], log.header[static_cast<size_t>(axis)]) + ": " +
                       message);
}

}  // namespace

PendulumFit FitPendulum(const GyroLog& log, const PendulumOptions& options) {
  PendulumFit out;
  out.axis = options.axis >= 0 ? options.axis : LargestSwing(log);
  HOVERLAB_CHECK(out.axis >= 0 && out.axis < 3, "an axis of x, y, z");
  const std::vector<double>& rate = log.rate_rad_s[static_cast<size_t>(out.axis)];
  if (rate.empty()) {
    throw InputError(log.path, log.line.front(), "",
                     std::string("no gyro column for the ") + "xyz"[out.axis] + " axis in the header");
  }
  std::vector<int> rows;
  for (int i = 0; i < log.rows(); ++i) {
    const double t = log.time_s[static_cast<size_t>(i)];
    if (t >= options.from_s && t <= options.to_s) rows.push_back(i);
  }
  if (rows.size() < 20) {
    Refuse(log, out.axis, log.line.front(), std::to_string(rows.size()) + " rows in the fit window; it needs 20");
  }
  DampedSine model;
  const auto n = static_cast<Eigen::Index>(rows.size());
  model.tau.resize(n);
  model.g.resize(n);
  const double t0 = log.time_s[static_cast<size_t>(rows.front())];
  for (Eigen::Index i = 0; i < n; ++i) {
    model.tau(i) = log.time_s[static_cast<size_t>(rows[static_cast<size_t>(i)])] - t0;
    model.g(i) = rate[static_cast<size_t>(rows[static_cast<size_t>(i)])];
  }
  out.first_line = log.line[static_cast<size_t>(rows.front())];
  out.last_line = log.line[static_cast<size_t>(rows.back())];
  out.samples = static_cast<int>(n);
  const std::vector<double> crossings = Crossings(model.tau, model.g);
  const double half_cycles = crossings.size() < 2 ? 0.0 : static_cast<double>(crossings.size() - 1);
  if (half_cycles < 2 * options.min_cycles) {
    Refuse(log, out.axis, out.last_line,
           "no swing: " + std::to_string(crossings.size()) + " zero crossings in the window, fewer than the " +
               std::to_string(static_cast<int>(2 * options.min_cycles + 1)) + " of " +
               std::to_string(options.min_cycles) + " cycles the fit needs");
  }
  const double omega0 = std::numbers::pi * half_cycles / (crossings.back() - crossings.front());
  Eigen::MatrixXd X(n, 3);  // a, b, c at sigma = 0: a linear start
  X.col(0) = (omega0 * model.tau.array()).sin().matrix();
  X.col(1) = (omega0 * model.tau.array()).cos().matrix();
  X.col(2).setOnes();
  const LinearFit start = FitLinear(X, model.g);
  const Eigen::Vector3d linear = start.rank_deficient ? Eigen::Vector3d::Zero() : Eigen::Vector3d(start.coefficients);
  // Noise alone crosses zero often too; a sine at the crossings' frequency
  // then explains nothing of it.
  if (start.rank_deficient || std::hypot(linear(0), linear(1)) < start.rms_residual) {
    Refuse(log, out.axis, out.last_line,
           "no swing: a sine at the zero crossings' frequency is below the noise (amplitude " +
               std::to_string(std::hypot(linear(0), linear(1))) + " rad/s, rms of the rest " +
               std::to_string(start.rms_residual) + " rad/s)");
  }
  Eigen::VectorXd p(5);
  p << linear(0), linear(1), 0.0, omega0, linear(2);
  DampedSine functor = model;  // the solver keeps a non-const reference
  Eigen::LevenbergMarquardt<DampedSine> lm(functor);
  lm.parameters.maxfev = 4000;
  lm.minimize(p);
  Eigen::VectorXd f(n);
  Eigen::MatrixXd J(n, 5);
  model(p, f);
  model.df(p, J);
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J);
  if (!p.allFinite() || qr.rank() < 5 || p(3) <= 0.0) {
    Refuse(log, out.axis, out.last_line, "the damped-sine fit did not converge");
  }
  const int dof = static_cast<int>(n) - 5;
  const Eigen::MatrixXd covariance = f.squaredNorm() / dof * (J.transpose() * J).inverse();
  double lag1 = 0.0;
  for (Eigen::Index i = 0; i + 1 < n; ++i) lag1 += f(i) * f(i + 1);
  out.residual_lag1_correlation = f.squaredNorm() > 0 ? lag1 / f.squaredNorm() : 0.0;
  const double rho = std::clamp(out.residual_lag1_correlation, 0.0, 0.99);
  out.standard_error_inflation = std::sqrt((1 + rho) / (1 - rho));
  const double sigma = p(2), omega = p(3), w2 = omega * omega + sigma * sigma;
  const Eigen::Vector2d gradient(-kTwoPi * sigma / std::pow(w2, 1.5), -kTwoPi * omega / std::pow(w2, 1.5));
  const double variance = gradient.dot(covariance.block<2, 2>(2, 2) * gradient);
  out.period_s = WithInterval(kTwoPi / std::sqrt(w2), std::sqrt(variance) * out.standard_error_inflation, dof, "s");
  out.damped_period_s = kTwoPi / omega;
  out.decay_rate_1_s = sigma;
  out.damping_ratio = sigma / std::sqrt(w2);
  out.amplitude_rad_s = std::hypot(p(0), p(1));
  out.bias_rad_s = p(4);
  out.rms_residual_rad_s = std::sqrt(f.squaredNorm() / static_cast<double>(n));
  out.cycles = model.tau(n - 1) * omega / kTwoPi;
  return out;
}

}  // namespace hoverlab::identify
