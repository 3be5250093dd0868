// Which spreads a Monte Carlo draws from: for mass and inertia the airframe's
// [uncertainty] over the scenario's [monte_carlo] over the defaults; for the
// per-rotor parameters the scenario's (or default) rotor-to-rotor spread plus
// the airframe's uncertainty of the rotors' common value; each with its
// source; and the draws follow the spreads chosen (statistical tests that
// fail for a spread that is not the one asked for).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

#include "common/errors.h"
#include "model/airframe_loader.h"
#include "tests/validate/test_gains.h"
#include "validate/monte_carlo.h"
#include "validate/validation.h"

namespace hoverlab::validate {
namespace {

using model::UncertainParameter;

std::size_t Index(UncertainParameter p) { return static_cast<std::size_t>(p); }

model::Airframe F450With(const std::string& uncertainty) {
  std::ifstream in("airframes/dji-f450.toml");
  std::ostringstream text;
  text << in.rdbuf() << uncertainty;
  model::Airframe a = model::ParseAirframe(text.str(), "f450-measured.toml");
  a.source_path = "f450-measured.toml";
  return a;
}

const char* kMeasured =
    "[uncertainty]\n"
    "mass = { rel_std = 0.002, source = \"kitchen scale\" }\n"
    "thrust_coefficient = 0.001\n";

TEST(MonteCarloSpread, AirframeUncertaintyWinsOverTheScenarioWhichWinsOverTheDefault) {
  const model::Airframe airframe = F450With(kMeasured);
  const MonteCarloSpread recovery = SpreadForAirframe(FindScenario("recovery-45deg").monte_carlo, airframe, "F");
  EXPECT_EQ(recovery.mass_rel_std, 0.002);
  EXPECT_EQ(recovery.source[Index(UncertainParameter::kMass)], "airframe F: kitchen scale");
  // A measured k_T is the rotors' common value; rotor to rotor stays the scenario's.
  EXPECT_EQ(recovery.thrust_coefficient_rel_std, 0.05);
  EXPECT_EQ(recovery.source[Index(UncertainParameter::kThrustCoefficient)], "scenario recovery-45deg [monte_carlo]");
  EXPECT_EQ(recovery.rotor_common_rel_std[0], 0.001);
  EXPECT_EQ(recovery.rotor_common_source[0], "airframe F") << "no source text";
  EXPECT_EQ(recovery.rotor_common_rel_std[1], 0.0);
  EXPECT_EQ(recovery.rotor_common_source[1], "none");
  EXPECT_EQ(recovery.inertia_rel_std[1], 0.10);
  EXPECT_EQ(recovery.source[Index(UncertainParameter::kInertiaY)], "scenario recovery-45deg [monte_carlo]");
  EXPECT_EQ(recovery.delay_max_s, 0.004);

  // hover-noise has no [monte_carlo] table: what the airframe does not state is the default.
  const MonteCarloSpread hover = SpreadForAirframe(FindScenario("hover-noise").monte_carlo, airframe, "F");
  EXPECT_EQ(hover.source[Index(UncertainParameter::kDragCoefficient)], "default");
  EXPECT_EQ(hover.drag_coefficient_rel_std, 0.10);
  EXPECT_EQ(hover.source[Index(UncertainParameter::kMass)], "airframe F: kitchen scale");

  // A scenario may keep its spreads on a measured vehicle.
  const Scenario stress = ParseScenario(
      "name = \"stress\"\n[monte_carlo]\nmass_rel_std = 0.2\nuse_airframe_uncertainty = false\n", "stress.toml");
  const MonteCarloSpread kept = SpreadForAirframe(stress.monte_carlo, airframe, "F");
  EXPECT_EQ(kept.mass_rel_std, 0.2);
  EXPECT_EQ(kept.source[Index(UncertainParameter::kMass)], "scenario stress [monte_carlo]");
  EXPECT_EQ(kept.thrust_coefficient_rel_std, 0.05);
  EXPECT_EQ(kept.source[Index(UncertainParameter::kThrustCoefficient)], "default");
}

TEST(MonteCarloSpread, ScenarioSpreadsAboveTheAirframeBoundAreRefused) {
  EXPECT_THROW(ParseScenario("name = \"x\"\n[monte_carlo]\ninertia_rel_std = 0.31\n", "x.toml"), InputError);
  EXPECT_THROW(ParseScenario("name = \"x\"\n[monte_carlo]\nuse_airframe_uncertainty = 1\n", "x.toml"), InputError);
}

// Standard deviation of (scale - 1) over every rotor of `runs` draws.
double ThrustScaleStd(const MonteCarloSpread& spread, int runs) {
  double sum2 = 0;
  int n = 0;
  for (int i = 0; i < runs; ++i) {
    for (double s : DrawRun(spread, 4, 11, static_cast<uint64_t>(i)).thrust_coefficient_scale) {
      sum2 += (s - 1) * (s - 1);
      ++n;
    }
  }
  return std::sqrt(sum2 / n);
}

// Standard deviation over `runs` draws of the rotors' common k_T factor (the mean of the four
// rotors' scales divided by the mean without the common factor: exactly the common factor).
double CommonScaleStd(const MonteCarloSpread& spread, int runs) {
  MonteCarloSpread without = spread;
  without.rotor_common_rel_std = {0, 0, 0};
  double sum2 = 0;
  for (int i = 0; i < runs; ++i) {
    const MonteCarloDraw a = DrawRun(spread, 4, 11, static_cast<uint64_t>(i));
    const MonteCarloDraw b = DrawRun(without, 4, 11, static_cast<uint64_t>(i));
    const double f = a.thrust_coefficient_scale[0] / b.thrust_coefficient_scale[0];
    for (std::size_t r = 1; r < 4; ++r) {
      EXPECT_NEAR(a.thrust_coefficient_scale[r] / b.thrust_coefficient_scale[r], f, 1e-12) << "one factor, all rotors";
    }
    sum2 += (f - 1) * (f - 1);
  }
  return std::sqrt(sum2 / runs);
}

// 8000 per-rotor deviates, 8000 common ones. A normal clipped at 3 sigma (set to +-3 sigma
// beyond) has a standard deviation of 0.99750 sigma; the relative standard error of a sample
// standard deviation of 8000 is 1 / sqrt(2 * 8000) = 0.8 %, so 4 % is five
// standard errors: a spread off by a factor 1.05 or more fails.
TEST(MonteCarloSpread, TinyAndLargeAirframeSpreadsDrawWithTheirOwnStandardDeviation) {
  const Scenario scenario = FindScenario("recovery-45deg");
  const MonteCarloSpread tiny =
      SpreadForAirframe(scenario.monte_carlo, F450With("[uncertainty]\nthrust_coefficient = 0.002\n"), "F");
  const MonteCarloSpread large =
      SpreadForAirframe(scenario.monte_carlo, F450With("[uncertainty]\nthrust_coefficient = 0.2\n"), "F");
  const double clipped = 0.99750;
  EXPECT_NEAR(CommonScaleStd(tiny, 8000) / (clipped * 0.002), 1.0, 0.04);
  EXPECT_NEAR(CommonScaleStd(large, 8000) / (clipped * 0.2), 1.0, 0.04);
  // Rotor to rotor stays the scenario's 5 % whatever the airframe states.
  EXPECT_NEAR(ThrustScaleStd(scenario.monte_carlo, 2000) / (clipped * 0.05), 1.0, 0.04) << "the scenario's 5 %";
  MonteCarloSpread rotor_only = large;
  rotor_only.rotor_common_rel_std = {0, 0, 0};
  EXPECT_NEAR(ThrustScaleStd(rotor_only, 2000) / (clipped * 0.05), 1.0, 0.04);
  // Negative control: the bound tells 0.2 from 0.22.
  EXPECT_GT(std::abs(CommonScaleStd(large, 8000) / (clipped * 0.22) - 1.0), 0.04);
  // The common factor comes after every other draw: the others are those of the unmeasured airframe.
  for (uint64_t i = 0; i < 50; ++i) {
    const MonteCarloDraw a = DrawRun(tiny, 4, 11, i), b = DrawRun(scenario.monte_carlo, 4, 11, i);
    EXPECT_EQ(a.mass_scale, b.mass_scale) << "mass spread unchanged, the same draw";
    EXPECT_EQ(a.extra_delay_s, b.extra_delay_s);
    EXPECT_EQ(a.drag_coefficient_scale, b.drag_coefficient_scale);
  }
}

TEST(MonteCarloSpread, ValidationFliesAndRecordsTheAirframeSpreads) {
  const model::Airframe airframe = F450With(kMeasured);
  const codegen::GainsFile gains = testing::ParseTestGains(airframe);
  ValidationOptions options;
  options.scenarios = {"recovery-45deg"};
  options.monte_carlo_runs = 4;
  options.seed = 3;
  std::vector<MonteCarloRun> runs(4);
  options.monte_carlo_observer = [&runs](const std::string&, uint64_t index, const MonteCarloRun& run) { runs[index] = run; };
  const Validation v = RunValidation(airframe, gains, options);
  ASSERT_EQ(v.monte_carlo.size(), 1u);
  const MonteCarloResult& mc = v.monte_carlo[0];
  EXPECT_EQ(mc.spread.mass_rel_std, 0.002);
  EXPECT_EQ(mc.spread.source[Index(UncertainParameter::kMass)], "airframe f450-measured.toml: kitchen scale");
  ASSERT_EQ(mc.runs, 4);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const MonteCarloDraw expected = DrawRun(mc.spread, 4, 3, i);
    EXPECT_EQ(runs[i].draw.mass_scale, expected.mass_scale) << i;
    EXPECT_LE(std::abs(runs[i].draw.mass_scale - 1), 3 * 0.002 + 1e-12) << "clipped at 3 sigma of 0.2 %";
  }
}

}  // namespace
}  // namespace hoverlab::validate
