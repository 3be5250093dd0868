#include "validate/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <utility>

#include "linearize/linear_model.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/output_paths.h"
#include "validate/binomial_interval.h"
#include "validate/monte_carlo_partial.h"
#include "validate/plots.h"
#include "validate/report_model.h"
#include "validate/report_text.h"
#include "validate/verdict.h"

namespace hoverlab::validate {
namespace fs = std::filesystem;
namespace {

using nlohmann::json;
using report::Fmt;
using report::MetricRow;
using report::MetricRows;
using report::SuccessRate;

void WriteTrace(const fs::path& path, const RunResult& run) {
  const Trace& t = run.trace;
  std::string out = "t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad,p_rad_s,q_rad_s,r_rad_s,"
                    "sp_x_m,sp_y_m,sp_z_m,sp_roll_rad,sp_pitch_rad,sp_yaw_rad";
  for (int i = 0; i < t.rotor_count; ++i) out += ",motor" + std::to_string(i + 1);
  out += "\n";
  char buffer[64];
  for (std::size_t k = 0; k < t.t.size(); ++k) {
    std::snprintf(buffer, sizeof buffer, "%.6g", t.t[k]);
    out += buffer;
    for (double v : t.state[k]) {
      std::snprintf(buffer, sizeof buffer, ",%.9g", v);
      out += buffer;
    }
    for (double v : t.setpoint[k]) {
      std::snprintf(buffer, sizeof buffer, ",%.9g", v);
      out += buffer;
    }
    for (int i = 0; i < t.rotor_count; ++i) {
      const std::size_t j = k * static_cast<std::size_t>(t.rotor_count) + static_cast<std::size_t>(i);
      std::snprintf(buffer, sizeof buffer, ",%.6g", j < t.motor.size() ? t.motor[j] : NAN);
      out += buffer;
    }
    out += "\n";
  }
  report::WriteText(path, out);
}

// Every run's trace as traces/SCENARIO_CONTROLLER.csv under root.
void WriteTraces(const fs::path& root, const Validation& v) {
  for (const ScenarioOutcome& s : v.scenarios) {
    for (const ControllerRun& r : s.runs) {
      WriteTrace(root / "traces" / report::TraceFileName(s.scenario.name, r.controller), r.run);
    }
  }
}

json Nullable(const std::optional<double>& v) { return v && std::isfinite(*v) ? json(*v) : json(nullptr); }

const ScenarioOutcome* FindOutcome(const Validation& v, const std::string& name) {
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.name == name) return &s;
  }
  return nullptr;
}

const ControllerRun* FindRun(const ScenarioOutcome& s, const std::string& controller) {
  for (const ControllerRun& r : s.runs) {
    if (r.controller == controller) return &r;
  }
  return nullptr;
}

const Scenario* ScenarioOf(const Validation& v, const std::string& name) {
  const ScenarioOutcome* s = FindOutcome(v, name);
  return s ? &s->scenario : nullptr;
}

// [lo, hi] of the Wilson interval of `events` in `runs` (binomial_interval.h).
json Interval(int events, std::size_t runs) {
  if (runs == 0) return json(nullptr);
  const RateInterval ci = WilsonInterval(events, static_cast<long long>(runs));
  return json::array({ci.lo, ci.hi});
}

// {count, mean, min, p05, q1, median, q3, p95, max, max_run} of one metric
// over the runs of controller c where it is defined and finite, from its
// MetricSummary (metric_summary.h: count, mean, min, max and max_run exact,
// the quantiles within the bound "quantiles" states).
json DistributionJson(const MonteCarloResult& mc, std::size_t c, const std::string& output, const std::string& metric) {
  const MetricSummary* summary = nullptr;
  if (c < mc.per_controller.size()) {
    const auto& metrics = mc.per_controller[c].metrics;
    if (const auto o = metrics.find(output); o != metrics.end()) {
      if (const auto m = o->second.find(metric); m != o->second.end()) summary = &m->second;
    }
  }
  const Distribution d = summary ? summary->Summary() : Distribution{};
  json jd = {{"count", d.count}};
  if (d.count > 0) {
    jd["mean"] = d.mean; jd["min"] = d.min; jd["p05"] = d.p05; jd["q1"] = d.q1;
    jd["median"] = d.median; jd["q3"] = d.q3; jd["p95"] = d.p95; jd["max"] = d.max;
    jd["max_run"] = summary->max_run();  // the worst case, for --monte-carlo-case
  }
  return jd;
}

