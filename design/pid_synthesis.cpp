#include "design/pid_synthesis.h"

#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <numbers>
#include <sstream>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Complex = std::complex<double>;

// Zero-order hold of (A, B) at dt through exp([[A, B], [0, 0]] dt) (Van Loan).
void Zoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double dt, Eigen::MatrixXd& Ad,
         Eigen::MatrixXd& Bd) {
  const int n = static_cast<int>(A.rows()), m = static_cast<int>(B.cols());
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * dt;
  M.topRightCorner(n, m) = B * dt;
  const Eigen::MatrixXd E = M.exp();
  Ad = E.topLeftCorner(n, n);
  Bd = E.topRightCorner(n, m);
}

double FilterAlpha(double derivative_filter_rad_s, double dt) {
  return 1 - std::exp(-derivative_filter_rad_s * dt);
}

}  // namespace

StateSpace AxisPlantModel(const AxisPlant& plant) {
  if (!(plant.inertia > 0) || !(plant.dt > 0) || !(plant.actuator_time_constant_s >= 0) ||
      (plant.computation_delay_samples != 0 && plant.computation_delay_samples != 1)) {
    std::ostringstream os;
    os << "axis " << plant.name << ": J = " << plant.inertia << ", dt = " << plant.dt
       << ", tau = " << plant.actuator_time_constant_s
       << ", delay = " << plant.computation_delay_samples << " (need J > 0, dt > 0, tau >= 0, delay 0 or 1)";
    throw NumericalError("invalid_axis_plant", plant.name, os.str());
  }
  const bool lag = plant.actuator_time_constant_s > 0;
  const int nc = lag ? 3 : 2;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nc, nc), B = Eigen::MatrixXd::Zero(nc, 1);
  A(0, 1) = 1;
  if (lag) {
    A(1, 2) = 1 / plant.inertia;
    A(2, 2) = -1 / plant.actuator_time_constant_s;
    B(2, 0) = 1 / plant.actuator_time_constant_s;
  } else {
    B(1, 0) = 1 / plant.inertia;
  }
  Eigen::MatrixXd Ad, Bd;
  Zoh(A, B, plant.dt, Ad, Bd);
  const int delay = plant.computation_delay_samples;
  const int n = nc + delay;
  StateSpace sys;
  sys.dt = plant.dt;
  sys.A = Eigen::MatrixXd::Zero(n, n);
  sys.B = Eigen::MatrixXd::Zero(n, 1);
  sys.A.topLeftCorner(nc, nc) = Ad;
  if (delay == 1) {
    sys.A.block(0, nc, nc, 1) = Bd;  // the held input is last sample's command
    sys.B(nc, 0) = 1;
  } else {
    sys.B.topRows(nc) = Bd;
  }
  sys.C = Eigen::MatrixXd::Zero(2, n);
  sys.C(0, 0) = 1;
  sys.C(1, 1) = 1;
  sys.D = Eigen::MatrixXd::Zero(2, 1);
  return sys;
}

StateSpace AxisController(const AxisGains& gains, double dt) {
  const double alpha = FilterAlpha(gains.derivative_filter_rad_s, dt);
  const bool integral = gains.ki != 0;
  const int n = integral ? 2 : 1;
  const int d = integral ? 1 : 0;  // index of d_prev
  StateSpace c;
  c.dt = dt;
  c.A = Eigen::MatrixXd::Zero(n, n);
  c.B = Eigen::MatrixXd::Zero(n, 2);
  c.C = Eigen::MatrixXd::Zero(1, n);
  c.D = Eigen::MatrixXd::Zero(1, 2);
  if (integral) {
    c.B(0, 0) = -dt;  // xi[k+1] = xi[k] + dt (0 - theta)
    c.A(0, 0) = 1;
    c.C(0, 0) = gains.ki;
  }
  c.A(d, d) = 1 - alpha;  // d_prev[k+1] = d[k] = (1-alpha) d_prev + alpha omega
  c.B(d, 1) = alpha;
  c.C(0, d) = -gains.kd * (1 - alpha);
  c.D(0, 0) = -gains.kp;
  c.D(0, 1) = -gains.kd * alpha;
  return c;
}

