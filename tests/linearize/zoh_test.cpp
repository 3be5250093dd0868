// DiscretizeZoh against analytic answers, its rejected inputs, and the
// input-delay augmentation against a direct simulation of the delayed plant.
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <limits>
#include <string>
#include <vector>

#include "linearize/linear_model.h"
#include "common/errors.h"

namespace hoverlab::linearize {
namespace {

TEST(DiscretizeZoh, DoubleIntegrator) {
  const double dt = 0.004;
  Eigen::Matrix2d a;
  a << 0, 1, 0, 0;
  const Eigen::Vector2d b(0, 1);
  const DiscreteModel d = DiscretizeZoh(a, b, dt);
  Eigen::Matrix2d ad;
  ad << 1, dt, 0, 1;
  EXPECT_DOUBLE_EQ(d.dt, dt);
  EXPECT_LE((d.A - ad).cwiseAbs().maxCoeff(), 1e-15) << d.A;
  EXPECT_LE((d.B - Eigen::Vector2d(dt * dt / 2, dt)).cwiseAbs().maxCoeff(), 1e-15) << d.B;
}

TEST(DiscretizeZoh, FirstOrderLagAndRotation) {
  // x' = -x / tau + u / tau: Ad = e^{-dt/tau}, Bd = 1 - e^{-dt/tau}.
  const double tau = 0.03, dt = 0.0025;
  const DiscreteModel lag = DiscretizeZoh(Eigen::MatrixXd::Constant(1, 1, -1 / tau),
                                          Eigen::MatrixXd::Constant(1, 1, 1 / tau), dt);
  EXPECT_NEAR(lag.A(0, 0), std::exp(-dt / tau), 1e-15);
  EXPECT_NEAR(lag.B(0, 0), 1 - std::exp(-dt / tau), 1e-15);
  // Harmonic oscillator: Ad is a rotation by w dt; Bd = [(1 - cos) / w^2, sin / w].
  const double w = 7.0, h = 0.05;
  Eigen::Matrix2d a;
  a << 0, 1, -w * w, 0;
  const DiscreteModel osc = DiscretizeZoh(a, Eigen::Vector2d(0, 1), h);
  EXPECT_NEAR(osc.A(0, 0), std::cos(w * h), 1e-14);
  EXPECT_NEAR(osc.A(0, 1), std::sin(w * h) / w, 1e-14);
  EXPECT_NEAR(osc.A(1, 0), -w * std::sin(w * h), 1e-13);
  EXPECT_NEAR(osc.B(0, 0), (1 - std::cos(w * h)) / (w * w), 1e-15);
  EXPECT_NEAR(osc.B(1, 0), std::sin(w * h) / w, 1e-14);
}

TEST(DiscretizeZoh, RejectsNonPositiveSampleTimeAndNaN) {
  const Eigen::MatrixXd a = Eigen::MatrixXd::Zero(2, 2), b = Eigen::MatrixXd::Ones(2, 1);
  for (double dt : {0.0, -0.01, std::nan(""), std::numeric_limits<double>::infinity()}) {
    try {
      DiscretizeZoh(a, b, dt);
      FAIL() << "dt = " << dt;
    } catch (const NumericalError& error) {
      EXPECT_EQ(error.failure(), "dt_not_positive");
    }
  }
  Eigen::MatrixXd bad = a;
  bad(1, 0) = std::nan("");
  try {
    DiscretizeZoh(bad, b, 0.01);
    FAIL();
  } catch (const NumericalError& error) {
    EXPECT_EQ(error.subject(), "A");
  }
}

TEST(InputDelay, OneSampleStructure) {
  DiscreteModel plant;
  plant.dt = 0.01;
  plant.A = (Eigen::Matrix2d() << 1, 0.01, 0, 1).finished();
  plant.B = Eigen::Vector2d(5e-5, 0.01);
  const DelayedDiscreteModel d = AugmentInputDelay(plant, 1, {"z", "vz"}, {"thrust"});
  Eigen::Matrix3d a;
  a << 1, 0.01, 5e-5, 0, 1, 0.01, 0, 0, 0;
  EXPECT_EQ(d.A, Eigen::MatrixXd(a));
  EXPECT_EQ(d.B, Eigen::MatrixXd(Eigen::Vector3d(0, 0, 1)));
  EXPECT_EQ(d.state_names, (std::vector<std::string>{"z", "vz", "thrust[k-1]"}));
  EXPECT_EQ(d.delay_samples, 1);
  EXPECT_DOUBLE_EQ(d.dt, 0.01);
}

TEST(InputDelay, AugmentedModelReproducesTheDelayedPlant) {
  // Two inputs, three samples of delay: simulate x_{k+1} = Ad x_k + Bd u_{k-3}
  // directly with a queue, and the augmented model from the same inputs.
  DiscreteModel plant;
  plant.dt = 0.02;
  plant.A = (Eigen::Matrix3d() << 0.9, 0.1, 0, -0.2, 0.95, 0.05, 0, 0.3, 0.8).finished();
  plant.B = (Eigen::Matrix<double, 3, 2>() << 1, 0, 0.5, -1, 0, 2).finished();
  const int delay = 3;
  const DelayedDiscreteModel d = AugmentInputDelay(plant, delay, {"a", "b", "c"}, {"u", "v"});
  ASSERT_EQ(d.A.rows(), 3 + delay * 2);
  EXPECT_EQ(d.state_names[3], "u[k-3]");
  EXPECT_EQ(d.state_names[8], "v[k-1]");
  Eigen::VectorXd x = Eigen::Vector3d(1, -2, 0.5);
  Eigen::VectorXd xi = Eigen::VectorXd::Zero(d.A.rows());
  xi.head(3) = x;
  std::deque<Eigen::Vector2d> in_flight(delay, Eigen::Vector2d::Zero());
  for (int k = 0; k < 12; ++k) {
    const Eigen::Vector2d u(std::sin(0.7 * k), std::cos(1.3 * k) + 0.1 * k);
    in_flight.push_back(u);
    x = plant.A * x + plant.B * in_flight.front();
    in_flight.pop_front();
    xi = d.A * xi + d.B * u;
    EXPECT_LE((xi.head(3) - x).cwiseAbs().maxCoeff(), 1e-12) << "k = " << k;
  }
}

TEST(InputDelay, RejectsZeroDelay) {
  DiscreteModel plant;
  plant.A = Eigen::MatrixXd::Identity(1, 1);
  plant.B = Eigen::MatrixXd::Identity(1, 1);
  EXPECT_THROW(AugmentInputDelay(plant, 0, {"x"}, {"u"}), NumericalError);
}

// A dimension mismatch is the caller's bug: InternalError in the Release
// build, not a NumericalError (exit status 1, not 2).
TEST(DiscretizeZoh, NonSquareAThrowsInternalError) {
  try {
    DiscretizeZoh(Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Zero(2, 1), 0.01);
    FAIL() << "no InternalError for a 2 x 3 A";
  } catch (const InternalError& e) {
    EXPECT_TRUE(e.file().ends_with("linearize/linear_model.cpp"));
    EXPECT_EQ(e.condition(), "A.rows() == A.cols()");
    EXPECT_EQ(e.message(), "A is square");
  }
}

}  // namespace
}  // namespace hoverlab::linearize
