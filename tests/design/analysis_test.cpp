#include "design/analysis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Complex = std::complex<double>;
constexpr double kPi = std::numbers::pi;

TEST(DescribeEigenvalues, ContinuousPairHasDampingAndFrequency) {
  Eigen::VectorXcd e(2);
  e << Complex(-1, 2), Complex(-1, -2);
  const auto info = DescribeEigenvalues(e, 0);
  ASSERT_EQ(info.size(), 2u);
  EXPECT_NEAR(info[0].natural_frequency_rad_s, std::sqrt(5.0), 1e-14);
  EXPECT_NEAR(info[0].damping_ratio, 1 / std::sqrt(5.0), 1e-14);
}

TEST(DescribeEigenvalues, DiscretePoleMapsBackThroughLog) {
  const double dt = 0.002;
  const Complex s(-3, 7);
  Eigen::VectorXcd e(1);
  e << std::exp(s * dt);
  const auto info = DescribeEigenvalues(e, dt);
  EXPECT_NEAR(info[0].s.real(), -3, 1e-9);
  EXPECT_NEAR(info[0].s.imag(), 7, 1e-9);
  EXPECT_NEAR(info[0].magnitude, std::exp(-3 * dt), 1e-15);
  EXPECT_NEAR(info[0].damping_ratio, 3 / std::sqrt(58.0), 1e-9);
}

TEST(IsStable, UnitCircleAndHalfPlane) {
  Eigen::VectorXcd inside(2), on(1), lhp(1);
  inside << Complex(0.5, 0.5), Complex(0.99, 0);
  on << Complex(1, 0);
  lhp << Complex(-0.1, 3);
  EXPECT_TRUE(IsStable(inside, 0.01));
  EXPECT_FALSE(IsStable(on, 0.01));
  EXPECT_TRUE(IsStable(lhp, 0));
  EXPECT_FALSE(IsStable(inside, 0));
}

TEST(LoopMargins, IntegratorHasNinetyDegreesAndInfiniteGainMargin) {
  const double k = 5;
  const auto m = ComputeLoopMargins([k](double w) { return k / Complex(0, w); }, 0);
  ASSERT_TRUE(m.phase_margin_deg && m.gain_crossover_rad_s && m.delay_margin_s);
  EXPECT_NEAR(*m.phase_margin_deg, 90, 1e-8);
  EXPECT_NEAR(*m.gain_crossover_rad_s, k, 1e-9);
  EXPECT_NEAR(*m.delay_margin_s, (kPi / 2) / k, 1e-9);
  EXPECT_FALSE(m.gain_margin_db.has_value());
  EXPECT_NEAR(m.disk_margin, 2, 1e-9);  // |1 + L| = |1 - L| for imaginary L
  EXPECT_FALSE(m.disk_gain_margin_db.has_value());
  EXPECT_NEAR(m.disk_phase_margin_deg, 90, 1e-7);
}

TEST(LoopMargins, IntegratorWithDoubleLagHasGainMarginTwo) {
  // L = k / (s (s+1)^2): phase -180 deg at w = 1 where |L| = k/2.
  const double k = 1;
  auto L = [k](double w) {
    const Complex s(0, w);
    return k / (s * (s + 1.0) * (s + 1.0));
  };
  const auto m = ComputeLoopMargins(L, 0);
  ASSERT_TRUE(m.gain_margin_db && m.phase_crossover_rad_s && m.phase_margin_deg);
  EXPECT_NEAR(*m.gain_margin_db, 20 * std::log10(2.0), 1e-9);
  EXPECT_NEAR(*m.phase_crossover_rad_s, 1, 1e-9);
  // Gain crossover: w (1 + w^2) = 1.
  double wc = 0.68;
  for (int i = 0; i < 50; ++i) wc -= (wc * (1 + wc * wc) - 1) / (1 + 3 * wc * wc);
  EXPECT_NEAR(*m.gain_crossover_rad_s, wc, 1e-9);
  EXPECT_NEAR(*m.phase_margin_deg, (kPi / 2 - 2 * std::atan(wc)) * 180 / kPi, 1e-7);
}

TEST(LoopMargins, DiscreteIntegratorMatchesClosedForm) {
  // L(z) = k dt / (z - 1): crossover at 2 sin(w dt / 2) = k dt, PM = pi/2 - w_c dt / 2,
  // phase crossover at Nyquist with L = -k dt / 2.
  const double dt = 0.01, k = 20;
  auto L = [=](double w) { return k * dt / (std::exp(Complex(0, w * dt)) - 1.0); };
  const auto m = ComputeLoopMargins(L, dt);
  const double wc = 2 / dt * std::asin(k * dt / 2);
  ASSERT_TRUE(m.phase_margin_deg && m.gain_margin_db && m.delay_margin_samples);
  EXPECT_NEAR(*m.gain_crossover_rad_s, wc, 1e-8);
  EXPECT_NEAR(*m.phase_margin_deg, (kPi / 2 - wc * dt / 2) * 180 / kPi, 1e-7);
  EXPECT_NEAR(*m.gain_margin_db, 20 * std::log10(2 / (k * dt)), 1e-9);
  EXPECT_NEAR(*m.phase_crossover_rad_s, kPi / dt, 1e-9);
  EXPECT_NEAR(*m.delay_margin_samples, (kPi / 2 - wc * dt / 2) / (wc * dt), 1e-7);
}

