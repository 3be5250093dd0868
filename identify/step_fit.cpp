// Step fit: first-order response with dead time per step, combined per
// direction (identify/step_fit.h).
#include "identify/step_fit.h"

#include <unsupported/Eigen/NonLinearOptimization>

#include <algorithm>
#include <cmath>

#include "common/errors.h"

namespace hoverlab::identify {
namespace {

// The residuals w_model(t) - w for the parameters (w0, w1, tau, d), or
// (w0, w1, tau) with d fixed at 0; analytic Jacobian.
struct StepModel {
  using Scalar = double;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;

  Eigen::VectorXd t;  // time since the change
  Eigen::VectorXd w;
  bool with_dead_time = true;

  int inputs() const { return with_dead_time ? 4 : 3; }
  int values() const { return static_cast<int>(t.size()); }

  int operator()(const Eigen::VectorXd& p, Eigen::VectorXd& f) const {
    const double d = with_dead_time ? p(3) : 0.0;
    const double tau = std::max(p(2), 1e-9);
    for (Eigen::Index i = 0; i < t.size(); ++i) {
      const double s = t(i) - d;
      f(i) = (s <= 0 ? p(0) : p(1) + (p(0) - p(1)) * std::exp(-s / tau)) - w(i);
    }
    return 0;
  }
  int df(const Eigen::VectorXd& p, Eigen::MatrixXd& J) const {
    const double d = with_dead_time ? p(3) : 0.0;
    const double tau = std::max(p(2), 1e-9);
    J.setZero();
    for (Eigen::Index i = 0; i < t.size(); ++i) {
      const double s = t(i) - d;
      if (s <= 0) {
        J(i, 0) = 1.0;
        continue;
      }
      const double e = std::exp(-s / tau);
      J(i, 0) = e;
      J(i, 1) = 1.0 - e;
      J(i, 2) = (p(0) - p(1)) * e * s / (tau * tau);
      if (with_dead_time) J(i, 3) = (p(0) - p(1)) * e / tau;
    }
    return 0;
  }
};

struct ModelFit {
  bool ok = false;
  Eigen::VectorXd p;
  Eigen::MatrixXd covariance;
  double rms = 0.0;
  int dof = 0;
};

ModelFit Solve(const StepModel& model, Eigen::VectorXd start) {
  ModelFit out;
  StepModel functor = model;  // the solver keeps a non-const reference
  Eigen::LevenbergMarquardt<StepModel> lm(functor);
  lm.parameters.maxfev = 2000;
  lm.minimize(start);
  Eigen::VectorXd f(model.values());
  Eigen::MatrixXd J(model.values(), model.inputs());
  model(start, f);
  model.df(start, J);
  out.dof = model.values() - model.inputs();
  if (!start.allFinite() || start(2) <= 0.0 || out.dof < 1) return out;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J);
  if (qr.rank() < model.inputs()) return out;
  const Eigen::MatrixXd jtj_inv = (J.transpose() * J).inverse();
  const double s2 = f.squaredNorm() / out.dof;
  out.covariance = s2 * jtj_inv;
  out.rms = std::sqrt(f.squaredNorm() / model.values());
  out.p = start;
  out.ok = out.covariance.allFinite();
  return out;
}

double Mean(const Eigen::VectorXd& v, Eigen::Index from, Eigen::Index to) {
  return v.segment(from, to - from).mean();
}

// Fits the step whose first row at the new command is `k`, the window running
// from `begin` to `end` (exclusive). nullopt with a reason when it cannot be used.
std::optional<StepResponse> FitOneStep(const StandLog& log, int begin, int k, int end, double fastest,
                                       const StepOptions& options, std::string* reason) {
  const double tc = log.time_s[static_cast<size_t>(k)];
  StepModel model;
  model.t.resize(end - begin);
  model.w.resize(end - begin);
  for (int i = begin; i < end; ++i) {
    model.t(i - begin) = log.time_s[static_cast<size_t>(i)] - tc;
    model.w(i - begin) = log.speed_rad_s[static_cast<size_t>(i)];
  }
  const Eigen::Index pre = k - begin, n = end - begin;
  const double w0 = Mean(model.w, 0, pre);
  const double w1 = Mean(model.w, n - std::max<Eigen::Index>((n - pre) / 4, 1), n);
  if (std::min(w0, w1) <= std::max(options.stopped_fraction * fastest, 1.0)) {  // 1 rad/s as in the sweep
    *reason = "the motor is stopped on one side (a start or a stop is not a first-order lag)";
    return std::nullopt;
  }
  double tau0 = 0.0;
  for (Eigen::Index i = pre; i < n; ++i) {
    if ((model.w(i) - w0) / (w1 - w0) >= 0.632) {
      tau0 = model.t(i);
      break;
    }
  }
  tau0 = std::max(tau0, 0.5 * (model.t(pre + 1) - model.t(pre)));
  Eigen::VectorXd start(4);
  start << w0, w1, tau0, 0.0;
  ModelFit fit = Solve(model, start);
  bool fixed = !fit.ok || fit.p(3) < 0.0;
  if (fixed) {
    model.with_dead_time = false;
    fit = Solve(model, start.head(3));
  }
  if (!fit.ok) {
    *reason = "the first-order fit did not converge";
    return std::nullopt;
  }
  StepResponse r;
  r.file = log.path;
  r.line = log.line[static_cast<size_t>(k)];
  r.up = fit.p(1) > fit.p(0);
  r.from_rad_s = fit.p(0);
  r.to_rad_s = fit.p(1);
  r.time_constant = WithInterval(fit.p(2), std::sqrt(fit.covariance(2, 2)), fit.dof, "s");
  if (fixed) {
    r.dead_time.unit = "s";
  } else {
    r.dead_time = WithInterval(fit.p(3), std::sqrt(fit.covariance(3, 3)), fit.dof, "s");
  }
  r.rms_residual_rad_s = fit.rms;
  r.samples = static_cast<int>(n);
  return r;
}

// Inverse-variance weighted mean of the estimates, Birge-inflated when they
// disagree (identify/step_fit.h).
std::optional<Estimate> Combine(const std::vector<const Estimate*>& estimates) {
  std::vector<const Estimate*> usable;
  for (const Estimate* e : estimates) {
    if (e->dof >= 1 && e->standard_error > 0.0) usable.push_back(e);
  }
  if (usable.empty()) return std::nullopt;
  if (usable.size() == 1) return *usable.front();
  double weights = 0, sum = 0;
  int dof = 0;
  for (const Estimate* e : usable) {
    const double w = 1.0 / (e->standard_error * e->standard_error);
    weights += w, sum += w * e->value, dof += e->dof;
  }
  const double mean = sum / weights;
  double chi2 = 0;
  for (const Estimate* e : usable) chi2 += std::pow((e->value - mean) / e->standard_error, 2);
  const int k = static_cast<int>(usable.size());
  double se = std::sqrt(1.0 / weights);
  if (chi2 / (k - 1) > 1.0) {
    se *= std::sqrt(chi2 / (k - 1));
    dof = k - 1;
  }
  return WithInterval(mean, se, dof, usable.front()->unit);
}

std::string CommandLabel(const StandLog& log) {
  return "column " + std::to_string(log.command_column.index) + " (" + log.command_column.header + ")";
}

}  // namespace

