// Structured-gain tuning problem: cost, constraints and their exact
// derivatives. The equations are in tune_problem.h.
#include "design/tune_problem.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "design/riccati.h"
#include "common/errors.h"

namespace hoverlab::design {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double Inner(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y) {
  return X.cwiseProduct(Y).sum();
}

}  // namespace

double RotorCommandMap::Eval(double thrust_n, double* derivative) const {
  // speed = sqrt(T / k_T) above a knee at 5 % of the table's top speed, its
  // tangent below (so negative thrust demands keep a slope); the command is
  // piecewise linear in speed and extended by the end segments' slopes. The
  // firmware clamps to [0, 1]; the constraint must see how far beyond a
  // bound a demand goes, so it never sees a flat (zero-gradient) piece.
  const std::vector<double>& s = speed_rad_s;
  const std::vector<double>& c = command;
  HOVERLAB_CHECK(s.size() >= 2 && s.size() == c.size(),
                 "the throttle table has two or more (speed, command) pairs");
  const double knee_speed = 0.05 * s.back();
  const double knee_thrust = thrust_coefficient * knee_speed * knee_speed;
  double speed, dspeed;
  if (thrust_n >= knee_thrust) {
    speed = std::sqrt(thrust_n / thrust_coefficient);
    dspeed = 0.5 / std::sqrt(thrust_n * thrust_coefficient);
  } else {
    dspeed = 0.5 / std::sqrt(knee_thrust * thrust_coefficient);
    speed = knee_speed + (thrust_n - knee_thrust) * dspeed;
  }
  std::size_t k = 0;
  if (speed >= s.back()) {
    k = s.size() - 2;
  } else if (speed > s.front()) {
    k = static_cast<std::size_t>(std::upper_bound(s.begin(), s.end(), speed) - s.begin()) - 1;
  }
  const double slope = (c[k + 1] - c[k]) / (s[k + 1] - s[k]);
  if (derivative) *derivative = slope * dspeed;
  return c[k] + slope * (speed - s[k]);
}

struct TuneProblem::Loop {
  int n = 0, np = 0, ixi = -1, idp = -1;
  double kp = 0;
  Eigen::MatrixXd A0, Acl, Qz, Sigma0;
  Eigen::VectorXd B0, Br;           // control input and reference input (r = 1)
  Eigen::RowVectorXd F;
  double R = 0;
  std::vector<int> vars;            // theta indices of this axis
  std::vector<Eigen::MatrixXd> dA0;
  std::vector<Eigen::RowVectorXd> dF;
  std::vector<double> dkp;
};