TEST(LoopMargins, StaticGainDiskMarginIsClosedForm) {
  // L = 0.5: alpha = 2 (1 + 0.5) / (1 - 0.5) = 6, disk PM = 2 atan(3).
  const auto m = ComputeLoopMargins([](double) { return Complex(0.5, 0); }, 0);
  EXPECT_NEAR(m.disk_margin, 6, 1e-12);
  EXPECT_NEAR(m.disk_phase_margin_deg, 2 * std::atan(3.0) * 180 / kPi, 1e-10);
  EXPECT_FALSE(m.phase_margin_deg.has_value());
  EXPECT_FALSE(m.gain_margin_db.has_value());
}

TEST(LoopMargins, DiskMarginRefinementMatchesDenseSearch) {
  auto L = [](double w) {
    const Complex s(0, w);
    return 4.0 * (s + 2.0) / (s * (s * s + 1.2 * s + 9.0));
  };
  const auto m = ComputeLoopMargins(L, 0);
  double best = 1e300;
  for (int i = 0; i <= 400000; ++i) {
    const double w = 1e-2 * std::pow(1e4, i / 400000.0);
    const Complex l = L(w);
    best = std::min(best, 2 * std::abs(1.0 + l) / std::abs(1.0 - l));
  }
  EXPECT_LE(m.disk_margin, best + 1e-12);
  EXPECT_NEAR(m.disk_margin, best, 1e-6);
  // The disk margin can never exceed what the classical margins allow.
  ASSERT_TRUE(m.phase_margin_deg);
  EXPECT_LE(m.disk_phase_margin_deg, *m.phase_margin_deg + 1e-9);
}

TEST(LoopAtATime, ReturnDifferenceIsRatioOfDeterminants) {
  // 1 + L_j = det(I + L) / det(I + L_oo) for any coupled loop matrix.
  Eigen::MatrixXcd L(3, 3);
  L << Complex(1, 2), Complex(0.3, -0.1), Complex(0.2, 0.5), Complex(-0.4, 0.2), Complex(2, -1),
      Complex(0.1, 0.1), Complex(0.5, 0), Complex(0, 0.7), Complex(0.8, 0.3);
  for (int j = 0; j < 3; ++j) {
    Eigen::MatrixXcd I_L = Eigen::MatrixXcd::Identity(3, 3) + L;
    Eigen::MatrixXcd minor(2, 2);
    int a = 0;
    for (int r = 0; r < 3; ++r) {
      if (r == j) continue;
      int b = 0;
      for (int c = 0; c < 3; ++c) {
        if (c == j) continue;
        minor(a, b++) = I_L(r, c);
      }
      ++a;
    }
    const Complex expected = I_L.determinant() / minor.determinant();
    EXPECT_NEAR(std::abs(1.0 + LoopAtATime(L, j) - expected), 0, 1e-13);
  }
}

// One loop: the simultaneous disk margin is the scalar one.
TEST(MultiloopDiskMargin, OneLoopEqualsTheScalarDiskMargin) {
  auto scalar = [](double w) { const Complex s(0, w); return 2.0 / (s * (s + 1.0)); };
  const LoopMargins m = ComputeLoopMargins(scalar, 0);
  const MultiloopDiskMargin mm = ComputeMultiloopDiskMargin(
      [&](double w) { Eigen::MatrixXcd L(1, 1); L(0, 0) = scalar(w); return L; }, 0);
  EXPECT_NEAR(mm.disk_margin, m.disk_margin, 1e-6 * m.disk_margin);
}

// Decoupled loops: mu of a diagonal matrix is its largest entry, so the simultaneous margin
// is the smaller of the two scalar ones (and the D-scaling must not make it smaller).
TEST(MultiloopDiskMargin, DecoupledLoopsGiveTheSmallerScalarMargin) {
  auto l1 = [](double w) { const Complex s(0, w); return 2.0 / (s * (s + 1.0)); };
  auto l2 = [](double w) { const Complex s(0, w); return 0.5 / (s * (0.1 * s + 1.0)); };
  const double expected = std::min(ComputeLoopMargins(l1, 0).disk_margin, ComputeLoopMargins(l2, 0).disk_margin);
  const MultiloopDiskMargin mm = ComputeMultiloopDiskMargin(
      [&](double w) {
        Eigen::MatrixXcd L = Eigen::MatrixXcd::Zero(2, 2);
        L(0, 0) = l1(w);
        L(1, 1) = l2(w);
        return L;
      },
      0);
  EXPECT_NEAR(mm.disk_margin, expected, 1e-6 * expected);
}

