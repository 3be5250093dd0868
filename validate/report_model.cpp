#include "validate/report_model.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "linearize/trim.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "validate/binomial_interval.h"
#include "validate/evaluate.h"
#include "validate/report_text.h"
#include "validate/verdict.h"
#include "model/state_names.h"

namespace hoverlab::validate::report {
namespace {

using nlohmann::json;

const std::set<std::string> kSharedMetrics = {"peak_motor_command", "rms_motor_command", "rms_motor_deviation",
                                              "rms_motor_deviation_hf", "saturation_fraction", "max_tilt_rad",
                                              "diverged"};

std::string UnitOf(const std::string& output, const std::string& metric) {
  const bool angle = output != "z";
  if (metric == "rise_time_s" || metric == "settling_time_s") return "s";
  if (metric == "overshoot_pct") return "%";
  if (metric == "steady_state_error") return angle ? "rad" : "m";
  if (metric == "iae") return angle ? "rad·s" : "m·s";
  if (metric == "ise") return angle ? "rad²·s" : "m²·s";
  if (metric == "max_tilt_rad") return "rad";
  if (metric == "diverged") return "0/1";
  return "0–1";
}

std::string ComplexText(const json& c) {
  if (!c.is_object() || !c.contains("re")) return c.dump();
  const double re = c.value("re", 0.0), im = c.value("im", 0.0);
  std::string out = Fmt(re, 5);
  if (std::abs(im) > 0) out += (im < 0 ? " − " : " + ") + Fmt(std::abs(im), 5) + "j";
  if (c.contains("magnitude")) out += "  (|z| " + Fmt(c.value("magnitude", 0.0), 5) + ")";
  return out;
}

void Flatten(const json& j, const std::string& prefix, std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "units") continue;  // unit strings: the table header says SI
      Flatten(*it, prefix.empty() ? it.key() : prefix + "." + it.key(), out);
    }
  } else if (j.is_array()) {
    if (j.size() <= 4 && std::all_of(j.begin(), j.end(), [](const json& e) { return e.is_number(); })) {
      std::string s;
      for (const json& e : j) s += (s.empty() ? "" : ", ") + Fmt(e.get<double>());
      out.emplace_back(prefix, "[" + s + "]");
    } else {
      for (std::size_t i = 0; i < j.size(); ++i) Flatten(j[i], prefix + "[" + std::to_string(i) + "]", out);
    }
  } else if (j.is_number()) {
    out.emplace_back(prefix, Fmt(j.get<double>()));
  } else if (j.is_boolean()) {
    out.emplace_back(prefix, j.get<bool>() ? "yes" : "no");
  } else if (j.is_string()) {
    out.emplace_back(prefix, j.get<std::string>());
  } else if (j.is_null()) {
    out.emplace_back(prefix, "—");
  }
}

// A side-by-side table (rows = union of keys, in first-seen order) of one
// field of every controller.
struct SideBySide {
  std::vector<std::string> keys;
  std::map<std::string, std::vector<std::string>> cells;  // key -> per controller

  std::vector<std::string>& Row(const std::string& key, std::size_t controllers) {
    if (!cells.count(key)) {
      keys.push_back(key);
      cells[key].assign(controllers, "");
    }
    return cells[key];
  }
};

// The field of gains.json's entry for `controller`; null when absent.
const json* ControllerField(const json& gains, const std::string& controller, const char* field) {
  if (!gains.contains("controllers") || !gains["controllers"].contains(controller)) return nullptr;
  const json& ctl = gains["controllers"][controller];
  return ctl.contains(field) ? &ctl[field] : nullptr;
}

SideBySide FieldSideBySide(const json& gains, const std::vector<std::string>& controllers, const char* field) {
  SideBySide out;
  for (std::size_t c = 0; c < controllers.size(); ++c) {
    const json* node = ControllerField(gains, controllers[c], field);
    if (node == nullptr) continue;
    std::vector<std::pair<std::string, std::string>> flat;
    Flatten(*node, "", flat);
    for (const auto& [key, value] : flat) out.Row(key, controllers.size())[c] = value;
  }
  return out;
}

