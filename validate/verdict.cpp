#include "validate/verdict.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "validate/binomial_interval.h"
#include "validate/evaluate.h"

namespace hoverlab::validate {
namespace {

using nlohmann::json;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

std::string Fmt(double v, int digits = 3) {
  if (std::isinf(v)) return "never";
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

// A percentage that never reads 100 when a run was lost: one decimal, more
// when needed (2999 of 3000 is 99.97 %, not 100.0 %).
std::string RateText(int recovered, int runs) {
  const double percent = runs > 0 ? 100.0 * recovered / runs : 0.0;
  char buffer[48];
  for (int decimals = 1; decimals <= 6; ++decimals) {
    std::snprintf(buffer, sizeof buffer, "%.*f", decimals, percent);
    if (recovered == runs || std::string(buffer).rfind("100", 0) != 0) break;
  }
  return std::string(buffer) + " %";
}

std::string Join(const std::vector<std::string>& items, const std::string& separator = ", ") {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? separator : "") + items[i];
  return out;
}

bool SameValue(double a, double b) {
  if (a == b) return true;  // also both infinite
  if (std::isinf(a) || std::isinf(b)) return false;
  return std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b));
}

// --- Evidence -------------------------------------------------------------

void AddCrashes(const Validation& v, ControllerEvidence& e) {
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.expect_crash) continue;
    for (const ControllerRun& r : s.runs) {
      if (r.controller != e.controller) continue;
      ++e.scenario_runs;
      if (r.run.diverged) {
        ++e.scenario_crashes;
        e.crashed_scenarios.push_back(s.scenario.name);
      }
    }
  }
}

// The Monte Carlo with the lowest recovered rate.
void AddMonteCarlo(const Validation& v, ControllerEvidence& e) {
  for (const MonteCarloResult& mc : v.monte_carlo) {
    const auto it = std::find(mc.controllers.begin(), mc.controllers.end(), e.controller);
    if (it == mc.controllers.end() || mc.runs == 0) continue;
    const std::size_t c = static_cast<std::size_t>(it - mc.controllers.begin());
    const int recovered = c < mc.per_controller.size() ? mc.per_controller[c].successes : 0;
    const int runs = mc.runs;
    const bool worse = !e.has_monte_carlo() ||
                       static_cast<double>(recovered) / runs < e.recovered_rate();
    if (!worse) continue;
    e.monte_carlo_scenario = mc.scenario;
    e.monte_carlo_runs = runs;
    e.monte_carlo_recovered = recovered;
    e.monte_carlo_crashes = CrashCount(mc, c);
  }
}

// {"recovered_rate": [lo, hi]}: the 95 % Wilson interval of the recovered count.
json RecoveredInterval(const ControllerEvidence& e) {
  const RateInterval ci = WilsonInterval(e.monte_carlo_recovered, e.monte_carlo_runs);
  return {{"recovered_rate", json::array({ci.lo, ci.hi})}};
}

void AddMargins(const json& gains, ControllerEvidence& e) {
  if (!gains.is_object() || !gains.contains("controllers") || !gains["controllers"].is_object()) return;
  const json& controllers = gains["controllers"];
  if (!controllers.contains(e.controller) || !controllers[e.controller].contains("margins")) return;
  const json& margins = controllers[e.controller]["margins"];
  if (!margins.is_object()) return;
  for (const char* input : {"thrust", "tau_x", "tau_y", "tau_z"}) {
    if (!margins.contains(input) || !margins[input].is_object()) continue;
    const json& dm = margins[input].value("disk_margin", json());
    if (!dm.is_number()) continue;
    const double value = dm.get<double>();
    if (!e.loop_disk_margin || value < *e.loop_disk_margin) {
      e.loop_disk_margin = value;
      e.loop_disk_margin_input = input;
    }
  }
  if (margins.contains("simultaneous") && margins["simultaneous"].is_object()) {
    const json& dm = margins["simultaneous"].value("disk_margin", json());
    if (dm.is_number()) e.simultaneous_disk_margin = dm.get<double>();
  }
}

