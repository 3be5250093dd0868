// A rerun of one Monte Carlo case (ValidationOptions::monte_carlo_case) is
// that run of the Monte Carlo: the same draw, delay and noise stream, so the
// same metrics and verdicts bit for bit; run i depends on (seed, i) only,
// not on how many runs the Monte Carlo has.
#include <gtest/gtest.h>

#include <cstring>

#include "common/errors.h"
#include "model/airframe_loader.h"
#include "tests/validate/test_gains.h"
#include "validate/validation.h"

namespace hoverlab::validate {
namespace {

bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct Fixture {
  model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  codegen::GainsFile gains = testing::ParseTestGains(airframe);
  ValidationOptions Options() const {
    ValidationOptions options;
    options.scenarios = {"recovery-45deg", "fault-motor-order"};
    options.seed = 11;
    return options;
  }
};

void ExpectSameMetrics(const std::map<std::string, OutputMetrics>& a, const std::map<std::string, OutputMetrics>& b,
                       const std::string& where) {
  ASSERT_EQ(a.size(), b.size()) << where;
  for (const auto& [output, m] : a) {
    const OutputMetrics& n = b.at(output);
    EXPECT_EQ(m.diverged, n.diverged) << where << " " << output;
    for (const std::string& metric : MetricNames()) {
      const auto x = MetricValue(m, metric), y = MetricValue(n, metric);
      ASSERT_EQ(x.has_value(), y.has_value()) << where << " " << output << " " << metric;
      if (x) {
        EXPECT_TRUE(Same(*x, *y)) << where << " " << output << " " << metric << ": " << *x << " vs " << *y;
      }
    }
  }
}

TEST(MonteCarloCase, EqualsThatRunOfTheFullMonteCarlo) {
  const Fixture f;
  ValidationOptions full = f.Options();
  full.monte_carlo_runs = 12;
  std::vector<MonteCarloRun> runs(12);  // the Monte Carlo keeps summaries only: the runs as they are flown
  full.monte_carlo_observer = [&runs](const std::string&, uint64_t index, const MonteCarloRun& run) { runs[index] = run; };
  const Validation mc = RunValidation(f.airframe, f.gains, full);
  ASSERT_EQ(mc.monte_carlo.size(), 1u);  // the fault demonstration has none
  const MonteCarloResult& result = mc.monte_carlo.front();
  for (uint64_t i : {0u, 5u, 11u}) {
    ValidationOptions one = f.Options();
    one.monte_carlo_case = i;
    const Validation c = RunValidation(f.airframe, f.gains, one);
    ASSERT_TRUE(c.monte_carlo_case.has_value());
    EXPECT_TRUE(c.monte_carlo.empty());
    ASSERT_EQ(c.scenarios.size(), 1u) << "only the scenarios the Monte Carlo flies";
    EXPECT_EQ(c.scenarios[0].scenario.name, "recovery-45deg");
    const MonteCarloRun& run = runs[i];
    ASSERT_EQ(c.monte_carlo_case->draws.size(), 1u);
    EXPECT_TRUE(Same(c.monte_carlo_case->draws[0].mass_scale, run.draw.mass_scale));
    EXPECT_TRUE(Same(c.monte_carlo_case->draws[0].extra_delay_s, run.draw.extra_delay_s));
    ASSERT_EQ(c.scenarios[0].runs.size(), result.controllers.size());
    for (std::size_t k = 0; k < result.controllers.size(); ++k) {
      const ControllerRun& r = c.scenarios[0].runs[k];
      const std::string where = "case " + std::to_string(i) + " " + r.controller;
      EXPECT_EQ(r.controller, result.controllers[k]);
      ExpectSameMetrics(r.metrics, run.metrics[k], where);
      EXPECT_EQ(r.run.diverged, run.diverged[k]) << where;
      EXPECT_EQ(RunSucceeded(c.scenarios[0].scenario, r.metrics), run.success[k]) << where;
      EXPECT_EQ(RunSettled(c.scenarios[0].scenario, r.metrics), run.settled[k]) << where;
      EXPECT_FALSE(r.run.trace.t.empty()) << where << ": the case keeps its full trace";
    }
  }
}

// Run i of a shorter Monte Carlo is run i of a longer one: the stream of a
// run depends on (seed, i), not on N.
TEST(MonteCarloCase, RunIDoesNotDependOnTheNumberOfRuns) {
  const Fixture f;
  ValidationOptions small = f.Options(), large = f.Options();
  small.monte_carlo_runs = 3;
  large.monte_carlo_runs = 7;
  large.threads = 1;
  std::vector<MonteCarloRun> a(3), b(7);
  small.monte_carlo_observer = [&a](const std::string&, uint64_t index, const MonteCarloRun& run) { a[index] = run; };
  large.monte_carlo_observer = [&b](const std::string&, uint64_t index, const MonteCarloRun& run) { b[index] = run; };
  RunValidation(f.airframe, f.gains, small);
  RunValidation(f.airframe, f.gains, large);
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (std::size_t k = 0; k < a[i].metrics.size(); ++k) {
      ExpectSameMetrics(a[i].metrics[k], b[i].metrics[k], "run " + std::to_string(i));
    }
  }
}

TEST(MonteCarloCase, RefusesWhenNoSelectedScenarioHasAMonteCarlo) {
  const Fixture f;
  ValidationOptions options = f.Options();
  options.scenarios = {"fault-motor-order"};
  options.monte_carlo_case = 0;
  try {
    RunValidation(f.airframe, f.gains, options);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "--monte-carlo-case");
  }
}

}  // namespace
}  // namespace hoverlab::validate