// Closed-loop eigenvalues as complex text, one row per index.
SideBySide EigenvalueSideBySide(const json& gains, const std::vector<std::string>& controllers) {
  SideBySide out;
  for (std::size_t c = 0; c < controllers.size(); ++c) {
    const json* node = ControllerField(gains, controllers[c], "closed_loop_eigenvalues");
    if (node == nullptr || !node->is_array()) continue;
    for (std::size_t i = 0; i < node->size(); ++i) {
      out.Row("λ" + std::to_string(i + 1), controllers.size())[c] = ComplexText((*node)[i]);
    }
  }
  return out;
}

std::string OptionalText(const std::optional<double>& v, int digits = 3) {
  if (!v) return "—";
  if (std::isinf(*v)) return "never";
  return Fmt(*v, digits);
}

// The ranking as table rows: place, controller, then the keys in ranking order.
std::vector<std::vector<std::string>> RankingRows(const Ranking& ranking) {
  std::vector<std::vector<std::string>> rows;
  for (const RankedController& r : ranking.order) {
    const ControllerEvidence& e = r.evidence;
    std::string mc = "—";
    if (e.has_monte_carlo()) {
      mc = Fmt(100 * e.recovered_rate(), 4) + " % (" + std::to_string(e.monte_carlo_recovered) + " / " +
           std::to_string(e.monte_carlo_runs) + ", " + std::to_string(e.monte_carlo_crashes) + " crashed)";
    }
    rows.push_back({std::to_string(r.place), e.controller, r.eligible ? "yes" : "no",
                    std::to_string(e.scenario_crashes) + " / " + std::to_string(e.scenario_runs), mc,
                    OptionalText(e.loop_disk_margin), OptionalText(e.simultaneous_disk_margin),
                    OptionalText(e.settling_time_s), OptionalText(e.overshoot_pct),
                    OptionalText(e.tracking_iae_ratio), OptionalText(e.rms_motor_deviation_hf),
                    std::to_string(r.performance_score)});
  }
  return rows;
}

// The verdict's head: which controller to fly, the ranking behind it, and how it ranks.
ReportModel::RankingTable BuildRanking(const Ranking& ranking) {
  ReportModel::RankingTable table;
  table.sentence = ranking.sentence;
  table.head = {"place", "controller", "eligible (no scenario crash)", "scenario crashes",
                "Monte Carlo recovered (worst)", "disk margin, loop at a time",
                "disk margin, simultaneous", "worst settling (s)", "worst overshoot (%)",
                "IAE / best IAE", "motor deviation above " +
                    Fmt(MotorMetricOptions{}.high_pass_corner_hz, 3) + " Hz",
                "performance places"};
  table.rows = RankingRows(ranking);
  table.how =
      "Ranked by safety first: crashes in the nominal scenarios (a controller with any is not safe to fly), then the "
      "lowest Monte Carlo recovered rate, then the disk margins of gains.json against the " +
      Fmt(ranking.disk_margin_floor, 3) +
      " floor (above it margins do not order); then performance: the places on worst settling, worst overshoot, "
      "IAE relative to the best, and the high-frequency motor deviation, summed (smaller is better).";
  return table;
}

ReportModel::Header BuildHeader(const Validation& v) {
  return {v.airframe_name, NumericName(v.numeric), Fmt(v.loop_rate_hz), Version(), v.airframe_sha256,
          v.gains_sha256};
}

// Verdicts first: what a user wants to know.
ReportModel::VerdictSection BuildVerdict(const ReportInputs& inputs, const Validation& v) {
  ReportModel::VerdictSection out;
  const auto verdicts = Verdicts(v);
  out.claim = RecoveryClaim(v);
  const auto winners = WinnersByMetric(v);
  out.ranking = BuildRanking(RankControllers(GatherEvidence(v, inputs.gains)));
  const std::vector<ControllerVerdict> counts = ControllerVerdicts(v);
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    const auto& [name, text] = verdicts[i];
    const ControllerVerdict& c = counts[i];
    const char* kind = c.crashed() ? "fail" : c.fault_crashes > 0 ? "expected" : "ok";
    out.cards.push_back({name, ColourOf(name, i), kind, c.Badge(), text});
  }
  for (const std::string& w : winners) {
    const auto colon = w.find(':');
    out.winners.push_back({w.substr(0, colon), w.substr(colon + 2)});
  }
  out.notes = v.notes;
  return out;
}

