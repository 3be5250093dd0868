// Mass properties: each primitive against its textbook formula, the
// parallel-axis combination against hand-computed numbers and an invariance
// property, the pendulum formulas against "Altitude Controller Design" and a physical pendulum.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "common/errors.h"
#include "model/mass_properties.h"

namespace hoverlab::model {
namespace {

constexpr double kTolerance = 1e-14;

void ExpectMatrixNear(const Eigen::Matrix3d& actual, const Eigen::Matrix3d& expected, double tol) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(actual(r, c), expected(r, c), tol) << "entry (" << r << ", " << c << ")";
    }
  }
}

TEST(MassPropertiesTest, PointMassHasNoInertiaAboutItself) {
  const MassElement point = PointMass(0.3, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(point.inertia_kg_m2, Eigen::Matrix3d::Zero());
  EXPECT_EQ(point.position_m, Eigen::Vector3d(1, 2, 3));
}

TEST(MassPropertiesTest, SolidCylinderAlongZMatchesTextbook) {
  const double m = 2.0, r = 0.1, h = 0.5;
  const MassElement cylinder = SolidCylinder(m, r, h, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero());
  const double axial = m * r * r / 2.0;                     // 0.01
  const double transverse = m * (3 * r * r + h * h) / 12.0;  // 0.04666..
  ExpectMatrixNear(cylinder.inertia_kg_m2, Eigen::Vector3d(transverse, transverse, axial).asDiagonal(),
                   kTolerance);
  EXPECT_NEAR(axial, 0.01, kTolerance);
  EXPECT_NEAR(transverse, 0.28 / 6.0, kTolerance);
}

TEST(MassPropertiesTest, SolidCylinderAlongXPutsAxialMomentOnIxx) {
  const MassElement cylinder = SolidCylinder(2.0, 0.1, 0.5, Eigen::Vector3d(3, 0, 0), Eigen::Vector3d::Zero());
  ExpectMatrixNear(cylinder.inertia_kg_m2, Eigen::Vector3d(0.01, 0.28 / 6.0, 0.28 / 6.0).asDiagonal(),
                   kTolerance);
}

TEST(MassPropertiesTest, TiltedCylinderIsTheRotatedTensor) {
  // Axis (1, 1, 1)/sqrt(3): the tensor must equal R diag(t, t, a) R^T for any
  // rotation R taking z onto the axis.
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 1).normalized();
  const MassElement cylinder = SolidCylinder(2.0, 0.1, 0.5, Eigen::Vector3d(1, 1, 1), Eigen::Vector3d::Zero());
  const Eigen::Matrix3d rotation =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  const Eigen::Matrix3d expected =
      rotation * Eigen::Vector3d(0.28 / 6.0, 0.28 / 6.0, 0.01).asDiagonal() * rotation.transpose();
  ExpectMatrixNear(cylinder.inertia_kg_m2, expected, 1e-15);
  EXPECT_GT(std::abs(cylinder.inertia_kg_m2(0, 1)), 1e-3);  // really off-diagonal
}

TEST(MassPropertiesTest, BoxMatchesTextbookAndYawSwapsAxes) {
  // m = 3, edges 0.2 x 0.4 x 0.1: Ixx = m (ly^2 + lz^2) / 12 = 0.0425,
  // Iyy = m (lx^2 + lz^2) / 12 = 0.0125, Izz = m (lx^2 + ly^2) / 12 = 0.05.
  const MassElement box = Box(3.0, Eigen::Vector3d(0.2, 0.4, 0.1), 0.0, Eigen::Vector3d::Zero());
  ExpectMatrixNear(box.inertia_kg_m2, Eigen::Vector3d(0.0425, 0.0125, 0.05).asDiagonal(), kTolerance);
  const MassElement turned =
      Box(3.0, Eigen::Vector3d(0.2, 0.4, 0.1), std::numbers::pi / 2, Eigen::Vector3d::Zero());
  ExpectMatrixNear(turned.inertia_kg_m2, Eigen::Vector3d(0.0125, 0.0425, 0.05).asDiagonal(), 1e-15);
}

