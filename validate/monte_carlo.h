// Monte Carlo validation: N runs of one scenario, each on a vehicle drawn
// around the design model, each flown by every controller (paired: all
// controllers meet the same vehicle and the same noise).
//
// Draws per run (normal, relative standard deviations from the airframe's
// [uncertainty] or the scenario's [monte_carlo] table, SpreadForAirframe,
// clipped at 3 sigma): mass; Ixx, Iyy, Izz
// independently; k_T, k_Q and the motor time constant per rotor; an extra
// output delay uniform in [0, delay_max_s]; then one factor each for the
// rotors' common k_T, k_Q and time constant (1 unless the airframe states
// their uncertainty), applied to every rotor. Run i draws from
// RandomStream(seed, i) and its sensor noise from stream i + 1 of the
// scenario's noise seed, so results depend on (seed, i) only: the same seed
// gives bit-identical results whatever the thread count or scheduling
// (tests/validate/monte_carlo_test.cpp). Workers take run indices from a
// shared counter and reduce each finished run into the result's summaries
// (AddRun, under a lock; order-independent, so the summaries are too). For the
// same reason a
// block of the runs (a shard, ShardRuns) and a rerun of one case are the
// runs of the whole Monte Carlo, bit for bit (docs/monte-carlo.md).
//
// Two verdicts per run and controller (docs/scenarios.md):
//  success (recovered): no divergence, and every output with a step ends
//    inside scenario.monte_carlo.success_band_fraction (10 %) of its step and
//    stays there;
//  settled: no divergence, and every output with a step settles into the
//    2 % band of validate/metrics.h (no steady offset: needs integral action
//    on every stepped axis once the rotors differ).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "validate/evaluate.h"
#include "validate/metric_summary.h"
#include "validate/scenario.h"
#include "validate/sil_controller.h"
#include "validate/simulation.h"

