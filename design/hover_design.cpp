#include "design/hover_design.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "design/bryson.h"
#include "linearize/trim.h"
#include "common/errors.h"
#include "model/state_names.h"

namespace hoverlab::design {
namespace {

constexpr double kPi = std::numbers::pi;
const std::vector<std::string>& kStateNames = model::RigidBodyStateNames();
const std::vector<std::string>& kInputNames = model::VirtualInputNames();

int IndexOf(const std::vector<std::string>& names, const std::string& name) {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

struct AxisWiring {
  const char* axis;
  const char* measured;
  const char* rate;
  const char* output;
};
const AxisWiring kAxes[] = {{"roll", "roll", "p", "tau_x"},
                            {"pitch", "pitch", "q", "tau_y"},
                            {"yaw", "yaw", "r", "tau_z"},
                            {"z", "z", "vz", "thrust"}};

// Integral outputs by default. With the horizontal states in the loop, the integral of roll
// (pitch) is a combination of vy (vx) and a constant, an uncontrollable mode at z = 1: a
// full-hover design integrates the position instead.
const std::vector<std::string> kDefaultIntegralOutputs = {"roll", "pitch", "yaw", "z"};
const std::vector<std::string> kDefaultFullHoverIntegralOutputs = {"x", "y", "z", "yaw"};

const std::vector<std::string>& DefaultIntegralOutputs(const HoverDesign& d) {
  return d.lqr_loops == "full_hover" ? kDefaultFullHoverIntegralOutputs : kDefaultIntegralOutputs;
}
constexpr double kDefaultInputFraction = 0.5;

// Default LQR weights: maximum deviations by state group (Bryson's rule, docs/design-spec.md).
const std::map<std::string, double> kDefaultMaxDeviation = {
    {"x", 1.0},     {"y", 1.0},     {"z", 0.2},   {"vx", 1.0}, {"vy", 1.0}, {"vz", 0.5},
    {"roll", 0.2},  {"pitch", 0.2}, {"yaw", 0.3}, {"p", 0.7},  {"q", 0.7},  {"r", 0.7}};
const std::map<std::string, double> kDefaultMaxIntegral = {
    {"x", 0.5}, {"y", 0.5}, {"z", 0.2}, {"yaw", 0.06}, {"vx", 0.5}, {"vy", 0.5}, {"vz", 0.5},
    {"roll", 0.04}, {"pitch", 0.04}, {"p", 1.0}, {"q", 1.0}, {"r", 1.0}};

// The default LQR's R is multiplied by sqrt(2) (at most kMaxRScaleSteps times) until every
// virtual input meets the margin floors on the flight loop.
constexpr int kMaxRScaleSteps = 24;

// Rotor speed range usable through the throttle map.
void UsableSpeedRange(const model::Airframe& airframe, const model::Rotor& rotor, double& lo,
                      double& hi) {
  lo = rotor.speed_min_rad_s;
  hi = rotor.speed_max_rad_s;
  const auto& map = airframe.throttle_map;
  if (!map.speed_rad_s.empty()) {
    lo = std::max(lo, map.speed_rad_s.front());
    hi = std::min(hi, map.speed_rad_s.back());
  }
}

// The symmetric range |v_j - v_trim,j| each virtual input has at hover
// before some rotor leaves [T_min, T_max] (other inputs at trim).
Eigen::Vector4d VirtualHeadroom(const Eigen::MatrixXd& allocation, const Eigen::VectorXd& hover,
                                const Eigen::VectorXd& t_min, const Eigen::VectorXd& t_max) {
  Eigen::Vector4d out;
  for (int j = 0; j < 4; ++j) {
    double up = std::numeric_limits<double>::infinity(), down = up;
    const double scale = allocation.col(j).cwiseAbs().maxCoeff();
    for (int i = 0; i < allocation.rows(); ++i) {
      const double a = allocation(i, j);
      if (std::abs(a) <= 1e-12 * scale) continue;
      if (a > 0) {
        up = std::min(up, (t_max(i) - hover(i)) / a);
        down = std::min(down, (hover(i) - t_min(i)) / a);
      } else {
        up = std::min(up, (t_min(i) - hover(i)) / a);
        down = std::min(down, (hover(i) - t_max(i)) / a);
      }
    }
    out(j) = std::max(0.0, std::min(up, down));
  }
  return out;
}

// Zero-order hold of the kept states plus rotor lags, then the input delay.
struct FlightLoop {
  StateSpace discrete, continuous;
  int lag_states = 0;
};
FlightLoop BuildFlightLoop(const HoverDesign& d, const model::Airframe& airframe,
                           const std::vector<int>& kept) {
  FlightLoop loop;
  const int nk = static_cast<int>(kept.size());
  const int nr = airframe.rotor_count();
  Eigen::MatrixXd Akk(nk, nk), Bk(nk, 4);
  for (int a = 0; a < nk; ++a) {
    Bk.row(a) = d.linear.B.row(kept[a]);
    for (int b = 0; b < nk; ++b) Akk(a, b) = d.linear.A(kept[a], kept[b]);
  }
  const bool lag = d.motor_time_constant_s.maxCoeff() > 0;
  const int nl = lag ? nr : 0;
  Eigen::MatrixXd Ac = Eigen::MatrixXd::Zero(nk + nl, nk + nl), Bc = Eigen::MatrixXd::Zero(nk + nl, 4);
  Ac.topLeftCorner(nk, nk) = Akk;
  if (lag) {
    // A rotor without a stated lag gets 0.1 ms: far below the loop period.
    Eigen::VectorXd inv_tau(nr);
    for (int i = 0; i < nr; ++i) inv_tau(i) = 1 / std::max(d.motor_time_constant_s(i), 1e-4);
    Ac.topRightCorner(nk, nr) = Bk * d.mixer.effectiveness;
    Ac.bottomRightCorner(nr, nr) = Eigen::MatrixXd((-inv_tau).asDiagonal());
    Bc.bottomRows(nr) = inv_tau.asDiagonal() * d.mixer.allocation;
  } else {
    Bc.topRows(nk) = Bk;
  }
  const int nc = nk + nl;
  loop.lag_states = nl;
  loop.continuous = {Ac, Bc, Eigen::MatrixXd::Identity(nk, nc), Eigen::MatrixXd::Zero(nk, 4), 0};
  const linearize::DiscreteModel zoh = linearize::DiscretizeZoh(Ac, Bc, d.dt);
  const int delay = d.computation_delay_samples;
  const int n = nc + 4 * delay;
  StateSpace p;
  p.dt = d.dt;
  p.A = Eigen::MatrixXd::Zero(n, n);
  p.B = Eigen::MatrixXd::Zero(n, 4);
  p.A.topLeftCorner(nc, nc) = zoh.A;
  if (delay == 1) {
    p.A.block(0, nc, nc, 4) = zoh.B;
    p.B.bottomRows(4) = Eigen::MatrixXd::Identity(4, 4);
  } else {
    p.B.topRows(nc) = zoh.B;
  }
  p.C = Eigen::MatrixXd::Zero(nk, n);
  p.C.leftCols(nk) = Eigen::MatrixXd::Identity(nk, nk);
  p.D = Eigen::MatrixXd::Zero(nk, 4);
  loop.discrete = p;
  return loop;
}

double DefaultAttitudeOmega(double tau, double rate_hz) {
  const double loop_cap = 2 * kPi * rate_hz / 40;
  return tau > 0 ? std::min(0.3 / tau, loop_cap) : loop_cap;
}

// PD (pid = false) or PID per axis, with the default rules and backoff.
PidAxesController DesignAxes(const HoverDesign& d, const DesignSpec& spec, bool pid) {
  PidAxesController out;
  const auto& table = pid ? spec.pid : spec.pd;
  const double tau = d.motor_time_constant_s.maxCoeff();
  const double w_att = DefaultAttitudeOmega(tau, d.loop_rate_hz);
  for (const auto& wiring : kAxes) {
    AxisResult r;
    r.axis = wiring.axis;
    r.measured = wiring.measured;
    r.rate = wiring.rate;
    r.output = wiring.output;
    const int rate_index = IndexOf(kStateNames, r.rate);
    const int out_index = IndexOf(kInputNames, r.output);
    const double b = d.linear.B(rate_index, out_index);
    if (!(b > 0)) {
      std::ostringstream os;
      os << "axis " << r.axis << ": d(" << r.rate << ")/dt per unit " << r.output << " is " << b
         << " at hover (expected positive)";
      throw NumericalError("axis_not_actuated", r.axis, os.str());
    }
    r.plant = {r.axis, 1 / b, tau, d.dt, d.computation_delay_samples};
    AxisTargetSpec given;
    if (auto it = table.find(r.axis); it != table.end()) given = it->second;
    const double w_default = (r.axis == "roll" || r.axis == "pitch") ? w_att : 0.5 * w_att;
    const bool default_omega = !given.natural_frequency_rad_s.has_value();
    r.targets_from_defaults = default_omega && !given.damping_ratio && !given.extra_pole_rad_s &&
                              !given.derivative_filter_rad_s;
    double wn = given.natural_frequency_rad_s.value_or(w_default);
    for (int step = 0;; ++step) {
      r.targets.damping_ratio = given.damping_ratio.value_or(0.7);
      r.targets.natural_frequency_rad_s = wn;
      r.targets.derivative_filter_rad_s =
          given.derivative_filter_rad_s.value_or(std::min(10 * wn, kPi * d.loop_rate_hz / 4));
      r.targets.extra_pole_rad_s.reset();
      if (pid) r.targets.extra_pole_rad_s = given.extra_pole_rad_s.value_or(0.4 * wn);
      r.design = SynthesizeAxis(r.plant, r.targets);
      r.default_backoff_steps = step;
      if ((r.design.stable && r.design.dominant) || !default_omega || step >= 12) break;
      wn *= 0.85;
    }
    if (!r.design.stable) {
      std::ostringstream os;
      os << (pid ? "pid" : "pd") << " axis " << r.axis << ": the closed loop with motor lag "
         << tau << " s and " << d.computation_delay_samples
         << " sample(s) of delay is unstable for omega_n = " << r.targets.natural_frequency_rad_s
         << " rad/s (spectral radius " << r.design.spectral_radius << "); lower the target";
      throw NumericalError("unstable_design", std::string(pid ? "pid." : "pd.") + r.axis, os.str());
    }
    r.output_limit = d.virtual_headroom(out_index);
    r.integrator_limit = pid ? 0.5 * r.output_limit : 0.0;
    out.axes.push_back(r);
  }
  return out;
}

// The pid_axes controller as one discrete system: kept states -> v.
StateSpace AxesControllerSystem(const PidAxesController& c, const std::vector<std::string>& kept,
                                double dt) {
  int n = 0;
  for (const auto& a : c.axes) n += (a.design.gains.ki != 0 ? 2 : 1);
  const int nk = static_cast<int>(kept.size());
  StateSpace s{Eigen::MatrixXd::Zero(n, n), Eigen::MatrixXd::Zero(n, nk), Eigen::MatrixXd::Zero(4, n),
               Eigen::MatrixXd::Zero(4, nk), dt};
  int offset = 0;
  for (const auto& a : c.axes) {
    const StateSpace axis = AxisController(a.design.gains, dt);  // inputs [measured, rate]
    const int m = IndexOf(kept, a.measured), r = IndexOf(kept, a.rate);
    const int o = IndexOf(kInputNames, a.output);
    const int na = axis.states();
    s.A.block(offset, offset, na, na) = axis.A;
    s.B.block(offset, m, na, 1) += axis.B.col(0);
    s.B.block(offset, r, na, 1) += axis.B.col(1);
    s.C.block(o, offset, 1, na) = axis.C;
    s.D(o, m) += axis.D(0, 0);
    s.D(o, r) += axis.D(0, 1);
    offset += na;
  }
  return s;
}

// Bryson weights of the kept states, the integrals and the inputs (the spec's maxima or the
// defaults), recorded in `c`. Returns Q on [kept, integrals] and R (times r_scale).
void LqiWeights(const HoverDesign& d, const DesignSpec& spec, double r_scale, StateFeedbackController& c,
                Eigen::MatrixXd& Q_kept, Eigen::MatrixXd& Q_integral, Eigen::MatrixXd& R) {
  std::vector<double> maxima, integral_maxima;
  std::vector<std::string> names, integral_names;
  for (const auto& s : d.kept_states) {
    const auto it = spec.lqr.max_deviation.find(s);
    const double v = it != spec.lqr.max_deviation.end() ? it->second : kDefaultMaxDeviation.at(s);
    c.max_deviation[s] = v;
    maxima.push_back(v);
    names.push_back("lqr.max_deviation." + s);
  }
  for (const auto& s : c.integral_outputs) {
    const auto it = spec.lqr.max_integral.find(s);
    const double v = it != spec.lqr.max_integral.end() ? it->second : kDefaultMaxIntegral.at(s);
    c.max_integral[s] = v;
    integral_maxima.push_back(v);
    integral_names.push_back("lqr.max_integral." + s);
  }
  Q_kept = BrysonRule(maxima, names, spec.source).weight;
  Q_integral = BrysonRule(integral_maxima, integral_names, spec.source).weight;
  const double fraction = spec.lqr.input_fraction.value_or(kDefaultInputFraction);
  std::vector<double> input_max;
  std::vector<std::string> input_keys;
  for (int j = 0; j < 4; ++j) {
    const auto it = spec.lqr.max_input.find(kInputNames[j]);
    const double v = it != spec.lqr.max_input.end() ? it->second : fraction * d.virtual_headroom(j);
    c.max_input[kInputNames[j]] = v;
    input_max.push_back(v);
    input_keys.push_back("lqr.max_input." + kInputNames[j]);
  }
  R = BrysonRule(input_max, input_keys, spec.source).weight * r_scale;
}

// The integral outputs as a selection of the kept states (InputError for one outside them).
Eigen::MatrixXd IntegralSelection(const HoverDesign& d, const DesignSpec& spec,
                                  const std::vector<std::string>& outputs) {
  const int ni = static_cast<int>(outputs.size());
  Eigen::MatrixXd Sel = Eigen::MatrixXd::Zero(ni, static_cast<int>(d.kept_states.size()));
  for (int j = 0; j < ni; ++j) {
    const int k = IndexOf(d.kept_states, outputs[j]);
    if (k < 0) {
      throw InputError(spec.source, 0, "lqr.integral_outputs",
                       "\"" + outputs[j] + "\" is not among the states of the " + d.lqr_loops +
                           " design; use loops = \"full_hover\" to integrate it");
    }
    Sel(j, k) = 1;
  }
  return Sel;
}

void SetIntegratorLimits(const HoverDesign& d, StateFeedbackController& c) {
  c.integrator_limit.clear();
  for (Eigen::Index j = 0; j < c.Ki.cols(); ++j) {
    double limit = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 4; ++i)
      if (std::abs(c.Ki(i, j)) > 0) limit = std::min(limit, d.virtual_headroom(i) / std::abs(c.Ki(i, j)));
    c.integrator_limit.push_back(std::isfinite(limit) && limit > 0 ? 0.5 * limit : 1.0);
  }
}

void ScatterKeptGains(const std::vector<int>& kept, const Eigen::MatrixXd& Kk, StateFeedbackController& c) {
  c.K = Eigen::MatrixXd::Zero(4, 12);
  for (size_t a = 0; a < kept.size(); ++a) c.K.col(kept[a]) = Kk.col(static_cast<Eigen::Index>(a));
}

}  // namespace

StateSpace FlightLoopLqiController(const HoverDesign& d, const StateFeedbackController& c) {
  const StateSpace& F = d.flight_loop;
  const int nk = static_cast<int>(d.kept_states.size());
  const int np = F.states() - nk;
  const int ni = static_cast<int>(c.Ki.cols());
  Eigen::MatrixXd Kk(4, nk);
  for (int a = 0; a < nk; ++a) Kk.col(a) = c.K.col(IndexOf(kStateNames, d.kept_states[a]));
  Eigen::MatrixXd Kp(4, np);
  Kp << c.K_rotor_thrust, c.K_previous_command;
  const Eigen::MatrixXd Ap = F.A.bottomRightCorner(np, np), Bp = F.B.bottomRows(np);
  Eigen::MatrixXd Sel = Eigen::MatrixXd::Zero(ni, nk);
  for (int j = 0; j < ni; ++j) Sel(j, IndexOf(d.kept_states, c.integral_outputs[j])) = 1;
  StateSpace s;
  s.dt = d.dt;
  s.A = Eigen::MatrixXd::Zero(np + ni, np + ni);
  s.A.topLeftCorner(np, np) = Ap - Bp * Kp;
  s.A.topRightCorner(np, ni) = -Bp * c.Ki;
  s.A.bottomRightCorner(ni, ni) = Eigen::MatrixXd::Identity(ni, ni);
  s.B = Eigen::MatrixXd::Zero(np + ni, nk);
  s.B.topRows(np) = -Bp * Kk;
  s.B.bottomRows(ni) = d.dt * Sel;
  s.C.resize(4, np + ni);
  s.C << -Kp, -c.Ki;
  s.D = -Kk;
  return s;
}

namespace {

// What both LQI designs state before their gains: method, state and input
// names, trim, R scale and the integrated outputs.
StateFeedbackController LqiControllerNamed(const std::string& method, const HoverDesign& d,
                                           const DesignSpec& spec, double r_scale) {
  StateFeedbackController c;
  c.method = method;
  c.state_names = kStateNames;
  c.input_names = kInputNames;
  c.u_trim = d.linear.u_trim;
  c.r_scale = r_scale;
  c.integral_outputs = spec.lqr.integral_outputs.value_or(DefaultIntegralOutputs(d));
  return c;
}

// The discrete LQI on the flight loop, see StateFeedbackController in hover_design.h.
StateFeedbackController DesignFlightLoopLqi(const HoverDesign& d, const DesignSpec& spec,
                                            const model::Airframe& airframe, const std::vector<int>& kept,
                                            double r_scale, bool analyse = true) {
  StateFeedbackController c = LqiControllerNamed("dlqr+lqi", d, spec, r_scale);
  const Eigen::MatrixXd Sel = IntegralSelection(d, spec, c.integral_outputs);
  const StateSpace& F = d.flight_loop;
  const int nk = static_cast<int>(kept.size());
  const int n = F.states(), np = n - nk;
  const int ni = static_cast<int>(c.integral_outputs.size());
  const int nl = d.flight_loop_lag_states;
  const int nu = np - nl;  // previous-command states (4 with a one-sample delay)
  // The predictor states must evolve on their own (driven by the command only): the firmware
  // runs them open loop.
  if (!F.A.block(nk, 0, np, nk).isZero(0)) {
    throw NumericalError("unexpected_model_layout", "lqr", "the rotor-lag states of the flight loop depend on the airframe's states");
  }
  Eigen::MatrixXd Q_kept, Q_integral;
  LqiWeights(d, spec, r_scale, c, Q_kept, Q_integral, c.R);
  for (const auto& s : d.kept_states) c.design_state_names.push_back(s);
  for (int i = 0; i < nl; ++i) c.predictor_state_names.push_back("T_" + airframe.rotors[i].name);
  for (int j = 0; j < nu; ++j) c.predictor_state_names.push_back("v_prev_" + kInputNames[j]);
  for (const auto& s : c.predictor_state_names) c.design_state_names.push_back(s);
  for (const auto& s : c.integral_outputs) c.design_state_names.push_back("xi_" + s);
  c.Q = Eigen::MatrixXd::Zero(n + ni, n + ni);
  c.Q.topLeftCorner(nk, nk) = Q_kept;
  c.Q.bottomRightCorner(ni, ni) = Q_integral;

  Eigen::MatrixXd Aa = Eigen::MatrixXd::Zero(n + ni, n + ni), Ba = Eigen::MatrixXd::Zero(n + ni, 4);
  Aa.topLeftCorner(n, n) = F.A;
  Aa.block(n, 0, ni, nk) = d.dt * Sel;
  Aa.bottomRightCorner(ni, ni) = Eigen::MatrixXd::Identity(ni, ni);
  Ba.topRows(n) = F.B;
  c.riccati = DiscreteLinearQuadraticRegulator(Aa, Ba, c.Q, c.R);
  c.design_eigenvalues = c.riccati.closed_loop_eigenvalues;
  ScatterKeptGains(kept, c.riccati.K.leftCols(nk), c);
  c.K_rotor_thrust = c.riccati.K.block(0, nk, 4, nl);
  c.K_previous_command = c.riccati.K.block(0, nk + nl, 4, nu);
  c.Ki = c.riccati.K.rightCols(ni);
  c.rotor_thrust_trim = d.linear.trim.rotor_thrust_n;
  c.rotor_lag_decay.resize(nl);
  for (int i = 0; i < nl; ++i) c.rotor_lag_decay(i) = F.A(nk + i, nk + i);
  SetIntegratorLimits(d, c);
  if (analyse) c.analysis = AnalyzeClosedLoop(F, FlightLoopLqiController(d, c), kInputNames);
  return c;
}

// The continuous comparison: the same weights on the continuous kept states (no lag, no
// delay) with xi' = y - y_ref, analysed in continuous time with the lag.
StateFeedbackController DesignContinuousLqi(const HoverDesign& d, const DesignSpec& spec,
                                            const std::vector<int>& kept, double r_scale) {
  StateFeedbackController c = LqiControllerNamed("lqr+lqi (continuous)", d, spec, r_scale);
  const Eigen::MatrixXd Sel = IntegralSelection(d, spec, c.integral_outputs);
  const int nk = static_cast<int>(kept.size());
  const int ni = static_cast<int>(c.integral_outputs.size());
  Eigen::MatrixXd Q_kept, Q_integral;
  LqiWeights(d, spec, r_scale, c, Q_kept, Q_integral, c.R);
  for (const auto& s : d.kept_states) c.design_state_names.push_back(s);
  for (const auto& s : c.integral_outputs) c.design_state_names.push_back("xi_" + s);
  c.Q = Eigen::MatrixXd::Zero(nk + ni, nk + ni);
  c.Q.topLeftCorner(nk, nk) = Q_kept;
  c.Q.bottomRightCorner(ni, ni) = Q_integral;
  Eigen::MatrixXd Akk(nk, nk), Bk(nk, 4);
  for (int a = 0; a < nk; ++a) {
    Bk.row(a) = d.linear.B.row(kept[a]);
    for (int b = 0; b < nk; ++b) Akk(a, b) = d.linear.A(kept[a], kept[b]);
  }
  Eigen::MatrixXd Aa = Eigen::MatrixXd::Zero(nk + ni, nk + ni), Ba = Eigen::MatrixXd::Zero(nk + ni, 4);
  Aa.topLeftCorner(nk, nk) = Akk;
  Aa.bottomLeftCorner(ni, nk) = Sel;
  Ba.topRows(nk) = Bk;
  c.riccati = LinearQuadraticRegulator(Aa, Ba, c.Q, c.R);
  c.design_eigenvalues = c.riccati.closed_loop_eigenvalues;
  ScatterKeptGains(kept, c.riccati.K.leftCols(nk), c);
  c.Ki = c.riccati.K.rightCols(ni);
  SetIntegratorLimits(d, c);
  StateSpace ctrl{Eigen::MatrixXd::Zero(ni, ni), Sel, -c.Ki, -c.riccati.K.leftCols(nk), 0.0};
  c.analysis = AnalyzeClosedLoop(d.flight_loop_continuous, ctrl, kInputNames);
  return c;
}

// The PD by pole placement on the 6-state attitude subsystem of
// "Investigations in the Control of a Four-Rotor Aerial Robot", see
// AttitudePlacement in hover_design.h.
AttitudePlacement DesignAttitudePlacement(const HoverDesign& d) {
  AttitudePlacement out;
  out.state_names = {"roll", "pitch", "yaw", "p", "q", "r"};
  out.input_names = {"tau_x", "tau_y", "tau_z"};
  Eigen::MatrixXd A(6, 6), B(6, 3);
  for (int i = 0; i < 6; ++i) {
    const int si = IndexOf(kStateNames, out.state_names[i]);
    for (int j = 0; j < 6; ++j) A(i, j) = d.linear.A(si, IndexOf(kStateNames, out.state_names[j]));
    for (int j = 0; j < 3; ++j) B(i, j) = d.linear.B(si, IndexOf(kInputNames, out.input_names[j]));
  }
  out.requested_poles.resize(6);
  int k = 0;
  for (const AxisResult& a : d.pd.axes) {
    if (a.axis == "z") continue;
    const double z = a.targets.damping_ratio, w = a.targets.natural_frequency_rad_s;
    const double im = z < 1 ? w * std::sqrt(1 - z * z) : 0.0;
    const double re1 = z < 1 ? -z * w : -w * (z - std::sqrt(z * z - 1));
    const double re2 = z < 1 ? -z * w : -w * (z + std::sqrt(z * z - 1));
    out.requested_poles(k++) = {re1, im};
    out.requested_poles(k++) = {re2, -im};
  }
  // With repeated targets (roll and pitch usually share theirs) the gain
  // that places the poles is not unique, and the robust MIMO method may mix
  // the axes. When the subsystem decouples at hover (axis i's angle and rate
  // driven by its own states and torque only) each axis is placed on its own,
  // which gives the unique block-diagonal K; otherwise KNV on all six states.
  const double scale = std::max(A.cwiseAbs().maxCoeff(), B.cwiseAbs().maxCoeff());
  bool decoupled = true;
  for (int i = 0; i < 6; ++i) {
    const int axis = i % 3;
    for (int j = 0; j < 6; ++j) {
      if (j % 3 != axis && std::abs(A(i, j)) > 1e-12 * scale) decoupled = false;
    }
    for (int j = 0; j < 3; ++j) {
      if (j != axis && std::abs(B(i, j)) > 1e-12 * scale) decoupled = false;
    }
  }
  if (decoupled) {
    out.placement.K = Eigen::MatrixXd::Zero(3, 6);
    out.placement.achieved_poles.resize(6);
    out.placement.conditioning = 1;
    for (int axis = 0; axis < 3; ++axis) {
      const int idx[2] = {axis, axis + 3};
      Eigen::Matrix2d Aa;
      Eigen::Vector2d Ba;
      for (int r = 0; r < 2; ++r) {
        for (int c = 0; c < 2; ++c) Aa(r, c) = A(idx[r], idx[c]);
        Ba(r) = B(idx[r], axis);
      }
      const PlacementResult r = PlacePoles(Aa, Ba, out.requested_poles.segment(2 * axis, 2));
      for (int c = 0; c < 2; ++c) out.placement.K(axis, idx[c]) = r.K(0, c);
      out.placement.achieved_poles.segment(2 * axis, 2) = r.achieved_poles;
      out.placement.conditioning = std::max(out.placement.conditioning, r.conditioning);
      out.placement.method = r.method + " per axis (the attitude subsystem decouples at hover)";
    }
  } else {
    out.placement = PlacePoles(A, B, out.requested_poles);
  }
  const Eigen::MatrixXd& K = out.placement.K;
  double off = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 6; ++j) {
      if (j != i && j != i + 3) off = std::max(off, std::abs(K(i, j)));
    }
  }
  out.coupling = off / std::max(K.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min());

