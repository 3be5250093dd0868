// The `hoverlab tune` pipeline (cli/tune_command.h): pole-placement design
// for the vehicle block and the warm start, Ipopt tuning, one atomic write.
#include "cli/tune_command.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <ostream>

#include "design/design_spec.h"
#include "design/gains_file.h"
#include "design/hover_design.h"
#include "model/airframe_loader.h"
#include "common/errors.h"
#include "common/file_io.h"

namespace hoverlab::cli {

// The tuner's vocabulary, used throughout this file.
using namespace hoverlab::design;

namespace {

// `tune -o FILE` adds to an existing gains.json of the same airframe and loop
// rate (its pd, pid and lqr stay as designed, e.g. with a custom design spec;
// a previous pid_tuned is replaced). A file that is not a hoverlab gains file,
// or one for another airframe or loop rate, is refused: mixing designs
// silently would lose the user's file. Called before Ipopt runs, so a
// refusal costs nothing.
void MergeIntoExisting(const std::string& path, nlohmann::json& fresh) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return;
  nlohmann::json existing;
  try {
    existing = nlohmann::json::parse(ReadFile(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, 0, "", std::string("exists and is not JSON (") + e.what() +
                                      "); remove it or choose another -o");
  }
  if (!existing.is_object() || existing.value("format", "") != fresh["format"].get<std::string>()) {
    throw InputError(path, 0, "format", "exists and is not a hoverlab gains file; remove it or choose another -o");
  }
  for (const char* key : {"airframe_sha256", "loop_rate_hz"}) {
    if (!existing.contains(key) || existing[key] != fresh[key]) {
      throw InputError(path, 0, key,
                       "exists for a different " + std::string(key) + " (" +
                           (existing.contains(key) ? existing[key].dump() : std::string("missing")) +
                           ", this tune " + fresh[key].dump() + "); remove it or choose another -o");
    }
  }
  if (!existing.contains("controllers") || !existing["controllers"].is_object()) {
    throw InputError(path, 0, "controllers", "exists without a controllers object");
  }
  fresh = std::move(existing);
}

// The smallest exact margins over the loop-at-a-time checks; an absent
// phase or gain crossover counts as infinite, and the lower gain margin
// (dB below 0) as its magnitude.
struct WorstMargins {
  double disk = std::numeric_limits<double>::infinity();
  double phase_deg = std::numeric_limits<double>::infinity();
  double gain_db = std::numeric_limits<double>::infinity();
};

WorstMargins WorstOf(const std::vector<TuneMarginCheck>& checks) {
  WorstMargins worst;
  for (const TuneMarginCheck& m : checks) {
    worst.disk = std::min(worst.disk, m.margins.disk_margin);
    if (m.margins.phase_margin_deg) worst.phase_deg = std::min(worst.phase_deg, *m.margins.phase_margin_deg);
    if (m.margins.gain_margin_db) worst.gain_db = std::min(worst.gain_db, *m.margins.gain_margin_db);
    if (m.margins.gain_margin_lower_db) worst.gain_db = std::min(worst.gain_db, -*m.margins.gain_margin_lower_db);
  }
  return worst;
}

}  // namespace

TuneResult TuneGainsFile(const std::string& airframe_path, const std::string& spec_path,
                         const std::string& output_path, std::ostream& summary,
                         const TuneProgress& progress) {
  const model::Airframe airframe = model::LoadAirframe(airframe_path);
  const TuneSpec spec = spec_path.empty() ? DefaultTuneSpec() : LoadTuneSpec(spec_path);
  DesignSpec design_spec;
  design_spec.loop_rate_hz = spec.loop_rate_hz;
  design_spec.computation_delay_samples = spec.computation_delay ? 1 : 0;
  const HoverDesign design = DesignHoverControllers(airframe, design_spec);
  nlohmann::json gains = GainsJson(design, airframe);
  MergeIntoExisting(output_path, gains);  // the warm start is then the file's own pid
  const std::optional<std::vector<PidAxisGains>> pid = PidGainsFromJson(gains, spec.integral ? "pid" : "pd");
  const double pid_ratio = pid ? CostRatioToLqr(airframe, spec, *pid) : std::nan("");
  const TuneResult result = TunePid(airframe, spec, pid, progress);  // throws before anything is written
  AddTunedController(gains, result, spec);
  // The margins gains.json gives every controller: the nominal flight loop (all
  // rotors' lags, the coupled linearisation), loop at a time.
  std::vector<AxisGains> flight_gains;
  for (const AxisResult& axis : design.pid.axes) {
    AxisGains g = axis.design.gains;
    for (std::size_t a = 0; a < result.axis_names.size(); ++a) {
      if (result.axis_names[a] != axis.axis) continue;
      g = {result.gains[a].kp, result.gains[a].ki, result.gains[a].kd, result.gains[a].derivative_filter_rad_s};
    }
    flight_gains.push_back(g);
  }
  const PidAxesController tuned = PidAxesWithGains(design, flight_gains);
  gains["controllers"]["pid_tuned"]["margins"] = FlightLoopMarginsJson(tuned.analysis, design);
  if (spec.margins.enabled) {
    const double keep = 1 - spec.margins.verify_tolerance;
    const DiskMarginRequirement floor = DiskMarginForFloors(
        spec.margins.min_disk_margin, spec.margins.min_gain_margin_db, spec.margins.min_phase_margin_deg);
    const MarginFloors floors{spec.margins.min_phase_margin_deg * keep, spec.margins.min_gain_margin_db * keep,
                              floor.alpha * keep};
    const std::string shortfall = MarginShortfall(tuned.analysis, floors);
    if (!shortfall.empty()) {
      throw NumericalError("tune_infeasible", "margins.flight_loop",
                           "the tuned PID meets the floors on the per-axis samples but not on the "
                           "nominal coupled flight loop: " + shortfall);
    }
  }
  gains["controllers"]["pid_tuned"]["design"]["pole_placement_cost_ratio_to_lqr"] =
      std::isfinite(pid_ratio) ? nlohmann::json(pid_ratio) : nlohmann::json(nullptr);
  WriteFileAtomic(output_path, gains.dump(2) + "\n");

  char line[256];
  summary << "hoverlab tune: " << airframe.name << ", " << result.sample_labels.size()
          << " plant samples, aggregate " << result.aggregate << "\n";
  std::snprintf(line, sizeof line,
                "  J_tuned/J_LQR %.6f   J_pid(pole placement)/J_LQR %.6f   warm start %.6f (%s)\n",
                result.cost_ratio_to_lqr, pid_ratio, result.warm_start_cost_ratio,
                result.warm_start_source.c_str());
  summary << line;
  for (std::size_t a = 0; a < result.gains.size(); ++a) {
    std::snprintf(line, sizeof line, "  %-5s kp %.6g  ki %.6g  kd %.6g  filter %.4g rad/s\n",
                  result.axis_names[a].c_str(), result.gains[a].kp, result.gains[a].ki,
                  result.gains[a].kd, result.gains[a].derivative_filter_rad_s);
    summary << line;
  }
  std::snprintf(line, sizeof line,
                "  Ipopt: %s, %d iterations, %.3f s inside Ipopt (%.3f s in model evaluations), "
                "%.3f s around it\n",
                result.ipopt_status.c_str(), result.iterations, result.timing.inside_ipopt_s,
                result.timing.evaluations_s, result.timing.setup_s + result.timing.after_s);
  summary << line;
  if (spec.margins.enabled) {
    const WorstMargins worst = WorstOf(result.margin_checks);
    std::snprintf(line, sizeof line,
                  "  floor: disk margin %.6g (%s); exact, worst over axes and samples: disk margin %.4f, "
                  "phase margin %.2f deg, gain margin %.2f dB\n",
                  result.margin_floor, result.margin_floor_key.c_str(), worst.disk, worst.phase_deg,
                  worst.gain_db);
    summary << line;
  }
  for (const std::string& name : result.active_constraints) summary << "  active: " << name << "\n";
  for (const std::string& d : result.diagnostics) summary << "  note: " << d << "\n";
  return result;
}

LqrTuneResult TuneLqrGainsFile(const std::string& airframe_path, const std::string& spec_path,
                               const std::string& output_path, std::ostream& summary,
                               const TuneProgress& progress) {
  const model::Airframe airframe = model::LoadAirframe(airframe_path);
  const TuneSpec spec = spec_path.empty() ? DefaultTuneSpec() : LoadTuneSpec(spec_path);
  if (!spec.margins.enabled) {  // before the design: a refusal costs nothing
    throw InputError(spec_path.empty() ? "(default tune spec)" : spec_path, 0, "margins.enabled",
                     "--controller lqr tunes the LQR weights against margin floors: set [margins] enabled = true "
                     "(without floors the default weights are the optimum)");
  }
  DesignSpec design_spec;
  design_spec.loop_rate_hz = spec.loop_rate_hz;
  design_spec.computation_delay_samples = spec.computation_delay ? 1 : 0;
  const HoverDesign design = DesignHoverControllers(airframe, design_spec);
  nlohmann::json gains = GainsJson(design, airframe);
  MergeIntoExisting(output_path, gains);
  const LqrTuneResult result = TuneLqrWeights(airframe, design, spec, progress);  // throws before writing
  AddTunedLqr(gains, result, design, spec);
  WriteFileAtomic(output_path, gains.dump(2) + "\n");

  char line[256];
  summary << "hoverlab tune --controller lqr: " << airframe.name << ", " << result.sample_labels.size()
          << " plant samples, floor: disk margin " << result.margin_floor << " (" << result.margin_floor_key << ")\n";
  std::snprintf(line, sizeof line, "  J/J(default weights) %.6f\n", result.cost_ratio_to_default);
  summary << line;
  for (std::size_t i = 0; i < result.variable_names.size(); ++i) {
    std::snprintf(line, sizeof line, "  %-24s x %.6g (log-scale %+.5f)\n", result.variable_names[i].c_str(),
                  std::exp(result.log_scale(static_cast<Eigen::Index>(i))),
                  result.log_scale(static_cast<Eigen::Index>(i)));
    summary << line;
  }
  const WorstMargins worst = WorstOf(result.margin_checks);
  std::snprintf(line, sizeof line,
                "  exact, worst over inputs and samples: disk margin %.4f, phase margin %.2f deg, gain margin %.2f dB\n",
                worst.disk, worst.phase_deg, worst.gain_db);
  summary << line;
  std::snprintf(line, sizeof line, "  Ipopt: %s, %d iterations, %d DLQR evaluations, %.3f s\n",
                result.ipopt_status.c_str(), result.iterations, result.evaluations, result.timing.total_s);
  summary << line;
  for (const std::string& name : result.active_constraints) summary << "  active: " << name << "\n";
  return result;
}

}  // namespace hoverlab::cli
