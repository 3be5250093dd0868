// identify/pendulum_fit.h and identify/gyro_log.h on synthetic swings
// (tests/identify/synthetic_gyro.h): the period, the coverage of its 95 %
// interval over 100 seeded logs (white and correlated noise), and the refusals.
#include "identify/pendulum_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/errors.h"
#include "tests/identify/synthetic_gyro.h"

namespace {

using hoverlab::InputError;
using hoverlab::identify::FitPendulum;
using hoverlab::identify::ParseGyroLog;
using hoverlab::testing::GyroCsv;
using hoverlab::testing::TrueSwing;

std::string Refusal(const std::string& csv) {
  try {
    FitPendulum(ParseGyroLog(csv, "gyro.csv"));
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(PendulumFitTest, RecoversTheUndampedPeriodOnTheSwingingAxis) {
  const TrueSwing truth;
  const auto fit = FitPendulum(ParseGyroLog(GyroCsv(truth, 1, 1), "gyro.csv"));
  EXPECT_EQ(fit.axis, 1) << "the axis with the largest swing";
  EXPECT_NEAR(fit.period_s.value / truth.period_s, 1.0, 0.002);
  EXPECT_LT(fit.period_s.lo, truth.period_s);
  EXPECT_GT(fit.period_s.hi, truth.period_s);
  EXPECT_NEAR(fit.damping_ratio, truth.damping_ratio, 0.002);
  EXPECT_NEAR(fit.bias_rad_s, truth.bias_rad_s, 0.003);
  EXPECT_NEAR(fit.amplitude_rad_s, truth.amplitude_rad_s, 0.02);
  EXPECT_GT(fit.damped_period_s, fit.period_s.value);
  EXPECT_NEAR(fit.cycles, 15.0 / 1.4, 0.1);
  EXPECT_EQ(fit.period_s.unit, "s");
}

int Coverage(TrueSwing truth, unsigned first_seed) {
  int covered = 0;
  for (unsigned seed = first_seed; seed < first_seed + 100; ++seed) {
    const auto fit = FitPendulum(ParseGyroLog(GyroCsv(truth, seed), "gyro.csv"));
    covered += fit.period_s.lo <= truth.period_s && truth.period_s <= fit.period_s.hi;
  }
  return covered;
}

TEST(PendulumFitTest, IntervalCoversTheTruthInAtLeast93Of100SeededSwings) {
  const int white = Coverage(TrueSwing{}, 100);
  TrueSwing correlated;
  correlated.correlation = 0.6;  // gyro noise at a high rate is rarely white
  const int ar1 = Coverage(correlated, 300);
  EXPECT_GE(white, 93);
  EXPECT_GE(ar1, 93);
  std::printf("coverage of 100 swings: white noise %d, AR(1) 0.6 noise %d\n", white, ar1);
}

TEST(PendulumFitTest, AWindowSelectsPartOfTheLog) {
  hoverlab::identify::PendulumOptions options;
  options.from_s = 2.0;
  options.to_s = 10.0;
  const auto fit = FitPendulum(ParseGyroLog(GyroCsv(TrueSwing{}, 2), "gyro.csv"), options);
  EXPECT_EQ(fit.first_line, 2 + 200);
  EXPECT_NEAR(fit.period_s.value / 1.40, 1.0, 0.003);
}

TEST(PendulumFitTest, NoSwingOrTooFewCyclesIsRefused) {
  TrueSwing still;
  still.amplitude_rad_s = 0.0;
  EXPECT_NE(Refusal(GyroCsv(still, 3)).find("no swing"), std::string::npos) << Refusal(GyroCsv(still, 3));
  TrueSwing short_log;
  short_log.duration_s = 3.0;  // about two cycles
  const std::string message = Refusal(GyroCsv(short_log, 4));
  EXPECT_EQ(message.rfind("gyro.csv:301: column 2 (Gyro X (deg/s)): no swing:", 0), 0u) << message;
}

TEST(PendulumFitTest, GyroLogsAreReadWithUnitsAndRefusedNamingLineAndColumn) {
  const auto log = ParseGyroLog("time_s,gyro_z_rad_s\n0,1\n0.01,2\n", "g.csv");
  EXPECT_EQ(log.column[2], 2);
  EXPECT_TRUE(log.rate_rad_s[0].empty());
  EXPECT_DOUBLE_EQ(log.rate_rad_s[2][1], 2.0);
  const auto deg = ParseGyroLog("Time (ms),Gyro Y (deg/s)\n0,180\n10,90\n", "g.csv");
  EXPECT_DOUBLE_EQ(deg.time_s[1], 0.01);
  EXPECT_NEAR(deg.rate_rad_s[1][0], std::numbers::pi, 1e-12);
  const auto message = [](const std::string& text) {
    try {
      ParseGyroLog(text, "g.csv");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("time_s,accel_x\n0,1\n"),
            "g.csv:1: column 3 (past the last of 2): no gyro column (\"Gyro X (rad/s)\", \"(deg/s)\", or gyro_x_rad_s; "
            "likewise y, z)");
  EXPECT_EQ(message("Time (s),Gyro X (rpm)\n"), "g.csv:1: column 2 (Gyro X (rpm)): unit 'rpm' is not one of rad/s, deg/s "
                                               "(docs/identify.md)");
  EXPECT_EQ(message("time_s,gyro_x_rad_s\n0,1\n0.1,x\n"), "g.csv:3: column 2 (gyro_x_rad_s): 'x' is not a finite number");
  EXPECT_EQ(message("time_s,gyro_x_rad_s\n0,1\n0.1,1\n0.1,1\n"),
            "g.csv:4: column 1 (time_s): time does not increase (0.100000 s after 0.100000 s on line 3)");
  EXPECT_EQ(message(""), "g.csv:1: column 1: no header and no data (empty, or only blank lines and comments)");
}

}  // namespace