// How exact the distributions are (metric_summary.h).
json QuantileMethodJson() {
  return {{"method", "log-histogram"},
          {"relative_error", MetricSummary::kRelativeError},
          {"zero_below", MetricSummary::kZeroBelow},
          {"exact", json::array({"count", "mean", "min", "max", "max_run"})}};
}

// One Monte Carlo block of metrics.json. Every rate is its count over the
// runs, and carries the 95 % Wilson interval of that count in "ci95".
// crash_runs and unrecovered_runs: the lowest kMaxListedRuns indices.
json MonteCarloJson(const MonteCarloResult& mc, const Scenario* scenario) {
  json j;
  const std::size_t runs = static_cast<std::size_t>(mc.runs);
  j["runs"] = mc.runs;
  j["seed"] = mc.seed;
  j["threads"] = mc.threads;
  j["shards"] = mc.shards;
  j["spreads"] = SpreadsJson(mc.spread);
  j["delay_max_s"] = mc.spread.delay_max_s;
  j["quantiles"] = QuantileMethodJson();
  for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
    json jc;
    int successes = 0;
    jc["success_rate"] = SuccessRate(mc, c, &successes);
    jc["successes"] = successes;
    int settled = 0;
    jc["settled_rate"] = SuccessRate(mc, c, &settled, true);
    jc["settled"] = settled;
    const int crashed = CrashCount(mc, c);
    jc["crashes"] = crashed;
    jc["crash_rate"] = runs == 0 ? 0.0 : static_cast<double>(crashed) / static_cast<double>(runs);
    const ControllerSummary none;
    const ControllerSummary& summary = c < mc.per_controller.size() ? mc.per_controller[c] : none;
    jc["crash_runs"] = summary.crash_runs;
    jc["unrecovered_runs"] = summary.unrecovered_runs;
    jc["ci95"] = {{"success_rate", Interval(successes, runs)},
                  {"settled_rate", Interval(settled, runs)},
                  {"crash_rate", Interval(crashed, runs)}};
    const std::vector<std::string> outputs =
        scenario ? scenario->outputs : std::vector<std::string>{"roll", "pitch", "yaw", "z"};
    for (const std::string& output : outputs) {
      json jo;
      for (const std::string& metric : MetricNames()) jo[metric] = DistributionJson(mc, c, output, metric);
      jc[output] = jo;
    }
    j[mc.controllers[c]] = jc;
  }
  return j;
}

json DrawJson(const MonteCarloDraw& d) {
  return {{"mass_scale", d.mass_scale},
          {"inertia_scale", {d.inertia_scale(0), d.inertia_scale(1), d.inertia_scale(2)}},
          {"thrust_coefficient_scale", d.thrust_coefficient_scale},
          {"drag_coefficient_scale", d.drag_coefficient_scale},
          {"time_constant_scale", d.time_constant_scale},
          {"extra_delay_s", d.extra_delay_s}};
}

// {"index", "seed", "scenarios": {NAME: {"draw", CONTROLLER: {"success",
// "settled", "crashed"}}}}: which Monte Carlo vehicle the scenarios flew and
// the verdicts the Monte Carlo gives that run.
json CaseJson(const Validation& v) {
  const MonteCarloCase& c = *v.monte_carlo_case;
  HOVERLAB_CHECK(c.draws.size() == v.scenarios.size(), "one draw per scenario of the rerun case");
  json scenarios = json::object();
  for (std::size_t s = 0; s < v.scenarios.size(); ++s) {
    const ScenarioOutcome& outcome = v.scenarios[s];
    json js = {{"draw", DrawJson(c.draws[s])}};
    for (const ControllerRun& r : outcome.runs) {
      js[r.controller] = {{"success", RunSucceeded(outcome.scenario, r.metrics)},
                          {"settled", RunSettled(outcome.scenario, r.metrics)},
                          {"crashed", r.run.diverged}};
    }
    scenarios[outcome.scenario.name] = js;
  }
  return {{"index", c.index}, {"seed", c.seed}, {"scenarios", scenarios}};
}

// Worst (largest) value of a metric over the attitude outputs; nullopt if any is undefined.
std::optional<double> WorstAttitude(const ControllerRun& r, const std::string& metric) {
  std::optional<double> worst;
  for (const char* o : {"roll", "pitch", "yaw"}) {
    const auto it = r.metrics.find(o);
    if (it == r.metrics.end()) continue;
    const auto v = MetricValue(it->second, metric);
    if (!v) return std::nullopt;
    worst = worst ? std::max(*worst, *v) : *v;
  }
  return worst;
}

}  // namespace

