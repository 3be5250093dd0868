// The shipped example logs (docs/examples/identify/) are synthetic: this
// test regenerates them from the coefficients of TrueRotor
// (tests/identify/synthetic_stand.h) and checks the shipped files byte for
// byte, so what the files and docs/identify.md say about their origin stays
// true. After changing the generator, rewrite them with
//   HOVERLAB_WRITE_EXAMPLES=1 build/tests/test_identify_example_log
// (from the repository root) and commit the result.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

#include "identify/step_fit.h"
#include "identify/sweep_fit.h"
#include "tests/identify/synthetic_stand.h"
#include "tests/test_support.h"

namespace {

using namespace hoverlab::testing;

const std::string kDir = std::string(HOVERLAB_SOURCE_DIR) + "/docs/examples/identify/";

std::string Provenance(const char* what, unsigned seed, double rate_hz) {
  const TrueRotor r;
  char text[1024];
  std::snprintf(text, sizeof text,
                "# SYNTHETIC %s log, not a measurement: written by tests/identify/example_log_test.cpp\n"
                "# (tests/identify/synthetic_stand.h, seed %u, %g Hz) from k_T = %g N/(rad/s)^2, k_Q = %g "
                "N*m/(rad/s)^2,\n"
                "# speed = %g rad/s * command + %g rad/s above a dead band of %g, tau_up = %g s, tau_down = %g s,\n"
                "# dead time %g s; noise 1 %% thrust, 2 %% torque, 15 rpm speed, plus load-cell offsets.\n",
                what, seed, rate_hz, r.k_t, r.k_q, r.slope, r.intercept, r.dead_band, r.tau_up, r.tau_down,
                r.dead_time);
  return text;
}

std::string Sweep() { return RcbenchmarkCsv({}, {}, SweepHolds(), 40.0, 16, Provenance("thrust-stand sweep", 16, 40)); }
std::string Steps() { return RcbenchmarkCsv({}, {}, StepHolds(), 200.0, 17, Provenance("step-test", 17, 200)); }

TEST(ExampleLogTest, ShippedExamplesAreTheGeneratorsOutput) {
  if (std::getenv("HOVERLAB_WRITE_EXAMPLES") != nullptr) {
    std::ofstream(kDir + "stand-sweep.csv", std::ios::binary) << Sweep();
    std::ofstream(kDir + "stand-steps.csv", std::ios::binary) << Steps();
  }
  EXPECT_TRUE(Slurp(kDir + "stand-sweep.csv") == Sweep()) << "regenerate: see the top of this file";
  EXPECT_TRUE(Slurp(kDir + "stand-steps.csv") == Steps()) << "regenerate: see the top of this file";
}

TEST(ExampleLogTest, ShippedExamplesGiveBackTheirCoefficients) {
  const TrueRotor truth;
  const auto sweep = hoverlab::identify::FitSweep({hoverlab::identify::ReadStandLog(kDir + "stand-sweep.csv", {})});
  EXPECT_NEAR(sweep.thrust_coefficient.value / truth.k_t, 1, 0.02);
  EXPECT_NEAR(sweep.drag_coefficient.value / truth.k_q, 1, 0.05);
  hoverlab::identify::StandLogOptions options;
  options.require_thrust = options.require_torque = false;
  const auto steps = hoverlab::identify::FitSteps({hoverlab::identify::ReadStandLog(kDir + "stand-steps.csv", options)});
  ASSERT_TRUE(steps.time_constant_up && steps.time_constant_down);
  EXPECT_NEAR(steps.time_constant_up->value / truth.tau_up, 1, 0.1);
  EXPECT_NEAR(steps.time_constant_down->value / truth.tau_down, 1, 0.1);
}

}  // namespace