TuneProblem::TuneProblem(TuneProblemData data) : data_(std::move(data)) {
  HOVERLAB_CHECK(data_.dt > 0, "a positive loop period");
  const int sample_count = static_cast<int>(data_.samples.size());
  std::vector<double> lo, hi;
  for (const TuneAxis& axis : data_.axes) {
    HOVERLAB_CHECK(static_cast<int>(axis.samples.size()) == sample_count,
                   "every axis has one plant per sample");
    AxisLayout layout;
    layout.first_var = static_cast<int>(names_.size());
    auto add = [&](const char* gain, double l, double h) {
      names_.push_back(axis.name + "." + gain);
      lo.push_back(l);
      hi.push_back(h);
      return static_cast<int>(names_.size()) - 1;
    };
    layout.kp = add("kp", axis.bounds.kp_min, axis.bounds.kp_max);
    if (data_.integral) layout.ki = add("ki", axis.bounds.ki_min, axis.bounds.ki_max);
    layout.kd = add("kd", axis.bounds.kd_min, axis.bounds.kd_max);
    if (data_.filter && data_.tune_filter) {
      layout.wf = add("derivative_filter_rad_s", axis.bounds.filter_min_rad_s,
                      axis.bounds.filter_max_rad_s);
    }
    layout_.push_back(layout);
  }
  lower_ = Eigen::Map<Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
  upper_ = Eigen::Map<Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));

  if (data_.decay_enabled) {
    for (int s = 0; s < sample_count; ++s) {
      for (const TuneAxis& axis : data_.axes) {
        constraints_.push_back({"decay_radius[" + axis.name + ", " + data_.samples[s].label + "]",
                                -kInf, 0.0});
      }
    }
  }
  if (data_.peak_enabled) {
    for (const TuneManeuver& m : data_.maneuvers) {
      for (int s = 0; s < sample_count; ++s) {
        const std::string where = "[" + m.name + ", " + data_.samples[s].label + "]";
        constraints_.push_back({"peak_command_max" + where, -kInf, data_.command_max});
        constraints_.push_back({"peak_command_min" + where, data_.command_min, kInf});
      }
    }
  }

  if (data_.margins_enabled) {
    HOVERLAB_CHECK(!data_.margin_grid_rad_s.empty(), "margin constraints come with a frequency grid");
    for (int s = 0; s < sample_count; ++s) {
      for (const TuneAxis& axis : data_.axes) {
        constraints_.push_back({"disk_margin[" + axis.name + ", " + data_.samples[s].label + "]",
                                data_.margin_floor, kInf});
      }
    }
    const int G = static_cast<int>(data_.margin_grid_rad_s.size());
    margin_plant_.resize(data_.axes.size());
    for (std::size_t a = 0; a < data_.axes.size(); ++a) {
      for (int s = 0; s < sample_count; ++s) {
        Eigen::MatrixXcd P(2, G);
        for (int k = 0; k < G; ++k) {
          P.col(k) = PlantResponse(static_cast<int>(a), s, data_.margin_grid_rad_s[k]);
        }
        margin_plant_[a].push_back(P);
      }
    }
  }

  // J_LQR: DARE on the plant augmented with the integrator, same weights.
  lqr_cost_ = Eigen::VectorXd::Zero(sample_count);
  for (const TuneAxis& axis : data_.axes) {
    for (int s = 0; s < sample_count; ++s) {
      const TuneAxisSample& plant = axis.samples[s];
      const int np = static_cast<int>(plant.Ad.rows());
      const int n = np + (data_.integral ? 1 : 0);
      Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
      Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, 1);
      Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(n, n);
      A.topLeftCorner(np, np) = plant.Ad;
      B.topRows(np) = plant.Bd;
      Q(0, 0) = axis.q_measured;
      Q(1, 1) = axis.q_rate;
      if (data_.integral) {
        A(np, 0) = -data_.dt;
        A(np, np) = 1;
        Q(np, np) = axis.q_integral;
      }
      Eigen::MatrixXd R(1, 1);
      R(0, 0) = axis.r_output;
      const RiccatiResult dare = DiscreteRiccati(A, B, Q, R);
      lqr_cost_(s) += dare.X(0, 0) * axis.initial_measured * axis.initial_measured +
                      dare.X(1, 1) * axis.initial_rate * axis.initial_rate;
    }
  }
}

Eigen::VectorXd TuneProblem::Pack(const std::vector<PidAxisGains>& gains) const {
  HOVERLAB_CHECK(gains.size() == data_.axes.size(), "one set of gains per tuned axis");
  Eigen::VectorXd theta(variable_count());
  for (std::size_t a = 0; a < gains.size(); ++a) {
    const AxisLayout& l = layout_[a];
    theta(l.kp) = gains[a].kp;
    if (l.ki >= 0) theta(l.ki) = gains[a].ki;
    theta(l.kd) = gains[a].kd;
    if (l.wf >= 0) theta(l.wf) = gains[a].derivative_filter_rad_s;
  }
  return theta;
}

std::vector<PidAxisGains> TuneProblem::Unpack(const Eigen::VectorXd& theta) const {
  std::vector<PidAxisGains> gains(data_.axes.size());
  for (std::size_t a = 0; a < gains.size(); ++a) {
    const AxisLayout& l = layout_[a];
    gains[a].kp = theta(l.kp);
    gains[a].ki = l.ki >= 0 ? theta(l.ki) : 0.0;
    gains[a].kd = theta(l.kd);
    gains[a].derivative_filter_rad_s =
        !data_.filter ? 0.0
                      : (l.wf >= 0 ? theta(l.wf) : data_.axes[a].warm_start.derivative_filter_rad_s);
  }
  return gains;
}

