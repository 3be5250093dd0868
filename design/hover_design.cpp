#include "design/hover_design.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "design/bryson.h"
#include "linearize/trim.h"
#include "model/errors.h"

namespace hoverlab::design {
namespace {

constexpr double kPi = std::numbers::pi;
const std::vector<std::string> kStateNames = {"x", "y", "z", "vx", "vy", "vz",
                                              "roll", "pitch", "yaw", "p", "q", "r"};
const std::vector<std::string> kInputNames = {"thrust", "tau_x", "tau_y", "tau_z"};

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

// The default LQR is made less aggressive (R doubled) until every plant-input
// disk margin on the flight loop reaches this (+-4.4 dB, +-28 deg at once).
constexpr double kDefaultLqrDiskMargin = 0.5;

const std::map<std::string, double> kDefaultMaxDeviation = {
    {"x", 1.0},     {"y", 1.0},     {"z", 0.2},   {"vx", 1.0}, {"vy", 1.0}, {"vz", 0.5},
    {"roll", 0.2},  {"pitch", 0.2}, {"yaw", 0.3}, {"p", 2.0},  {"q", 2.0},  {"r", 2.0}};
const std::map<std::string, double> kDefaultMaxIntegral = {
    {"x", 0.5}, {"y", 0.5}, {"z", 0.2}, {"yaw", 0.3}, {"vx", 0.5}, {"vy", 0.5}, {"vz", 0.5},
    {"roll", 0.2}, {"pitch", 0.2}, {"p", 1.0}, {"q", 1.0}, {"r", 1.0}};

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

StateFeedbackController DesignLqi(const HoverDesign& d, const DesignSpec& spec,
                                  const std::vector<int>& kept, bool continuous, double r_scale) {
  StateFeedbackController c;
  c.method = continuous ? "lqr+lqi (continuous)" : "dlqr+lqi";
  c.state_names = kStateNames;
  c.input_names = kInputNames;
  c.u_trim = d.linear.u_trim;
  c.r_scale = r_scale;
  const int nk = static_cast<int>(kept.size());
  c.integral_outputs = spec.lqr.integral_outputs.value_or(std::vector<std::string>{"z", "yaw"});
  const int ni = static_cast<int>(c.integral_outputs.size());
  Eigen::MatrixXd Sel = Eigen::MatrixXd::Zero(ni, nk);
  for (int j = 0; j < ni; ++j) {
    const int k = IndexOf(d.kept_states, c.integral_outputs[j]);
    if (k < 0) {
      throw InputError(spec.source, 0, "lqr.integral_outputs",
                       "\"" + c.integral_outputs[j] + "\" is not among the states of the " + d.lqr_loops +
                           " design; use loops = \"full_hover\" to integrate it");
    }
    Sel(j, k) = 1;
  }
  // Bryson weights.
  std::vector<double> maxima;
  std::vector<std::string> names;
  for (const auto& s : d.kept_states) {
    const auto it = spec.lqr.max_deviation.find(s);
    const double v = it != spec.lqr.max_deviation.end() ? it->second : kDefaultMaxDeviation.at(s);
    c.max_deviation[s] = v;
    maxima.push_back(v);
    names.push_back("lqr.max_deviation." + s);
    c.design_state_names.push_back(s);
  }
  for (const auto& s : c.integral_outputs) {
    const auto it = spec.lqr.max_integral.find(s);
    const double v = it != spec.lqr.max_integral.end() ? it->second : kDefaultMaxIntegral.at(s);
    c.max_integral[s] = v;
    maxima.push_back(v);
    names.push_back("lqr.max_integral." + s);
    c.design_state_names.push_back("xi_" + s);
  }
  c.Q = BrysonRule(maxima, names, spec.source).weight;
  const double fraction = spec.lqr.input_fraction.value_or(0.5);
  std::vector<double> input_max;
  std::vector<std::string> input_keys;
  for (int j = 0; j < 4; ++j) {
    const auto it = spec.lqr.max_input.find(kInputNames[j]);
    const double v = it != spec.lqr.max_input.end() ? it->second : fraction * d.virtual_headroom(j);
    c.max_input[kInputNames[j]] = v;
    input_max.push_back(v);
    input_keys.push_back("lqr.max_input." + kInputNames[j]);
  }
  c.R = BrysonRule(input_max, input_keys, spec.source).weight * r_scale;

  Eigen::MatrixXd Akk(nk, nk), Bk(nk, 4);
  for (int a = 0; a < nk; ++a) {
    Bk.row(a) = d.linear.B.row(kept[a]);
    for (int b = 0; b < nk; ++b) Akk(a, b) = d.linear.A(kept[a], kept[b]);
  }
  Eigen::MatrixXd Aa = Eigen::MatrixXd::Zero(nk + ni, nk + ni), Ba = Eigen::MatrixXd::Zero(nk + ni, 4);
  if (continuous) {
    Aa.topLeftCorner(nk, nk) = Akk;
    Aa.bottomLeftCorner(ni, nk) = Sel;
    Ba.topRows(nk) = Bk;
    c.riccati = LinearQuadraticRegulator(Aa, Ba, c.Q, c.R);
  } else {
    const linearize::DiscreteModel zoh = linearize::DiscretizeZoh(Akk, Bk, d.dt);
    Aa.topLeftCorner(nk, nk) = zoh.A;
    Aa.bottomLeftCorner(ni, nk) = d.dt * Sel;
    Aa.bottomRightCorner(ni, ni) = Eigen::MatrixXd::Identity(ni, ni);
    Ba.topRows(nk) = zoh.B;
    c.riccati = DiscreteLinearQuadraticRegulator(Aa, Ba, c.Q, c.R);
  }
  c.design_eigenvalues = c.riccati.closed_loop_eigenvalues;
  const Eigen::MatrixXd Kk = c.riccati.K.leftCols(nk);
  c.Ki = c.riccati.K.rightCols(ni);
  c.K = Eigen::MatrixXd::Zero(4, 12);
  for (int a = 0; a < nk; ++a) c.K.col(kept[a]) = Kk.col(a);
  for (int j = 0; j < ni; ++j) {
    double limit = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 4; ++i)
      if (std::abs(c.Ki(i, j)) > 0) limit = std::min(limit, d.virtual_headroom(i) / std::abs(c.Ki(i, j)));
    c.integrator_limit.push_back(std::isfinite(limit) && limit > 0 ? 0.5 * limit : 1.0);
  }
  // Analysis on the flight loop.
  StateSpace ctrl;
  ctrl.dt = continuous ? 0 : d.dt;
  ctrl.A = Eigen::MatrixXd::Identity(ni, ni);
  if (continuous) ctrl.A.setZero();
  ctrl.B = continuous ? Sel : Eigen::MatrixXd(d.dt * Sel);
  ctrl.C = -c.Ki;
  ctrl.D = -Kk;
  c.analysis = AnalyzeClosedLoop(continuous ? d.flight_loop_continuous : d.flight_loop, ctrl, kInputNames);
  return c;
}

// Seed 001's PD by pole placement on the 6-state attitude subsystem, see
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
                         "the hover model does not have the 12 states and 4 virtual inputs of ARCHITECTURE.md");
  }
  d.mixer = model::MixerFromGeometry(airframe);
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

  const bool full = spec.lqr.loops.value_or(LqrLoops::kAttitudeAltitude) == LqrLoops::kFullHover;
  d.lqr_loops = full ? "full_hover" : "attitude_altitude";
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
  const FlightLoop axes_loop = BuildFlightLoop(d, airframe, axes_kept);
  d.axes_flight_loop = axes_loop.discrete;
  const FlightLoop lqr_loop = BuildFlightLoop(d, airframe, kept);
  d.flight_loop = lqr_loop.discrete;
  d.flight_loop_continuous = lqr_loop.continuous;

  // Per-axis PD and PID.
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

  d.pd_attitude_placement = DesignAttitudePlacement(d);
  if (!d.pd_attitude_placement.analysis.stable) {
    d.warnings.push_back("pd (seed 001 state feedback by pole placement): unstable once the motor lag and the "
                         "computation delay are included");
  }

  // LQI, with the default backoff on R.
  const bool lqr_defaults = spec.lqr.max_deviation.empty() && spec.lqr.max_input.empty() &&
                            spec.lqr.max_integral.empty() && !spec.lqr.input_fraction;
  auto min_disk_margin = [](const ClosedLoopAnalysis& a) {
    double m = std::numeric_limits<double>::infinity();
    for (const auto& l : a.margins) m = std::min(m, l.disk_margin);
    return m;
  };
  double r_scale = 1;
  for (int step = 0;; ++step) {
    d.lqr = DesignLqi(d, spec, kept, false, r_scale);
    const bool robust = d.lqr.analysis.stable && min_disk_margin(d.lqr.analysis) >= kDefaultLqrDiskMargin;
    if (robust || !lqr_defaults || step >= 12) break;
    r_scale *= 2;
  }
  d.lqr_default_r_scale_reason =
      r_scale == 1 ? "" : "default weights: R scaled until every input's disk margin on the flight loop is at least 0.5";
  if (!d.lqr.analysis.stable) {
    std::ostringstream os;
    os << "the DLQR/LQI gains are unstable on the flight loop with motor lag and delay (spectral radius "
       << d.lqr.analysis.stability_measure << "); allow larger deviations or smaller inputs";
    throw NumericalError("unstable_design", "lqr", os.str());
  }
  d.lqr_continuous = DesignLqi(d, spec, kept, true, r_scale);
  if (!d.lqr_continuous.analysis.stable) {
    d.warnings.push_back("lqr (continuous comparison): unstable with the motor lag included");
  }
  return d;
}

}  // namespace hoverlab::design