namespace {

// Refuses targets no discrete PD/PID can reach: zeta outside (0, 1), a
// damped frequency at or above Nyquist, a non-positive filter or extra pole.
void CheckAxisTargets(const AxisPlant& plant, const AxisTargets& targets) {
  const double nyquist = std::numbers::pi / plant.dt;
  const bool pid = targets.extra_pole_rad_s.has_value();
  std::ostringstream os;
  bool bad = !(targets.damping_ratio > 0 && targets.damping_ratio < 1) ||
             !(targets.natural_frequency_rad_s > 0) ||
             !(targets.natural_frequency_rad_s * std::sqrt(1 - std::pow(targets.damping_ratio, 2)) < nyquist) ||
             !(targets.derivative_filter_rad_s > 0) || !std::isfinite(targets.derivative_filter_rad_s) ||
             (pid && !(*targets.extra_pole_rad_s > 0));
  if (bad) {
    os << "axis " << plant.name << ": zeta = " << targets.damping_ratio
       << ", omega_n = " << targets.natural_frequency_rad_s
       << " rad/s, derivative filter = " << targets.derivative_filter_rad_s << " rad/s";
    if (pid) os << ", extra pole = " << *targets.extra_pole_rad_s << " rad/s";
    os << " (need 0 < zeta < 1, positive frequencies, damped frequency below Nyquist "
       << nyquist << " rad/s)";
    throw NumericalError("invalid_axis_target", plant.name, os.str());
  }
}

// The loop with the gains as unknowns: state [plant states, xi (PID),
// d_prev], x+ = A0 x + b u with u = g' M x and g = (kp, kd[, ki]).
struct PlacementLoop {
  Eigen::MatrixXd A0;
  Eigen::VectorXd b;
  Eigen::MatrixXd M;  // ng x n
  int ng = 0;

  // M (z I - A0)^-1 b: where the closed-loop characteristic equation
  // 1 = g' m(z) puts a pole at z.
  Eigen::VectorXcd At(Complex z) const {
    Eigen::MatrixXcd pencil = -A0.cast<Complex>();
    pencil.diagonal().array() += z;
    const Eigen::VectorXcd v = pencil.partialPivLu().solve(b.cast<Complex>());
    return M.cast<Complex>() * v;
  }
};

PlacementLoop BuildPlacementLoop(const StateSpace& P, bool pid, double alpha, double dt) {
  const int np = P.states();
  const int xi = np;
  const int dprev = pid ? np + 1 : np;
  const int n = dprev + 1;
  PlacementLoop loop;
  loop.A0 = Eigen::MatrixXd::Zero(n, n);
  loop.A0.topLeftCorner(np, np) = P.A;
  if (pid) {
    loop.A0(xi, xi) = 1;
    loop.A0(xi, 0) = -dt;
  }
  loop.A0(dprev, dprev) = 1 - alpha;
  loop.A0(dprev, 1) = alpha;
  loop.b = Eigen::VectorXd::Zero(n);
  loop.b.head(np) = P.B.col(0);
  loop.ng = pid ? 3 : 2;
  loop.M = Eigen::MatrixXd::Zero(loop.ng, n);
  loop.M(0, 0) = -1;                   // kp: e = -theta
  loop.M(1, 1) = -alpha;               // kd: -d[k] = -((1-alpha) d_prev + alpha omega)
  loop.M(1, dprev) = -(1 - alpha);
  if (pid) loop.M(2, xi) = 1;          // ki: +xi
  return loop;
}

// The gains g = (kp, kd[, ki]) that put poles at out.target_pole_z (and its
// conjugate) and, for a PID, at out.target_extra_pole_z: g' m(z) = 1 at
// each, solved with equilibrated columns. Throws "placement_singular".
Eigen::VectorXd SolvePlacementGains(const PlacementLoop& loop, const AxisDesign& out, const std::string& name) {
  const int ng = loop.ng;
  Eigen::MatrixXd E(ng, ng);
  Eigen::VectorXd rhs(ng);
  const Eigen::VectorXcd md = loop.At(out.target_pole_z);
  E.row(0) = md.real().transpose();
  E.row(1) = md.imag().transpose();
  rhs(0) = 1;
  rhs(1) = 0;
  if (out.target_extra_pole_z) {
    const Eigen::VectorXcd me = loop.At(*out.target_extra_pole_z);
    E.row(2) = me.real().transpose();
    rhs(2) = 1;
  }
  // Equilibrate the columns: kp, kd and ki differ by orders of magnitude.
  Eigen::VectorXd scale = E.colwise().norm().transpose();
  for (int i = 0; i < ng; ++i) scale(i) = scale(i) > 0 ? 1 / scale(i) : 1;
  const Eigen::MatrixXd Es = E * scale.asDiagonal();
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(Es);
  const double rcond_estimate = lu.rcond();
  if (!Es.allFinite() || lu.rank() < ng || rcond_estimate < 1e-13) {
    std::ostringstream os;
    os << "axis " << name << ": the requested poles cannot be moved by the gains "
       << "(placement equations rank " << lu.rank() << " of " << ng
       << "; a target coincides with an open-loop pole of the plant or filter)";
    throw NumericalError("placement_singular", name, os.str());
  }
  return scale.asDiagonal() * lu.solve(rhs);
}

// Checks out.gains on the assembled loop, independently of the placement
// equations: closed-loop poles, placement error, spectral radius, and
// whether the requested poles dominate (diagnostics say what does not).
void VerifyPlacement(const StateSpace& P, double dt, const std::string& name, AxisDesign& out) {
  const bool pid = out.target_extra_pole_z.has_value();
  const StateSpace C = AxisController(out.gains, dt);
  const Eigen::MatrixXd A_cl = ClosedLoopMatrix(P, C);
  out.closed_loop_poles = A_cl.eigenvalues();
  auto nearest = [&](Complex target) {
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < out.closed_loop_poles.size(); ++i)
      best = std::min(best, std::abs(out.closed_loop_poles(i) - target));
    return best;
  };
  out.placement_error = std::max(nearest(out.target_pole_z), nearest(std::conj(out.target_pole_z)));
  if (pid) out.placement_error = std::max(out.placement_error, nearest(*out.target_extra_pole_z));
  out.spectral_radius = 0;
  for (Eigen::Index i = 0; i < out.closed_loop_poles.size(); ++i)
    out.spectral_radius = std::max(out.spectral_radius, std::abs(out.closed_loop_poles(i)));
  out.stable = out.spectral_radius < 1;