  // On the flight loop: the PD's altitude axis for thrust, u = -K x for the torques.
  PidAxesController altitude;
  for (const AxisResult& a : d.pd.axes) {
    if (a.axis == "z") altitude.axes.push_back(a);
  }
  StateSpace ctrl = AxesControllerSystem(altitude, d.axes_kept_states, d.dt);
  for (int i = 0; i < 3; ++i) {
    const int o = IndexOf(kInputNames, out.input_names[i]);
    for (int j = 0; j < 6; ++j) ctrl.D(o, IndexOf(d.axes_kept_states, out.state_names[j])) -= K(i, j);
  }
  out.analysis = AnalyzeClosedLoop(d.axes_flight_loop, ctrl, kInputNames);
  return out;
}

}  // namespace

PidAxesController PidAxesWithGains(const HoverDesign& d, const std::vector<AxisGains>& gains) {
  PidAxesController c = d.pid;
  if (gains.size() != c.axes.size()) {
    throw std::invalid_argument("PidAxesWithGains: one gain set per axis expected");
  }
  for (std::size_t a = 0; a < gains.size(); ++a) c.axes[a].design.gains = gains[a];
  c.analysis = AnalyzeClosedLoop(d.axes_flight_loop, AxesControllerSystem(c, d.axes_kept_states, d.dt),
                                 kInputNames);
  return c;
}

