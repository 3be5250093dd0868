// identify/step_fit.h on synthetic step logs (tests/identify/synthetic_stand.h):
// time constants up and down and the dead time, the coverage of their 95 %
// intervals over 100 seeded logs, and the refusals.
#include "identify/step_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/errors.h"
#include "tests/identify/synthetic_stand.h"

namespace {

using hoverlab::InputError;
using hoverlab::identify::FitSteps;
using hoverlab::identify::ParseStandLog;
using hoverlab::identify::StandLog;
using hoverlab::testing::Hold;
using hoverlab::testing::RcbenchmarkCsv;
using hoverlab::testing::StepHolds;
using hoverlab::testing::TrueRotor;

constexpr double kRate = 200.0;  // Hz: a step test logs faster than a sweep

StandLog Log(const std::vector<Hold>& holds, unsigned seed, const TrueRotor& rotor = {}) {
  hoverlab::identify::StandLogOptions options;
  options.require_thrust = options.require_torque = false;
  return ParseStandLog(RcbenchmarkCsv(rotor, {}, holds, kRate, seed), "steps.csv", options);
}

bool Covers(const hoverlab::identify::Estimate& e, double truth) { return e.lo <= truth && truth <= e.hi; }

TEST(StepFitTest, RecoversBothTimeConstantsAndTheDeadTime) {
  const TrueRotor truth;
  const auto fit = FitSteps({Log(StepHolds(), 1)});
  ASSERT_EQ(fit.steps.size(), 7u);
  ASSERT_TRUE(fit.time_constant_up && fit.time_constant_down && fit.dead_time);
  EXPECT_NEAR(fit.time_constant_up->value / truth.tau_up, 1.0, 0.10);
  EXPECT_NEAR(fit.time_constant_down->value / truth.tau_down, 1.0, 0.10);
  EXPECT_NEAR(fit.dead_time->value, truth.dead_time, 0.002);
  EXPECT_TRUE(fit.dead_time_present);
  int up = 0;
  for (const auto& s : fit.steps) up += s.up;
  EXPECT_EQ(up, 4);
  EXPECT_EQ(fit.steps.front().line, 202) << "the first row at 1600 us (header + 200 rows at 1300 us)";
}

TEST(StepFitTest, WithoutDeadTimeNoneIsReported) {
  TrueRotor rotor;
  rotor.dead_time = 0.0;
  const auto fit = FitSteps({Log(StepHolds(), 2, rotor)});
  ASSERT_TRUE(fit.dead_time);
  EXPECT_FALSE(fit.dead_time_present) << fit.dead_time->lo << " " << fit.dead_time->hi;
  EXPECT_NEAR(fit.time_constant_up->value / rotor.tau_up, 1.0, 0.10);
}

TEST(StepFitTest, IntervalsCoverTheTruthInAtLeast93Of100SeededLogs) {
  const TrueRotor truth;
  int up = 0, down = 0;
  double worst_up = 0, worst_down = 0;
  for (unsigned seed = 1; seed <= 100; ++seed) {
    const auto fit = FitSteps({Log(StepHolds(), 2000 + seed)});
    ASSERT_TRUE(fit.time_constant_up && fit.time_constant_down);
    up += Covers(*fit.time_constant_up, truth.tau_up);
    down += Covers(*fit.time_constant_down, truth.tau_down);
    worst_up = std::max(worst_up, std::abs(fit.time_constant_up->value / truth.tau_up - 1));
    worst_down = std::max(worst_down, std::abs(fit.time_constant_down->value / truth.tau_down - 1));
  }
  EXPECT_GE(up, 93);
  EXPECT_GE(down, 93);
  EXPECT_LT(worst_up, 0.10);
  EXPECT_LT(worst_down, 0.10);
  std::printf("coverage of 100 step logs: tau_up %d, tau_down %d; worst error up %.3g %%, down %.3g %%\n", up, down,
              100 * worst_up, 100 * worst_down);
}

TEST(StepFitTest, ALogWithoutAStepIsRefused) {
  try {
    FitSteps({Log({{1.0, 1400}, {1.0, 1405}}, 3)});
    FAIL() << "no step was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("steps.csv:2: column 2 (ESC signal (\xC2\xB5s)): no step:", 0), 0u)
        << e.what();
  }
}

TEST(StepFitTest, AStartFromRestIsNotAFirstOrderStep) {
  const auto fit = FitSteps({Log({{1.0, 1000}, {1.0, 1500}, {1.0, 1300}}, 4)});
  ASSERT_EQ(fit.steps.size(), 1u);
  EXPECT_FALSE(fit.steps[0].up);
  EXPECT_FALSE(fit.time_constant_up);
  bool skipped = false;
  for (const auto& n : fit.notes) skipped |= n.find("stopped") != std::string::npos;
  EXPECT_TRUE(skipped);
}

}  // namespace