  // Dominance: every pole other than the requested ones decays faster.
  const double pair_magnitude = std::abs(out.target_pole_z);
  const double match = std::max(1e-6, 10 * out.placement_error);
  out.dominant = true;
  for (Eigen::Index i = 0; i < out.closed_loop_poles.size(); ++i) {
    const Complex p = out.closed_loop_poles(i);
    const bool requested = std::abs(p - out.target_pole_z) <= match ||
                           std::abs(p - std::conj(out.target_pole_z)) <= match ||
                           (pid && std::abs(p - *out.target_extra_pole_z) <= match);
    if (!requested && std::abs(p) >= pair_magnitude) {
      out.dominant = false;
      std::ostringstream os;
      os << "axis " << name << ": pole " << p << " (|z| = " << std::abs(p)
         << ") is slower than the requested pair (|z| = " << pair_magnitude << ")";
      out.diagnostics.push_back(os.str());
    }
  }
  if (!out.stable) {
    std::ostringstream os;
    os << "axis " << name << ": closed loop unstable, spectral radius " << out.spectral_radius;
    out.diagnostics.push_back(os.str());
  }
}

}  // namespace

AxisDesign SynthesizeAxis(const AxisPlant& plant, const AxisTargets& targets) {
  const double dt = plant.dt;
  const StateSpace P = AxisPlantModel(plant);
  const bool pid = targets.extra_pole_rad_s.has_value();
  CheckAxisTargets(plant, targets);

  const double alpha = FilterAlpha(targets.derivative_filter_rad_s, dt);
  const PlacementLoop loop = BuildPlacementLoop(P, pid, alpha, dt);
  AxisDesign out;
  const double zeta = targets.damping_ratio, wn = targets.natural_frequency_rad_s;
  const Complex s_d(-zeta * wn, wn * std::sqrt(1 - zeta * zeta));
  out.target_pole_z = std::exp(s_d * dt);
  if (pid) out.target_extra_pole_z = std::exp(-*targets.extra_pole_rad_s * dt);
  const Eigen::VectorXd g = SolvePlacementGains(loop, out, plant.name);
  out.gains.kp = g(0);
  out.gains.kd = g(1);
  out.gains.ki = pid ? g(2) : 0;
  out.gains.derivative_filter_rad_s = targets.derivative_filter_rad_s;
  VerifyPlacement(P, dt, plant.name, out);
  return out;
}

}  // namespace hoverlab::design
