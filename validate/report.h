// The validation report: DIR/report.html (one self-contained file, plots as
// data: URIs), DIR/report.md with its plot images in DIR/plots/,
// DIR/metrics.json and DIR/traces/*.csv.
//
// Everything is written into a fresh sibling directory first and renamed
// into place at the end, so a failure (gnuplot missing, disk full) leaves no
// partial report: DIR is either the old one or the complete new one.
//
// Plots are drawn by gnuplot (pngcairo): per scenario the roll, pitch, yaw,
// altitude and motor commands of every controller overlaid with the
// setpoint; per Monte Carlo the box plots of the main metrics.
//
// How it is made: validate/plots.h draws the figures, report_model.h builds
// the report's content once from the Validation, and one writer per format
// (report_html.cpp, report_markdown.cpp) renders that content.
#pragma once

#include <complex>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model/airframe.h"
#include "validate/validation.h"

namespace hoverlab::validate {

struct ReportInputs {
  const model::Airframe* airframe = nullptr;
  nlohmann::json gains;                         // the gains.json as read (gains, poles, margins)
  std::vector<std::complex<double>> open_loop_poles;  // linear model about hover (with motors)
  std::string open_loop_note;                   // how they were obtained, or why not
  std::string gnuplot = "gnuplot";              // the plotting program
  // Fraction of the plotting done (0..1), called from the writing thread
  // while gnuplot runs; may be empty (then gnuplot runs as before, unpolled).
  std::function<void(double fraction)> progress;
};

// Eigenvalues of the linearised hover model with motor states (linearize/).
// On failure returns none and says why in `note`.
std::vector<std::complex<double>> OpenLoopPoles(const model::Airframe& airframe, std::string& note);

// metrics.json: {"hoverlab_version", "airframe_sha256", "gains_sha256",
//  "crashes": {CONTROLLER: {"scenario_runs", "scenario_crashes", "fault_demonstration_runs",
//   "fault_demonstration_crashes", "monte_carlo": {NAME: {"runs", "crashes"}}, "crashed"}},
//  "scenarios": {NAME: {CONTROLLER: {OUTPUT: {METRIC: value}}}},
//  "monte_carlo"?: {NAME: {"runs", "seed", "threads", "shards", CONTROLLER: {"success_rate",
//   "successes", "settled_rate", "settled", "crashes", "crash_rate",
//   "ci95": {"success_rate", "settled_rate", "crash_rate": [lo, hi]} (the 95 %
//   Wilson interval of each rate's count, validate/binomial_interval.h),
//   "crash_runs", "unrecovered_runs" (the first 100 run indices of each, for
//   --monte-carlo-case),
//   OUTPUT: {METRIC: {count, mean, min, p05, q1, median, q3, p95, max}}}}},
//  "monte_carlo_case"?: {"index", "seed", "scenarios": {NAME: {"draw": {"mass_scale",
//   "inertia_scale", "thrust_coefficient_scale", "drag_coefficient_scale",
//   "time_constant_scale", "extra_delay_s"}, CONTROLLER: {"success", "settled",
//   "crashed"}}}} when the scenarios flew one Monte Carlo vehicle,
//  "verdict": RankingJson (validate/verdict.h) of the controllers, with the
//   margins read from `gains` (the gains.json as read; null: none)}
// Undefined metrics are null.
nlohmann::json MetricsJson(const Validation& validation, const nlohmann::json& gains);

// What a controller did, counted from the divergence flag of its runs: the
// nominal runs of the scenarios (fault demonstrations, expect_crash, apart)
// and each Monte Carlo separately.
struct ControllerVerdict {
  struct MonteCarloCount {
    std::string scenario;
    int runs = 0, crashes = 0, recovered = 0, settled = 0;
  };
  std::string controller;
  int scenario_runs = 0, scenario_crashes = 0;
  std::vector<std::string> crashed_scenarios;        // "NAME (reason)"
  int fault_runs = 0, fault_crashes = 0;             // fault demonstrations
  std::vector<MonteCarloCount> monte_carlo;
  // Any crash outside the fault demonstrations (nominal or Monte Carlo).
  bool crashed() const;
  // The card's badge: "no crash" only when no run of any kind crashed.
  std::string Badge() const;
};
std::vector<ControllerVerdict> ControllerVerdicts(const Validation& validation);

// Plain-language card per controller (also in the report): the crash
// counts of ControllerVerdicts first, then performance. Which controller to
// fly is the ranking's (validate/verdict.h), not these cards'.
std::vector<std::pair<std::string, std::string>> Verdicts(const Validation& validation);

// Which controller is best on each metric, counted over scenarios and
// outputs: "metric -> controller (n of m)" lines, for the summary. A count,
// not a verdict: a controller that crashed may hold the best value of a row.
std::vector<std::string> WinnersByMetric(const Validation& validation);

// Whether the claim of "Investigations in the Control of a Four-Rotor Aerial
// Robot" holds here: LQR settles within 2 s on every axis from pi/4 and
// overshoots less than PD. Empty when the scenario or a
// controller is missing.
std::string RecoveryClaim(const Validation& validation);

// Writes the report files (report.html, report.md, metrics.json, plots/,
// traces/) into the existing directory `dir`. Throws std::runtime_error on
// an I/O or plotting failure.
void WriteReportInto(const ReportInputs& inputs, const Validation& validation, const std::string& dir);

// The report as a directory of its own: `dir` is replaced whole, only if
// hoverlab made it (common/output_paths.h); InputError when it belongs to
// someone else. A failure leaves the previous report as it was.
void WriteReport(const ReportInputs& inputs, const Validation& validation, const std::string& dir);

}  // namespace hoverlab::validate
