// Which controller to fly: the validation's controllers ranked by safety
// first, then performance, and one sentence that says why.
//
// Keys, compared in this order; the first on which two controllers differ
// orders them:
//  1. crashes in the nominal scenarios (fault demonstrations apart), fewer
//     first. A controller with any is not safe to fly and is never named.
//  2. the Monte Carlo recovered rate, the lowest over the Monte Carlos that
//     ran, higher first; compared exactly, since every controller meets the
//     same vehicles (monte_carlo.h): a difference is a vehicle one brought
//     back and the other did not. Absent without a Monte Carlo.
//  3. the disk margins of gains.json: the worst loop at a time (smallest over
//     the virtual inputs) and the simultaneous one. A controller with both at
//     or above RankingOptions::disk_margin_floor ranks before one without;
//     below the floor (or not stated) the larger of the two smaller margins
//     first. Above the floor margins do not order: margin beyond the
//     requirement is no reason to fly a slower controller. Absent when no
//     controller states margins.
//  4. performance, the sum of the controller's places (1 = best, equal
//     values share a place) on four criteria over the nominal scenarios:
//     worst settling time of a stepped output (a step that never settles is
//     worst), worst overshoot, tracking (geometric mean over scenario and
//     output of IAE divided by the smallest IAE of any controller there),
//     and the largest rms_motor_deviation_hf (metrics.h). Smaller first.
// Controllers equal on every key tie. The ranking names a controller to fly
// only when the first is safe and does not tie with the second.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "validate/validation.h"

namespace hoverlab::validate {

// What the ranking reads about one controller.
struct ControllerEvidence {
  std::string controller;
  // Nominal scenarios.
  int scenario_runs = 0, scenario_crashes = 0;
  std::vector<std::string> crashed_scenarios;  // names
  // The Monte Carlo with the lowest recovered rate (runs = 0: none ran).
  std::string monte_carlo_scenario;
  int monte_carlo_runs = 0, monte_carlo_recovered = 0, monte_carlo_crashes = 0;
  // From gains.json; empty when the file states none.
  std::optional<double> loop_disk_margin;  // smallest over the virtual inputs
  std::string loop_disk_margin_input;      // where it is smallest
  std::optional<double> simultaneous_disk_margin;
  // Performance over the nominal scenarios; null when nothing to measure
  // (no stepped output; no IAE; no motor trace).
  std::optional<double> settling_time_s;  // +infinity: a step never settled
  std::optional<double> overshoot_pct;
  std::optional<double> tracking_iae_ratio;  // 1 = smallest IAE everywhere
  std::optional<double> rms_motor_deviation_hf;

  bool has_monte_carlo() const { return monte_carlo_runs > 0; }
  double recovered_rate() const;  // 0 without a Monte Carlo
};

struct RankingOptions {
  // Disk margin a safe controller must keep, loop at a time and
  // simultaneous: the default LQR's floor (docs/design-spec.md).
  double disk_margin_floor = 0.6;
};

enum class RankingKey {
  kScenarioCrashes,
  kMonteCarloRecovered,
  kDiskMargin,
  kPerformance,
  kTie,             // the first two are equal on every key
  kOnlyController,  // nothing to compare with
  kNoneSafe,        // every controller crashed in a nominal scenario
};
std::string RankingKeyName(RankingKey key);  // snake_case, for metrics.json

struct RankedController {
  ControllerEvidence evidence;
  int place = 0;  // 1-based; controllers that tie share a place
  bool eligible = false;  // no crash in the nominal scenarios: only such a controller can be named
  bool meets_margin_floor = false;
  std::vector<int> performance_places;  // settling, overshoot, tracking, motor
  int performance_score = 0;            // their sum
};

struct Ranking {
  std::vector<RankedController> order;  // best first
  std::optional<std::string> fly;       // the controller to fly, if the ranking names one
  std::vector<std::string> tied;        // the controllers tied at the top (two or more), else empty
  RankingKey deciding_key = RankingKey::kOnlyController;  // what puts the first ahead of the second
  double disk_margin_floor = 0;
  bool margins_compared = false, monte_carlo_compared = false;
  std::string reason;    // the deciding comparison, with its numbers
  std::string sentence;  // "Fly lqr: ..." / "Fly lqr or pid: ..." / "Fly none: ..."
};

// The evidence of every controller of the validation, in its controller
// order. gains is the gains.json as read (margins under
// controllers.NAME.margins); null or without margins gives no margins.
std::vector<ControllerEvidence> GatherEvidence(const Validation& validation, const nlohmann::json& gains);

// Ranks the controllers by the keys above. Empty evidence gives an empty
// ranking whose sentence says there is nothing to fly.
Ranking RankControllers(std::vector<ControllerEvidence> evidence, const RankingOptions& options = {});

// metrics.json's "verdict": {"fly" (name or null), "tied", "deciding_key",
// "reason", "sentence", "disk_margin_floor", "ranking": [{"controller",
// "place", "eligible", "scenario_runs", "scenario_crashes",
// "crashed_scenarios", "monte_carlo" ({"scenario", "runs", "recovered",
// "recovered_rate", "crashes", "ci95": {"recovered_rate": [lo, hi]}, the 95 %
// Wilson interval of validate/binomial_interval.h} or null), "loop_disk_margin",
// "loop_disk_margin_input", "simultaneous_disk_margin", "meets_margin_floor",
// "settling_time_s" (null also when a step never settled: "every_step_settled"
// false), "overshoot_pct", "tracking_iae_ratio", "rms_motor_deviation_hf",
// "performance_places", "performance_score"}]}.
nlohmann::json RankingJson(const Ranking& ranking);

}  // namespace hoverlab::validate
