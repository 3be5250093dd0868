// The validation report as data: what report.html and report.md show, in the
// order they show it, built once from the Validation (BuildReportModel) and
// rendered by one writer per format (ReportHtml, ReportMarkdown). Numbers are
// formatted here, once, so both formats print the same digits; the wording
// and the markup are the writers'.
//
// Internal to the report (validate/report.h is the public interface).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "model/airframe.h"
#include "validate/plots.h"
#include "validate/report.h"
#include "validate/validation.h"

namespace hoverlab::validate::report {

// A row of a scenario's metrics table: (output or "all", metric), one value
// per controller run, and which of them is the best (smallest) of the row.
// best is all false unless two or more values are defined and not all equal.
struct MetricRow {
  std::string output, metric;
  std::vector<std::optional<double>> values;  // per controller
  std::vector<bool> best;
};
// Per-output metrics first (scenario outputs in order), then the metrics
// shared by all outputs under "all"; rows with no defined value are left out.
std::vector<MetricRow> MetricRows(const ScenarioOutcome& outcome);

// Fraction of the Monte Carlo runs controller c recovered (with settled:
// ended inside the 2 % band); the count in *successes when given.
double SuccessRate(const MonteCarloResult& mc, std::size_t c, int* successes = nullptr, bool settled = false);

struct Figure {
  std::string alt;   // what it shows, for the HTML alt text and the Markdown link
  std::string file;  // relative to the report root
};

// A controller named in a table header, with its colour.
struct ControllerHeading {
  std::string name, colour;
};

struct ReportModel {
  struct Header {
    std::string airframe_name, numeric, loop_rate_hz, version, airframe_sha256, gains_sha256;
  };
  // The ranking (validate/verdict.h) as a table, with the sentence naming
  // the controller to fly and how the ranking orders.
  struct RankingTable {
    std::string sentence, how;
    std::vector<std::string> head;
    std::vector<std::vector<std::string>> rows;
  };
  struct Card {
    std::string controller, colour, kind, badge, text;  // kind: ok, fail or expected
  };
  struct Winner {
    std::string metric, counts;  // a line of WinnersByMetric, split at its colon
  };
  struct VerdictSection {
    RankingTable ranking;
    std::vector<Card> cards;
    std::string claim;  // empty: none
    std::vector<Winner> winners;
    std::vector<std::string> notes;
  };
  struct HoverTrimFacts {
    std::string speed_rad_s, speed_rpm, throttle_pct, thrust_to_weight;
  };
  struct AirframeFacts {
    std::string name, mass_kg, inertia_source;
    std::string inertia_kg_m2[3];  // Ixx, Iyy, Izz
    int rotors = 0;
    std::optional<HoverTrimFacts> trim;  // none: trim_error says why
    std::string trim_error;
    std::vector<model::Warning> warnings;
  };
  struct AirframeSection {
    std::optional<AirframeFacts> airframe;  // none when the report has no airframe
    std::string poles_note;
    std::vector<std::string> poles;  // "re ± im j"
  };
  // K or Ki of one controller: rows are the virtual inputs.
  struct GainMatrix {
    std::string controller, field;
    std::vector<std::string> columns;
    std::vector<std::string> row_labels;
    std::vector<std::vector<std::string>> cells;  // per row, as many as gains.json gives
  };
  // One field of gains.json for every controller, flattened to keys.
  struct SideBySideTable {
    std::string title;
    std::vector<std::string> keys;
    std::vector<std::vector<std::string>> cells;  // per key, per controller
  };
  struct ControllersSection {
    std::string gains_path;
    std::vector<GainMatrix> matrices;
    std::vector<ControllerHeading> controllers;  // columns of the side-by-side tables
    std::vector<SideBySideTable> tables;
  };
  struct StepFacts {
    std::string rk4_step_ms;
    int substeps = 0, delay_ticks = 0;
  };
  struct RunNote {
    std::string controller, text;
    bool crashed = false;  // else it survived a fault demonstration
  };
  struct MetricCell {
    std::string text;
    bool best = false, crash = false;
  };
  struct MetricTableRow {
    std::string output, metric, unit;
    std::vector<MetricCell> cells;
  };
  struct ScenarioSection {
    std::string name, description, wiring;  // wiring empty: none
    bool fault_demonstration = false;
    std::optional<StepFacts> step;
    std::vector<RunNote> run_notes;
    Figure figure;
    std::string stride_note;  // empty: every sample plotted
    std::vector<ControllerHeading> controllers;
    std::vector<MetricTableRow> rows;
  };
  struct MonteCarloRow {
    ControllerHeading controller;
    int crashes = 0, recovered = 0, settled = 0;
    std::string recovered_pct, settled_pct, crash_pct;
    // The 95 % Wilson interval of each rate (binomial_interval.h), in
    // percent: "[lo, hi]".
    std::string recovered_ci, settled_ci, crash_ci;
  };
  // One spread a Monte Carlo drew from (MonteCarloSpread) and its source.
  struct SpreadRow {
    std::string parameter, rel_std_pct, source;
  };
  struct MonteCarloSection {
    std::string scenario, wall_time_s, band_pct, delay_max_ms;
    std::vector<SpreadRow> spreads;
    std::size_t runs = 0;
    uint64_t seed = 0;
    int threads = 0, shards = 1;
    std::vector<MonteCarloRow> rows;
    std::optional<Figure> figure;  // none: nothing to plot
  };

  // Processor in the loop: the image and its instruction counts per flight.
  struct PilSection {
    std::string sentence;              // what ran where, flash and RAM
    std::vector<std::string> head;     // table header
    std::vector<std::vector<std::string>> rows;
    std::string note;                  // how the count is made and what the budget means
  };

  Header header;
  std::optional<PilSection> pil;       // none: software in the loop
  VerdictSection verdict;
  AirframeSection airframe;
  ControllersSection controllers;
  std::vector<ScenarioSection> scenarios;
  std::vector<MonteCarloSection> monte_carlo;
};

// The report's content from the validation, the inputs (airframe, gains,
// open-loop poles) and the figures drawn. Solves the hover trim of the
// airframe; a trim that fails is reported in the model, an InternalError is
// rethrown.
ReportModel BuildReportModel(const ReportInputs& inputs, const Validation& validation, const ReportFigures& figures);

// report.html: one self-contained page, the figures read from `root` and
// embedded as data: URIs. std::runtime_error when a figure cannot be read.
std::string ReportHtml(const ReportModel& model, const std::filesystem::path& root);

// report.md: the same content, the figures linked by their relative paths.
std::string ReportMarkdown(const ReportModel& model);

}  // namespace hoverlab::validate::report
