// The arithmetic of Monte Carlo results that needs no flight: merging the summaries of two
// blocks of runs, the block of a shard, the crash count. Apart from monte_carlo.cpp so that the
// reader of `merge`'s partials (monte_carlo_partial.cpp) links without the simulation, as its
// fuzz target does (tests/validate/fuzz/partial_fuzz.cpp).
#include <algorithm>
#include <cstdint>
#include <iterator>
#include <vector>

#include "common/errors.h"
#include "validate/monte_carlo.h"

namespace hoverlab::validate {
namespace {

// The ascending union of two lists of run indices, its lowest kMaxListedRuns entries kept.
std::vector<uint64_t> LowestOfBoth(const std::vector<uint64_t>& a, const std::vector<uint64_t>& b) {
  std::vector<uint64_t> out;
  std::merge(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  out.erase(std::unique(out.begin(), out.end()), out.end());
  if (out.size() > kMaxListedRuns) out.resize(kMaxListedRuns);
  return out;
}

}  // namespace

void MergeRuns(MonteCarloResult& mc, const MonteCarloResult& part) {
  HOVERLAB_CHECK(mc.controllers == part.controllers, "the Monte Carlos merged fly the same controllers");
  mc.per_controller.resize(mc.controllers.size());
  mc.runs += part.runs;
  mc.stiff_runs += part.stiff_runs;
  for (std::size_t c = 0; c < part.per_controller.size(); ++c) {
    ControllerSummary& s = mc.per_controller[c];
    const ControllerSummary& p = part.per_controller[c];
    s.successes += p.successes;
    s.settled += p.settled;
    s.crashes += p.crashes;
    s.crash_runs = LowestOfBoth(s.crash_runs, p.crash_runs);
    s.unrecovered_runs = LowestOfBoth(s.unrecovered_runs, p.unrecovered_runs);
    for (const auto& [output, metrics] : p.metrics) {
      for (const auto& [metric, summary] : metrics) s.metrics[output][metric].Merge(summary);
    }
  }
}

RunBlock ShardRuns(int runs, Shard shard) {
  HOVERLAB_CHECK(runs >= 1 && shard.count >= 1 && shard.index >= 1 && shard.index <= shard.count,
                 "at least one run and a shard k/n with 1 <= k <= n");
  // 64-bit products: runs and count are each below 2^31.
  const auto edge = [&](int k) {
    return static_cast<uint64_t>(static_cast<int64_t>(runs) * k / shard.count);
  };
  const uint64_t first = edge(shard.index - 1);
  return {first, static_cast<int>(edge(shard.index) - first)};
}

int CrashCount(const MonteCarloResult& mc, std::size_t c) {
  return c < mc.per_controller.size() ? mc.per_controller[c].crashes : 0;
}

}  // namespace hoverlab::validate