ReportModel::AirframeFacts BuildAirframeFacts(const model::Airframe& af) {
  ReportModel::AirframeFacts out;
  const Eigen::Matrix3d& I = af.mass.inertia_kg_m2;
  out.name = af.name;
  out.mass_kg = Fmt(af.mass.mass_kg);
  for (int i = 0; i < 3; ++i) out.inertia_kg_m2[i] = Fmt(I(i, i));
  out.inertia_source = af.mass.inertia_source;
  out.rotors = af.rotor_count();
  try {
    const linearize::HoverTrim trim = linearize::SolveHoverTrim(af);
    out.trim = ReportModel::HoverTrimFacts{Fmt(trim.rotor_speed_rad_s.mean()),
                                           Fmt(trim.rotor_speed_rad_s.mean() * 60 / (2 * std::numbers::pi)),
                                           Fmt(100 * trim.throttle.mean(), 3), Fmt(trim.thrust_to_weight, 3)};
  } catch (const InternalError&) {
    throw;  // a bug, not a property of this vehicle: not for the report to absorb
  } catch (const std::exception& e) {
    out.trim_error = e.what();
  }
  out.warnings = af.warnings;
  return out;
}

ReportModel::AirframeSection BuildAirframe(const ReportInputs& inputs) {
  ReportModel::AirframeSection out;
  if (inputs.airframe != nullptr) out.airframe = BuildAirframeFacts(*inputs.airframe);
  out.poles_note = inputs.open_loop_note;
  for (const std::complex<double>& p : inputs.open_loop_poles) {
    out.poles.push_back(Fmt(p.real(), 4) + (std::abs(p.imag()) > 1e-9
                                                ? (p.imag() < 0 ? " − " : " + ") + Fmt(std::abs(p.imag()), 4) + "j"
                                                : ""));
  }
  return out;
}

// State-feedback gains as matrices (rows: virtual inputs; columns: states).
std::vector<ReportModel::GainMatrix> BuildGainMatrices(const json& g, const std::vector<std::string>& controllers) {
  const std::vector<std::string>& kStates = model::RigidBodyStateNames();
  static const char* kInputs[] = {"thrust", "τx", "τy", "τz"};
  std::vector<ReportModel::GainMatrix> out;
  for (const std::string& name : controllers) {
    if (!g.contains("controllers") || !g["controllers"].contains(name)) continue;
    const json& ctl = g["controllers"][name];
    for (const char* field : {"K", "Ki"}) {
      if (!ctl.contains(field) || !ctl[field].is_array() || ctl[field].empty()) continue;
      const json& rows = ctl[field];
      ReportModel::GainMatrix m{name, field, {}, {}, {}};
      for (std::size_t j = 0; j < rows[0].size(); ++j) {
        if (std::string(field) == "K" && j < 12) m.columns.push_back(kStates[j]);
        else if (ctl.contains("integral_outputs") && j < ctl["integral_outputs"].size())
          m.columns.push_back("∫" + ctl["integral_outputs"][j].get<std::string>());
        else m.columns.push_back(std::to_string(j));
      }
      for (std::size_t i = 0; i < rows.size(); ++i) {
        m.row_labels.push_back(i < 4 ? kInputs[i] : "?");
        std::vector<std::string>& cells = m.cells.emplace_back();
        for (const json& e : rows[i]) {
          const double x = e.is_number() ? e.get<double>() : NAN;
          cells.push_back(std::abs(x) < 1e-9 ? "0" : Fmt(x));
        }
      }
      out.push_back(std::move(m));
    }
  }
  return out;
}

