// The validation stage as a library call: every selected scenario flown by
// every controller of a gains file, optionally a Monte Carlo per scenario,
// with the metrics of validate/evaluate.h. `hoverlab validate` and
// `hoverlab run` call RunValidation and then WriteReport (report.h).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "model/airframe.h"
#include "validate/evaluate.h"
#include "validate/monte_carlo.h"
#include "validate/pil.h"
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
  // Rerun of one Monte Carlo case instead of the nominal runs and the Monte
  // Carlo: every scenario the Monte Carlo would fly is flown on perturbed
  // vehicle `monte_carlo_case` of seed `seed` (its draw, extra delay and
  // noise stream: RunSimulationOptions), with full traces, so that a rare
  // failure can be looked at. The metrics are those of that run inside
  // RunMonteCarlo, bit for bit; monte_carlo_runs is then not flown.
  std::optional<uint64_t> monte_carlo_case;
  // Only shard k of n of every Monte Carlo: the block of runs ShardRuns
  // gives (monte_carlo.h); 1/1 is the whole Monte Carlo.
  Shard shard;
  // Processor-in-the-loop: every controller runs on this image (not owned) instead of the host
  // library; the Monte Carlo then runs on one thread. nullptr: software-in-the-loop.
  PilLink* pil = nullptr;
  // Flight stacks flown next to the gains' controllers ("px4"; validate/stack_controller.h), each
  // with the parameters `hoverlab export STACK --controller stack_controller` writes.
  std::vector<std::string> stacks;
  std::string stack_controller = "pid";
  std::function<void(const std::string&)> progress;  // one line per step, may be empty
  // Monte Carlo runs finished of a scenario, from any worker thread (thread-safe); may be empty.
  std::function<void(const std::string& scenario, int done, int total)> monte_carlo_progress;
  // Each Monte Carlo run of a scenario before it is reduced (MonteCarloObserver:
  // one call at a time); may be empty. For tests that look at single runs.
  std::function<void(const std::string& scenario, uint64_t index, const MonteCarloRun& run)> monte_carlo_observer;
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

// Which Monte Carlo vehicle a rerun flew (ValidationOptions::monte_carlo_case).
struct MonteCarloCase {
  uint64_t index = 0, seed = 0;
  std::vector<MonteCarloDraw> draws;  // per scenario of Validation::scenarios, in order
};

struct Validation {
  std::string airframe_name, airframe_sha256, gains_path, gains_sha256;
  Numeric numeric = Numeric::kFloat;
  double loop_rate_hz = 0;
  std::vector<std::string> controllers;
  std::vector<ScenarioOutcome> scenarios;
  std::vector<MonteCarloResult> monte_carlo;
  std::vector<std::string> notes;    // e.g. gains made for a different airframe file
  std::optional<MonteCarloCase> monte_carlo_case;  // set when the scenarios flew one Monte Carlo vehicle
  std::optional<PilSummary> pil;   // set when the controllers ran on a processor-in-the-loop image
};

// Throws InputError for unknown scenarios, scenarios that do not fit the
// airframe's rotor count (before anything is flown), unbuildable controllers,
// or a monte_carlo_case when no selected scenario has a Monte Carlo.
Validation RunValidation(const model::Airframe& airframe, const codegen::GainsFile& gains,
                         const ValidationOptions& options);

// Appends a Monte Carlo to the validation with its note on stiff motors
// (shared by RunValidation and the merge of shards, so both say the same).
void AddMonteCarlo(Validation& v, MonteCarloResult mc);

// Whether the Monte Carlo of these options flies `scenario`: a scenario of
// monte_carlo_scenarios, or, when that is empty, any but a fault demonstration.
bool MonteCarloFlies(const ValidationOptions& options, const Scenario& scenario);

// The controllers of a gains file the firmware can run, built for `numeric`.
std::vector<SilController> BuildControllers(const codegen::GainsFile& gains, Numeric numeric);

// The same, followed by one controller per stack of `stacks` (ParseStack's names), built from
// the stack's export of `stack_controller`; the note of each says what it is. Throws
// InputError (the export's, naming the parameter) when a stack refuses the vehicle, and for a
// stack named twice.
std::vector<SilController> BuildControllers(const codegen::GainsFile& gains, Numeric numeric,
                                            const std::vector<std::string>& stacks,
                                            const std::string& stack_controller, std::vector<std::string>& notes);

}  // namespace hoverlab::validate