// Settling, overshoot and the motor criterion of one controller.
void AddPerformance(const Validation& v, ControllerEvidence& e) {
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.expect_crash) continue;
    for (const ControllerRun& r : s.runs) {
      if (r.controller != e.controller) continue;
      for (const std::string& output : s.scenario.outputs) {
        const auto it = r.metrics.find(output);
        if (it == r.metrics.end()) continue;
        const OutputMetrics& m = it->second;
        if (m.step.overshoot_pct) {  // a stepped output
          e.overshoot_pct = std::max(e.overshoot_pct.value_or(0.0), *m.step.overshoot_pct);
          e.settling_time_s = std::max(e.settling_time_s.value_or(0.0), m.step.settling_time_s.value_or(kInfinity));
        }
      }
      if (!s.scenario.outputs.empty()) {
        const auto it = r.metrics.find(s.scenario.outputs.front());
        if (it != r.metrics.end() && !r.run.trace.motor.empty()) {
          e.rms_motor_deviation_hf =
              std::max(e.rms_motor_deviation_hf.value_or(0.0), it->second.motor.rms_motor_deviation_hf);
        }
      }
    }
  }
}

// Tracking: per (scenario, output), IAE over the smallest IAE of any
// controller there; the geometric mean of those ratios per controller.
void AddTracking(const Validation& v, std::vector<ControllerEvidence>& evidence) {
  std::map<std::string, double> log_sum;
  std::map<std::string, int> count;
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.expect_crash) continue;
    for (const std::string& output : s.scenario.outputs) {
      double best = kInfinity;
      for (const ControllerRun& r : s.runs) {
        const auto it = r.metrics.find(output);
        if (it != r.metrics.end()) best = std::min(best, it->second.step.iae);
      }
      if (!(best > 0) || std::isinf(best)) continue;  // a row every controller tracks exactly says nothing
      for (const ControllerRun& r : s.runs) {
        const auto it = r.metrics.find(output);
        if (it == r.metrics.end()) continue;
        log_sum[r.controller] += std::log(it->second.step.iae / best);
        ++count[r.controller];
      }
    }
  }
  for (ControllerEvidence& e : evidence) {
    if (count[e.controller] > 0) e.tracking_iae_ratio = std::exp(log_sum[e.controller] / count[e.controller]);
  }
}

// --- Ranking --------------------------------------------------------------

bool MeetsFloor(const ControllerEvidence& e, double floor) {
  return e.loop_disk_margin && e.simultaneous_disk_margin && *e.loop_disk_margin >= floor &&
         *e.simultaneous_disk_margin >= floor;
}

// The smaller of the two margins; -infinity when one is not stated.
double SmallerMargin(const ControllerEvidence& e) {
  if (!e.loop_disk_margin || !e.simultaneous_disk_margin) return -kInfinity;
  return std::min(*e.loop_disk_margin, *e.simultaneous_disk_margin);
}

// Places on one criterion (smaller is better; null is worst).
std::vector<int> Places(const std::vector<std::optional<double>>& values) {
  std::vector<int> places(values.size(), 1);
  for (std::size_t i = 0; i < values.size(); ++i) {
    for (std::size_t j = 0; j < values.size(); ++j) {
      const bool better = values[j] && (!values[i] || (*values[j] < *values[i] && !SameValue(*values[j], *values[i])));
      if (better) ++places[i];
    }
  }
  return places;
}

void ScorePerformance(std::vector<RankedController>& ranked) {
  using Field = std::optional<double> ControllerEvidence::*;
  const Field fields[] = {&ControllerEvidence::settling_time_s, &ControllerEvidence::overshoot_pct,
                          &ControllerEvidence::tracking_iae_ratio, &ControllerEvidence::rms_motor_deviation_hf};
  for (const Field field : fields) {
    std::vector<std::optional<double>> values;
    for (const RankedController& r : ranked) values.push_back(r.evidence.*field);
    const std::vector<int> places = Places(values);
    for (std::size_t i = 0; i < ranked.size(); ++i) {
      ranked[i].performance_places.push_back(places[i]);
      ranked[i].performance_score += places[i];
    }
  }
}

struct Comparison {
  int sign = 0;  // < 0: a ahead, > 0: b ahead, 0: equal on every key
  RankingKey key = RankingKey::kTie;
};