ReportModel::ControllersSection BuildControllers(const ReportInputs& inputs, const Validation& v) {
  ReportModel::ControllersSection out;
  out.gains_path = v.gains_path;
  out.matrices = BuildGainMatrices(inputs.gains, v.controllers);
  for (std::size_t c = 0; c < v.controllers.size(); ++c) {
    out.controllers.push_back({v.controllers[c], ColourOf(v.controllers[c], c)});
  }
  const std::pair<const char*, const char*> fields[] = {{"axes", "PD/PID axis gains"},
                                                        {"closed_loop_eigenvalues", "Closed-loop poles"},
                                                        {"margins", "Stability margins"},
                                                        {"design", "Design targets"}};
  for (const auto& [field, title] : fields) {
    SideBySide table = std::string(field) == "closed_loop_eigenvalues"
                           ? EigenvalueSideBySide(inputs.gains, v.controllers)
                           : FieldSideBySide(inputs.gains, v.controllers, field);
    if (table.keys.empty()) continue;
    ReportModel::SideBySideTable& t = out.tables.emplace_back();
    t.title = title;
    t.keys = table.keys;
    for (const std::string& key : table.keys) t.cells.push_back(table.cells[key]);
  }
  return out;
}

// What each run of a scenario did worth a line: a crash, or surviving a
// fault demonstration. Said plainly when the fault did not bring a
// controller down within the run (e.g. a swap of adjacent arms on a + frame
// mixes the axes instead of reversing one; docs/scenarios.md).
std::vector<ReportModel::RunNote> RunNotes(const ScenarioOutcome& s) {
  std::vector<ReportModel::RunNote> out;
  for (const ControllerRun& r : s.runs) {
    if (r.run.diverged) {
      out.push_back({r.controller, r.run.divergence_reason, true});
    } else if (s.scenario.expect_crash) {
      out.push_back({r.controller,
                     r.controller + " did not crash within " + Fmt(s.scenario.duration_s, 3) + " s (max tilt " +
                         Fmt(r.run.max_tilt_rad * 180 / std::numbers::pi, 3) + " deg)",
                     false});
    }
  }
  return out;
}

std::vector<ReportModel::MetricTableRow> MetricTable(const ScenarioOutcome& s) {
  std::vector<ReportModel::MetricTableRow> out;
  for (const MetricRow& row : MetricRows(s)) {
    ReportModel::MetricTableRow& r = out.emplace_back();
    r.output = row.output;
    r.metric = row.metric;
    r.unit = UnitOf(row.output, row.metric);
    for (std::size_t c = 0; c < row.values.size(); ++c) {
      const auto& val = row.values[c];
      std::string text = val ? Fmt(*val) : "—";
      if (row.metric == "diverged" && val) text = *val > 0.5 ? "yes" : "no";
      const bool crash = row.metric == "diverged" && val && *val > 0.5;
      r.cells.push_back({text, row.best[c], crash});
    }
  }
  return out;
}

ReportModel::ScenarioSection BuildScenario(const ScenarioOutcome& s, const ReportFigures& figures) {
  ReportModel::ScenarioSection out;
  out.name = s.scenario.name;
  out.description = s.scenario.description;
  out.wiring = DescribeWiring(s.scenario.effects.motor_wiring);
  out.fault_demonstration = s.scenario.expect_crash;
  if (!s.runs.empty()) {
    const RunResult& r0 = s.runs.front().run;
    out.step = ReportModel::StepFacts{Fmt(r0.loop_period_s / r0.substeps * 1e3), r0.substeps, r0.delay_ticks};
  }
  out.run_notes = RunNotes(s);
  out.figure = {"time histories of " + s.scenario.name, figures.scenario.at(s.scenario.name)};
  if (const std::size_t k = PlotStride(s); k > 1) {
    out.stride_note = "The plot draws every k-th sample (k = " + std::to_string(k) +
                      "); the traces and the metrics use all of them.";
  }
  for (std::size_t c = 0; c < s.runs.size(); ++c) {
    out.controllers.push_back({s.runs[c].controller, ColourOf(s.runs[c].controller, c)});
  }
  out.rows = MetricTable(s);
  return out;
}