StateFeedbackController DesignFlightLoopLqr(const HoverDesign& d, const model::Airframe& airframe,
                                            const DesignSpec& spec, bool analyse) {
  std::vector<int> kept;
  for (const auto& s : d.kept_states) kept.push_back(IndexOf(kStateNames, s));
  return DesignFlightLoopLqi(d, spec, airframe, kept, 1.0, analyse);
}

StateSpace PerturbedFlightLoop(const HoverDesign& nominal, const model::Airframe& perturbed, double input_gain) {
  HoverDesign d;
  d.dt = nominal.dt;
  d.computation_delay_samples = nominal.computation_delay_samples;
  d.linear = linearize::Linearize(perturbed);
  d.mixer = model::MixerFromGeometry(perturbed);
  d.motor_time_constant_s.resize(perturbed.rotor_count());
  for (int i = 0; i < perturbed.rotor_count(); ++i) d.motor_time_constant_s(i) = perturbed.rotors[i].time_constant_s;
  std::vector<int> kept;
  for (const auto& s : nominal.kept_states) kept.push_back(IndexOf(kStateNames, s));
  StateSpace loop = BuildFlightLoop(d, perturbed, kept).discrete;
  if (loop.states() != nominal.flight_loop.states()) {
    throw NumericalError("unexpected_model_layout", "flight_loop",
                         "the perturbed airframe's flight loop has another state count than the nominal one");
  }
  loop.B *= input_gain;
  return loop;
}