Comparison Compare(const RankedController& a, const RankedController& b, const Ranking& ranking) {
  const auto decide = [](double x, double y, RankingKey key) {  // smaller ahead
    return SameValue(x, y) ? Comparison{} : Comparison{x < y ? -1 : 1, key};
  };
  if (a.evidence.scenario_crashes != b.evidence.scenario_crashes) {
    return {a.evidence.scenario_crashes < b.evidence.scenario_crashes ? -1 : 1, RankingKey::kScenarioCrashes};
  }
  if (ranking.monte_carlo_compared && a.evidence.recovered_rate() != b.evidence.recovered_rate()) {
    return {a.evidence.recovered_rate() > b.evidence.recovered_rate() ? -1 : 1, RankingKey::kMonteCarloRecovered};
  }
  if (ranking.margins_compared) {
    if (a.meets_margin_floor != b.meets_margin_floor) return {a.meets_margin_floor ? -1 : 1, RankingKey::kDiskMargin};
    if (!a.meets_margin_floor) {
      const Comparison c = decide(-SmallerMargin(a.evidence), -SmallerMargin(b.evidence), RankingKey::kDiskMargin);
      if (c.sign != 0) return c;
    }
  }
  return decide(a.performance_score, b.performance_score, RankingKey::kPerformance);
}

// --- Words ----------------------------------------------------------------

std::string ScenarioText(const ControllerEvidence& e) {
  if (e.scenario_crashes == 0) {
    return e.scenario_runs == 1 ? std::string("no crash in its one scenario")
                                : "no crash in " + std::to_string(e.scenario_runs) + " scenarios";
  }
  return "crashed in " + std::to_string(e.scenario_crashes) + " of " + std::to_string(e.scenario_runs) +
         " scenarios (" + Join(e.crashed_scenarios) + ")";
}

std::string MarginText(const ControllerEvidence& e, double floor) {
  if (!e.loop_disk_margin && !e.simultaneous_disk_margin) return "no disk margin in gains.json";
  std::string out = "disk margin ";
  out += e.loop_disk_margin ? Fmt(*e.loop_disk_margin) + " loop at a time (" + e.loop_disk_margin_input + ")"
                            : std::string("not stated loop at a time");
  out += e.simultaneous_disk_margin ? ", " + Fmt(*e.simultaneous_disk_margin) + " simultaneous"
                                    : std::string(", not stated simultaneous");
  if (!MeetsFloor(e, floor)) out += " (not both at the " + Fmt(floor) + " floor)";
  return out;
}

// Safety facts of the first, compared with the second where it helps.
std::string SafetyText(const Ranking& ranking, const ControllerEvidence& x, const ControllerEvidence* y) {
  std::string out = ScenarioText(x);
  if (x.has_monte_carlo()) {
    out += ", " + RateText(x.monte_carlo_recovered, x.monte_carlo_runs) + " of " +
           std::to_string(x.monte_carlo_runs) + " Monte Carlo vehicles recovered (" + x.monte_carlo_scenario + ")";
    if (y && y->has_monte_carlo()) {
      out += " against " + RateText(y->monte_carlo_recovered, y->monte_carlo_runs) + " for " + y->controller;
    }
    if (x.monte_carlo_crashes > 0) out += ", " + std::to_string(x.monte_carlo_crashes) + " of them crashed";
  }
  if (ranking.margins_compared) out += ", " + MarginText(x, ranking.disk_margin_floor);
  return out;
}

std::string ValueText(const std::optional<double>& v, const std::string& unit = "") {
  if (!v) return "—";
  if (std::isinf(*v)) return "never";
  return Fmt(*v) + unit;
}

std::string PerformanceText(const ControllerEvidence& x, const ControllerEvidence& y) {
  std::vector<std::string> parts;
  const auto add = [&parts](const std::string& label, const std::optional<double>& a, const std::optional<double>& b,
                            const std::string& unit, const std::string& tail = "") {
    if (a || b) parts.push_back(label + " " + ValueText(a, unit) + " vs " + ValueText(b, unit) + tail);
  };
  add("worst settling", x.settling_time_s, y.settling_time_s, " s");
  add("worst overshoot", x.overshoot_pct, y.overshoot_pct, " %");
  add("IAE", x.tracking_iae_ratio, y.tracking_iae_ratio, "", " times the best");
  add("high-frequency motor deviation", x.rms_motor_deviation_hf, y.rms_motor_deviation_hf, "");
  return Join(parts);
}