std::vector<std::complex<double>> OpenLoopPoles(const model::Airframe& airframe, std::string& note) {
  try {
    linearize::LinearizeOptions options;
    options.motors = true;
    const linearize::LinearModel lm = linearize::Linearize(airframe, options);
    Eigen::EigenSolver<Eigen::MatrixXd> solver(lm.A, false);
    std::vector<std::complex<double>> poles;
    for (int i = 0; i < solver.eigenvalues().size(); ++i) poles.push_back(solver.eigenvalues()(i));
    std::sort(poles.begin(), poles.end(), [](const auto& a, const auto& b) {
      return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
    });
    note = "eigenvalues of A of the " + std::to_string(lm.A.rows()) +
           "-state hover model with motor lag (linearize/, virtual inputs)";
    return poles;
  } catch (const InternalError&) {
    throw;  // a bug, not a property of this vehicle: not for the report to absorb
  } catch (const std::exception& e) {
    note = std::string("linear model not available: ") + e.what();
    return {};
  }
}

json MetricsJson(const Validation& v, const json& gains) {
  json out;
  out["hoverlab_version"] = Version();
  out["airframe_sha256"] = v.airframe_sha256;
  out["gains_sha256"] = v.gains_sha256;
  json crashes = json::object();
  for (const ControllerVerdict& c : ControllerVerdicts(v)) {
    json mc = json::object();
    for (const ControllerVerdict::MonteCarloCount& m : c.monte_carlo) mc[m.scenario] = {{"runs", m.runs}, {"crashes", m.crashes}};
    crashes[c.controller] = {{"scenario_runs", c.scenario_runs}, {"scenario_crashes", c.scenario_crashes},
                             {"fault_demonstration_runs", c.fault_runs},
                             {"fault_demonstration_crashes", c.fault_crashes}, {"monte_carlo", mc},
                             {"crashed", c.crashed()}};
  }
  out["crashes"] = crashes;
  json scenarios = json::object();
  for (const ScenarioOutcome& s : v.scenarios) {
    json per_controller = json::object();
    for (const ControllerRun& r : s.runs) {
      json per_output = json::object();
      for (const std::string& output : s.scenario.outputs) {
        json m = json::object();
        const OutputMetrics& om = r.metrics.at(output);
        for (const std::string& metric : MetricNames()) {
          if (metric == "diverged") m[metric] = om.diverged;
          else m[metric] = Nullable(MetricValue(om, metric));
        }
        per_output[output] = m;
      }
      per_controller[r.controller] = per_output;
    }
    scenarios[s.scenario.name] = per_controller;
  }
  out["scenarios"] = scenarios;
  if (!v.monte_carlo.empty()) {
    json mcs = json::object();
    for (const MonteCarloResult& mc : v.monte_carlo) mcs[mc.scenario] = MonteCarloJson(mc, ScenarioOf(v, mc.scenario));
    out["monte_carlo"] = mcs;
  }
  if (v.monte_carlo_case) out["monte_carlo_case"] = CaseJson(v);
  if (v.pil) {
    const PilSummary& p = *v.pil;
    json runs = json::array();
    for (const PilStepCounts& r : p.runs) {
      runs.push_back({{"scenario", r.scenario}, {"controller", r.controller}, {"steps", r.steps},
                      {"median_instructions", r.median}, {"max_instructions", r.max}, {"max_step", r.max_step},
                      {"max_time_s", r.max_time_s}, {"max_over_budget", r.max / p.period_cycles}});
    }
    out["pil"] = {{"target", p.target}, {"numeric", p.numeric}, {"machine", p.machine}, {"image", "pil/pil.elf"},
                  {"flash_bytes", p.flash_bytes}, {"ram_bytes", p.ram_bytes}, {"clock_hz", p.clock_hz},
                  {"loop_rate_hz", p.loop_rate_hz}, {"budget_cycles", p.period_cycles},
                  {"count", "instructions of the core's step per period (hl_step, hl_q15_step or hl_q31_step), "
                            "from QEMU's executed-block log; budget at one cycle per instruction"},
                  {"runs", runs}};
  }
  out["verdict"] = RankingJson(RankControllers(GatherEvidence(v, gains)));
  return out;
}