std::string MarginShortfall(const ClosedLoopAnalysis& a, const MarginFloors& floors) {
  std::ostringstream os;
  if (!a.stable) {
    os << "unstable on the flight loop (spectral radius " << a.stability_measure << ")";
    return os.str();
  }
  for (size_t j = 0; j < a.margins.size(); ++j) {
    const LoopMargins& m = a.margins[j];
    const std::string& in = a.channel_names[j];
    // No gain crossover (|L| never 1) or no phase crossover is no shortfall: that margin is infinite.
    if (m.disk_margin < floors.disk_margin) {
      os << in << ": disk margin " << m.disk_margin << " below " << floors.disk_margin;
    } else if (m.phase_margin_deg && *m.phase_margin_deg < floors.phase_margin_deg) {
      os << in << ": phase margin " << *m.phase_margin_deg << " deg below " << floors.phase_margin_deg;
    } else if (m.gain_margin_db && *m.gain_margin_db < floors.gain_margin_db) {
      os << in << ": gain margin " << *m.gain_margin_db << " dB below " << floors.gain_margin_db;
    } else if (m.gain_margin_lower_db && *m.gain_margin_lower_db > -floors.gain_margin_db) {
      os << in << ": lower gain margin " << *m.gain_margin_lower_db << " dB above " << -floors.gain_margin_db;
    }
    if (!os.str().empty()) return os.str();
  }
  return "";
}