TEST(MassPropertiesTest, BoxAtThirtyDegreesHasTheRotatedProductOfInertia) {
  // R_z(t) diag(a, b, c) R_z(t)^T has xy entry (a - b) cos t sin t.
  const double t = std::numbers::pi / 6;
  const MassElement box = Box(3.0, Eigen::Vector3d(0.2, 0.4, 0.1), t, Eigen::Vector3d::Zero());
  EXPECT_NEAR(box.inertia_kg_m2(0, 1), (0.0425 - 0.0125) * std::cos(t) * std::sin(t), kTolerance);
  EXPECT_NEAR(box.inertia_kg_m2(0, 0), 0.0425 * std::cos(t) * std::cos(t) + 0.0125 * std::sin(t) * std::sin(t),
              kTolerance);
  EXPECT_NEAR(box.inertia_kg_m2(2, 2), 0.05, kTolerance);
}

TEST(MassPropertiesTest, ThinRodHasNoAxialMoment) {
  const MassElement rod = ThinRod(0.6, 0.5, Eigen::Vector3d::UnitY(), Eigen::Vector3d::Zero());
  ExpectMatrixNear(rod.inertia_kg_m2, Eigen::Vector3d(0.0125, 0.0, 0.0125).asDiagonal(), kTolerance);
}

TEST(MassPropertiesTest, TwoPointMassesByHand) {
  // 1 kg at (1, 0, 0) and 3 kg at (-1, 2, 0): CoM (-0.5, 1.5, 0);
  // arms (1.5, -1.5, 0) and (-0.5, 0.5, 0);
  // I = [[3, 3, 0], [3, 3, 0], [0, 0, 6]] (Ixy = -sum m dx dy = +3).
  const CombinedMass combined = CombineMasses(
      {PointMass(1.0, Eigen::Vector3d(1, 0, 0)), PointMass(3.0, Eigen::Vector3d(-1, 2, 0))});
  EXPECT_DOUBLE_EQ(combined.mass_kg, 4.0);
  EXPECT_NEAR((combined.center_of_mass_m - Eigen::Vector3d(-0.5, 1.5, 0)).norm(), 0.0, kTolerance);
  Eigen::Matrix3d expected;
  expected << 3, 3, 0, 3, 3, 0, 0, 0, 6;
  ExpectMatrixNear(combined.inertia_kg_m2, expected, 1e-13);
}

TEST(MassPropertiesTest, OffCentrePartShiftsCentreAndAddsParallelAxisTerms) {
  // 2 kg cylinder (r 0.1, h 0.3, axis z) at the origin plus a 0.5 kg point at
  // (0.2, -0.1, 0.05): CoM = 0.5 (0.2, -0.1, 0.05) / 2.5 = (0.04, -0.02, 0.01).
  // About the CoM: cylinder arm -c, point arm (0.16, -0.08, 0.04).
  //   Ixx = 2 (0.3^2 + 3*0.1^2)/12 + 2 (0.02^2 + 0.01^2) + 0.5 (0.08^2 + 0.04^2)
  //       = 0.02 + 0.001 + 0.004 = 0.025
  //   Izz = 2 * 0.1^2 / 2 + 2 (0.04^2 + 0.02^2) + 0.5 (0.16^2 + 0.08^2)
  //       = 0.01 + 0.004 + 0.016 = 0.03
  //   Ixy = -(2 * 0.04 * 0.02 ... ) = -(2 (-0.04)(0.02) + 0.5 (0.16)(-0.08)) = 0.008
  const CombinedMass combined =
      CombineMasses({SolidCylinder(2.0, 0.1, 0.3, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::Zero()),
                     PointMass(0.5, Eigen::Vector3d(0.2, -0.1, 0.05))});
  EXPECT_NEAR((combined.center_of_mass_m - Eigen::Vector3d(0.04, -0.02, 0.01)).norm(), 0.0, kTolerance);
  EXPECT_NEAR(combined.inertia_kg_m2(0, 0), 0.025, 1e-15);
  EXPECT_NEAR(combined.inertia_kg_m2(2, 2), 0.03, 1e-15);
  EXPECT_NEAR(combined.inertia_kg_m2(0, 1), 0.008, 1e-15);
  EXPECT_NEAR(combined.inertia_kg_m2(1, 0), 0.008, 1e-15);
}