TuneProblem::Loop TuneProblem::BuildLoop(const Eigen::VectorXd& theta, int a, int s) const {
  const TuneAxis& axis = data_.axes[a];
  const TuneAxisSample& plant = axis.samples[s];
  const AxisLayout& l = layout_[a];
  const PidAxisGains g = Unpack(theta)[a];
  const double dt = data_.dt;
  Loop loop;
  loop.np = static_cast<int>(plant.Ad.rows());
  int n = loop.np;
  if (data_.integral) loop.ixi = n++;
  if (data_.filter) loop.idp = n++;
  loop.n = n;
  loop.kp = g.kp;
  const double alpha = data_.filter ? 1.0 - std::exp(-g.derivative_filter_rad_s * dt) : 1.0;

  loop.A0 = Eigen::MatrixXd::Zero(n, n);
  loop.A0.topLeftCorner(loop.np, loop.np) = plant.Ad;
  loop.B0 = Eigen::VectorXd::Zero(n);
  loop.B0.head(loop.np) = plant.Bd.col(0);
  Eigen::VectorXd e_ref = Eigen::VectorXd::Zero(n);  // direct reference path (besides kp r)
  if (loop.ixi >= 0) {
    loop.A0(loop.ixi, 0) = -dt;
    loop.A0(loop.ixi, loop.ixi) = 1;
    e_ref(loop.ixi) = dt;
  }
  if (loop.idp >= 0) {
    loop.A0(loop.idp, 1) = alpha;
    loop.A0(loop.idp, loop.idp) = 1 - alpha;
  }
  loop.F = Eigen::RowVectorXd::Zero(n);
  loop.F(0) = -g.kp;
  loop.F(1) = -g.kd * alpha;
  if (loop.ixi >= 0) loop.F(loop.ixi) = g.ki;
  if (loop.idp >= 0) loop.F(loop.idp) = -g.kd * (1 - alpha);
  loop.Acl = loop.A0 + loop.B0 * loop.F;
  loop.Br = loop.B0 * g.kp + e_ref;

  loop.Qz = Eigen::MatrixXd::Zero(n, n);
  loop.Qz(0, 0) = axis.q_measured;
  loop.Qz(1, 1) = axis.q_rate;
  if (loop.ixi >= 0) loop.Qz(loop.ixi, loop.ixi) = axis.q_integral;
  loop.R = axis.r_output;
  loop.Sigma0 = Eigen::MatrixXd::Zero(n, n);
  loop.Sigma0(0, 0) = axis.initial_measured * axis.initial_measured;
  const double w2 = axis.initial_rate * axis.initial_rate;
  loop.Sigma0(1, 1) = w2;
  if (loop.idp >= 0) {
    loop.Sigma0(loop.idp, loop.idp) = w2;
    loop.Sigma0(1, loop.idp) = loop.Sigma0(loop.idp, 1) = w2;
  }

  auto add_var = [&](int var) {
    loop.vars.push_back(var);
    loop.dA0.push_back(Eigen::MatrixXd::Zero(n, n));
    loop.dF.push_back(Eigen::RowVectorXd::Zero(n));
    loop.dkp.push_back(0.0);
    return static_cast<int>(loop.vars.size()) - 1;
  };
  {
    const int i = add_var(l.kp);
    loop.dF[i](0) = -1;
    loop.dkp[i] = 1;
  }
  if (l.ki >= 0) {
    const int i = add_var(l.ki);
    loop.dF[i](loop.ixi) = 1;
  }
  {
    const int i = add_var(l.kd);
    loop.dF[i](1) = -alpha;
    if (loop.idp >= 0) loop.dF[i](loop.idp) = -(1 - alpha);
  }
  if (l.wf >= 0) {
    const int i = add_var(l.wf);
    const double dalpha = dt * std::exp(-g.derivative_filter_rad_s * dt);
    loop.dA0[i](loop.idp, 1) = dalpha;
    loop.dA0[i](loop.idp, loop.idp) = -dalpha;
    loop.dF[i](1) = -g.kd * dalpha;
    loop.dF[i](loop.idp) = g.kd * dalpha;
  }
  return loop;
}

Eigen::Vector2cd TuneProblem::PlantResponse(int a, int s, double omega) const {
  const TuneAxisSample& plant = data_.axes[a].samples[s];
  const int n = static_cast<int>(plant.Ad.rows());
  const std::complex<double> z = std::polar(1.0, omega * data_.dt);
  const Eigen::MatrixXcd M = z * Eigen::MatrixXcd::Identity(n, n) - plant.Ad.cast<std::complex<double>>();
  const Eigen::VectorXcd x = M.partialPivLu().solve(plant.Bd.col(0).cast<std::complex<double>>());
  return x.head<2>();
}