// Doyle's spinning body, L = 1/(s^2 + a^2) [[s - a^2, a (s + 1)], [-a (s + 1), s - a^2]], a = 10:
// each loop at a time (the other closed) is 1/s, disk margin 2, but the gains 1.1 and 0.9 at
// once destabilise it, so the simultaneous margin is at most the disk that holds both
// (0.9 = (2 - alpha)/(2 + alpha): alpha = 0.2 / 1.9).
TEST(MultiloopDiskMargin, SpinningBodyHasGoodLoopAtATimeButPoorSimultaneousMargins) {
  const double a = 10;
  auto loop = [a](double w) {
    const Complex s(0, w);
    Eigen::MatrixXcd L(2, 2);
    L << s - a * a, a * (s + 1.0), -a * (s + 1.0), s - a * a;
    return Eigen::MatrixXcd(L / (s * s + a * a));
  };
  for (int j = 0; j < 2; ++j) {
    const LoopMargins m = ComputeLoopMargins([&](double w) { return LoopAtATime(loop(w), j); }, 0);
    EXPECT_GT(m.disk_margin, 1.9);
  }
  const MultiloopDiskMargin mm = ComputeMultiloopDiskMargin(loop, 0);
  EXPECT_GT(mm.disk_margin, 0);
  EXPECT_LE(mm.disk_margin, 0.2 / 1.9);
  // The unstructured bound is sampled on the grid only; the structured one is also refined between.
  EXPECT_GE(mm.disk_margin, mm.unstructured_disk_margin * (1 - 1e-4));
}

TEST(AnalyzeClosedLoop, LqrDoubleIntegratorHasClassicalMargins) {
  // u = -K x with K = [1, sqrt 3] (LQR for Q = I, R = 1): PM >= 60 deg, GM infinite.
  StateSpace plant{Eigen::MatrixXd(2, 2), Eigen::MatrixXd(2, 1), Eigen::MatrixXd::Identity(2, 2),
                   Eigen::MatrixXd::Zero(2, 1), 0};
  plant.A << 0, 1, 0, 0;
  plant.B << 0, 1;
  StateSpace controller{Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 2), Eigen::MatrixXd(1, 0),
                        Eigen::MatrixXd(1, 2), 0};
  controller.D << -1, -std::sqrt(3.0);
  const auto a = AnalyzeClosedLoop(plant, controller, {"u"});
  EXPECT_TRUE(a.stable);
  ASSERT_EQ(a.margins.size(), 1u);
  ASSERT_TRUE(a.margins[0].phase_margin_deg);
  EXPECT_GE(*a.margins[0].phase_margin_deg, 60);
  EXPECT_FALSE(a.margins[0].gain_margin_db.has_value());
  // Closed loop s^2 + sqrt3 s + 1: wn = 1, zeta = sqrt3/2.
  EXPECT_NEAR(a.eigenvalues[0].natural_frequency_rad_s, 1, 1e-12);
  EXPECT_NEAR(a.eigenvalues[0].damping_ratio, std::sqrt(3.0) / 2, 1e-12);
}

TEST(AnalyzeClosedLoop, UnstableLoopIsReported) {
  StateSpace plant{Eigen::MatrixXd(1, 1), Eigen::MatrixXd(1, 1), Eigen::MatrixXd::Identity(1, 1),
                   Eigen::MatrixXd::Zero(1, 1), 0.01};
  plant.A << 1.0;
  plant.B << 1.0;
  StateSpace controller{Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 1), Eigen::MatrixXd(1, 0),
                        Eigen::MatrixXd(1, 1), 0.01};
  controller.D << -3.0;  // z = 1 - 3 = -2
  const auto a = AnalyzeClosedLoop(plant, controller, {"u"});
  EXPECT_FALSE(a.stable);
  EXPECT_NEAR(a.stability_measure, 2, 1e-12);
}

// Plant and controller on different sample times: a caller's bug, an
// InternalError in the Release build.
TEST(AnalyzeClosedLoop, MismatchedSampleTimesThrowInternalError) {
  StateSpace plant{Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Ones(1, 1), Eigen::MatrixXd::Identity(1, 1),
                   Eigen::MatrixXd::Zero(1, 1), 0.01};
  StateSpace controller{Eigen::MatrixXd(0, 0), Eigen::MatrixXd(0, 1), Eigen::MatrixXd(1, 0),
                        Eigen::MatrixXd::Constant(1, 1, -0.5), 0.02};
  try {
    AnalyzeClosedLoop(plant, controller, {"u"});
    FAIL() << "no InternalError for dt 0.01 against 0.02";
  } catch (const InternalError& e) {
    EXPECT_TRUE(e.file().ends_with("design/state_space.cpp"));
    EXPECT_EQ(e.condition(), "plant.dt == controller.dt");
  }
}

}  // namespace
}  // namespace hoverlab::design
