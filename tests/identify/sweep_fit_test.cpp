// identify/sweep_fit.h on synthetic stand logs from known coefficients
// (tests/identify/synthetic_stand.h): accuracy, the coverage of the 95 %
// intervals over 100 seeded logs, and the refusals.
#include "identify/sweep_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "common/errors.h"
#include "tests/identify/synthetic_stand.h"

namespace {

using hoverlab::InputError;
using hoverlab::identify::FitSweep;
using hoverlab::identify::ParseStandLog;
using hoverlab::identify::StandLog;
using hoverlab::testing::Hold;
using hoverlab::testing::RcbenchmarkCsv;
using hoverlab::testing::SensorNoise;
using hoverlab::testing::SweepHolds;
using hoverlab::testing::TrueRotor;

constexpr double kRate = 40.0;  // Hz, what RCbenchmark logs continuously at

StandLog Log(const std::vector<Hold>& holds, unsigned seed, const TrueRotor& rotor = {}, const SensorNoise& noise = {}) {
  return ParseStandLog(RcbenchmarkCsv(rotor, noise, holds, kRate, seed), "sweep.csv", {});
}

bool Covers(const hoverlab::identify::Estimate& e, double truth) { return e.lo <= truth && truth <= e.hi; }

TEST(SweepFitTest, RecoversCoefficientsAndThrottleMapFromOneNoisySweep) {
  const TrueRotor truth;
  const auto fit = FitSweep({Log(SweepHolds(), 1)});
  EXPECT_EQ(fit.spinning_points, 17);
  EXPECT_EQ(fit.points.size(), 19u) << "a stopped point at each end gives the tare";
  EXPECT_NEAR(fit.thrust_coefficient.value / truth.k_t, 1.0, 0.02);
  EXPECT_NEAR(fit.drag_coefficient.value / truth.k_q, 1.0, 0.05);
  EXPECT_NEAR(fit.throttle_map.slope.value / truth.slope, 1.0, 0.01);
  EXPECT_NEAR(fit.throttle_map.intercept.value, truth.intercept, 5.0);
  EXPECT_DOUBLE_EQ(fit.throttle_map.dead_band, 0.05) << "midway between stopped at 0 and spinning at 0.1";
  EXPECT_EQ(fit.throttle_map.table_command.size(), 18u);
  EXPECT_TRUE(fit.throttle_map.table_increasing);
  EXPECT_NEAR(fit.speed_max_measured_rad_s, truth.slope * 0.9 + truth.intercept, 2.0);
  EXPECT_GT(fit.thrust_rms_residual_n, 0.0);
  EXPECT_EQ(fit.thrust_coefficient.unit, "N/(rad/s)^2");
  EXPECT_EQ(fit.thrust_coefficient.dof, 16);
  EXPECT_TRUE(fit.notes.empty());
  EXPECT_TRUE(fit.weighted) << "every point averages about 60 rows";
}

TEST(SweepFitTest, IntervalsCoverTheTruthInAtLeast93Of100SeededSweeps) {
  const TrueRotor truth;
  int thrust = 0, drag = 0, slope = 0;
  double worst_kt = 0, worst_kq = 0;
  for (unsigned seed = 1; seed <= 100; ++seed) {
    const auto fit = FitSweep({Log(SweepHolds(), 1000 + seed)});
    thrust += Covers(fit.thrust_coefficient, truth.k_t);
    drag += Covers(fit.drag_coefficient, truth.k_q);
    slope += Covers(fit.throttle_map.slope, truth.slope);
    worst_kt = std::max(worst_kt, std::abs(fit.thrust_coefficient.value / truth.k_t - 1));
    worst_kq = std::max(worst_kq, std::abs(fit.drag_coefficient.value / truth.k_q - 1));
  }
  EXPECT_GE(thrust, 93);
  EXPECT_GE(drag, 93);
  EXPECT_GE(slope, 93);
  EXPECT_LT(worst_kt, 0.02);
  EXPECT_LT(worst_kq, 0.05);
  std::printf("coverage of 100 sweeps: k_T %d, k_Q %d, slope %d; worst error k_T %.3g %%, k_Q %.3g %%\n", thrust,
              drag, slope, 100 * worst_kt, 100 * worst_kq);
}

TEST(SweepFitTest, OneRowPerStepIsFittedUnweightedWithHc3) {
  // The stand software's step sequences may log one averaged row per step, at its end.
  const StandLog full = Log(SweepHolds(), 10);
  StandLog log = full;
  for (auto* column : {&log.time_s, &log.command, &log.speed_rad_s, &log.thrust_n, &log.torque_n_m}) column->clear();
  log.line.clear();
  for (int i = 0; i < full.rows(); ++i) {
    const size_t k = static_cast<size_t>(i);
    if (i + 1 < full.rows() && full.command[k + 1] == full.command[k]) continue;  // keep each hold's last row
    log.time_s.push_back(full.time_s[k]);
    log.command.push_back(full.command[k]);
    log.speed_rad_s.push_back(full.speed_rad_s[k]);
    log.thrust_n.push_back(full.thrust_n[k]);
    log.torque_n_m.push_back(full.torque_n_m[k]);
    log.line.push_back(full.line[k]);
  }
  ASSERT_EQ(log.rows(), 19);
  const auto fit = FitSweep({log});
  EXPECT_FALSE(fit.weighted);
  EXPECT_EQ(fit.spinning_points, 17);
  EXPECT_NEAR(fit.thrust_coefficient.value / TrueRotor{}.k_t, 1.0, 0.02);
  EXPECT_NEAR(fit.drag_coefficient.value / TrueRotor{}.k_q, 1.0, 0.05);
  EXPECT_LT(fit.thrust_coefficient.lo, TrueRotor{}.k_t * 1.02);
  EXPECT_GT(fit.thrust_coefficient.hi, TrueRotor{}.k_t * 0.98);
}

TEST(SweepFitTest, WithoutAStoppedPointThereIsNoTareAndTheFitSaysSo) {
  std::vector<Hold> holds = SweepHolds();
  holds.front().pwm_us = holds.back().pwm_us = 1200;
  SensorNoise noise;
  noise.thrust_offset_n = 0.0;
  noise.torque_offset_n_m = 0.0;
  const auto fit = FitSweep({Log(holds, 3, {}, noise)});
  ASSERT_EQ(fit.notes.size(), 1u);
  EXPECT_NE(fit.notes[0].find("no tare"), std::string::npos);
  EXPECT_NEAR(fit.thrust_coefficient.value / TrueRotor{}.k_t, 1.0, 0.02);
}

TEST(SweepFitTest, NegativeThrustOfAPusherMountIsFittedByMagnitude) {
  std::string csv = RcbenchmarkCsv({}, {}, SweepHolds(), kRate, 4);
  StandLog log = ParseStandLog(csv, "pusher.csv", {});
  for (double& t : log.thrust_n) t = -t;
  const auto fit = FitSweep({log});
  EXPECT_NEAR(fit.thrust_coefficient.value / TrueRotor{}.k_t, 1.0, 0.02);
  EXPECT_NE(fit.notes.at(0).find("negative"), std::string::npos);
}

std::string Refusal(const std::vector<StandLog>& logs) {
  try {
    FitSweep(logs);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(SweepFitTest, OneSettledPointIsRefusedNamingFileLineAndColumn) {
  const std::string message = Refusal({Log({{2.0, 1000}, {2.0, 1500}}, 5)});
  EXPECT_EQ(message.rfind("sweep.csv:161: column 2 (ESC signal (\xC2\xB5s)): 1 settled point(s) with the motor spinning", 0),
            0u)
      << message;
}

TEST(SweepFitTest, CommandsHeldShorterThanTheSettlingTimeGiveNoPoints) {
  std::vector<Hold> holds;
  for (double pwm = 1100; pwm <= 1900; pwm += 50) holds.push_back({0.3, pwm});
  EXPECT_NE(Refusal({Log(holds, 6)}).find("0 settled point(s)"), std::string::npos);
}

TEST(SweepFitTest, SaturatedSpeedAtTheTopIsRefused) {
  TrueRotor rotor;
  std::vector<Hold> holds = SweepHolds();
  holds.insert(holds.end() - 1, Hold{2.0, 2000});
  // The ESC cannot go faster than at 1900 us: speed at 2000 us stays there.
  std::string csv = RcbenchmarkCsv(rotor, {}, holds, kRate, 7);
  StandLog log = ParseStandLog(csv, "sat.csv", {});
  const double top = rotor.slope * 0.9 + rotor.intercept;
  for (int i = 0; i < log.rows(); ++i) {
    if (log.command[static_cast<size_t>(i)] > 0.95) log.speed_rad_s[static_cast<size_t>(i)] = top + (i % 3 - 1);
  }
  const std::string message = Refusal({log});
  EXPECT_NE(message.find("saturates"), std::string::npos) << message;
  EXPECT_EQ(message.rfind("sat.csv:", 0), 0u) << message;
}

TEST(SweepFitTest, TwoLogsAreFittedTogetherEachWithItsOwnTare) {
  SensorNoise other;
  other.thrust_offset_n = -0.2;
  const auto fit = FitSweep({Log(SweepHolds(), 8), Log(SweepHolds(), 9, {}, other)});
  EXPECT_EQ(fit.spinning_points, 34);
  EXPECT_NEAR(fit.thrust_coefficient.value / TrueRotor{}.k_t, 1.0, 0.01);
}

}  // namespace
