// Every metric on a first-order step with a closed-form answer:
// y(t) = y0 + D (1 - exp(-t / T)) toward r = y0 + D over [0, t1].
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>

#include "common/errors.h"
#include "validate/metrics.h"
#include "validate/random.h"

namespace hoverlab::validate {
namespace {

constexpr double kT = 0.3;    // time constant, s
constexpr double kT1 = 4.0;   // run length, s
constexpr double kDt = 1e-4;  // sample period, s

struct FirstOrder {
  std::vector<double> t, y;
};

FirstOrder Response(double y0, double step, double delay = 0) {
  FirstOrder out;
  const int n = static_cast<int>(std::lround(kT1 / kDt));
  for (int k = 0; k <= n; ++k) {
    const double t = k * kDt;
    out.t.push_back(t);
    const double s = std::max(0.0, t - delay);
    out.y.push_back(y0 + step * (1 - std::exp(-s / kT)));
  }
  return out;
}

TEST(StepMetrics, FirstOrderUpStepHasTheClosedFormValues) {
  const double D = 0.5;
  const FirstOrder r = Response(0.0, D);
  const StepMetrics m = ComputeStepMetrics(r.t, r.y, {{0.0, D}});
  ASSERT_TRUE(m.rise_time_s && m.settling_time_s && m.overshoot_pct);
  EXPECT_NEAR(*m.rise_time_s, kT * std::log(9.0), 1e-6);
  EXPECT_NEAR(*m.settling_time_s, kT * std::log(50.0), 1e-6);
  EXPECT_NEAR(*m.overshoot_pct, 0.0, 1e-12);
  EXPECT_NEAR(m.iae, D * kT * (1 - std::exp(-kT1 / kT)), 1e-7);
  EXPECT_NEAR(m.ise, D * D * kT / 2 * (1 - std::exp(-2 * kT1 / kT)), 1e-7);
  // Mean of D exp(-t/T) over the last 10 % of the run.
  const double a = 0.9 * kT1;
  const double sse = D * kT / (kT1 - a) * (std::exp(-a / kT) - std::exp(-kT1 / kT));
  EXPECT_NEAR(m.steady_state_error, sse, 1e-9);
}

TEST(StepMetrics, DownStepFromAnOffsetIsMeasuredFromItsOwnStart) {
  // "Four-Rotor Aerial Robot"'s shape: from pi/4 back to 0.
  const double y0 = std::numbers::pi / 4;
  const FirstOrder r = Response(y0, -y0);
  const StepMetrics m = ComputeStepMetrics(r.t, r.y, {{0.0, 0.0}});
  ASSERT_TRUE(m.rise_time_s && m.settling_time_s);
  EXPECT_NEAR(*m.rise_time_s, kT * std::log(9.0), 1e-6);
  EXPECT_NEAR(*m.settling_time_s, kT * std::log(50.0), 1e-6);
  EXPECT_NEAR(m.iae, y0 * kT * (1 - std::exp(-kT1 / kT)), 1e-7);
}

TEST(StepMetrics, OvershootOfAnUnderdampedSecondOrderMatchesTheFormula) {
  // y = 1 - e^{-z w t} (cos wd t + z / sqrt(1 - z^2) sin wd t): overshoot exp(-pi z / sqrt(1 - z^2)).
  const double z = 0.3, w = 8.0, wd = w * std::sqrt(1 - z * z);
  std::vector<double> t, y;
  for (int k = 0; k <= 40000; ++k) {
    const double s = k * kDt;
    t.push_back(s);
    y.push_back(1 - std::exp(-z * w * s) * (std::cos(wd * s) + z / std::sqrt(1 - z * z) * std::sin(wd * s)));
  }
  const StepMetrics m = ComputeStepMetrics(t, y, {{0.0, 1.0}});
  ASSERT_TRUE(m.overshoot_pct);
  EXPECT_NEAR(*m.overshoot_pct, 100 * std::exp(-std::numbers::pi * z / std::sqrt(1 - z * z)), 1e-3);
}

TEST(StepMetrics, TwoStepsReportTheWorstStepAndTheSummedIntegrals) {
  // Step up at 0 with T, then at 2 s back down: segments tile the run.
  const double D = 1.0;
  std::vector<double> t, y;
  for (int k = 0; k <= 50000; ++k) {
    const double s = k * kDt;
    t.push_back(s);
    if (s < 2.0) {
      y.push_back(D * (1 - std::exp(-s / kT)));
    } else {
      const double y_at_2 = D * (1 - std::exp(-2.0 / kT));
      y.push_back(y_at_2 * std::exp(-(s - 2.0) / (2 * kT)));  // slower on the way down
    }
  }
  const StepMetrics m = ComputeStepMetrics(t, y, {{0.0, D}, {2.0, 0.0}});
  ASSERT_TRUE(m.settling_time_s && m.rise_time_s);
  EXPECT_NEAR(*m.rise_time_s, 2 * kT * std::log(9.0), 1e-3);  // the slower step
  const double y_at_2 = D * (1 - std::exp(-2.0 / kT));
  EXPECT_NEAR(*m.settling_time_s, 2 * kT * std::log(50.0), 1e-3);  // band: 2 % of the second step, y_at_2
  const double iae1 = D * kT * (1 - std::exp(-2.0 / kT));
  const double iae2 = y_at_2 * 2 * kT * (1 - std::exp(-3.0 / (2 * kT)));
  EXPECT_NEAR(m.iae, iae1 + iae2, 1e-6);
}

TEST(StepMetrics, AStepThatNeverSettlesHasNoSettlingTime) {
  const FirstOrder r = Response(0.0, 0.5);
  const StepMetrics m = ComputeStepMetrics(r.t, r.y, {{0.0, 1.0}});  // only reaches half
  EXPECT_FALSE(m.settling_time_s.has_value());
  EXPECT_FALSE(m.rise_time_s.has_value());
  EXPECT_NEAR(m.steady_state_error, 0.5, 1e-3);
}

TEST(StepMetrics, RegulationWithoutAStepHasOnlyTheIntegralsAndTheError) {
  // An offset below min_step (1e-3) is not a step.
  std::vector<double> t, y;
  for (int k = 0; k <= 1000; ++k) {
    t.push_back(k * 1e-3);
    y.push_back(5e-4);
  }
  const StepMetrics m = ComputeStepMetrics(t, y, {{0.0, 0.0}});
  EXPECT_FALSE(m.rise_time_s || m.settling_time_s || m.overshoot_pct);
  EXPECT_NEAR(m.iae, 5e-4, 1e-12);
  EXPECT_NEAR(m.ise, 2.5e-7, 1e-15);
  EXPECT_NEAR(m.steady_state_error, 5e-4, 1e-12);
}

TEST(MotorMetrics, PeakRmsAndSaturationOfAKnownSequence) {
  // Two motors, four ticks; ticks 1 and 3 have a motor at a limit.
  const std::vector<double> u = {0.5, 0.5, 1.0, 0.2, 0.4, 0.6, 0.0, 0.8};
  const MotorMetrics m = ComputeMotorMetrics(u, 2, {0.5, 0.4}, 1e-3);
  EXPECT_DOUBLE_EQ(m.peak_motor_command, 1.0);
  double sum = 0;
  for (double v : u) sum += v * v;
  EXPECT_DOUBLE_EQ(m.rms_motor_command, std::sqrt(sum / 8));
  EXPECT_DOUBLE_EQ(m.saturation_fraction, 0.5);
  // Deviations from (0.5, 0.4): 0 0.1 0.5 -0.2 -0.1 0.2 -0.5 0.4.
  ASSERT_TRUE(m.rms_motor_deviation.has_value());
  EXPECT_NEAR(*m.rms_motor_deviation, std::sqrt((0.01 + 0.25 + 0.04 + 0.01 + 0.04 + 0.25 + 0.16) / 8), 1e-15);
}

// Commands of two motors with different trims, one sample per millisecond.
struct TwoMotorCommands {
  std::vector<double> trim = {0.42, 0.31};
  std::vector<double> u;
  double period_s = 1e-3;
  // deviation(k, i) added to motor i's trim at tick k.
  template <typename F>
  TwoMotorCommands(int ticks, F deviation) {
    for (int k = 0; k < ticks; ++k) {
      for (int i = 0; i < 2; ++i) u.push_back(trim[static_cast<std::size_t>(i)] + deviation(k, i));
    }
  }
};

// Steady-state gain of y_k = a (y_(k-1) + d_k - d_(k-1)) at w.
double HighPassGain(double a, double w, double period_s) {
  const std::complex<double> z = std::exp(std::complex<double>(0, -w * period_s));
  return a * std::abs(1.0 - z) / std::abs(1.0 - a * z);
}

TEST(MotorMetrics, ACommandHeldAtTrimDeviatesByNothing) {
  const TwoMotorCommands c(5000, [](int, int) { return 0.0; });
  const MotorMetrics m = ComputeMotorMetrics(c.u, 2, c.trim, c.period_s);
  ASSERT_TRUE(m.rms_motor_deviation.has_value());
  EXPECT_EQ(*m.rms_motor_deviation, 0.0);
  EXPECT_EQ(m.rms_motor_deviation_hf, 0.0);
  EXPECT_GT(m.rms_motor_command, 0.3);  // the old metric sees the hover level
  // Without a trim per motor the deviation is undefined, not 0.
  EXPECT_FALSE(ComputeMotorMetrics(c.u, 2, {0.42}, c.period_s).rms_motor_deviation.has_value());
}

TEST(MotorMetrics, ASinusoidAboutTrimHasRmsAmplitudeOverRootTwo) {
  // 50 Hz, 20 samples a period, 200 whole periods; the motors out of phase.
  const double amplitude = 0.05, w = 2 * std::numbers::pi * 50;
  const TwoMotorCommands c(4000, [&](int k, int i) { return amplitude * std::sin(w * k * 1e-3 + i * 1.3); });
  const MotorMetrics m = ComputeMotorMetrics(c.u, 2, c.trim, c.period_s);
  ASSERT_TRUE(m.rms_motor_deviation.has_value());
  EXPECT_NEAR(*m.rms_motor_deviation, amplitude / std::sqrt(2.0), 1e-12);
  // Above the 20 Hz corner the high-pass keeps A |H| / sqrt(2) once its
  // 8 ms start-up has passed (over 4 s a 3e-4 A effect; a = 1 / (1 + w_c T)
  // instead of exp(-w_c T) would be 3.6e-4 A off).
  const double a = std::exp(-2 * std::numbers::pi * 20 * c.period_s);
  const double gain = HighPassGain(a, w, c.period_s);
  EXPECT_GT(gain, 0.85);
  EXPECT_NEAR(m.rms_motor_deviation_hf, amplitude * gain / std::sqrt(2.0), 1e-3 * amplitude * gain);
}

TEST(MotorMetrics, ASlowSinusoidOrRampHasASmallHighFrequencyPart) {
  // 0.5 Hz, amplitude 0.05: the deviation is large, its part above 20 Hz is not.
  const double amplitude = 0.05, w = 2 * std::numbers::pi * 0.5;
  const TwoMotorCommands slow(4000, [&](int k, int) { return amplitude * std::sin(w * k * 1e-3); });
  const MotorMetrics s = ComputeMotorMetrics(slow.u, 2, slow.trim, slow.period_s);
  EXPECT_NEAR(*s.rms_motor_deviation, amplitude / std::sqrt(2.0), 1e-12);
  const double a = std::exp(-2 * std::numbers::pi * 20 * slow.period_s);
  EXPECT_NEAR(s.rms_motor_deviation_hf, amplitude * HighPassGain(a, w, slow.period_s) / std::sqrt(2.0),
              1e-3 * amplitude);
  EXPECT_LT(s.rms_motor_deviation_hf, 0.03 * *s.rms_motor_deviation);

  // A ramp of 0.1 per second tends to a s T / (1 - a) = 7.5e-4, about s / (2 pi f_c).
  const double slope = 0.1;
  const TwoMotorCommands ramp(2000, [&](int k, int) { return slope * k * 1e-3; });
  const MotorMetrics r = ComputeMotorMetrics(ramp.u, 2, ramp.trim, ramp.period_s);
  const double settled = a * slope * 1e-3 / (1 - a);
  EXPECT_NEAR(settled, slope / (2 * std::numbers::pi * 20), 1e-4);
  EXPECT_LT(r.rms_motor_deviation_hf, settled);
  EXPECT_GT(r.rms_motor_deviation_hf, 0.99 * settled);  // all but the first few ms at the steady value
  EXPECT_LT(r.rms_motor_deviation_hf, 0.01 * *r.rms_motor_deviation);
}

TEST(MotorMetrics, WhiteNoiseAboutTrimKeepsTheHighPassShareOfItsPower) {
  // White noise of variance s^2 leaves the high-pass with s^2 times the sum
  // of its squared impulse response a, a (a - 1), a^2 (a - 1), ...: 2 a^2 / (1 + a).
  RandomStream noise(3, 0);
  const double sigma = 0.01;
  const TwoMotorCommands c(20000, [&](int, int) { return sigma * noise.Normal(); });
  const MotorMetrics m = ComputeMotorMetrics(c.u, 2, c.trim, c.period_s);
  const double a = std::exp(-2 * std::numbers::pi * 20 * c.period_s);
  EXPECT_NEAR(*m.rms_motor_deviation, sigma, 0.02 * sigma);
  EXPECT_NEAR(m.rms_motor_deviation_hf, sigma * std::sqrt(2 * a * a / (1 + a)), 0.02 * sigma);
  // A corner above the noise band's middle keeps less of it.
  MotorMetricOptions high;
  high.high_pass_corner_hz = 200;
  EXPECT_LT(ComputeMotorMetrics(c.u, 2, c.trim, c.period_s, high).rms_motor_deviation_hf,
            0.7 * m.rms_motor_deviation_hf);
}

TEST(UnwrapTowards, BringsAnAngleWithinPiOfTheTarget) {
  EXPECT_NEAR(UnwrapTowards(-3.0, 3.0), 2 * std::numbers::pi - 3.0, 1e-12);
  EXPECT_NEAR(UnwrapTowards(0.2, 0.0), 0.2, 1e-12);
}

TEST(MotorMetrics, ZeroSamplePeriodThrowsInternalError) {
  const std::vector<double> u = {0.5, 0.5};
  try {
    ComputeMotorMetrics(u, 2, {0.5, 0.5}, 0.0);
    FAIL() << "no InternalError for a zero sample period";
  } catch (const InternalError& e) {
    EXPECT_TRUE(e.file().ends_with("validate/metrics.cpp"));
    EXPECT_EQ(e.condition(), "sample_period_s > 0");
  }
}

}  // namespace
}  // namespace hoverlab::validate