// "[lo, hi]" in percent, the 95 % Wilson interval of `events` in `runs`.
std::string IntervalPct(int events, std::size_t runs) {
  if (runs == 0) return "[—]";
  const RateInterval ci = WilsonInterval(events, static_cast<long long>(runs));
  return "[" + Fmt(100 * ci.lo, 4) + ", " + Fmt(100 * ci.hi, 4) + "]";
}

ReportModel::MonteCarloSection BuildMonteCarlo(const Validation& v, const MonteCarloResult& mc,
                                               const ReportFigures& figures) {
  ReportModel::MonteCarloSection out;
  out.scenario = mc.scenario;
  out.runs = static_cast<std::size_t>(mc.runs);
  out.seed = mc.seed;
  out.threads = mc.threads;
  out.shards = mc.shards;
  out.wall_time_s = Fmt(mc.wall_time_s, 3);
  const Scenario* scenario = nullptr;
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.name == mc.scenario) {
      scenario = &s.scenario;
      break;
    }
  }
  out.band_pct = Fmt(100 * (scenario ? scenario->monte_carlo.success_band_fraction : 0.1), 3);
  out.delay_max_ms = Fmt(1e3 * mc.spread.delay_max_s, 3);
  for (int p = 0; p < model::kUncertainParameterCount; ++p) {
    const bool per_rotor = p >= static_cast<int>(model::UncertainParameter::kThrustCoefficient);
    out.spreads.push_back({std::string(model::kUncertaintyKeys[static_cast<std::size_t>(p)]) +
                               (per_rotor ? ", rotor to rotor" : ""),
                           Fmt(100 * RelativeStd(mc.spread, static_cast<model::UncertainParameter>(p)), 3),
                           mc.spread.source[static_cast<std::size_t>(p)]});
  }
  for (int i = 0; i < kRotorCommonCount; ++i) {
    const std::size_t key = static_cast<std::size_t>(model::UncertainParameter::kThrustCoefficient) + i;
    if (mc.spread.rotor_common_rel_std[static_cast<std::size_t>(i)] == 0.0) continue;
    out.spreads.push_back({std::string(model::kUncertaintyKeys[key]) + ", common to all rotors",
                           Fmt(100 * mc.spread.rotor_common_rel_std[static_cast<std::size_t>(i)], 3),
                           mc.spread.rotor_common_source[static_cast<std::size_t>(i)]});
  }
  for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
    ReportModel::MonteCarloRow& row = out.rows.emplace_back();
    row.controller = {mc.controllers[c], ColourOf(mc.controllers[c], c)};
    row.recovered_pct = Fmt(100 * SuccessRate(mc, c, &row.recovered), 4);
    row.settled_pct = Fmt(100 * SuccessRate(mc, c, &row.settled, true), 4);
    row.crashes = CrashCount(mc, c);
    row.crash_pct = Fmt(100.0 * row.crashes / static_cast<double>(std::max(1, mc.runs)), 4);
    row.recovered_ci = IntervalPct(row.recovered, static_cast<std::size_t>(mc.runs));
    row.settled_ci = IntervalPct(row.settled, static_cast<std::size_t>(mc.runs));
    row.crash_ci = IntervalPct(row.crashes, static_cast<std::size_t>(mc.runs));
  }
  if (const auto it = figures.monte_carlo.find(mc.scenario); it != figures.monte_carlo.end()) {
    out.figure = Figure{"Monte Carlo distributions of " + mc.scenario, it->second};
  }
  return out;
}

}  // namespace