StepFit FitSteps(const std::vector<StandLog>& logs, const StepOptions& options) {
  HOVERLAB_CHECK(!logs.empty(), "at least one step log");
  StepFit out;
  for (const StandLog& log : logs) {
    double fastest = 0.0;
    for (double w : log.speed_rad_s) fastest = std::max(fastest, std::abs(w));
    std::vector<int> changes;  // first row at each new command
    for (int i = 1; i < log.rows(); ++i) {
      if (std::abs(log.command[static_cast<size_t>(i)] - log.command[static_cast<size_t>(i - 1)]) > 1e-6) {
        changes.push_back(i);
      }
    }
    const size_t before = out.steps.size();
    for (size_t c = 0; c < changes.size(); ++c) {
      const int k = changes[c];
      const double jump = log.command[static_cast<size_t>(k)] - log.command[static_cast<size_t>(k - 1)];
      if (std::abs(jump) < options.min_step) continue;
      int begin = c == 0 ? 0 : changes[c - 1];
      int end = c + 1 == changes.size() ? log.rows() : changes[c + 1];
      const double tc = log.time_s[static_cast<size_t>(k)];
      while (begin < k && tc - log.time_s[static_cast<size_t>(begin)] > options.window_s) ++begin;
      while (end > k && log.time_s[static_cast<size_t>(end - 1)] - tc > options.window_s) --end;
      const std::string where = log.path + ":" + std::to_string(log.line[static_cast<size_t>(k)]);
      if (k - begin < options.min_hold_samples || end - k < options.min_hold_samples) {
        out.notes.push_back(where + ": step skipped: held for fewer than " +
                            std::to_string(options.min_hold_samples) + " rows on one side");
        continue;
      }
      std::string reason;
      if (auto r = FitOneStep(log, begin, k, end, fastest, options, &reason)) {
        out.steps.push_back(*r);
      } else {
        out.notes.push_back(where + ": step skipped: " + reason);
      }
    }
    if (out.steps.size() == before) {
      throw InputError(log.path, log.line.front(), "",
                       CommandLabel(log) + ": no step: no command change of at least " +
                           std::to_string(options.min_step) + " (normalised) between two spinning speeds, held for " +
                           std::to_string(options.min_hold_samples) + " rows on each side, could be fitted");
    }
  }
  std::vector<const Estimate*> up, down, dead;
  for (const StepResponse& s : out.steps) {
    (s.up ? up : down).push_back(&s.time_constant);
    dead.push_back(&s.dead_time);
  }
  out.time_constant_up = Combine(up);
  out.time_constant_down = Combine(down);
  out.dead_time = Combine(dead);
  out.dead_time_present = out.dead_time && out.dead_time->lo > 0.0;
  if (!out.time_constant_up) out.notes.push_back("no step up: time_constant_up_s is not measured");
  if (!out.time_constant_down) out.notes.push_back("no step down: time_constant_down_s is not measured");
  return out;
}

}  // namespace hoverlab::identify
