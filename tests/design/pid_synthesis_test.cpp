#include "design/pid_synthesis.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Complex = std::complex<double>;

double NearestDistance(const Eigen::VectorXcd& poles, Complex target) {
  double best = 1e300;
  for (Eigen::Index i = 0; i < poles.size(); ++i) best = std::min(best, std::abs(poles(i) - target));
  return best;
}

AxisPlant F450Roll() { return {"roll", 0.0115, 0.05, 0.002, 1}; }

TEST(SynthesizeAxis, PdPutsTheDominantPairWhereAsked) {
  const AxisPlant plant = F450Roll();
  const AxisTargets targets{0.7, 8.0, std::nullopt, 80.0};
  const AxisDesign d = SynthesizeAxis(plant, targets);
  const Complex s(-0.7 * 8, 8 * std::sqrt(1 - 0.49));
  const Complex z = std::exp(s * plant.dt);
  EXPECT_NEAR(std::abs(d.target_pole_z - z), 0, 1e-15);
  // Independent check on the loop assembled from the public models.
  const Eigen::MatrixXd A = ClosedLoopMatrix(AxisPlantModel(plant), AxisController(d.gains, plant.dt));
  const Eigen::VectorXcd poles = A.eigenvalues();
  EXPECT_LT(NearestDistance(poles, z), 1e-6);
  EXPECT_LT(NearestDistance(poles, std::conj(z)), 1e-6);
  EXPECT_LT(d.placement_error, 1e-6);
  EXPECT_TRUE(d.stable);
  EXPECT_TRUE(d.dominant);
  EXPECT_EQ(d.gains.ki, 0);
  EXPECT_GT(d.gains.kp, 0);
  EXPECT_GT(d.gains.kd, 0);
  // Plant (theta, omega, lag, delay) + filter: five poles, all inside the unit circle.
  EXPECT_EQ(poles.size(), 5);
  for (Eigen::Index i = 0; i < poles.size(); ++i) EXPECT_LT(std::abs(poles(i)), 1);
}

TEST(SynthesizeAxis, PidPutsPairAndExtraPoleWhereAsked) {
  const AxisPlant plant{"z", 0.986, 0.05, 0.002, 1};
  const AxisTargets targets{0.8, 4.0, 1.5, 40.0};
  const AxisDesign d = SynthesizeAxis(plant, targets);
  const Eigen::MatrixXd A = ClosedLoopMatrix(AxisPlantModel(plant), AxisController(d.gains, plant.dt));
  const Eigen::VectorXcd poles = A.eigenvalues();
  const Complex z = std::exp(Complex(-0.8 * 4, 4 * 0.6) * plant.dt);
  EXPECT_LT(NearestDistance(poles, z), 1e-6);
  EXPECT_LT(NearestDistance(poles, std::exp(Complex(-1.5 * plant.dt, 0))), 1e-6);
  EXPECT_EQ(poles.size(), 6);
  EXPECT_TRUE(d.stable);
  EXPECT_TRUE(d.dominant);
  EXPECT_GT(d.gains.ki, 0);
}

TEST(SynthesizeAxis, GainsScaleWithInertiaInPhysicalUnits) {
  AxisPlant a = F450Roll();
  AxisPlant b = a;
  b.inertia *= 3;
  const AxisTargets t{0.7, 6.0, 2.0, 60.0};
  const AxisDesign da = SynthesizeAxis(a, t), db = SynthesizeAxis(b, t);
  EXPECT_NEAR(db.gains.kp / da.gains.kp, 3, 1e-9);
  EXPECT_NEAR(db.gains.kd / da.gains.kd, 3, 1e-9);
  EXPECT_NEAR(db.gains.ki / da.gains.ki, 3, 1e-9);
}

TEST(SynthesizeAxis, FastSamplingWithoutLagApproachesContinuousPd) {
  // J s^2 + kd s + kp: kp = J wn^2, kd = 2 zeta wn J as dt -> 0, no lag, fast filter.
  const AxisPlant plant{"roll", 0.02, 0.0, 1e-5, 0};
  const AxisTargets t{0.6, 10.0, std::nullopt, 5000.0};
  const AxisDesign d = SynthesizeAxis(plant, t);
  EXPECT_NEAR(d.gains.kp / (0.02 * 100), 1, 1e-2);
  EXPECT_NEAR(d.gains.kd / (2 * 0.6 * 10 * 0.02), 1, 1e-2);
}

TEST(SynthesizeAxis, DelayAndLagChangeTheGains) {
  // The same targets on the ideal plant give different gains: the lag and
  // the delay are really in the design model.
  AxisPlant with = F450Roll();
  AxisPlant without{"roll", with.inertia, 0.0, with.dt, 0};
  const AxisTargets t{0.7, 8.0, std::nullopt, 80.0};
  const double kd_with = SynthesizeAxis(with, t).gains.kd;
  const double kd_without = SynthesizeAxis(without, t).gains.kd;
  EXPECT_GT(std::abs(kd_with - kd_without) / kd_without, 0.05);
}

TEST(SynthesizeAxis, TooFastTargetIsReportedNotHidden) {
  const AxisPlant plant = F450Roll();  // tau = 50 ms
  const AxisDesign d = SynthesizeAxis(plant, {0.7, 120.0, std::nullopt, 600.0});
  EXPECT_LT(d.placement_error, 1e-6);  // placed anyway ...
  EXPECT_FALSE(d.stable && d.dominant);  // ... but the rest of the loop says no
  EXPECT_FALSE(d.diagnostics.empty());
}

TEST(SynthesizeAxis, RejectsInvalidTargets) {
  const AxisPlant plant = F450Roll();
  EXPECT_THROW(SynthesizeAxis(plant, {1.0, 8.0, std::nullopt, 80.0}), NumericalError);
  EXPECT_THROW(SynthesizeAxis(plant, {0.7, -1.0, std::nullopt, 80.0}), NumericalError);
  EXPECT_THROW(SynthesizeAxis(plant, {0.7, 8.0, -2.0, 80.0}), NumericalError);
  EXPECT_THROW(SynthesizeAxis(plant, {0.7, 8.0, std::nullopt, 0.0}), NumericalError);
  EXPECT_THROW(SynthesizeAxis(plant, {0.7, 3000.0, std::nullopt, 80.0}), NumericalError);
  AxisPlant bad = plant;
  bad.inertia = 0;
  EXPECT_THROW(SynthesizeAxis(bad, {0.7, 8.0, std::nullopt, 80.0}), NumericalError);
}

TEST(SynthesizeAxis, ExtraPoleOnAnOpenLoopPoleIsSingular) {
  // An extra pole at z = 1 sits on the integrator's open-loop pole, which the
  // gains cannot move: the placement equations are singular.
  const AxisPlant plant = F450Roll();
  try {
    SynthesizeAxis(plant, {0.7, 8.0, 1e-300, 80.0});
    FAIL() << "expected placement_singular";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "placement_singular");
  }
}

}  // namespace
}  // namespace hoverlab::design