std::string RecoveryClaim(const Validation& v) {
  const ScenarioOutcome* s = FindOutcome(v, "recovery-45deg");
  if (s == nullptr) return "";
  const ControllerRun* lqr = FindRun(*s, "lqr");
  const ControllerRun* pd = FindRun(*s, "pd");
  if (lqr == nullptr || pd == nullptr) return "";
  const auto settle = WorstAttitude(*lqr, "settling_time_s");
  const auto over_lqr = WorstAttitude(*lqr, "overshoot_pct");
  const auto over_pd = WorstAttitude(*pd, "overshoot_pct");
  std::string out = "\"Four-Rotor Aerial Robot\" claims LQR settles in under 2 s from π/4 with less overshoot than PD. Here: ";
  if (lqr->run.diverged) return out + "LQR crashed (" + lqr->run.divergence_reason + "), so the claim does not hold.";
  if (!settle) return out + "LQR did not settle within the 5 s run on every axis, so the claim does not hold.";
  out += "LQR settles (2 % band, worst of roll/pitch/yaw) in " + Fmt(*settle, 3) + " s";
  out += *settle < 2.0 ? " (under 2 s: holds)" : " (not under 2 s: does not hold)";
  if (over_lqr && over_pd) {
    out += "; worst overshoot LQR " + Fmt(*over_lqr, 3) + " % vs PD " + Fmt(*over_pd, 3) + " %";
    out += *over_lqr < *over_pd ? " (less: holds)." : " (not less: does not hold).";
  } else {
    out += ".";
  }
  return out;
}

std::vector<std::string> WinnersByMetric(const Validation& v) {
  std::map<std::string, std::map<std::string, int>> wins;  // metric -> controller -> count
  std::map<std::string, int> rows;
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.expect_crash) continue;
    for (const MetricRow& row : MetricRows(s)) {
      bool any = false;
      for (std::size_t i = 0; i < row.best.size(); ++i) {
        if (row.best[i]) {
          wins[row.metric][s.runs[i].controller]++;
          any = true;
        }
      }
      if (any) rows[row.metric]++;
    }
  }
  std::vector<std::string> out;
  for (const std::string& metric : MetricNames()) {
    if (!rows.count(metric)) continue;
    std::string line = metric + ": ";
    std::vector<std::pair<int, std::string>> ranked;
    for (const auto& [controller, n] : wins[metric]) ranked.emplace_back(-n, controller);
    std::sort(ranked.begin(), ranked.end());
    for (std::size_t i = 0; i < ranked.size(); ++i) {
      line += (i ? ", " : "") + ranked[i].second + " " + std::to_string(-ranked[i].first);
    }
    out.push_back(line + " (best of " + std::to_string(rows[metric]) + " rows)");
  }
  return out;
}

bool ControllerVerdict::crashed() const {
  if (scenario_crashes > 0) return true;
  for (const MonteCarloCount& mc : monte_carlo) {
    if (mc.crashes > 0) return true;
  }
  return false;
}

std::string ControllerVerdict::Badge() const {
  if (crashed()) {
    std::string parts;
    if (scenario_crashes > 0) {
      parts = std::to_string(scenario_crashes) + " of " + std::to_string(scenario_runs) + " scenarios";
    }
    for (const MonteCarloCount& mc : monte_carlo) {
      if (mc.crashes == 0) continue;
      parts += (parts.empty() ? "" : ", ") + std::to_string(mc.crashes) + " of " + std::to_string(mc.runs) +
               " Monte Carlo runs";
    }
    return "crashed: " + parts;
  }
  if (fault_crashes > 0) return "crashed only in the fault demonstration";
  return "no crash";
}