TEST(MassPropertiesTest, InertiaAboutTheOriginIsTheSameWhicheverWayItIsSummed) {
  // Property: I_origin = I_com + M (|c|^2 E - c c^T) = sum [I_k + m_k (|p_k|^2 E - p_k p_k^T)].
  const std::vector<MassElement> parts = {
      Box(0.4, Eigen::Vector3d(0.15, 0.05, 0.03), 0.3, Eigen::Vector3d(0.02, 0.01, -0.03)),
      ThinRod(0.05, 0.2, Eigen::Vector3d(1, 2, 0), Eigen::Vector3d(0.1, 0.12, 0.0)),
      SolidCylinder(0.03, 0.014, 0.03, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(-0.16, 0.2, 0.02)),
      PointMass(0.07, Eigen::Vector3d(0.0, -0.25, 0.01))};
  const CombinedMass combined = CombineMasses(parts);
  auto shift = [](double m, const Eigen::Vector3d& p) {
    return Eigen::Matrix3d(m * (p.squaredNorm() * Eigen::Matrix3d::Identity() - p * p.transpose()));
  };
  Eigen::Matrix3d direct = Eigen::Matrix3d::Zero();
  for (const MassElement& part : parts) direct += part.inertia_kg_m2 + shift(part.mass_kg, part.position_m);
  ExpectMatrixNear(combined.inertia_kg_m2 + shift(combined.mass_kg, combined.center_of_mass_m), direct, 1e-15);
  EXPECT_GT(combined.center_of_mass_m.norm(), 1e-3);  // the fixture really is off-centre
}

TEST(MassPropertiesTest, MirroredPartsGiveAnExactlyZeroCentreOfMass) {
  const CombinedMass combined = CombineMasses(
      {PointMass(0.048, Eigen::Vector3d(0.212132034, -0.212132034, 0)),
       PointMass(0.025, Eigen::Vector3d(0.084852814, 0.084852814, 0)),
       PointMass(0.048, Eigen::Vector3d(-0.212132034, 0.212132034, 0)),
       PointMass(0.404, Eigen::Vector3d(0, 0, 0)),
       PointMass(0.025, Eigen::Vector3d(-0.084852814, -0.084852814, 0))});
  EXPECT_EQ(combined.center_of_mass_m, Eigen::Vector3d::Zero());
}

TEST(MassPropertiesTest, BifilarReproducesAltitudeDesign) {
  // "Altitude Controller Design" Table 2 (m 0.80 kg, g 9.81, b 0.20 m, L 1.50 m) with eq. 17:
  // T = 1.40 s -> 0.01039 kg*m^2, T = 1.85 s -> 0.01814 kg*m^2 (docs/references.md).
  const double roll = BifilarInertia(0.80, 9.81, 1.40, 0.20, 1.50);
  const double yaw = BifilarInertia(0.80, 9.81, 1.85, 0.20, 1.50);
  EXPECT_NEAR(roll, 0.01039, 0.000005);
  EXPECT_NEAR(yaw, 0.01814, 0.000005);
  EXPECT_NEAR(roll, 0.8 * 9.81 * 1.96 * 0.04 / (4 * std::numbers::pi * std::numbers::pi * 1.5), 1e-16);
}

TEST(MassPropertiesTest, CompoundPendulumByHandAndForARodSwungAtItsEnd) {
  // I = m g (l+d) T^2 / (4 pi^2) - m (l+d)^2 with m 1, g 9.81, l+d 0.5, T 1.5.
  EXPECT_NEAR(CompoundPendulumInertia(1.0, 9.81, 1.5, 0.5), 0.029551478243187546, 1e-15);
  // A thin rod of length 0.6 swung at one end has period 2 pi sqrt(2 L / (3 g))
  // and I_com = m L^2 / 12.
  const double length = 0.6, g = 9.81, m = 0.2;
  const double period = 2 * std::numbers::pi * std::sqrt(2 * length / (3 * g));
  EXPECT_NEAR(CompoundPendulumInertia(m, g, period, length / 2), m * length * length / 12, 1e-15);
}

// A precondition the loader guarantees, checked in the Release build too.
TEST(MassPropertiesTest, BifilarWithZeroMassThrowsInternalErrorNamingTheCondition) {
  try {
    BifilarInertia(0.0, 9.81, 1.40, 0.20, 1.50);
    FAIL() << "no InternalError for a zero mass";
  } catch (const InternalError& e) {
    EXPECT_TRUE(e.file().ends_with("model/mass_properties.cpp"));
    EXPECT_NE(e.condition().find("mass_kg > 0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hoverlab::model
