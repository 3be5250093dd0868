// Unit conversion table (model/units.h): factors, spellings, rejections.
#include <gtest/gtest.h>

#include <numbers>

#include "model/units.h"

namespace hoverlab::model {
namespace {

constexpr double kRpm = 2.0 * std::numbers::pi / 60.0;

TEST(UnitsTest, RpmIsTwoPiOverSixtyRadPerSecond) {
  const UnitLookup rpm = LookUpUnit(Quantity::kAngularSpeed, "rpm");
  ASSERT_TRUE(rpm.ok);
  EXPECT_DOUBLE_EQ(rpm.factor_to_si, kRpm);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kAngularSpeed, "rad/s").factor_to_si, 1.0);
}

TEST(UnitsTest, CoefficientPerRpmSquaredScalesBySixtyOverTwoPiSquared) {
  // "DJIF450 Attitude Stabilization": C_T = 2.0e-6 N/rpm^2 is 2.0e-6 * (60 / 2 pi)^2 = 1.8238e-4 N/(rad/s)^2.
  const UnitLookup thrust = LookUpUnit(Quantity::kThrustCoefficient, "N/rpm^2");
  ASSERT_TRUE(thrust.ok);
  EXPECT_NEAR(2.0e-6 * thrust.factor_to_si, 2.0e-6 * 3600.0 / (4.0 * std::numbers::pi * std::numbers::pi),
              1e-18);
  EXPECT_NEAR(2.0e-6 * thrust.factor_to_si, 1.82378e-4, 1e-9);
  const UnitLookup drag = LookUpUnit(Quantity::kDragCoefficient, "N*m/rpm^2");
  ASSERT_TRUE(drag.ok);
  EXPECT_DOUBLE_EQ(drag.factor_to_si, thrust.factor_to_si);
}

TEST(UnitsTest, SpacesInsideAUnitAreIgnored) {
  const UnitLookup spaced = LookUpUnit(Quantity::kDragCoefficient, "N m / rpm^2");
  ASSERT_TRUE(spaced.ok);
  EXPECT_DOUBLE_EQ(spaced.factor_to_si, LookUpUnit(Quantity::kDragCoefficient, "Nm/rpm^2").factor_to_si);
}

TEST(UnitsTest, SmallUnitsConvertToSi) {
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kMass, "g").factor_to_si, 1e-3);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kLength, "mm").factor_to_si, 1e-3);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kLength, "cm").factor_to_si, 1e-2);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kTime, "ms").factor_to_si, 1e-3);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kFraction, "%").factor_to_si, 0.01);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kAngle, "deg").factor_to_si, std::numbers::pi / 180.0);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kInertia, "kg*mm^2").factor_to_si, 1e-6);
  EXPECT_DOUBLE_EQ(LookUpUnit(Quantity::kInertia, "g*cm^2").factor_to_si, 1e-7);
}

TEST(UnitsTest, ThrottleSlopePerPercentIsPerUnitCommandTimesHundred) {
  // "DJIF450 Attitude Stabilization" eq. 15: C_r = 46.48 rpm per throttle percent -> 4648 rpm per unit command.
  const UnitLookup slope = LookUpUnit(Quantity::kSpeedPerCommand, "rpm/%");
  ASSERT_TRUE(slope.ok);
  EXPECT_NEAR(46.48 * slope.factor_to_si, 4648.0 * kRpm, 1e-9);
}

TEST(UnitsTest, UnitOfAnotherQuantityIsRejectedNamingBoth) {
  const UnitLookup wrong = LookUpUnit(Quantity::kMass, "rpm");
  EXPECT_FALSE(wrong.ok);
  EXPECT_NE(wrong.error.find("angular speed"), std::string::npos) << wrong.error;
  EXPECT_NE(wrong.error.find("mass"), std::string::npos) << wrong.error;
  // A thrust coefficient is not a drag coefficient, although both are "per rpm^2".
  EXPECT_FALSE(LookUpUnit(Quantity::kThrustCoefficient, "N*m/rpm^2").ok);
}

TEST(UnitsTest, UnknownUnitIsRejectedListingAcceptedOnes) {
  const UnitLookup unknown = LookUpUnit(Quantity::kLength, "furlong");
  EXPECT_FALSE(unknown.ok);
  EXPECT_NE(unknown.error.find("unknown unit"), std::string::npos) << unknown.error;
  EXPECT_NE(unknown.error.find("\"mm\""), std::string::npos) << unknown.error;
  EXPECT_FALSE(LookUpUnit(Quantity::kMass, "KG").ok);  // case matters: no guessing
}

}  // namespace
}  // namespace hoverlab::model