namespace hoverlab::validate {

struct MonteCarloDraw {
  double mass_scale = 1;
  Eigen::Vector3d inertia_scale = Eigen::Vector3d::Ones();
  std::vector<double> thrust_coefficient_scale, drag_coefficient_scale, time_constant_scale;
  double extra_delay_s = 0;
};

// The spreads a Monte Carlo of `scenario_spread` draws from on `airframe`,
// when it states an [uncertainty] entry and
// scenario_spread.use_airframe_uncertainty holds (source "airframe FILE" or
// "airframe FILE: its source text", FILE = airframe_file): mass and inertia
// take the airframe's value in place of the scenario's (a measurement of
// this vehicle against a generic guess); k_T, k_Q and the time constant keep
// the scenario's per-rotor spread (rotor to rotor, which a stand that
// measured one rotor cannot see) and take the airframe's value as the
// uncertainty of the rotors' common value, rotor_common_rel_std
// (docs/monte-carlo.md, "Which spreads").
MonteCarloSpread SpreadForAirframe(const MonteCarloSpread& scenario_spread, const model::Airframe& airframe,
                                   const std::string& airframe_file);

// The draw of run `index` (pure function of its arguments).
MonteCarloDraw DrawRun(const MonteCarloSpread& spread, int rotor_count, uint64_t seed, uint64_t index);

// The nominal plant with a draw applied.
PlantSetup ApplyDraw(const PlantSetup& nominal, const MonteCarloDraw& draw);

// How run `index` is flown besides its plant: the draw's extra output delay
// and sensor-noise stream index + 1 (stream 0 is the nominal run's). The one
// definition RunMonteCarlo and a rerun of one case (validation.h,
// ValidationOptions::monte_carlo_case) share, so that the case is the run.
SimulationOptions RunSimulationOptions(const MonteCarloDraw& draw, uint64_t index);

// One run as flown, every controller on the same drawn vehicle. A Monte
// Carlo does not keep it: AddRun reduces it into the summaries below as it
// arrives (a MonteCarloObserver can look at it first).
struct MonteCarloRun {
  MonteCarloDraw draw;
  std::vector<std::map<std::string, OutputMetrics>> metrics;  // per controller
  std::vector<bool> success;                                  // per controller: recovered
  std::vector<bool> settled;                                  // per controller: inside 2 %
  std::vector<bool> diverged;                                 // per controller: crashed (RunResult::diverged)
  int instantaneous_rotors = 0;  // motors of this draw flown without lag (simulation.h, stiff motors)
};

// What the report needs of one controller's runs, mergeable: exact counts,
// the lowest kMaxListedRuns indices of the crashed and of the unrecovered
// runs (the cases to fly again with --monte-carlo-case; a rare failure is
// then a short list, a controller that fails most runs does not fill the
// file), and per output and metric (evaluate.h, MetricValue, finite values
// only) a MetricSummary. Its size does not grow with the runs.
inline constexpr std::size_t kMaxListedRuns = 100;
struct ControllerSummary {
  int successes = 0, settled = 0, crashes = 0;
  std::vector<uint64_t> crash_runs, unrecovered_runs;  // ascending, at most kMaxListedRuns
  std::map<std::string, std::map<std::string, MetricSummary>> metrics;  // output -> metric
};

struct MonteCarloResult {
  std::string scenario;
  MonteCarloSpread spread;  // what the runs drew from, with where each spread came from
  uint64_t seed = 0;
  int threads = 0;
  int shards = 1;           // processes the runs were spread over (monte_carlo_partial.h)
  uint64_t first_run = 0;   // the first run index (a shard's block; 0 for a whole Monte Carlo)
  std::vector<std::string> controllers;
  int runs = 0;             // runs reduced into the summaries
  int stiff_runs = 0;       // runs with a motor flown without lag (instantaneous_rotors > 0)
  std::vector<ControllerSummary> per_controller;  // as controllers
  double wall_time_s = 0;   // summed over the shards of a merge
};

// Reduces run `index` into mc (mc.per_controller sized to mc.controllers).
// Every step is exact or order-independent, so the summaries do not depend on
// the order the runs arrive in.
void AddRun(MonteCarloResult& mc, uint64_t index, const MonteCarloRun& run);
// Adds the runs of `part` (same scenario and controllers, other run indices)
// into mc: counts add, lists keep the lowest indices, summaries merge. The
// result is the one of the runs reduced in one MonteCarloResult.
void MergeRuns(MonteCarloResult& mc, const MonteCarloResult& part);

// Recovered: not diverged, every stepped output inside the success band at the end.
bool RunSucceeded(const Scenario& scenario, const std::map<std::string, OutputMetrics>& metrics);
// Settled: not diverged, every stepped output inside the 2 % band at the end.
bool RunSettled(const Scenario& scenario, const std::map<std::string, OutputMetrics>& metrics);

// Called after each finished run with (runs finished, runs), from any
// worker thread: it must be thread-safe.
using MonteCarloProgress = std::function<void(int done, int total)>;
// Called with each finished run before it is reduced, one call at a time
// (never concurrently), in the order the runs finish.
using MonteCarloObserver = std::function<void(uint64_t index, const MonteCarloRun& run)>;

// Flies runs first_run .. first_run + runs - 1 (a shard flies its block;
// run i is the same whatever the block). Throws std::invalid_argument for
// runs < 1 or threads < 1.
MonteCarloResult RunMonteCarlo(const Scenario& scenario, const PlantSetup& nominal,
                               const std::vector<SilController>& controllers, int runs, uint64_t seed,
                               int threads = 2, const MonteCarloProgress& progress = {}, uint64_t first_run = 0,
                               const MonteCarloObserver& observe = {});

// Shard k of n (1-based) of a Monte Carlo spread over processes.
struct Shard {
  int index = 1, count = 1;
};
// The runs shard k of n flies out of `runs`: the contiguous block
// [floor((k-1) runs / n), floor(k runs / n)), first + [0, count). The blocks
// of k = 1..n cover 0..runs-1 once, in order, and differ in size by one at
// most. HOVERLAB_CHECK: runs >= 1 and 1 <= k <= n.
struct RunBlock {
  uint64_t first = 0;
  int count = 0;
};
RunBlock ShardRuns(int runs, Shard shard);

// Runs of controller c that crashed (diverged).
int CrashCount(const MonteCarloResult& mc, std::size_t c);

}  // namespace hoverlab::validate