namespace {

// The axis controller's two transfer functions and their derivatives with
// respect to the filter coefficient alpha, at z (tune_problem.h).
struct PidResponse {
  std::complex<double> integral;    // dt / (z - 1)
  std::complex<double> derivative;  // alpha z / (z - 1 + alpha)
  std::complex<double> d_derivative_d_alpha;  // z (z - 1) / (z - 1 + alpha)^2
};

PidResponse PidResponseAt(std::complex<double> z, double alpha, double dt) {
  const std::complex<double> den = z - 1.0 + alpha;
  return {dt / (z - 1.0), alpha * z / den, z * (z - 1.0) / (den * den)};
}

}  // namespace

std::complex<double> TuneProblem::LoopAt(const Eigen::VectorXd& theta, int a, int s,
                                         double omega) const {
  const PidAxisGains g = Unpack(theta)[a];
  const double alpha = data_.filter ? 1.0 - std::exp(-g.derivative_filter_rad_s * data_.dt) : 1.0;
  const PidResponse c = PidResponseAt(std::polar(1.0, omega * data_.dt), alpha, data_.dt);
  const Eigen::Vector2cd P = PlantResponse(a, s, omega);
  const double ki = data_.integral ? g.ki : 0.0;
  return (g.kp + ki * c.integral) * P(0) + g.kd * c.derivative * P(1);
}

Eigen::MatrixXd TuneProblem::ClosedLoop(const Eigen::VectorXd& theta, int axis, int sample) const {
  return BuildLoop(theta, axis, sample).Acl;
}

TuneEvaluation TuneProblem::Evaluate(const Eigen::VectorXd& theta, bool gradients) const {
  HOVERLAB_CHECK(theta.size() == variable_count(), "one value per tuning variable");
  const int S = static_cast<int>(data_.samples.size());
  const int A = static_cast<int>(data_.axes.size());
  const int nv = variable_count();
  TuneEvaluation ev;
  ev.stable = true;
  ev.sample_cost = Eigen::VectorXd::Zero(S);
  ev.sample_cost_gradient = Eigen::MatrixXd::Zero(S, nv);
  ev.constraints = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(constraints_.size()));
  ev.constraint_jacobian = Eigen::MatrixXd::Zero(ev.constraints.size(), nv);
  ev.unaggregated = Eigen::VectorXd::Constant(ev.constraints.size(), std::nan(""));

  std::vector<Loop> loops;
  loops.reserve(static_cast<std::size_t>(S * A));
  for (int s = 0; s < S; ++s)
    for (int a = 0; a < A; ++a) loops.push_back(BuildLoop(theta, a, s));

  AddCost(loops, gradients, ev);
  int row = 0;
  if (data_.decay_enabled) row = AddDecayRows(loops, gradients, row, ev);
  if (data_.peak_enabled) row = AddPeakCommandRows(loops, gradients, row, ev);
  if (data_.margins_enabled) row = AddMarginRows(theta, gradients, row, ev);
  HOVERLAB_CHECK(row == ev.constraints.size(), "every constraint row was filled");
  return ev;
}

const TuneProblem::Loop& TuneProblem::LoopOf(const std::vector<Loop>& loops, int axis, int sample) const {
  const int A = static_cast<int>(data_.axes.size());
  return loops[static_cast<std::size_t>(sample * A + axis)];
}

void TuneProblem::AddCost(const std::vector<Loop>& loops, bool gradients, TuneEvaluation& ev) const {
  const int S = static_cast<int>(data_.samples.size());
  const int A = static_cast<int>(data_.axes.size());
  LyapunovOptions lyap;
  lyap.method = data_.lyapunov_method;
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a) {
      const Loop& loop = LoopOf(loops, a, s);
      const Eigen::MatrixXd Qcl = loop.Qz + loop.F.transpose() * loop.R * loop.F;
      LyapunovResult P;
      try {
        P = DiscreteLyapunov(loop.Acl, Qcl, lyap);
      } catch (const NumericalError&) {
        if (ev.stable) ev.unstable_loop = data_.axes[a].name + ", " + data_.samples[s].label;
        ev.stable = false;
        ev.sample_cost(s) = kInf;
        continue;
      }
      ev.max_lyapunov_residual = std::max(ev.max_lyapunov_residual, P.residual);
      ev.sample_cost(s) += (P.P * loop.Sigma0).trace();
      if (!gradients) continue;
      const LyapunovResult L = DiscreteLyapunov(loop.Acl.transpose(), loop.Sigma0, lyap);
      const Eigen::MatrixXd GA = 2.0 * P.P * loop.Acl * L.P;
      const Eigen::RowVectorXd GF = loop.B0.transpose() * GA + 2.0 * loop.R * loop.F * L.P;
      for (std::size_t i = 0; i < loop.vars.size(); ++i) {
        ev.sample_cost_gradient(s, loop.vars[i]) += Inner(GA, loop.dA0[i]) + GF.dot(loop.dF[i]);
      }
    }
  }
}

