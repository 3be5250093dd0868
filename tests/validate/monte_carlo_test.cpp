// Monte Carlo: same seed, same results bit for bit, whatever the number of
// threads; different seeds, different draws; draws follow the spreads.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>

#include "model/airframe_loader.h"
#include "common/errors.h"
#include "tests/validate/monte_carlo_runs.h"
#include "tests/validate/test_gains.h"
#include "validate/monte_carlo.h"

namespace hoverlab::validate {
namespace {

struct Fixture {
  model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  codegen::GainsFile gains = testing::ParseTestGains(airframe);
  Scenario scenario = FindScenario("recovery-45deg");
  std::vector<SilController> controllers;
  Fixture() {
    scenario.duration_s = 1.5;  // keep the test short; the determinism argument does not depend on it
    for (const char* name : {"pd", "pid", "lqr"}) {
      controllers.emplace_back(gains, codegen::FindController(gains, name), Numeric::kFloat);
    }
  }
};

bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectBitIdentical(const testing::FlownMonteCarlo& x, const testing::FlownMonteCarlo& y) {
  testing::ExpectSameSummaries(x.result, y.result);
  const std::vector<MonteCarloRun>&a = x.runs, &b = y.runs;
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_TRUE(Same(a[i].draw.mass_scale, b[i].draw.mass_scale)) << i;
    ASSERT_TRUE(Same(a[i].draw.extra_delay_s, b[i].draw.extra_delay_s)) << i;
    ASSERT_EQ(a[i].success, b[i].success) << i;
    for (std::size_t c = 0; c < a[i].metrics.size(); ++c) {
      for (const auto& [output, m] : a[i].metrics[c]) {
        const OutputMetrics& n = b[i].metrics[c].at(output);
        for (const std::string& metric : MetricNames()) {
          const auto x = MetricValue(m, metric), y = MetricValue(n, metric);
          ASSERT_EQ(x.has_value(), y.has_value()) << i << " " << output << " " << metric;
          if (x) ASSERT_TRUE(Same(*x, *y)) << i << " " << output << " " << metric << " " << *x << " vs " << *y;
        }
      }
    }
  }
}

TEST(MonteCarlo, SameSeedGivesBitIdenticalResultsOnOneAndTwoThreads) {
  const Fixture f;
  const PlantSetup plant = MakePlant(f.airframe, f.gains, f.scenario);
  const auto one = testing::FlyKeepingRuns(f.scenario, plant, f.controllers, 24, 42, 1);
  const auto two = testing::FlyKeepingRuns(f.scenario, plant, f.controllers, 24, 42, 2);
  const auto again = testing::FlyKeepingRuns(f.scenario, plant, f.controllers, 24, 42, 2);
  ExpectBitIdentical(one, two);
  ExpectBitIdentical(two, again);
  // The summaries are those of the runs reduced in index order.
  testing::ExpectSameSummaries(two.result, testing::Reduce(two.result, two.runs));
  ASSERT_EQ(two.result.runs, 24);
}

// Streaming: the result is the reduction of its runs, which it does not keep;
// a split of the runs merged (MergeRuns) is the whole, bit for bit, however
// the runs were split (the same as shards and mpirun ranks are merged).
TEST(MonteCarlo, MergedBlocksGiveTheSummariesOfTheWholeRun) {
  const Fixture f;
  const PlantSetup plant = MakePlant(f.airframe, f.gains, f.scenario);
  const auto whole = testing::FlyKeepingRuns(f.scenario, plant, f.controllers, 20, 7, 2);
  for (const std::vector<int>& sizes : {std::vector<int>{10, 10}, std::vector<int>{1, 6, 13}, std::vector<int>{19, 1}}) {
    MonteCarloResult merged = whole.result;
    merged.runs = 0;
    merged.stiff_runs = 0;
    merged.per_controller.assign(merged.controllers.size(), {});
    uint64_t first = 0;
    for (int size : sizes) {
      const MonteCarloResult block = RunMonteCarlo(f.scenario, plant, f.controllers, size, 7, 1, {}, first);
      MergeRuns(merged, block);
      first += static_cast<uint64_t>(size);
    }
    testing::ExpectSameSummaries(whole.result, merged);
  }
  // The lists of runs to fly again are the lowest indices, whichever block found them.
  for (std::size_t c = 0; c < whole.result.per_controller.size(); ++c) {
    std::vector<uint64_t> unrecovered;
    for (std::size_t i = 0; i < whole.runs.size(); ++i) {
      if (!whole.runs[i].success[c]) unrecovered.push_back(i);
    }
    EXPECT_EQ(whole.result.per_controller[c].unrecovered_runs, unrecovered) << c;
  }
}

TEST(MonteCarlo, DifferentSeedsDrawDifferentVehicles) {
  const MonteCarloSpread spread;
  const MonteCarloDraw a = DrawRun(spread, 4, 1, 0), b = DrawRun(spread, 4, 2, 0), c = DrawRun(spread, 4, 1, 1);
  EXPECT_NE(a.mass_scale, b.mass_scale);
  EXPECT_NE(a.mass_scale, c.mass_scale);
  const MonteCarloDraw again = DrawRun(spread, 4, 1, 0);
  EXPECT_TRUE(Same(a.mass_scale, again.mass_scale));
}

TEST(MonteCarlo, DrawsFollowTheSpreadsAndTheirClipping) {
  MonteCarloSpread spread;
  spread.mass_rel_std = 0.1;
  spread.delay_max_s = 0.004;
  double sum = 0, sum2 = 0, max_delay = 0, min_delay = 1;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const MonteCarloDraw d = DrawRun(spread, 4, 7, static_cast<uint64_t>(i));
    sum += d.mass_scale - 1;
    sum2 += (d.mass_scale - 1) * (d.mass_scale - 1);
    EXPECT_LE(std::abs(d.mass_scale - 1), 0.3 + 1e-12);  // clipped at 3 sigma
    max_delay = std::max(max_delay, d.extra_delay_s);
    min_delay = std::min(min_delay, d.extra_delay_s);
  }
  EXPECT_NEAR(sum / n, 0.0, 0.01);
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.1, 0.01);
  EXPECT_LE(max_delay, 0.004);
  EXPECT_GE(min_delay, 0.0);
  EXPECT_GT(max_delay, 0.0039);
}

