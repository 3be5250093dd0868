// Test helpers for Monte Carlos, which keep summaries only
// (validate/monte_carlo.h): the runs themselves through the observer, in
// index order, and the exact comparison of two results' summaries.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "validate/monte_carlo.h"

namespace hoverlab::validate::testing {

struct FlownMonteCarlo {
  MonteCarloResult result;
  std::vector<MonteCarloRun> runs;  // runs[j] is run result.first_run + j
};

inline FlownMonteCarlo FlyKeepingRuns(const Scenario& scenario, const PlantSetup& plant,
                                      const std::vector<SilController>& controllers, int runs, uint64_t seed,
                                      int threads = 2, uint64_t first_run = 0) {
  FlownMonteCarlo out;
  out.runs.resize(static_cast<std::size_t>(runs));
  out.result = RunMonteCarlo(scenario, plant, controllers, runs, seed, threads, {}, first_run,
                             [&out, first_run](uint64_t index, const MonteCarloRun& run) {
                               out.runs[static_cast<std::size_t>(index - first_run)] = run;
                             });
  return out;
}

// A result with the header of `like` and the summaries of `runs` (run
// first + j), reduced in index order.
inline MonteCarloResult Reduce(const MonteCarloResult& like, const std::vector<MonteCarloRun>& runs, uint64_t first = 0) {
  MonteCarloResult mc = like;
  mc.runs = 0;
  mc.stiff_runs = 0;
  mc.per_controller.assign(mc.controllers.size(), {});
  for (std::size_t j = 0; j < runs.size(); ++j) AddRun(mc, first + j, runs[j]);
  return mc;
}

inline bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

inline void ExpectSameSummary(const MetricSummary& a, const MetricSummary& b, const std::string& where) {
  EXPECT_EQ(a.count(), b.count()) << where;
  EXPECT_TRUE(SameBits(a.min(), b.min())) << where;
  EXPECT_TRUE(SameBits(a.max(), b.max())) << where;
  EXPECT_EQ(a.max_run(), b.max_run()) << where;
  EXPECT_TRUE(SameBits(a.Mean(), b.Mean())) << where << ": " << a.Mean() << " vs " << b.Mean();
  EXPECT_EQ(a.zeros(), b.zeros()) << where;
  EXPECT_EQ(a.positive(), b.positive()) << where;
  EXPECT_EQ(a.negative(), b.negative()) << where;
}

// Every count, list and summary equal, bit for bit.
inline void ExpectSameSummaries(const MonteCarloResult& a, const MonteCarloResult& b) {
  ASSERT_EQ(a.runs, b.runs);
  EXPECT_EQ(a.stiff_runs, b.stiff_runs);
  ASSERT_EQ(a.per_controller.size(), b.per_controller.size());
  for (std::size_t c = 0; c < a.per_controller.size(); ++c) {
    const ControllerSummary &x = a.per_controller[c], &y = b.per_controller[c];
    const std::string where = "controller " + std::to_string(c);
    EXPECT_EQ(x.successes, y.successes) << where;
    EXPECT_EQ(x.settled, y.settled) << where;
    EXPECT_EQ(x.crashes, y.crashes) << where;
    EXPECT_EQ(x.crash_runs, y.crash_runs) << where;
    EXPECT_EQ(x.unrecovered_runs, y.unrecovered_runs) << where;
    ASSERT_EQ(x.metrics.size(), y.metrics.size()) << where;
    for (const auto& [output, metrics] : x.metrics) {
      ASSERT_EQ(y.metrics.count(output), 1u) << where << " " << output;
      const auto& other = y.metrics.at(output);
      ASSERT_EQ(metrics.size(), other.size()) << where << " " << output;
      for (const auto& [metric, summary] : metrics) {
        ASSERT_EQ(other.count(metric), 1u) << where << " " << output << " " << metric;
        ExpectSameSummary(summary, other.at(metric), where + " " + output + " " + metric);
      }
    }
  }
}

}  // namespace hoverlab::validate::testing