int TuneProblem::AddDecayRows(const std::vector<Loop>& loops, bool gradients, int row,
                              TuneEvaluation& ev) const {
  const int S = static_cast<int>(data_.samples.size());
  const int A = static_cast<int>(data_.axes.size());
  LyapunovOptions lyap;
  lyap.method = data_.lyapunov_method;
  const double log_bound = std::log(data_.decay_trace_bound);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a, ++row) {
      const Loop& loop = LoopOf(loops, a, s);
      ev.unaggregated(row) =
          Eigen::EigenSolver<Eigen::MatrixXd>(loop.Acl, false).eigenvalues().cwiseAbs().maxCoeff();
      const Eigen::MatrixXd As = loop.Acl / data_.decay_radius;
      const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(loop.n, loop.n);
      LyapunovResult X;
      try {
        X = DiscreteLyapunov(As, I, lyap);
      } catch (const NumericalError&) {
        ev.constraints(row) = kInf;  // rho(A_cl) >= radius: outside the surrogate's domain
        continue;
      }
      const double trace = X.P.trace();
      ev.constraints(row) = std::log(trace) - log_bound;
      if (!gradients) continue;
      const LyapunovResult L = DiscreteLyapunov(As.transpose(), I, lyap);
      const Eigen::MatrixXd G = (2.0 / (trace * data_.decay_radius)) * X.P * As * L.P;
      for (std::size_t i = 0; i < loop.vars.size(); ++i) {
        const Eigen::MatrixXd dA = loop.dA0[i] + loop.B0 * loop.dF[i];
        ev.constraint_jacobian(row, loop.vars[i]) = Inner(G, dA);
      }
    }
  }
  return row;
}

TuneProblem::CommandTrajectory TuneProblem::SimulateCommands(const Loop& loop, const TuneManeuver& m,
                                                             int s, bool gradients) const {
  const int N = static_cast<int>(data_.command_maps.size());
  const int out = data_.axes[m.axis].output_index;
  const int P = static_cast<int>(loop.vars.size());
  const int H = m.horizon_steps;
  CommandTrajectory t;
  Eigen::VectorXd& c = t.command;
  Eigen::MatrixXd& dc = t.gradient;
  c.resize(H * N);
  dc = Eigen::MatrixXd::Zero(H * N, gradients ? P : 0);
  Eigen::VectorXd z = Eigen::VectorXd::Zero(loop.n), z_next(loop.n);
  Eigen::MatrixXd dz = Eigen::MatrixXd::Zero(loop.n, gradients ? P : 0), dz_next = dz;
  std::vector<Eigen::MatrixXd> dAcl;
  if (gradients) {
    for (int i = 0; i < P; ++i) dAcl.push_back(loop.dA0[i] + loop.B0 * loop.dF[i]);
  }
  const double r = m.step;
  Eigen::RowVectorXd du(gradients ? P : 0);
  for (int k = 0; k < H; ++k) {
    const double u = loop.F.dot(z) + loop.kp * r;
    if (gradients) {
      du = loop.F * dz;
      for (int i = 0; i < P; ++i) du(i) += loop.dF[i].dot(z) + loop.dkp[i] * r;
    }
    for (int j = 0; j < N; ++j) {
      const double alloc = data_.allocation(j, out);
      double slope = 0;
      c(k * N + j) = data_.command_maps[j].Eval(
          data_.samples[s].trim_thrust_n(j) + alloc * u, gradients ? &slope : nullptr);
      if (gradients) dc.row(k * N + j) = (slope * alloc) * du;
    }
    z_next.noalias() = loop.Acl * z;
    z_next += loop.Br * r;
    if (gradients) {
      dz_next.noalias() = loop.Acl * dz;
      for (int i = 0; i < P; ++i) {
        dz_next.col(i) += dAcl[i] * z + loop.B0 * (loop.dkp[i] * r);
      }
      dz.swap(dz_next);
    }
    z.swap(z_next);
  }
  return t;
}