namespace {

// Per rotor the thrust range of its usable speeds and its motor lag; per
// virtual input the headroom from hover. Throws "no_control_authority" when
// a rotor at its limit leaves an input none.
void SetRotorLimits(const model::Airframe& airframe, HoverDesign& d) {
  const int nr = airframe.rotor_count();
  d.rotor_thrust_min_n.resize(nr);
  d.rotor_thrust_max_n.resize(nr);
  d.motor_time_constant_s.resize(nr);
  for (int i = 0; i < nr; ++i) {
    const auto& rotor = airframe.rotors[i];
    double lo, hi;
    UsableSpeedRange(airframe, rotor, lo, hi);
    d.rotor_thrust_min_n(i) = rotor.thrust_coefficient * lo * lo;
    d.rotor_thrust_max_n(i) = rotor.thrust_coefficient * hi * hi;
    d.motor_time_constant_s(i) = rotor.time_constant_s;
  }
  d.virtual_headroom = VirtualHeadroom(d.mixer.allocation, d.linear.trim.rotor_thrust_n,
                                       d.rotor_thrust_min_n, d.rotor_thrust_max_n);
  for (int j = 0; j < 4; ++j) {
    if (!(d.virtual_headroom(j) > 0)) {
      std::ostringstream os;
      os << "no control authority on " << kInputNames[j]
         << " at hover: a rotor is at its thrust limit (hover thrusts " << d.linear.trim.rotor_thrust_n.transpose()
         << " N, limits [" << d.rotor_thrust_min_n.transpose() << "] .. [" << d.rotor_thrust_max_n.transpose() << "] N)";
      throw NumericalError("no_control_authority", kInputNames[j], os.str());
    }
  }
}

// Indices (state order) of the states each design keeps.
struct KeptStates {
  std::vector<int> axes;  // the per-axis controllers': attitude and altitude
  std::vector<int> lqr;   // the LQR's: those, or all 12 for a full-hover LQR
};

// Chooses the kept states and sets their names in d.
KeptStates ChooseKeptStates(bool full, HoverDesign& d) {
  // The attitude + altitude states, which the PD/PID always use and the
  // default LQR too. The dropped states must not drive the kept ones (true at
  // hover); if they do, everything is analysed on all 12.
  std::vector<int> axes_kept;
  const std::vector<std::string> attitude_altitude = {"z", "vz", "roll", "pitch", "yaw", "p", "q", "r"};
  for (int i = 0; i < 12; ++i) {
    if (IndexOf(attitude_altitude, kStateNames[i]) >= 0) axes_kept.push_back(i);
  }
  const double a_scale = std::max(1.0, d.linear.A.cwiseAbs().maxCoeff());
  bool coupled = false;
  for (int a : axes_kept) {
    for (int b = 0; b < 12; ++b) {
      if (std::find(axes_kept.begin(), axes_kept.end(), b) != axes_kept.end()) continue;
      if (std::abs(d.linear.A(a, b)) > 1e-9 * a_scale) coupled = true;
    }
  }
  std::vector<int> all(12);
  for (int i = 0; i < 12; ++i) all[i] = i;
  if (coupled) {
    axes_kept = all;
    d.warnings.push_back("horizontal states couple into attitude/altitude at hover; analysing all 12");
  }
  const std::vector<int> kept = full ? all : axes_kept;
  for (int i : axes_kept) d.axes_kept_states.push_back(kStateNames[i]);
  for (int i : kept) d.kept_states.push_back(kStateNames[i]);
  return {axes_kept, kept};
}

// The per-axis PD and PID, each analysed on the coupled flight loop
// ("unstable_design" when it does not hold there).
void DesignPerAxisControllers(const DesignSpec& spec, HoverDesign& d) {
  for (bool pid : {false, true}) {
    PidAxesController c = DesignAxes(d, spec, pid);
    c.analysis = AnalyzeClosedLoop(d.axes_flight_loop, AxesControllerSystem(c, d.axes_kept_states, d.dt),
                                   kInputNames);
    if (!c.analysis.stable) {
      std::ostringstream os;
      os << "the per-axis " << (pid ? "PID" : "PD")
         << " is unstable on the coupled flight loop (spectral radius " << c.analysis.stability_measure << ")";
      throw NumericalError("unstable_design", pid ? "pid" : "pd", os.str());
    }
    for (const auto& a : c.axes) {
      for (const auto& note : a.design.diagnostics) d.warnings.push_back((pid ? "pid: " : "pd: ") + note);
    }
    (pid ? d.pid : d.pd) = c;
  }
}

// LQI on the flight loop, with the default rule on R (scaled by sqrt(2) until
// the margin floors hold, when the spec leaves the weights at their
// defaults), and its continuous-time comparison.
void DesignLqrControllers(const model::Airframe& airframe, const DesignSpec& spec,
                          const std::vector<int>& kept, HoverDesign& d) {
  const bool lqr_defaults = spec.lqr.max_deviation.empty() && spec.lqr.max_input.empty() &&
                            spec.lqr.max_integral.empty() && !spec.lqr.input_fraction;
  double r_scale = 1;
  std::string shortfall;
  for (int step = 0;; ++step) {
    d.lqr = DesignFlightLoopLqi(d, spec, airframe, kept, r_scale);
    shortfall = MarginShortfall(d.lqr.analysis, d.lqr_margin_floors);
    if (shortfall.empty() || !lqr_defaults || step >= kMaxRScaleSteps) break;
    r_scale *= std::sqrt(2.0);
  }
  if (r_scale != 1) {
    std::ostringstream os;
    os << "default weights: R scaled by " << r_scale << " (sqrt(2) steps) until every virtual input meets "
       << "the margin floors on the flight loop";
    d.lqr_default_r_scale_reason = os.str();
  }
  if (!d.lqr.analysis.stable) {
    std::ostringstream os;
    os << "the DLQR/LQI gains are unstable on the flight loop with motor lag and delay (spectral radius "
       << d.lqr.analysis.stability_measure << "); allow larger deviations or smaller inputs";
    throw NumericalError("unstable_design", "lqr", os.str());
  }
  if (!shortfall.empty()) d.warnings.push_back("lqr: margins below the floors: " + shortfall);
  d.lqr_continuous = DesignContinuousLqi(d, spec, kept, r_scale);
  if (!d.lqr_continuous.analysis.stable) {
    d.warnings.push_back("lqr (continuous comparison): unstable with the motor lag included");
  }
}

}  // namespace

