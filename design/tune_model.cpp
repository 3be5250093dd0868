// Tuning problem from an airframe (tune_model.h).
#include "design/tune_model.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "design/analysis.h"
#include "common/errors.h"
#include "model/mixer.h"

namespace hoverlab::design {
namespace {

// Sample factors in [-1, 1]^4: mass, inertia, thrust coefficient, motor tau.
std::array<double, 4> SampleFactors(int s) {
  if (s == 0) return {0, 0, 0, 0};
  if (s <= 8) {
    const int row = s - 1;
    const double a = (row & 1) ? 1 : -1, b = (row & 2) ? 1 : -1, c = (row & 4) ? 1 : -1;
    return {a, b, c, a * b * c};
  }
  auto halton = [](int index, int base) {
    double f = 1, r = 0;
    for (int i = index; i > 0; i /= base) {
      f /= base;
      r += f * (i % base);
    }
    return 2 * r - 1;
  };
  return {halton(s, 2), halton(s, 3), halton(s, 5), halton(s, 7)};
}

std::string SampleLabel(int s, const std::array<double, 4>& f) {
  if (s == 0) return "nominal";
  if (s > 8) return "halton_" + std::to_string(s);
  const char* names[4] = {"m", "I", "kT", "tau"};
  std::string label;
  for (int i = 0; i < 4; ++i) {
    label += (i ? " " : "") + std::string(names[i]) + (f[i] > 0 ? "+" : "-");
  }
  return label;
}

}  // namespace

TuneAxisSample DiscreteAxisPlant(double inertia, double damping, double tau_s, double input_gain,
                                 double dt, bool delay) {
  const bool lag = tau_s > 0;
  const int nc = lag ? 3 : 2;
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(nc + 1, nc + 1);  // [[Ac, Bc], [0, 0]]
  M(0, 1) = 1;
  M(1, 1) = -damping / inertia;
  if (lag) {
    M(1, 2) = input_gain / inertia;
    M(2, 2) = -1 / tau_s;
    M(2, 3) = 1 / tau_s;
  } else {
    M(1, 2) = input_gain / inertia;
  }
  const Eigen::MatrixXd E = (M * dt).exp();
  TuneAxisSample plant;
  const int n = nc + (delay ? 1 : 0);
  plant.Ad = Eigen::MatrixXd::Zero(n, n);
  plant.Bd = Eigen::MatrixXd::Zero(n, 1);
  plant.Ad.topLeftCorner(nc, nc) = E.topLeftCorner(nc, nc);
  if (delay) {
    plant.Ad.block(0, nc, nc, 1) = E.block(0, nc, nc, 1);
    plant.Bd(nc, 0) = 1;
  } else {
    plant.Bd.topRows(nc) = E.block(0, nc, nc, 1);
  }
  return plant;
}

namespace {

// Per rotor: thrust = k_T w^2 with w from the airframe's throttle map, or
// linear in speed up to speed_max at full throttle when it has no table.
std::vector<RotorCommandMap> RotorCommandMaps(const model::Airframe& airframe) {
  std::vector<RotorCommandMap> maps;
  for (const model::Rotor& r : airframe.rotors) {
    RotorCommandMap map;
    map.thrust_coefficient = r.thrust_coefficient;
    map.speed_rad_s = airframe.throttle_map.speed_rad_s;
    map.command = airframe.throttle_map.command;
    if (map.speed_rad_s.size() < 2) {  // no table: linear in speed up to full throttle
      map.speed_rad_s = {0.0, r.speed_max_rad_s};
      map.command = {0.0, 1.0};
    }
    maps.push_back(map);
  }
  return maps;
}

// The plant samples of spec.samples: the nominal vehicle, then mass, inertia,
// thrust coefficient and motor time constant spread by SampleFactors.
std::vector<TuneSampleInfo> PlantSamples(const SampleSpread& spread, double m, double g0, double tau,
                                         const Eigen::MatrixXd& allocation) {
  std::vector<TuneSampleInfo> samples;
  for (int s = 0; s < spread.count; ++s) {
    const std::array<double, 4> f = SampleFactors(s);
    TuneSampleInfo info;
    info.label = SampleLabel(s, f);
    info.mass_kg = m * (1 + spread.mass * f[0]);
    info.inertia_scale = 1 + spread.inertia * f[1];
    info.thrust_gain = 1 + spread.thrust_coefficient * f[2];
    info.motor_time_constant_s = tau * (1 + spread.motor_time_constant * f[3]);
    // The integrator holds the vehicle: desired thrust m_s g / gain.
    info.trim_thrust_n = allocation.col(0) * (info.mass_kg * g0 / info.thrust_gain);
    samples.push_back(info);
  }
  return samples;
}

// The largest |u| on virtual input `output_index` that every rotor can follow
// from nominal hover (the firmware's view: nominal k_T). Throws
// NumericalError "no_control_authority" when there is none.
double HoverAuthority(const model::Airframe& airframe, const model::Mixer& mixer, int output_index,
                      const std::string& axis_name) {
  const int N = airframe.rotor_count();
  const Eigen::VectorXd hover = mixer.allocation.col(0) * (airframe.mass.mass_kg * airframe.gravity_m_s2);
  double authority = std::numeric_limits<double>::infinity();
  for (int j = 0; j < N; ++j) {
    const model::Rotor& r = airframe.rotors[j];
    const double t_min = r.thrust_coefficient * r.speed_min_rad_s * r.speed_min_rad_s;
    const double t_max = r.thrust_coefficient * r.speed_max_rad_s * r.speed_max_rad_s;
    const double alloc = std::abs(mixer.allocation(j, output_index));
    if (alloc < 1e-12) continue;
    authority = std::min(authority, std::min(t_max - hover(j), hover(j) - t_min) / alloc);
  }
  if (!(authority > 0) || !std::isfinite(authority)) {
    throw NumericalError("no_control_authority", "axis " + axis_name,
                         "hover leaves no thrust margin on the rotors for this axis");
  }
  return authority;
}

// Axis `a` of the spec (roll, pitch, yaw, z): its Bryson weights, gain
// bounds (clipped to the fixed-point range), warm start and one discrete
// plant per sample.
TuneAxis AxisFromSpec(const model::Airframe& airframe, const model::Mixer& mixer, const TuneSpec& spec,
                      int a, const std::optional<std::vector<PidAxisGains>>& warm_start,
                      const std::vector<TuneSampleInfo>& samples, double dt) {
  const int output_of[4] = {1, 2, 3, 0};
  const double m = airframe.mass.mass_kg;
  const Eigen::Matrix3d I_inv = airframe.mass.inertia_kg_m2.inverse();
  const TuneAxisSpec& as = spec.axes[a];
  TuneAxis axis;
  axis.name = as.name;
  axis.output_index = output_of[a];
  axis.bounds = as.bounds;
  const double J = a < 3 ? 1.0 / I_inv(a, a) : m;
  const double damping = a == 3 ? airframe.linear_drag_n_s_m(2) : 0.0;
  axis.inertia = J;
  const double authority = HoverAuthority(airframe, mixer, axis.output_index, axis.name);
  axis.max_output = authority;
  const double u_max = as.weights.max_output > 0 ? as.weights.max_output : spec.input_fraction * authority;
  axis.q_measured = 1 / (as.weights.max_measured * as.weights.max_measured);
  axis.q_rate = 1 / (as.weights.max_rate * as.weights.max_rate);
  axis.q_integral = 1 / (as.weights.max_integral * as.weights.max_integral);
  axis.r_output = 1 / (u_max * u_max);
  axis.initial_measured = as.weights.initial_measured;
  axis.initial_rate = as.weights.initial_rate;
  if (spec.fixed_point.format != "none") {
    const int bits = spec.fixed_point.format == "q15" ? 15 : 31;
    const double top = spec.fixed_point.full_scale * (1 - std::ldexp(1.0, -bits));
    axis.bounds.kp_max = std::min(axis.bounds.kp_max, top);
    axis.bounds.ki_max = std::min(axis.bounds.ki_max, top);
    axis.bounds.kd_max = std::min(axis.bounds.kd_max, top);
  }
  axis.warm_start.derivative_filter_rad_s = spec.derivative_filter_rad_s;
  if (warm_start) {
    axis.warm_start = (*warm_start)[a];
    if (!spec.integral) axis.warm_start.ki = 0;
    if (!(axis.warm_start.derivative_filter_rad_s > 0))
      axis.warm_start.derivative_filter_rad_s = spec.derivative_filter_rad_s;
  }
  for (const TuneSampleInfo& info : samples) {
    const double Js = a < 3 ? J * info.inertia_scale : info.mass_kg;
    axis.samples.push_back(DiscreteAxisPlant(Js, damping, info.motor_time_constant_s,
                                             info.thrust_gain, dt, spec.computation_delay));
  }
  return axis;
}

// The disk-margin constraint: the floor the spec's margins imply and the
// log-spaced grid from omega_min to the Nyquist frequency pi / dt.
void SetMarginData(const MarginConstraint& margins, TuneProblemData& data) {
  data.margins_enabled = margins.enabled;
  if (!margins.enabled) return;
  const DiskMarginRequirement floor = DiskMarginForFloors(
      margins.min_disk_margin, margins.min_gain_margin_db, margins.min_phase_margin_deg);
  data.margin_min_disk = margins.min_disk_margin;
  data.margin_min_gain_db = margins.min_gain_margin_db;
  data.margin_min_phase_deg = margins.min_phase_margin_deg;
  data.margin_floor = floor.alpha;
  data.margin_floor_key = "margins." + floor.binding;
  data.margin_ks_sharpness = margins.ks_sharpness;
  const double w_max = M_PI / data.dt;
  const double w_min = std::min(margins.omega_min_rad_s, w_max / 10);
  const int G = margins.grid_points;
  for (int k = 0; k < G; ++k) {
    data.margin_grid_rad_s.push_back(w_min * std::pow(w_max / w_min, static_cast<double>(k) / (G - 1)));
  }
}

// The peak-command constraint: its bounds and the manoeuvres, each on an axis
// the spec tunes (InputError otherwise).
void SetPeakCommandData(const TuneSpec& spec, TuneProblemData& data) {
  data.peak_enabled = spec.peak_command.enabled && !spec.peak_command.maneuvers.empty();
  data.command_min = spec.peak_command.command_min;
  data.command_max = spec.peak_command.command_max;
  data.ks_sharpness = spec.peak_command.ks_sharpness;
  for (const Maneuver& mv : spec.peak_command.maneuvers) {
    TuneManeuver tm;
    tm.name = mv.name;
    tm.step = mv.step;
    tm.horizon_steps = std::max(1, static_cast<int>(std::lround(spec.peak_command.horizon_s / data.dt)));
    tm.axis = -1;
    for (std::size_t a = 0; a < data.axes.size(); ++a)
      if (data.axes[a].name == mv.axis) tm.axis = static_cast<int>(a);
    if (tm.axis < 0) {
      throw InputError(spec.source, 0, "peak_command.maneuvers",
                       "manoeuvre '" + mv.name + "' steps axis '" + mv.axis +
                           "', which the spec does not tune");
    }
    data.maneuvers.push_back(tm);
  }
}

}  // namespace

TuneProblemData BuildTuneProblemData(const model::Airframe& airframe, const TuneSpec& spec,
                                     const std::optional<std::vector<PidAxisGains>>& warm_start) {
  const model::Mixer mixer = model::MixerFromGeometry(airframe);
  double tau = 0;
  // The slowest motor, as the pole-placement design (design/hover_design.h).
  for (const model::Rotor& r : airframe.rotors) tau = std::max(tau, r.time_constant_s);
  if (!spec.motor_lag) tau = 0;

  TuneProblemData data;
  data.dt = 1.0 / spec.loop_rate_hz;
  data.integral = spec.integral;
  data.filter = true;
  data.tune_filter = spec.tune_derivative_filter;
  data.worst_case = spec.aggregate == "worst";
  data.allocation = mixer.allocation;
  data.command_maps = RotorCommandMaps(airframe);
  data.samples = PlantSamples(spec.samples, airframe.mass.mass_kg, airframe.gravity_m_s2, tau,
                              mixer.allocation);
  for (int a = 0; a < 4; ++a) {
    if (!spec.axes[a].enabled) continue;
    data.axes.push_back(AxisFromSpec(airframe, mixer, spec, a, warm_start, data.samples, data.dt));
  }
  data.decay_enabled = spec.decay.enabled;
  data.decay_radius = spec.decay.radius;
  data.decay_trace_bound = spec.decay.trace_bound;
  SetMarginData(spec.margins, data);
  SetPeakCommandData(spec, data);
  return data;
}

}  // namespace hoverlab::design