std::string Reason(const Ranking& ranking, const RankedController& first, const RankedController& second) {
  const ControllerEvidence& x = first.evidence;
  const ControllerEvidence& y = second.evidence;
  switch (ranking.deciding_key) {
    case RankingKey::kScenarioCrashes:
      return y.controller + " " + ScenarioText(y);
    case RankingKey::kMonteCarloRecovered: {
      const bool same_runs = x.monte_carlo_scenario == y.monte_carlo_scenario && x.monte_carlo_runs == y.monte_carlo_runs;
      if (same_runs) {
        return y.controller + " brought back " + std::to_string(x.monte_carlo_recovered - y.monte_carlo_recovered) +
               " fewer of the same " + std::to_string(x.monte_carlo_runs) + " vehicles";
      }
      return y.controller + " recovered " + RateText(y.monte_carlo_recovered, y.monte_carlo_runs) + " of " +
             y.monte_carlo_scenario;
    }
    case RankingKey::kDiskMargin:
      return y.controller + "'s " + MarginText(y, ranking.disk_margin_floor);
    case RankingKey::kPerformance:
      return "equal to " + y.controller + " on safety, ahead on performance (" + PerformanceText(x, y) +
             "; places summed " + std::to_string(first.performance_score) + " vs " +
             std::to_string(second.performance_score) + ")";
    case RankingKey::kTie:
      return "performance places summed " + std::to_string(first.performance_score) + " each";
    case RankingKey::kOnlyController:
      return "the only controller flown";
    case RankingKey::kNoneSafe:
      break;
  }
  std::vector<std::string> each;
  for (const RankedController& r : ranking.order) each.push_back(r.evidence.controller + ": " + Join(r.evidence.crashed_scenarios));
  return "every controller crashed in a nominal scenario (" + Join(each, "; ") + ")";
}

std::string Sentence(const Ranking& ranking) {
  if (ranking.order.empty()) return "Fly none: no controller was flown.";
  const RankedController& first = ranking.order.front();
  const RankedController* second = ranking.order.size() > 1 ? &ranking.order[1] : nullptr;
  if (ranking.deciding_key == RankingKey::kNoneSafe) return "Fly none: " + ranking.reason + ".";
  if (ranking.deciding_key == RankingKey::kTie) {
    return "Fly " + Join(ranking.tied, " or ") + ": they tie on every key (" +
           SafetyText(ranking, first.evidence, nullptr) + " each; " + ranking.reason + ").";
  }
  return "Fly " + first.evidence.controller + ": " +
         SafetyText(ranking, first.evidence, second ? &second->evidence : nullptr) + "; " + ranking.reason + ".";
}

json Nullable(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? json(*v) : json(nullptr);
}

}  // namespace

double ControllerEvidence::recovered_rate() const {
  return monte_carlo_runs > 0 ? static_cast<double>(monte_carlo_recovered) / monte_carlo_runs : 0.0;
}

std::string RankingKeyName(RankingKey key) {
  switch (key) {
    case RankingKey::kScenarioCrashes: return "scenario_crashes";
    case RankingKey::kMonteCarloRecovered: return "monte_carlo_recovered_rate";
    case RankingKey::kDiskMargin: return "disk_margin";
    case RankingKey::kPerformance: return "performance";
    case RankingKey::kTie: return "tie";
    case RankingKey::kOnlyController: return "only_controller";
    case RankingKey::kNoneSafe: return "none_safe";
  }
  return "unknown";
}

std::vector<ControllerEvidence> GatherEvidence(const Validation& v, const json& gains) {
  std::vector<ControllerEvidence> out;
  for (const std::string& name : v.controllers) {
    ControllerEvidence e;
    e.controller = name;
    AddCrashes(v, e);
    AddMonteCarlo(v, e);
    AddMargins(gains, e);
    AddPerformance(v, e);
    out.push_back(e);
  }
  AddTracking(v, out);
  return out;
}