std::vector<ControllerVerdict> ControllerVerdicts(const Validation& v) {
  std::vector<ControllerVerdict> out;
  for (const std::string& name : v.controllers) {
    ControllerVerdict c;
    c.controller = name;
    for (const ScenarioOutcome& s : v.scenarios) {
      const ControllerRun* r = FindRun(s, name);
      if (r == nullptr) continue;
      if (s.scenario.expect_crash) {
        ++c.fault_runs;
        if (r->run.diverged) ++c.fault_crashes;
        continue;
      }
      ++c.scenario_runs;
      if (r->run.diverged) {
        ++c.scenario_crashes;
        c.crashed_scenarios.push_back(s.scenario.name + " (" + r->run.divergence_reason + ")");
      }
    }
    for (const MonteCarloResult& mc : v.monte_carlo) {
      const auto it = std::find(mc.controllers.begin(), mc.controllers.end(), name);
      if (it == mc.controllers.end()) continue;
      const std::size_t ci = static_cast<std::size_t>(it - mc.controllers.begin());
      ControllerVerdict::MonteCarloCount count;
      count.scenario = mc.scenario;
      count.runs = mc.runs;
      count.crashes = CrashCount(mc, ci);
      SuccessRate(mc, ci, &count.recovered);
      SuccessRate(mc, ci, &count.settled, true);
      c.monte_carlo.push_back(count);
    }
    out.push_back(c);
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> Verdicts(const Validation& v) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const ControllerVerdict& c : ControllerVerdicts(v)) {
    const std::string& name = c.controller;
    std::string text;
    if (c.scenario_crashes == 0) {
      text = c.scenario_runs == 1 ? std::string("Flew its one scenario without a crash.")
                                  : "Flew all " + std::to_string(c.scenario_runs) + " scenarios without a crash.";
    } else {
      text = "Crashed in " + std::to_string(c.scenario_crashes) + " of " + std::to_string(c.scenario_runs) +
             " scenarios: ";
      for (std::size_t i = 0; i < c.crashed_scenarios.size(); ++i) text += (i ? "; " : "") + c.crashed_scenarios[i];
      text += ". Do not fly it as it is.";
    }
    if (c.fault_runs > 0) {
      text += " Fault demonstrations: crashed in " + std::to_string(c.fault_crashes) + " of " +
              std::to_string(c.fault_runs) + " (expected; not counted above).";
    }
    for (const ControllerVerdict::MonteCarloCount& mc : c.monte_carlo) {
      text += " Monte Carlo " + mc.scenario + ": " + std::to_string(mc.crashes) + " of " + std::to_string(mc.runs) +
              " perturbed vehicles crashed; " + std::to_string(mc.recovered) + " recovered (" +
              Fmt(100.0 * mc.recovered / std::max(1, mc.runs), 4) + " %), " + std::to_string(mc.settled) +
              " settled inside 2 % of the step.";
    }
    if (const ScenarioOutcome* s = FindOutcome(v, "recovery-45deg")) {
      if (const ControllerRun* r = FindRun(*s, name); r && !r->run.diverged) {
        const auto settle = WorstAttitude(*r, "settling_time_s");
        const auto over = WorstAttitude(*r, "overshoot_pct");
        text += v.monte_carlo_case ? " From π/4 (Monte Carlo vehicle " + std::to_string(v.monte_carlo_case->index) + ") it "
                                   : std::string(" From π/4 (nominal vehicle) it ");
        text += settle ? "settles in " + Fmt(*settle, 3) + " s" : std::string("does not settle within the run");
        if (over) text += " with " + Fmt(*over, 3) + " % worst overshoot";
        text += ".";
      }
    }
    if (const ScenarioOutcome* s = FindOutcome(v, "hover-noise")) {
      if (const ControllerRun* r = FindRun(*s, name); r && !r->run.diverged) {
        const auto it = r->metrics.find("roll");
        if (it != r->metrics.end()) {
          const MotorMetrics& motor = it->second.motor;
          text += " With sensor noise (hover-noise) its motor commands deviate from trim by RMS " +
                  (motor.rms_motor_deviation ? Fmt(*motor.rms_motor_deviation, 3) : std::string("—")) + " (RMS " +
                  Fmt(motor.rms_motor_deviation_hf, 3) + " above " + Fmt(MotorMetricOptions{}.high_pass_corner_hz, 3) +
                  " Hz; the command's own RMS " + Fmt(motor.rms_motor_command, 3) + " is the hover level), saturated " +
                  Fmt(100 * motor.saturation_fraction, 3) + " % of the time.";
        }
      }
    }
    out.emplace_back(name, text);
  }
  return out;
}

void WriteReportInto(const ReportInputs& inputs, const Validation& v, const std::string& dir) {
  const fs::path root(dir);
  fs::create_directories(root / "traces");
  fs::create_directories(root / "plots");
  WriteTraces(root, v);
  const report::ReportFigures figures = report::DrawFigures(v, root, inputs.gnuplot, inputs.progress);
  // Plot scripts and their data stay beside the images (reproducible with gnuplot).
  report::WriteText(root / "metrics.json", MetricsJson(v, inputs.gains).dump(2) + "\n");
  const report::ReportModel model = report::BuildReportModel(inputs, v, figures);
  report::WriteText(root / "report.html", report::ReportHtml(model, root));
  report::WriteText(root / "report.md", report::ReportMarkdown(model));
}

void WriteReport(const ReportInputs& inputs, const Validation& v, const std::string& dir) {
  OutputDirectory out(dir, "--report", "report");
  WriteReportInto(inputs, v, out.staging().string());
  out.Commit();
}

}  // namespace hoverlab::validate
