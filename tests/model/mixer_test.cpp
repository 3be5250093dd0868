// MixerFromGeometry: "My Quadcopter"'s matrix exactly, the allocation of eq. 26,
// asymmetric and off-centre layouts, a hexarotor, and singular layouts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "model/airframe_loader.h"
#include "common/errors.h"
#include "model/mixer.h"

namespace hoverlab::model {
namespace {

std::string Shipped(const std::string& name) {
  return std::string(HOVERLAB_SOURCE_DIR) + "/airframes/" + name;
}

// "My Quadcopter" eq. 29, rows motors 1..4, columns thrust, roll, pitch, yaw.
const double kMyQuadcopterMixer[4][4] = {{1, -1, -1, -1}, {1, -1, 1, 1}, {1, 1, 1, -1}, {1, 1, -1, 1}};

Rotor MakeRotor(double x, double y, int spin, double k_thrust = 1e-5, double k_drag = 2e-7) {
  Rotor rotor;
  rotor.position_m = Eigen::Vector3d(x, y, 0);
  rotor.spin = spin;
  rotor.thrust_coefficient = k_thrust;
  rotor.drag_coefficient = k_drag;
  rotor.speed_max_rad_s = 1000;
  return rotor;
}

Airframe WithRotors(std::vector<Rotor> rotors, const Eigen::Vector3d& com = Eigen::Vector3d::Zero()) {
  Airframe airframe;
  airframe.mass.mass_kg = 1.0;
  airframe.mass.center_of_mass_m = com;
  airframe.rotors = std::move(rotors);
  return airframe;
}

TEST(MixerTest, CarbonHNormalizedEqualsMyQuadcopterExactly) {
  const Mixer mixer = MixerFromGeometry(LoadAirframe(Shipped("carbon-h.toml")));
  ASSERT_EQ(mixer.normalized.rows(), 4);
  ASSERT_EQ(mixer.normalized.cols(), 4);
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(mixer.normalized(i, k), kMyQuadcopterMixer[i][k]) << "motor " << i + 1 << ", column " << k;
    }
  }
}

TEST(MixerTest, CarbonHAllocationIsMyQuadcopterEq26) {
  // T_i = 1/4 T -+ tau_x / (4 L_y) -+ tau_y / (4 L_x) -+ tau_z / (4 gamma)
  // with L_x = 0.075 m, L_y = 0.095 m, gamma = 0.016 m (carbon-h.toml).
  const Mixer mixer = MixerFromGeometry(LoadAirframe(Shipped("carbon-h.toml")));
  const double scale[4] = {0.25, 1 / (4 * 0.095), 1 / (4 * 0.075), 1 / (4 * 0.016)};
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) {
      EXPECT_NEAR(mixer.allocation(i, k), kMyQuadcopterMixer[i][k] * scale[k], 1e-12 * scale[k]);
    }
  }
  // Eq. 25 rows: [1 1 1 1], [-L_y -L_y L_y L_y], [-L_x L_x L_x -L_x], [-g g -g g].
  EXPECT_NEAR(mixer.effectiveness(1, 0), -0.095, 1e-15);
  EXPECT_NEAR(mixer.effectiveness(2, 1), 0.075, 1e-15);
  EXPECT_NEAR(mixer.effectiveness(3, 0), -0.016, 1e-15);
  EXPECT_NEAR(mixer.effectiveness(3, 1), 0.016, 1e-15);
}

TEST(MixerTest, CrazyflieMatchesTheFirmwareMixerWhichIsMyQuadcopters) {
  const Mixer mixer = MixerFromGeometry(LoadAirframe(Shipped("crazyflie2.toml")));
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) EXPECT_EQ(mixer.normalized(i, k), kMyQuadcopterMixer[i][k]);
  }
}