HoverDesign DesignHoverControllers(const model::Airframe& airframe, const DesignSpec& spec) {
  HoverDesign d;
  d.airframe_name = airframe.name;
  d.airframe_file = airframe.source_path;
  d.airframe_sha256 = airframe.sha256;
  d.loop_rate_hz = spec.loop_rate_hz.value_or(500.0);
  d.dt = 1 / d.loop_rate_hz;
  d.computation_delay_samples = spec.computation_delay_samples.value_or(1);
  d.linear = linearize::Linearize(airframe);
  if (d.linear.state_names != kStateNames || d.linear.input_names != kInputNames) {
    throw NumericalError("unexpected_model_layout", "linearize",
                         "the hover model does not have the 12 states and 4 virtual inputs of docs/architecture.md");
  }
  d.mixer = model::MixerFromGeometry(airframe);
  SetRotorLimits(airframe, d);

  const bool full = spec.lqr.loops.value_or(LqrLoops::kAttitudeAltitude) == LqrLoops::kFullHover;
  d.lqr_loops = full ? "full_hover" : "attitude_altitude";
  const KeptStates kept = ChooseKeptStates(full, d);
  const FlightLoop axes_loop = BuildFlightLoop(d, airframe, kept.axes);
  d.axes_flight_loop = axes_loop.discrete;
  const FlightLoop lqr_loop = BuildFlightLoop(d, airframe, kept.lqr);
  d.flight_loop = lqr_loop.discrete;
  d.flight_loop_lag_states = lqr_loop.lag_states;
  d.flight_loop_continuous = lqr_loop.continuous;

  DesignPerAxisControllers(spec, d);
  d.pd_attitude_placement = DesignAttitudePlacement(d);
  if (!d.pd_attitude_placement.analysis.stable) {
    d.warnings.push_back("pd (the state feedback of \"Four-Rotor Aerial Robot\" by pole placement): unstable once the motor lag and the "
                         "computation delay are included");
  }
  DesignLqrControllers(airframe, spec, kept.lqr, d);
  return d;
}

}  // namespace hoverlab::design
