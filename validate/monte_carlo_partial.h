// Monte Carlo shards and their merge, for batch schedulers (docs/monte-carlo.md).
//
// `hoverlab validate ... --monte-carlo N --shard k/n` flies only the runs of
// shard k (1 <= k <= n): the contiguous block [floor((k-1) N / n),
// floor(k N / n)) of run indices. Run i draws from (seed, i) alone
// (monte_carlo.h), so a run flown in a shard is bit for bit the run one
// process flies. The shard writes DIR/monte_carlo_partial.json: the inputs
// (airframe and gains bytes, the scenarios, numeric, seed, N, k/n), the
// spreads each Monte Carlo drew from (SpreadsJson), and per controller the
// summary of its block's runs (ControllerSummary: counts, the lowest listed
// run indices, and per output and metric the MetricSummary state: count, min,
// max, max_run, the exact sum's partials and the histogram bins), each
// double written so that it reads back to the same bits.
//
// `hoverlab merge DIR... --report OUT` reads the partials, refuses (InputError,
// naming the file and key) partials that do not belong together (another
// format (an older one is named with its version), hoverlab version,
// airframe, gains, numeric, seed, N, scenarios, spreads or shard count), a
// shard given twice and a missing shard, and returns the Monte Carlo results
// one process would have had: the summaries merged (MergeRuns), which give
// the same report bits as one process. The caller flies the nominal
// scenarios again from the embedded inputs (they are deterministic) and
// writes the report as `validate` does.
//
// Memory: a partial's size does not grow with its runs beyond the histogram
// bins that fill (docs/monte-carlo.md gives its size); the merge holds one
// summary per scenario, controller, output and metric.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "validate/monte_carlo.h"
#include "validate/validation.h"

namespace hoverlab::validate {

// Version 3 carries per-controller summaries (monte_carlo.h, ControllerSummary);
// version 2 carried every run and is refused.
inline constexpr const char* kPartialFormatPrefix = "hoverlab-monte-carlo-partial-";
inline constexpr const char* kPartialFormat = "hoverlab-monte-carlo-partial-3";
inline constexpr const char* kPartialFileName = "monte_carlo_partial.json";

// "k/n" with 1 <= k <= n <= 100000, plain decimal integers; InputError
// naming `option` otherwise.
Shard ParseShard(const std::string& text, const std::string& option);

// The spreads a Monte Carlo drew from, as metrics.json and the partial
// write them: {"mass": {"rel_std", "source"}, "inertia_x", "inertia_y",
// "inertia_z", "thrust_coefficient", "drag_coefficient",
// "motor_time_constant"} (model::kUncertaintyKeys).
nlohmann::json SpreadsJson(const MonteCarloSpread& spread);

// What a shard was asked to do, as recorded in its partial and compared
// between partials.
struct PartialInputs {
  std::string airframe_path, airframe_text, gains_path, gains_text;
  std::vector<std::string> scenarios;  // as ValidationOptions::scenarios (empty: every shipped one)
  std::string numeric = "float";
  uint64_t seed = 1;
  int runs = 0;  // N, over all shards
  Shard shard;
  bool allow_airframe_mismatch = false;
  // ValidationOptions::stacks and stack_controller (absent from an older partial: none, "pid").
  std::vector<std::string> stacks;
  std::string stack_controller = "pid";
};

// The partial file of a shard's validation (its Monte Carlo blocks hold the
// shard's runs only).
nlohmann::json PartialJson(const PartialInputs& inputs, const Validation& validation);

// One partial as read back.
struct Partial {
  std::string file;
  std::string hoverlab_version;
  PartialInputs inputs;
  std::vector<MonteCarloResult> monte_carlo;  // per scenario, the block's runs, first_run set
};

// Parses the text of a partial file; InputError (file, key) on anything
// that is not a partial of this format.
Partial ParsePartial(const std::string& file, const std::string& text);

// The Monte Carlo of one process from the partials of every shard: the
// summaries merged in shard order, threads the largest of the shards', shards = n,
// wall_time_s summed. InputError naming the file of the offending partial
// when they do not belong together or a shard is missing or repeated.
std::vector<MonteCarloResult> MergePartials(const std::vector<Partial>& partials);

}  // namespace hoverlab::validate
