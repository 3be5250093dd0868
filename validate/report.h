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
#pragma once

#include <complex>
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
};

// Eigenvalues of the linearised hover model with motor states (linearize/).
// On failure returns none and says why in `note`.
std::vector<std::complex<double>> OpenLoopPoles(const model::Airframe& airframe, std::string& note);

// metrics.json: {"hoverlab_version", "airframe_sha256", "gains_sha256",
//  "scenarios": {NAME: {CONTROLLER: {OUTPUT: {METRIC: value}}}},
//  "monte_carlo"?: {NAME: {"runs", "seed", "threads", CONTROLLER: {"success_rate",
//   "successes", "settled_rate", "settled", OUTPUT: {METRIC: {count, mean, min, p05, q1, median, q3, p95, max}}}}}}
// Undefined metrics are null.
nlohmann::json MetricsJson(const Validation& validation);

// Plain-language verdict per controller (also in the report).
std::vector<std::pair<std::string, std::string>> Verdicts(const Validation& validation);

// Which controller is best on each metric, counted over scenarios and
// outputs: "metric -> controller (n of m)" lines, for the summary.
std::vector<std::string> WinnersByMetric(const Validation& validation);

// Whether seed 001's claim holds here: LQR settles within 2 s on every axis
// from pi/4 and overshoots less than PD. Empty when the scenario or a
// controller is missing.
std::string Seed001Claim(const Validation& validation);

// Writes the report files (report.html, report.md, metrics.json, plots/,
// traces/) into the existing directory `dir`. Throws std::runtime_error on
// an I/O or plotting failure.
void WriteReportInto(const ReportInputs& inputs, const Validation& validation, const std::string& dir);

// The report as a directory of its own: `dir` is replaced whole, only if
// hoverlab made it (model/output_paths.h); InputError when it belongs to
// someone else. A failure leaves the previous report as it was.
void WriteReport(const ReportInputs& inputs, const Validation& validation, const std::string& dir);

}  // namespace hoverlab::validate
