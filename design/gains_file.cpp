#include "design/gains_file.h"

#include <cmath>

#include "common/file_io.h"

namespace hoverlab::design {
namespace {

using nlohmann::json;

json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json Optional(const std::optional<double>& v) { return v ? Number(*v) : json(nullptr); }

json Matrix(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    json row = json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

json Vector(const Eigen::VectorXd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(v(i));
  return out;
}

json ComplexJson(std::complex<double> z) { return {{"re", z.real()}, {"im", z.imag()}}; }

json Eigenvalues(const std::vector<EigenvalueInfo>& eigenvalues, bool discrete) {
  json out = json::array();
  for (const auto& e : eigenvalues) {
    json j = ComplexJson(e.value);
    if (discrete) j["magnitude"] = e.magnitude;
    j["damping_ratio"] = e.damping_ratio;
    j["natural_frequency_rad_s"] = Number(e.natural_frequency_rad_s);
    out.push_back(j);
  }
  return out;
}

json Eigenvalues(const Eigen::VectorXcd& eigenvalues, double dt) {
  return Eigenvalues(DescribeEigenvalues(eigenvalues, dt), dt > 0);
}

json Margins(const ClosedLoopAnalysis& a, const std::string& where) {
  json out;
  out["where"] = where;
  for (size_t j = 0; j < a.margins.size(); ++j) {
    const LoopMargins& m = a.margins[j];
    out[a.channel_names[j]] = {
        {"gain_margin_db", Optional(m.gain_margin_db)},
        {"gain_margin_lower_db", Optional(m.gain_margin_lower_db)},
        {"phase_crossover_rad_s", Optional(m.phase_crossover_rad_s)},
        {"phase_margin_deg", Optional(m.phase_margin_deg)},
        {"gain_crossover_rad_s", Optional(m.gain_crossover_rad_s)},
        {"delay_margin_s", Optional(m.delay_margin_s)},
        {"delay_margin_samples", Optional(m.delay_margin_samples)},
        {"disk_margin", Number(m.disk_margin)},
        {"disk_gain_margin_db", Optional(m.disk_gain_margin_db)},
        {"disk_phase_margin_deg", Number(m.disk_phase_margin_deg)},
        {"disk_margin_frequency_rad_s", Number(m.disk_margin_frequency_rad_s)}};
  }
  const MultiloopDiskMargin& s = a.simultaneous;
  out["simultaneous"] = {{"where", "plant input (virtual inputs), all loops perturbed at once, each by its own "
                                   "gain and phase in the disk"},
                         {"disk_margin", Number(s.disk_margin)},
                         {"disk_gain_margin_db", Optional(s.disk_gain_margin_db)},
                         {"disk_phase_margin_deg", Number(s.disk_phase_margin_deg)},
                         {"disk_margin_frequency_rad_s", Number(s.frequency_rad_s)},
                         {"unstructured_disk_margin", Number(s.unstructured_disk_margin)}};
  return out;
}

std::string LoopDescription(const HoverDesign& d, bool continuous) {
  std::string s = "plant input (virtual inputs), loop at a time with the others closed; flight loop with "
                  "first-order motor lag";
  if (continuous) return s + ", continuous time, no delay";
  return s + ", zero-order hold at " + std::to_string(d.loop_rate_hz) + " Hz and " +
         std::to_string(d.computation_delay_samples) + " sample(s) of computation delay";
}

const char* UnitsFor(const std::string& axis, const char* which) {
  const bool z = axis == "z";
  const std::string w = which;
  if (w == "kp") return z ? "N/m" : "N*m/rad";
  if (w == "ki") return z ? "N/(m*s)" : "N*m/(rad*s)";
  return z ? "N*s/m" : "N*m*s/rad";
}

// The PD by pole placement of "Investigations in the Control of a Four-Rotor Aerial Robot"
// (comparison only; the firmware runs the per-axis PD above). See
// AttitudePlacement in design/hover_design.h.
json AttitudePlacementJson(const AttitudePlacement& p, const HoverDesign& d) {
  json requested = json::array();
  for (Eigen::Index i = 0; i < p.requested_poles.size(); ++i) requested.push_back(ComplexJson(p.requested_poles(i)));
  return {{"method", "u = -K x on the continuous 6-state attitude subsystem (eq. 3.20-3.22 of \"Four-Rotor Aerial Robot\"), K by " +
                         p.placement.method + " pole placement at the per-axis PD targets; no motor lag, no delay"},
          {"state_names", p.state_names},
          {"input_names", p.input_names},
          {"units", "N*m per rad, N*m per rad/s"},
          {"K", Matrix(p.placement.K)},
          {"requested_poles", requested},
          {"achieved_poles", Eigenvalues(p.placement.achieved_poles, 0.0)},
          {"eigenvector_conditioning", p.placement.conditioning},
          {"off_axis_coupling", p.coupling},
          {"flight_loop_stable", p.analysis.stable},
          {"flight_loop_closed_loop_eigenvalues", Eigenvalues(p.analysis.eigenvalues, true)},
          {"flight_loop_spectral_radius", p.analysis.stability_measure},
          {"margins", Margins(p.analysis, LoopDescription(d, false) + "; altitude by the per-axis PD")}};
}

json PidController(const PidAxesController& c, const HoverDesign& d, bool pid) {
  json axes, targets;
  for (const auto& a : c.axes) {
    const AxisGains& g = a.design.gains;
    axes[a.axis] = {{"measured", a.measured},
                    {"rate", a.rate},
                    {"output", a.output},
                    {"kp", g.kp},
                    {"ki", g.ki},
                    {"kd", g.kd},
                    {"derivative_filter_rad_s", g.derivative_filter_rad_s},
                    {"integrator_limit", a.integrator_limit},
                    {"output_limit", a.output_limit},
                    {"units",
                     {{"kp", UnitsFor(a.axis, "kp")},
                      {"ki", UnitsFor(a.axis, "ki")},
                      {"kd", UnitsFor(a.axis, "kd")},
                      {"derivative_filter_rad_s", "rad/s"},
                      {"integrator_limit", a.axis == "z" ? "N" : "N*m"},
                      {"output_limit", a.axis == "z" ? "N" : "N*m"}}}};
    json t = {{"zeta", a.targets.damping_ratio},
              {"omega_n_rad_s", a.targets.natural_frequency_rad_s},
              {"extra_pole_rad_s", a.targets.extra_pole_rad_s ? json(*a.targets.extra_pole_rad_s) : json(nullptr)},
              {"derivative_filter_rad_s", a.targets.derivative_filter_rad_s},
              {"from_defaults", a.targets_from_defaults},
              {"default_backoff_steps", a.default_backoff_steps},
              {"axis_inertia", a.plant.inertia},
              {"axis_inertia_units", a.axis == "z" ? "kg" : "kg*m^2"},
              {"motor_time_constant_s", a.plant.actuator_time_constant_s},
              {"target_pole_z", ComplexJson(a.design.target_pole_z)},
              {"placement_error", a.design.placement_error},
              {"dominant", a.design.dominant},
              {"axis_closed_loop_eigenvalues", Eigenvalues(a.design.closed_loop_poles, d.dt)}};
    if (a.design.target_extra_pole_z) t["target_extra_pole_z"] = *a.design.target_extra_pole_z;
    targets[a.axis] = t;
  }
  json out;
  out["type"] = "pid_axes";
  out["axes"] = axes;
  out["tilt_compensation"] = c.tilt_compensation;
  out["design"] = {{"method", std::string("per-axis ") + (pid ? "PID" : "PD") +
                                  " by exact discrete pole placement on 1/(J s^2) with first-order motor "
                                  "lag, zero-order hold and computation delay"},
                   {"loop_rate_hz", d.loop_rate_hz},
                   {"computation_delay_samples", d.computation_delay_samples},
                   {"targets", targets}};
  out["closed_loop_eigenvalues"] = Eigenvalues(c.analysis.eigenvalues, true);
  out["closed_loop_spectral_radius"] = c.analysis.stability_measure;
  out["margins"] = Margins(c.analysis, LoopDescription(d, false));
  if (!pid) out["design"]["attitude_state_feedback"] = AttitudePlacementJson(d.pd_attitude_placement, d);
  return out;
}

json Predictor(const StateFeedbackController& c, const HoverDesign& d) {
  json names = json::array();
  for (size_t i = 0; i < static_cast<size_t>(c.K_rotor_thrust.cols()); ++i) names.push_back(c.predictor_state_names[i]);
  return {{"law", "T^_i[k+1] = a_i T^_i[k] + (1 - a_i) T_cmd,i[k-1] (T_cmd = the mixer's rotor thrusts); "
                  "v[k] = u_trim - K e - K_rotor_thrust (T^ - rotor_thrust_hover_n) - "
                  "K_previous_command (v[k-1] - u_trim) - Ki xi"},
          {"rotor_state_names", names},
          {"rotor_thrust_hover_n", Vector(c.rotor_thrust_trim)},
          {"rotor_lag_decay", Vector(c.rotor_lag_decay)},
          {"motor_time_constant_s", Vector(d.motor_time_constant_s)},
          {"K_rotor_thrust", Matrix(c.K_rotor_thrust)},
          {"previous_command", d.computation_delay_samples == 1},
          {"K_previous_command", Matrix(c.K_previous_command)},
          {"units", {{"K_rotor_thrust", "virtual input (N, N*m) per N of rotor thrust"},
                     {"K_previous_command", "virtual input per unit virtual input"}}}};
}

json StateFeedback(const StateFeedbackController& c, const HoverDesign& d) {
  json out;
  out["type"] = "state_feedback_predictor";
  out["state_names"] = c.state_names;
  out["input_names"] = c.input_names;
  out["u_trim"] = Vector(c.u_trim);
  out["K"] = Matrix(c.K);
  out["integral_outputs"] = c.integral_outputs;
  out["Ki"] = Matrix(c.Ki);
  out["integrator_limit"] = c.integrator_limit;
  out["units"] = {{"K", "virtual input (N, N*m) per unit state (m, m/s, rad, rad/s)"},
                  {"Ki", "virtual input per unit integrated output (m*s, rad*s)"},
                  {"integrator_limit", "units of the integrated output times s"}};
  json riccati = {{"residual", c.riccati.residual},
                  {"rcond", c.riccati.rcond},
                  {"iterations", c.riccati.iterations},
                  {"diagnostics", c.riccati.diagnostics}};
  out["predictor"] = Predictor(c, d);
  out["design"] = {{"method", "dlqr"},
                   {"design_model", "flight loop: hover linearisation, first-order thrust lag per rotor, zero-order "
                                    "hold, " + std::to_string(d.computation_delay_samples) +
                                    " sample(s) of computation delay (previous command as a state), integrators"},
                   {"integral_action", "lqi: xi[k+1] = xi[k] + dt (y - y_ref)"},
                   {"loops", d.lqr_loops},
                   {"design_state_names", c.design_state_names},
                   {"Q", Matrix(c.Q)},
                   {"R", Matrix(c.R)},
                   {"weights", "Bryson's rule: Q = diag(1/max_deviation^2, 0 on the predictor states, "
                               "1/max_integral^2), R = r_scale diag(1/max_input^2)"},
                   {"margin_floors", {{"phase_margin_deg", d.lqr_margin_floors.phase_margin_deg},
                                      {"gain_margin_db", d.lqr_margin_floors.gain_margin_db},
                                      {"disk_margin", d.lqr_margin_floors.disk_margin}}},
                   {"max_deviation", c.max_deviation},
                   {"max_integral", c.max_integral},
                   {"max_input", c.max_input},
                   {"r_scale", c.r_scale},
                   {"r_scale_reason", d.lqr_default_r_scale_reason},
                   {"loop_rate_hz", d.loop_rate_hz},
                   {"riccati", riccati},
                   {"design_model_eigenvalues", Eigenvalues(c.design_eigenvalues, d.dt)}};
  out["closed_loop_eigenvalues"] = Eigenvalues(c.analysis.eigenvalues, true);
  out["closed_loop_spectral_radius"] = c.analysis.stability_measure;
  out["margins"] = Margins(c.analysis, LoopDescription(d, false));
  const StateFeedbackController& k = d.lqr_continuous;
  out["design"]["continuous_comparison"] = {
      {"method", "lqr (continuous CARE, same weights, xi' = y - y_ref)"},
      {"K", Matrix(k.K)},
      {"Ki", Matrix(k.Ki)},
      {"closed_loop_eigenvalues", Eigenvalues(k.analysis.eigenvalues, false)},
      {"closed_loop_spectral_abscissa", k.analysis.stability_measure},
      {"margins", Margins(k.analysis, LoopDescription(d, true))}};
  return out;
}

json ThrustCurve(const HoverDesign& d, const model::Airframe& airframe) {
  json thrust = json::array(), command = json::array();
  const auto& map = airframe.throttle_map;
  for (int i = 0; i < airframe.rotor_count(); ++i) {
    const auto& rotor = airframe.rotors[i];
    const double lo = std::sqrt(d.rotor_thrust_min_n(i) / rotor.thrust_coefficient);
    const double hi = std::sqrt(d.rotor_thrust_max_n(i) / rotor.thrust_coefficient);
    json t = json::array(), c = json::array();
    for (int k = 0; k < kThrustCurvePoints; ++k) {
      const double w = lo + (hi - lo) * k / (kThrustCurvePoints - 1);
      t.push_back(rotor.thrust_coefficient * w * w);
      // Without a throttle map the command is taken as proportional to speed.
      c.push_back(map.speed_rad_s.empty() ? w / rotor.speed_max_rad_s : map.CommandFor(w));
    }
    thrust.push_back(t);
    command.push_back(c);
  }
  return {{"thrust_n", thrust}, {"command", command}};
}

}  // namespace

json StateFeedbackJson(const StateFeedbackController& c, const HoverDesign& d) { return StateFeedback(c, d); }

json FlightLoopMarginsJson(const ClosedLoopAnalysis& analysis, const HoverDesign& d) {
  return Margins(analysis, LoopDescription(d, false));
}

json GainsJson(const HoverDesign& d, const model::Airframe& airframe) {
  json g;
  g["format"] = "hoverlab-gains-1";
  g["hoverlab_version"] = Version();
  g["airframe_sha256"] = d.airframe_sha256;
  g["airframe"] = {{"name", d.airframe_name}, {"file", d.airframe_file}};
  g["loop_rate_hz"] = d.loop_rate_hz;
  g["computation_delay_samples"] = d.computation_delay_samples;
  json v;
  v["mass_kg"] = airframe.mass.mass_kg;
  v["gravity_m_s2"] = airframe.gravity_m_s2;
  v["hover_thrust_n"] = d.linear.u_trim(0);
  v["rotor_count"] = airframe.rotor_count();
  v["inertia_kg_m2"] = Matrix(airframe.mass.inertia_kg_m2);
  v["allocation"] = Matrix(d.mixer.allocation);
  v["effectiveness"] = Matrix(d.mixer.effectiveness);
  v["rotor_thrust_min_n"] = Vector(d.rotor_thrust_min_n);
  v["rotor_thrust_max_n"] = Vector(d.rotor_thrust_max_n);
  v["hover_rotor_thrust_n"] = Vector(d.linear.trim.rotor_thrust_n);
  v["thrust_curve"] = ThrustCurve(d, airframe);
  v["motor_time_constant_s"] = Vector(d.motor_time_constant_s);
  v["virtual_headroom"] = Vector(d.virtual_headroom);
  g["vehicle"] = v;
  g["controllers"] = {{"pd", PidController(d.pd, d, false)},
                      {"pid", PidController(d.pid, d, true)},
                      {"lqr", StateFeedback(d.lqr, d)}};
  g["warnings"] = d.warnings;
  return g;
}

void WriteGainsFile(const std::string& path, const HoverDesign& design,
                    const model::Airframe& airframe) {
  WriteFileAtomic(path, GainsJson(design, airframe).dump(2) + "\n");
}

}  // namespace hoverlab::design