int TuneProblem::AddPeakCommandRows(const std::vector<Loop>& loops, bool gradients, int row,
                                    TuneEvaluation& ev) const {
  const int S = static_cast<int>(data_.samples.size());
  for (const TuneManeuver& m : data_.maneuvers) {
    for (int s = 0; s < S; ++s, row += 2) {
      const Loop& loop = LoopOf(loops, m.axis, s);
      const int P = static_cast<int>(loop.vars.size());
      const CommandTrajectory trajectory = SimulateCommands(loop, m, s, gradients);
      const Eigen::VectorXd& c = trajectory.command;
      const Eigen::MatrixXd& dc = trajectory.gradient;
      const double rho = data_.ks_sharpness;
      // KS upper bound of max c.
      const double cmax = c.maxCoeff();
      const Eigen::ArrayXd wmax = (rho * (c.array() - cmax)).exp();
      ev.constraints(row) = cmax + std::log(wmax.sum()) / rho;
      // -KS(-c): lower bound of min c.
      const double cmin = c.minCoeff();
      const Eigen::ArrayXd wmin = (-rho * (c.array() - cmin)).exp();
      ev.constraints(row + 1) = cmin - std::log(wmin.sum()) / rho;
      ev.unaggregated(row) = cmax;
      ev.unaggregated(row + 1) = cmin;
      if (gradients) {
        const Eigen::RowVectorXd gmax = (wmax.matrix().transpose() * dc) / wmax.sum();
        const Eigen::RowVectorXd gmin = (wmin.matrix().transpose() * dc) / wmin.sum();
        for (int i = 0; i < P; ++i) {
          ev.constraint_jacobian(row, loop.vars[i]) = gmax(i);
          ev.constraint_jacobian(row + 1, loop.vars[i]) = gmin(i);
        }
      }
    }
  }
  return row;
}

int TuneProblem::AddMarginRows(const Eigen::VectorXd& theta, bool gradients, int row,
                               TuneEvaluation& ev) const {
  const int S = static_cast<int>(data_.samples.size());
  const int A = static_cast<int>(data_.axes.size());
  const int nv = variable_count();
  const std::vector<double>& grid = data_.margin_grid_rad_s;
  const int G = static_cast<int>(grid.size());
  const double rho = data_.margin_ks_sharpness;
  const std::vector<PidAxisGains> gains = Unpack(theta);
  for (int s = 0; s < S; ++s) {
    for (int a = 0; a < A; ++a, ++row) {
      const AxisLayout& l = layout_[a];
      const PidAxisGains& g = gains[a];
      const double alpha = data_.filter ? 1.0 - std::exp(-g.derivative_filter_rad_s * data_.dt) : 1.0;
      const double dalpha = data_.filter ? data_.dt * std::exp(-g.derivative_filter_rad_s * data_.dt) : 0.0;
      const double ki = data_.integral ? g.ki : 0.0;
      const Eigen::MatrixXcd& P = margin_plant_[a][s];
      Eigen::VectorXd f(G);
      Eigen::MatrixXd df = Eigen::MatrixXd::Zero(G, gradients ? nv : 0);
      for (int k = 0; k < G; ++k) {
        const PidResponse c = PidResponseAt(std::polar(1.0, grid[k] * data_.dt), alpha, data_.dt);
        const std::complex<double> L = (g.kp + ki * c.integral) * P(0, k) + g.kd * c.derivative * P(1, k);
        f(k) = std::log(std::abs(1.0 - L)) - std::log(std::abs(1.0 + L));
        if (!gradients) continue;
        const std::complex<double> w = -2.0 / (1.0 - L * L);  // df = Re(dL w)
        df(k, l.kp) = (P(0, k) * w).real();
        if (l.ki >= 0) df(k, l.ki) = (c.integral * P(0, k) * w).real();
        df(k, l.kd) = (c.derivative * P(1, k) * w).real();
        if (l.wf >= 0) df(k, l.wf) = (g.kd * c.d_derivative_d_alpha * dalpha * P(1, k) * w).real();
      }
      const double fmax = f.maxCoeff();
      const Eigen::ArrayXd weight = (rho * (f.array() - fmax)).exp();
      const double ks = fmax + std::log(weight.sum()) / rho;
      ev.constraints(row) = std::isfinite(ks) ? 2 * std::exp(-ks) : 0.0;
      ev.unaggregated(row) = 2 * std::exp(-fmax);
      if (gradients && std::isfinite(ks)) {
        const Eigen::RowVectorXd dks = (weight.matrix().transpose() * df) / weight.sum();
        ev.constraint_jacobian.row(row) = -ev.constraints(row) * dks;
      }
    }
  }
  return row;
}

}  // namespace hoverlab::design