// A recovery from pi/4 that ends at a steady offset (what a controller
// without integral action does when the rotors differ): inside the 10 %
// success band but not the 2 % settling band -> recovered, not settled.
RunResult RecoveryEndingAt(double offset_fraction) {
  RunResult r;
  r.trace.rotor_count = 1;
  const double d = std::acos(-1.0) / 4, tau = 0.3;
  for (int k = 0; k <= 2500; ++k) {
    const double t = 0.002 * k;
    std::array<double, 12> x{};
    x[6] = offset_fraction * d + (1 - offset_fraction) * d * std::exp(-t / tau);
    r.trace.t.push_back(t);
    r.trace.state.push_back(x);
    r.trace.setpoint.push_back({});
    r.trace.motor.push_back(0.5);
  }
  return r;
}

TEST(MonteCarlo, ASteadyOffsetInsideTheSuccessBandRecoversButDoesNotSettle) {
  Scenario s = FindScenario("recovery-45deg");
  s.outputs = {"roll"};
  ASSERT_DOUBLE_EQ(s.monte_carlo.success_band_fraction, 0.10);
  const auto exact = EvaluateRun(s, RecoveryEndingAt(0.0));
  EXPECT_TRUE(RunSucceeded(s, exact));
  EXPECT_TRUE(RunSettled(s, exact));
  const auto offset = EvaluateRun(s, RecoveryEndingAt(0.05));  // 0.039 rad = 2.25 deg
  EXPECT_TRUE(RunSucceeded(s, offset));
  EXPECT_FALSE(RunSettled(s, offset));
  const auto large = EvaluateRun(s, RecoveryEndingAt(0.15));
  EXPECT_FALSE(RunSucceeded(s, large));
  EXPECT_FALSE(RunSettled(s, large));
  RunResult crashed = RecoveryEndingAt(0.0);
  crashed.diverged = true;
  EXPECT_FALSE(RunSucceeded(s, EvaluateRun(s, crashed)));
}

TEST(MonteCarlo, SummaryOfAKnownSample) {
  const Distribution d = Summarise({5, 1, 4, 2, 3});
  EXPECT_EQ(d.count, 5);
  EXPECT_DOUBLE_EQ(d.min, 1);
  EXPECT_DOUBLE_EQ(d.max, 5);
  EXPECT_DOUBLE_EQ(d.median, 3);
  EXPECT_DOUBLE_EQ(d.q1, 2);
  EXPECT_DOUBLE_EQ(d.mean, 3);
}

// A broken precondition inside a worker thread (here: quad controllers on a
// hexa plant, which Simulate checks) reaches the caller as the InternalError,
// on one thread and on two, instead of terminating the process.
TEST(MonteCarlo, InternalErrorInAWorkerReachesTheCaller) {
  Fixture quad;
  quad.scenario.duration_s = 0.1;
  const model::Airframe hexa = model::LoadAirframe("tests/validate/airframes/test-hexa-x.toml");
  const codegen::GainsFile hexa_gains = testing::ParseTestGains(hexa);
  const PlantSetup plant = MakePlant(hexa, hexa_gains, quad.scenario);
  for (int threads : {1, 2}) {
    try {
      RunMonteCarlo(quad.scenario, plant, quad.controllers, 8, 42, threads);
      ADD_FAILURE() << "no InternalError on " << threads << " thread(s)";
    } catch (const InternalError& e) {
      EXPECT_EQ(e.condition(), "controller.rotor_count() == n") << threads;
      EXPECT_TRUE(e.file().ends_with("validate/simulation.cpp")) << threads;
    }
  }
}

}  // namespace
}  // namespace hoverlab::validate