std::vector<MetricRow> MetricRows(const ScenarioOutcome& outcome) {
  std::vector<MetricRow> rows;
  const auto add = [&](const std::string& output, const std::string& metric) {
    MetricRow row;
    row.output = kSharedMetrics.count(metric) ? "all" : output;
    row.metric = metric;
    bool any = false;
    for (const ControllerRun& r : outcome.runs) {
      const auto it = r.metrics.find(output);
      std::optional<double> v;
      if (it != r.metrics.end()) v = MetricValue(it->second, metric);
      any = any || v.has_value();
      row.values.push_back(v);
    }
    if (!any) return;
    row.best.assign(row.values.size(), false);
    std::optional<double> best;
    for (const auto& v : row.values) {
      if (v && (!best || *v < *best)) best = v;
    }
    int defined = 0, at_best = 0;
    for (const auto& v : row.values) {
      if (v) ++defined;
      if (v && best && std::abs(*v - *best) <= 1e-9 * std::max(1.0, std::abs(*best))) ++at_best;
    }
    if (best && defined >= 2 && at_best < defined) {
      for (std::size_t i = 0; i < row.values.size(); ++i) {
        const auto& v = row.values[i];
        row.best[i] = v && std::abs(*v - *best) <= 1e-9 * std::max(1.0, std::abs(*best));
      }
    }
    rows.push_back(row);
  };
  for (const std::string& output : outcome.scenario.outputs) {
    for (const std::string& metric : MetricNames()) {
      if (!kSharedMetrics.count(metric)) add(output, metric);
    }
  }
  if (!outcome.scenario.outputs.empty()) {
    for (const std::string& metric : MetricNames()) {
      if (kSharedMetrics.count(metric)) add(outcome.scenario.outputs.front(), metric);
    }
  }
  return rows;
}

double SuccessRate(const MonteCarloResult& mc, std::size_t c, int* successes, bool settled) {
  int ok = 0;
  if (c < mc.per_controller.size()) ok = settled ? mc.per_controller[c].settled : mc.per_controller[c].successes;
  if (successes) *successes = ok;
  return mc.runs == 0 ? 0 : static_cast<double>(ok) / static_cast<double>(mc.runs);
}

namespace {

ReportModel::PilSection BuildPil(const PilSummary& p) {
  ReportModel::PilSection out;
  out.sentence = "Processor in the loop: every controller ran on the Cortex-" +
                 std::string(p.target == "m4f" ? "M4F" : "M0") + " image of these gains (" + p.numeric +
                 ", pil/pil.elf: " + std::to_string(p.flash_bytes) + " B flash, " + std::to_string(p.ram_bytes) +
                 " B RAM, the whole image with its link code) under qemu-system-arm " + p.machine +
                 ", one control period per exchange with the simulation.";
  out.head = {"scenario", "controller", "steps", "median instructions", "max instructions", "max at step (time)",
              "max / budget"};
  for (const PilStepCounts& r : p.runs) {
    out.rows.push_back({r.scenario, r.controller, std::to_string(r.steps), std::to_string(r.median),
                        std::to_string(r.max), std::to_string(r.max_step) + " (" + Fmt(r.max_time_s, 4) + " s)",
                        Fmt(100.0 * r.max / p.period_cycles, 3) + " %"});
  }
  out.note = "Instructions of the core's step per control period (fixed point: the conversion of its input is "
             "the caller's and not counted), counted "
             "from QEMU's log of the blocks it executed, over the whole flight after arming. Budget: one loop "
             "period at " + Fmt(p.clock_hz / 1e6, 4) + " MHz and " + Fmt(p.loop_rate_hz, 4) + " Hz, " +
             Fmt(p.period_cycles, 6) + " cycles, at one cycle per instruction: a lower bound on the cycles "
             "(docs/firmware.md prices the instructions with the TRM's timings).";
  return out;
}

}  // namespace

ReportModel BuildReportModel(const ReportInputs& inputs, const Validation& v, const ReportFigures& figures) {
  ReportModel model;
  model.header = BuildHeader(v);
  if (v.pil) model.pil = BuildPil(*v.pil);
  model.verdict = BuildVerdict(inputs, v);
  model.airframe = BuildAirframe(inputs);
  model.controllers = BuildControllers(inputs, v);
  for (const ScenarioOutcome& s : v.scenarios) model.scenarios.push_back(BuildScenario(s, figures));
  for (const MonteCarloResult& mc : v.monte_carlo) model.monte_carlo.push_back(BuildMonteCarlo(v, mc, figures));
  return model;
}

}  // namespace hoverlab::validate::report
