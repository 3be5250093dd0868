// The validation stage as a library call: every selected scenario flown by
// every controller of a gains file, optionally a Monte Carlo per scenario,
// with the metrics of validate/evaluate.h. `hoverlab validate` and
// `hoverlab run` call RunValidation and then WriteReport (report.h).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "model/airframe.h"
#include "validate/evaluate.h"
#include "validate/monte_carlo.h"
#include "validate/scenario.h"
#include "validate/sil_controller.h"
#include "validate/simulation.h"

namespace hoverlab::validate {

struct ValidationOptions {
  std::vector<std::string> scenarios;   // names or paths; empty = every shipped scenario
  Numeric numeric = Numeric::kFloat;
  int monte_carlo_runs = 0;             // 0: no Monte Carlo
  uint64_t seed = 1;
  int threads = 2;
  // Scenarios the Monte Carlo runs on; empty = every selected scenario that
  // is not a fault demonstration.
  std::vector<std::string> monte_carlo_scenarios;
  std::function<void(const std::string&)> progress;  // one line per step, may be empty
  // Monte Carlo runs finished of a scenario, from any worker thread (thread-safe); may be empty.
  std::function<void(const std::string& scenario, int done, int total)> monte_carlo_progress;
};

struct ControllerRun {
  std::string controller;
  RunResult run;
  std::map<std::string, OutputMetrics> metrics;
};

struct ScenarioOutcome {
  Scenario scenario;
  std::vector<ControllerRun> runs;   // in controller order
};

struct Validation {
  std::string airframe_name, airframe_sha256, gains_path, gains_sha256;
  Numeric numeric = Numeric::kFloat;
  double loop_rate_hz = 0;
  std::vector<std::string> controllers;
  std::vector<ScenarioOutcome> scenarios;
  std::vector<MonteCarloResult> monte_carlo;
  std::vector<std::string> notes;    // e.g. gains made for a different airframe file
};

// Throws InputError for unknown scenarios, scenarios that do not fit the
// airframe's rotor count (before anything is flown), or unbuildable controllers.
Validation RunValidation(const model::Airframe& airframe, const codegen::GainsFile& gains,
                         const ValidationOptions& options);

// The controllers of a gains file the firmware can run, built for `numeric`.
std::vector<SilController> BuildControllers(const codegen::GainsFile& gains, Numeric numeric);

}  // namespace hoverlab::validate
