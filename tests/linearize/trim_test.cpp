// Hover trim: analytic hover speed ("Altitude Controller Design"), torque balance with an
// off-centre centre of mass and unequal rotors, N = 6, and each failure.
#include "linearize/trim.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "model/dynamics.h"
#include "common/errors.h"
#include "tests/linearize/test_airframes.h"
#include "tests/test_support.h"

namespace hoverlab::linearize {
namespace {

// Net force (world z, minus weight) and torques about the CoM at level hover,
// summed here independently of trim.cpp.
Eigen::Vector4d HoverResidual(const model::Airframe& airframe, const Eigen::VectorXd& speed) {
  Eigen::Vector4d residual(-airframe.mass.mass_kg * airframe.gravity_m_s2, 0, 0, 0);
  for (int i = 0; i < airframe.rotor_count(); ++i) {
    const model::Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    const double thrust = rotor.thrust_coefficient * speed(i) * speed(i);
    const Eigen::Vector3d arm = rotor.position_m - airframe.mass.center_of_mass_m;
    const Eigen::Vector3d torque = arm.cross(Eigen::Vector3d(0, 0, thrust));
    residual(0) += thrust;
    residual(1) += torque.x();
    residual(2) += torque.y();
    residual(3) -= rotor.spin * rotor.drag_coefficient * speed(i) * speed(i);
  }
  return residual;
}

std::string FailureOf(const model::Airframe& airframe, const TrimOptions& options,
                      std::string* message) {
  return hoverlab::testing::FailureOf([&] { SolveHoverTrim(airframe, options); }, message);
}

TEST(HoverTrim, AltitudeDesignHoverSpeedIs361_66RadPerSecondWithGravity9_81) {
  // "Altitude Controller Design" uses g = 9.81 m/s^2; the fixture sets it (the project default
  // is 9.80665): w = sqrt(m g / (4 b)) = sqrt(0.8 * 9.81 / 6e-5) = 361.66.
  const model::Airframe airframe = testing::PlusQuad();
  ASSERT_DOUBLE_EQ(airframe.gravity_m_s2, 9.81);
  const HoverTrim trim = SolveHoverTrim(airframe);
  const double expected = std::sqrt(0.8 * 9.81 / (4 * 1.5e-5));
  ASSERT_EQ(trim.rotor_speed_rad_s.size(), 4);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(trim.rotor_speed_rad_s(i), 361.66, 0.005);
    EXPECT_NEAR(trim.rotor_speed_rad_s(i), expected, 1e-9 * expected);
    EXPECT_NEAR(trim.rotor_thrust_n(i), 0.8 * 9.81 / 4, 1e-12);
    EXPECT_NEAR(trim.throttle(i), expected / 1000.0, 1e-12);  // linear 0..1 -> 0..1000 rad/s
  }
  EXPECT_NEAR(trim.thrust_to_weight, 4 * 1.5e-5 * 1000.0 * 1000.0 / (0.8 * 9.81), 1e-12);
  EXPECT_NEAR(trim.virtual_input(0), 0.8 * 9.81, 1e-12);
  EXPECT_LE(trim.residual_n, 1e-12);
}

TEST(HoverTrim, OffCentreComAndUnequalRotorsBalanceTorquesTo1e10) {
  const model::Airframe airframe = testing::AsymmetricQuad();
  const HoverTrim trim = SolveHoverTrim(airframe);
  const Eigen::Vector4d residual = HoverResidual(airframe, trim.rotor_speed_rad_s);
  EXPECT_LE(residual.cwiseAbs().maxCoeff(), 1e-10) << residual.transpose();
  // The speeds really differ: the off-centre CoM is carried by unequal thrust.
  EXPECT_GT(trim.rotor_speed_rad_s.maxCoeff() - trim.rotor_speed_rad_s.minCoeff(), 10.0);
  EXPECT_GT(trim.iterations, 1);

  // The dynamics agree: at the trim the 12-state derivative vanishes.
  model::VehicleParameters parameters = model::ParametersFrom(airframe);
  const Eigen::VectorXd derivative = model::EulerDerivative<double>(
      parameters, Eigen::VectorXd::Zero(12), trim.rotor_speed_rad_s, Eigen::Vector3d::Zero(),
      Eigen::Vector3d::Zero());
  EXPECT_LE(derivative.cwiseAbs().maxCoeff(), 1e-10) << derivative.transpose();
}

TEST(HoverTrim, HexaWithOffCentreComUsesLeastNormStepsAndBalances) {
  const model::Airframe airframe = testing::OffCentreHexa();
  const HoverTrim trim = SolveHoverTrim(airframe);
  ASSERT_EQ(trim.rotor_speed_rad_s.size(), 6);
  const Eigen::Vector4d residual = HoverResidual(airframe, trim.rotor_speed_rad_s);
  EXPECT_LE(residual.cwiseAbs().maxCoeff(), 1e-10) << residual.transpose();
  EXPECT_TRUE((trim.rotor_speed_rad_s.array() > 0).all());
}

TEST(HoverTrim, RotorWithTooLowSpeedLimitIsNamedWithRequiredAndAvailableSpeed) {
  model::Airframe airframe = testing::PlusQuad();
  airframe.rotors[2].name = "rear_left";
  airframe.rotors[2].speed_max_rad_s = 300;
  std::string message;
  EXPECT_EQ(FailureOf(airframe, {}, &message), "hover_infeasible");
  EXPECT_NE(message.find("rear_left"), std::string::npos) << message;
  EXPECT_NE(message.find("rotors[2]"), std::string::npos) << message;
  EXPECT_NE(message.find("361.66"), std::string::npos) << message;  // required
  EXPECT_NE(message.find("300"), std::string::npos) << message;     // available
}

TEST(HoverTrim, ThrottleMapTopBelowHoverSpeedIsInfeasible) {
  model::Airframe airframe = testing::PlusQuad();
  airframe.throttle_map.speed_rad_s = {0.0, 350.0};
  std::string message;
  EXPECT_EQ(FailureOf(airframe, {}, &message), "hover_infeasible");
  EXPECT_NE(message.find("350"), std::string::npos) << message;
}

TEST(HoverTrim, CentreOfMassOutsideTheRotorsNeedsNegativeThrustAndNamesTheRotor) {
  model::Airframe airframe = testing::PlusQuad();
  airframe.mass.center_of_mass_m = Eigen::Vector3d(0.3, 0.0, 0.0);  // far ahead of the front rotors
  std::string message;
  EXPECT_EQ(FailureOf(airframe, {}, &message), "hover_infeasible");
  // The rear rotors (m2, m3) would have to pull down.
  EXPECT_TRUE(message.find("(m2)") != std::string::npos || message.find("(m3)") != std::string::npos)
      << message;
}

TEST(HoverTrim, TooFewIterationsReportsNotConverged) {
  TrimOptions options;
  options.max_iterations = 1;
  std::string message;
  EXPECT_EQ(FailureOf(testing::AsymmetricQuad(), options, &message), "trim_not_converged");
  EXPECT_NE(message.find("residual"), std::string::npos) << message;
}

TEST(HoverTrim, AirframeWithoutThrottleMapHasNoThrottle) {
  model::Airframe airframe = testing::PlusQuad();
  airframe.throttle_map = {};
  const HoverTrim trim = SolveHoverTrim(airframe);
  EXPECT_EQ(trim.throttle.size(), 0);
  EXPECT_EQ(trim.rotor_speed_rad_s.size(), 4);
}

}  // namespace
}  // namespace hoverlab::linearize