TEST(MixerTest, AsymmetricOffCentreLayoutInvertsAndUsesArmsAboutTheCentreOfMass) {
  const Eigen::Vector3d com(0.03, -0.02, 0.0);
  const Airframe airframe = WithRotors({MakeRotor(0.21, -0.17, 1, 1.0e-5, 1.5e-7),
                                        MakeRotor(-0.15, -0.22, -1, 1.2e-5, 2.5e-7),
                                        MakeRotor(-0.19, 0.20, 1, 0.9e-5, 1.1e-7),
                                        MakeRotor(0.24, 0.18, -1, 1.1e-5, 1.9e-7)},
                                       com);
  const Mixer mixer = MixerFromGeometry(airframe);
  for (int i = 0; i < 4; ++i) {
    const Rotor& r = airframe.rotors[static_cast<size_t>(i)];
    EXPECT_EQ(mixer.effectiveness(0, i), 1.0);
    EXPECT_NEAR(mixer.effectiveness(1, i), r.position_m.y() - com.y(), 1e-16);
    EXPECT_NEAR(mixer.effectiveness(2, i), -(r.position_m.x() - com.x()), 1e-16);
    EXPECT_NEAR(mixer.effectiveness(3, i), -r.spin * r.drag_coefficient / r.thrust_coefficient, 1e-16);
  }
  EXPECT_LT((mixer.effectiveness * mixer.allocation - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  EXPECT_LT((mixer.allocation * mixer.effectiveness - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  for (int k = 0; k < 4; ++k) EXPECT_DOUBLE_EQ(mixer.normalized.col(k).cwiseAbs().maxCoeff(), 1.0);
  EXPECT_GT(mixer.condition_number, 1.0);
}

TEST(MixerTest, HexarotorGetsTheLeastNormPseudoInverse) {
  // Flat hexa, alternating spin, one arm shortened so the rows are not orthogonal.
  std::vector<Rotor> rotors;
  for (int i = 0; i < 6; ++i) {
    const double angle = i * std::numbers::pi / 3.0 + 0.1;
    const double arm = i == 2 ? 0.18 : 0.25;
    rotors.push_back(MakeRotor(arm * std::cos(angle), arm * std::sin(angle), i % 2 == 0 ? 1 : -1));
  }
  const Mixer mixer = MixerFromGeometry(WithRotors(rotors));
  ASSERT_EQ(mixer.allocation.rows(), 6);
  ASSERT_EQ(mixer.allocation.cols(), 4);
  EXPECT_LT((mixer.effectiveness * mixer.allocation - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  // Least norm: A = E^T (E E^T)^-1, i.e. the columns of A lie in the row space of E.
  const Eigen::MatrixXd e = mixer.effectiveness;
  const Eigen::MatrixXd reference = e.transpose() * (e * e.transpose()).inverse();
  EXPECT_LT((mixer.allocation - reference).norm(), 1e-10);
}

TEST(MixerTest, RotorsOnOneLineCannotRollAndAreRejected) {
  const Airframe airframe = WithRotors(
      {MakeRotor(0.3, 0, 1), MakeRotor(0.1, 0, -1), MakeRotor(-0.1, 0, 1), MakeRotor(-0.3, 0, -1)});
  try {
    MixerFromGeometry(airframe);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), "rotors");
    EXPECT_NE(std::string(error.what()).find("singular"), std::string::npos) << error.what();
  }
}

TEST(MixerTest, AllRotorsSpinningTheSameWayCannotYawAndAreRejected) {
  const Airframe airframe = WithRotors(
      {MakeRotor(0.2, -0.2, 1), MakeRotor(-0.2, -0.2, 1), MakeRotor(-0.2, 0.2, 1), MakeRotor(0.2, 0.2, 1)});
  EXPECT_THROW(MixerFromGeometry(airframe), InputError);
}

TEST(MixerTest, ThreeRotorsAreRejected) {
  const Airframe airframe = WithRotors({MakeRotor(0.2, 0, 1), MakeRotor(-0.1, 0.17, -1), MakeRotor(-0.1, -0.17, 1)});
  EXPECT_THROW(MixerFromGeometry(airframe), InputError);
}

}  // namespace
}  // namespace hoverlab::model