Ranking RankControllers(std::vector<ControllerEvidence> evidence, const RankingOptions& options) {
  Ranking ranking;
  ranking.disk_margin_floor = options.disk_margin_floor;
  for (ControllerEvidence& e : evidence) {
    RankedController r;
    r.evidence = std::move(e);
    r.eligible = r.evidence.scenario_crashes == 0;
    r.meets_margin_floor = MeetsFloor(r.evidence, options.disk_margin_floor);
    ranking.margins_compared = ranking.margins_compared || r.evidence.loop_disk_margin.has_value() ||
                               r.evidence.simultaneous_disk_margin.has_value();
    ranking.monte_carlo_compared = ranking.monte_carlo_compared || r.evidence.has_monte_carlo();
    ranking.order.push_back(std::move(r));
  }
  ScorePerformance(ranking.order);
  std::stable_sort(ranking.order.begin(), ranking.order.end(),
                   [&ranking](const RankedController& a, const RankedController& b) {
                     return Compare(a, b, ranking).sign < 0;
                   });
  for (std::size_t i = 0; i < ranking.order.size(); ++i) {
    const bool tie = i > 0 && Compare(ranking.order[i - 1], ranking.order[i], ranking).sign == 0;
    ranking.order[i].place = tie ? ranking.order[i - 1].place : static_cast<int>(i) + 1;
  }
  if (ranking.order.empty()) {
    ranking.deciding_key = RankingKey::kNoneSafe;
    ranking.reason = "no controller was flown";
    ranking.sentence = Sentence(ranking);
    return ranking;
  }
  const RankedController& first = ranking.order.front();
  if (!first.eligible) {
    ranking.deciding_key = RankingKey::kNoneSafe;
  } else if (ranking.order.size() == 1) {
    ranking.deciding_key = RankingKey::kOnlyController;
  } else {
    ranking.deciding_key = Compare(first, ranking.order[1], ranking).key;
  }
  if (ranking.deciding_key == RankingKey::kTie) {
    for (const RankedController& r : ranking.order) {
      if (r.place == 1) ranking.tied.push_back(r.evidence.controller);
    }
  } else if (first.eligible) {
    ranking.fly = first.evidence.controller;
  }
  ranking.reason = Reason(ranking, first, ranking.order.size() > 1 ? ranking.order[1] : first);
  ranking.sentence = Sentence(ranking);
  return ranking;
}

json RankingJson(const Ranking& ranking) {
  json out;
  out["fly"] = ranking.fly ? json(*ranking.fly) : json(nullptr);
  out["tied"] = ranking.tied;
  out["deciding_key"] = RankingKeyName(ranking.deciding_key);
  out["reason"] = ranking.reason;
  out["sentence"] = ranking.sentence;
  out["disk_margin_floor"] = ranking.disk_margin_floor;
  json rows = json::array();
  for (const RankedController& r : ranking.order) {
    const ControllerEvidence& e = r.evidence;
    json row = {{"controller", e.controller},
                {"place", r.place},
                {"eligible", r.eligible},
                {"scenario_runs", e.scenario_runs},
                {"scenario_crashes", e.scenario_crashes},
                {"crashed_scenarios", e.crashed_scenarios},
                {"loop_disk_margin", Nullable(e.loop_disk_margin)},
                {"loop_disk_margin_input", e.loop_disk_margin ? json(e.loop_disk_margin_input) : json(nullptr)},
                {"simultaneous_disk_margin", Nullable(e.simultaneous_disk_margin)},
                {"meets_margin_floor", r.meets_margin_floor},
                {"settling_time_s", Nullable(e.settling_time_s)},
                {"every_step_settled", !(e.settling_time_s && std::isinf(*e.settling_time_s))},
                {"overshoot_pct", Nullable(e.overshoot_pct)},
                {"tracking_iae_ratio", Nullable(e.tracking_iae_ratio)},
                {"rms_motor_deviation_hf", Nullable(e.rms_motor_deviation_hf)},
                {"performance_places", r.performance_places},
                {"performance_score", r.performance_score}};
    row["monte_carlo"] = e.has_monte_carlo()
                             ? json{{"scenario", e.monte_carlo_scenario}, {"runs", e.monte_carlo_runs},
                                    {"recovered", e.monte_carlo_recovered}, {"recovered_rate", e.recovered_rate()},
                                    {"crashes", e.monte_carlo_crashes}, {"ci95", RecoveredInterval(e)}}
                             : json(nullptr);
    rows.push_back(row);
  }
  out["ranking"] = rows;
  return out;
}

}  // namespace hoverlab::validate
