// controllers.pid_tuned in gains.json (tune.h, docs/gains-format.md).
#include <cmath>

#include "design/tune.h"

namespace hoverlab::design {
namespace {

struct AxisNames {
  const char* measured;
  const char* rate;
  const char* output;
  const char* kp_unit;
  const char* ki_unit;
  const char* kd_unit;
};

AxisNames NamesFor(const std::string& axis) {
  if (axis == "roll") return {"roll", "p", "tau_x", "N*m/rad", "N*m/(rad*s)", "N*m*s/rad"};
  if (axis == "pitch") return {"pitch", "q", "tau_y", "N*m/rad", "N*m/(rad*s)", "N*m*s/rad"};
  if (axis == "yaw") return {"yaw", "r", "tau_z", "N*m/rad", "N*m/(rad*s)", "N*m*s/rad"};
  return {"z", "vz", "thrust", "N/m", "N/(m*s)", "N*s/m"};
}

nlohmann::json Bound(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
}

nlohmann::json Optional(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

}  // namespace

void AddTunedController(nlohmann::json& gains, const TuneResult& result, const TuneSpec& spec) {
  nlohmann::json c;
  c["type"] = "pid_axes";
  nlohmann::json axes = nlohmann::json::object();
  for (std::size_t a = 0; a < result.axis_names.size(); ++a) {
    const AxisNames n = NamesFor(result.axis_names[a]);
    const PidAxisGains& g = result.gains[a];
    axes[result.axis_names[a]] = {
        {"measured", n.measured},
        {"rate", n.rate},
        {"output", n.output},
        {"kp", g.kp},
        {"ki", g.ki},
        {"kd", g.kd},
        {"derivative_filter_rad_s", g.derivative_filter_rad_s},
        {"integrator_limit", result.axis_max_output[a]},
        {"output_limit", result.axis_max_output[a]},
        {"units", {{"kp", n.kp_unit}, {"ki", n.ki_unit}, {"kd", n.kd_unit}}},
    };
  }
  c["axes"] = axes;
  c["tilt_compensation"] = true;

  nlohmann::json eig = nlohmann::json::array();
  for (std::size_t a = 0; a < result.nominal_closed_loop_eigenvalues.size(); ++a) {
    for (const auto& z : result.nominal_closed_loop_eigenvalues[a]) {
      eig.push_back({{"re", z.real()}, {"im", z.imag()}, {"magnitude", std::abs(z)},
                     {"axis", result.axis_names[a]}});
    }
  }
  c["closed_loop_eigenvalues"] = eig;

  nlohmann::json samples = nlohmann::json::array();
  for (std::size_t s = 0; s < result.sample_labels.size(); ++s) {
    samples.push_back({{"label", result.sample_labels[s]},
                       {"cost", result.sample_cost(static_cast<Eigen::Index>(s))},
                       {"lqr_cost", result.lqr_sample_cost(static_cast<Eigen::Index>(s))},
                       {"warm_start_cost", result.warm_start_sample_cost(static_cast<Eigen::Index>(s))}});
  }
  c["design"] = {
      {"method", "ipopt_structured_lq"},
      {"spec", spec.source.empty() ? "defaults" : spec.source},
      {"objective", "trace(P Sigma0), P = A_cl' P A_cl + Q + F'RF, Bryson weights"},
      {"aggregate", result.aggregate},
      {"integral", spec.integral},
      {"tune_derivative_filter", spec.tune_derivative_filter},
      {"motor_lag", spec.motor_lag},
      {"computation_delay", spec.computation_delay},
      {"samples", samples},
      {"warm_start", {{"source", result.warm_start_source},
                      {"cost_ratio_to_lqr", result.warm_start_cost_ratio}}},
  };
  if (result.quantization_step) {
    c["design"]["fixed_point"] = {{"format", spec.fixed_point.format},
                                  {"full_scale", spec.fixed_point.full_scale},
                                  {"step", *result.quantization_step},
                                  {"cost_ratio_before_rounding", *result.cost_ratio_before_rounding}};
  }
  c["ipopt"] = {
      {"status", result.ipopt_status},
      {"iterations", result.iterations},
      {"time_inside_ipopt_s", result.timing.inside_ipopt_s},
      {"time_in_model_evaluations_s", result.timing.evaluations_s},
      {"time_around_ipopt_s", result.timing.setup_s + result.timing.after_s},
      {"time_total_s", result.timing.total_s},
      {"tol", spec.ipopt.tol},
      {"max_iter", spec.ipopt.max_iter},
  };
  c["cost_ratio_to_lqr"] = result.cost_ratio_to_lqr;
  c["worst_sample_cost_ratio_to_lqr"] = result.worst_sample_ratio;
  nlohmann::json constraints = nlohmann::json::array();
  for (const TuneConstraintValue& v : result.constraints) {
    nlohmann::json j = {{"name", v.name},     {"value", v.value},         {"lower", Bound(v.lower)},
                        {"upper", Bound(v.upper)}, {"multiplier", v.multiplier}, {"active", v.active}};
    if (v.unaggregated) {
      const char* key = v.name.rfind("decay", 0) == 0         ? "spectral_radius"
                        : v.name.rfind("disk_margin", 0) == 0 ? "grid_disk_margin"
                                                              : "peak_unaggregated";
      j[key] = *v.unaggregated;
    }
    constraints.push_back(j);
  }
  c["constraints"] = constraints;
  c["active_constraints"] = result.active_constraints;
  if (spec.margins.enabled) {
    nlohmann::json checks = nlohmann::json::array();
    for (const TuneMarginCheck& m : result.margin_checks) {
      checks.push_back({{"axis", m.axis},
                        {"sample", m.sample},
                        {"input", m.input},
                        {"disk_margin", m.margins.disk_margin},
                        {"phase_margin_deg", Optional(m.margins.phase_margin_deg)},
                        {"gain_margin_db", Optional(m.margins.gain_margin_db)},
                        {"gain_margin_lower_db", Optional(m.margins.gain_margin_lower_db)}});
    }
    c["margin_floors"] = {
        {"min_disk_margin", spec.margins.min_disk_margin},
        {"min_gain_margin_db", spec.margins.min_gain_margin_db},
        {"min_phase_margin_deg", spec.margins.min_phase_margin_deg},
        {"enforced_disk_margin", result.margin_floor},
        {"set_by", result.margin_floor_key},
        {"where", "loop at a time at each axis' virtual input, every plant sample (per-axis models)"},
        {"exact", checks},
    };
  }
  c["diagnostics"] = result.diagnostics;
  gains["controllers"]["pid_tuned"] = c;
}

std::optional<std::vector<PidAxisGains>> PidGainsFromJson(const nlohmann::json& gains,
                                                          const std::string& name) {
  if (!gains.contains("controllers") || !gains["controllers"].contains(name)) return std::nullopt;
  const nlohmann::json& axes = gains["controllers"][name].at("axes");
  std::vector<PidAxisGains> out(kTuneAxisNames.size());
  for (std::size_t a = 0; a < kTuneAxisNames.size(); ++a) {
    if (!axes.contains(kTuneAxisNames[a])) continue;
    const nlohmann::json& ax = axes[kTuneAxisNames[a]];
    out[a].kp = ax.value("kp", 0.0);
    out[a].ki = ax.value("ki", 0.0);
    out[a].kd = ax.value("kd", 0.0);
    out[a].derivative_filter_rad_s = ax.value("derivative_filter_rad_s", 0.0);
  }
  return out;
}

}  // namespace hoverlab::design
