// PX4 export (codegen/px4_export.h): the frame and sign conventions on an X and a + frame, the
// allocator's normalisation against its closed form, the thrust model fit, the round trip through
// the parameter file, and the vehicles and controllers PX4 cannot express.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "codegen/px4_export.h"
#include "common/errors.h"
#include "tests/codegen/stack_vehicle.h"
#include "tests/test_support.h"

namespace {

using hoverlab::InputError;
using hoverlab::codegen::GainsFile;
using hoverlab::codegen::Px4Export;
using hoverlab::codegen::Px4Parameter;

using hoverlab::testing::ByName;
using Rotor = hoverlab::testing::StackRotor;

GainsFile Vehicle(const std::vector<Rotor>& rotors, double ct, double f, double km, double ki = 0) {
  GainsFile g = hoverlab::testing::StackVehicle(rotors, ct, f, km, ki);
  g.controllers[0].axes[2].kd = 0.1;  // the yaw gain these PX4 expectations were written for
  return g;
}

const std::vector<Rotor>& kX = hoverlab::testing::kStackX;
const std::vector<Rotor>& kPlus = hoverlab::testing::kStackPlus;

TEST(Px4Export, XFrameGeometryIsFrdWithPx4KmSign) {
  const Px4Export e = hoverlab::codegen::ExportPx4(Vehicle(kX, 8.0, 0.5, 0.016), "pd");
  auto p = ByName(e.parameters);
  EXPECT_EQ(p["CA_ROTOR_COUNT"], 4);
  // Rotor 0 front right (FLU y < 0): FRD y > 0; CW: KM < 0 (PX4: positive for CCW).
  EXPECT_DOUBLE_EQ(p["CA_ROTOR0_PX"], 0.2);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR0_PY"], 0.2);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR0_KM"], -0.016);
  // Rotor 1 rear right, CCW.
  EXPECT_DOUBLE_EQ(p["CA_ROTOR1_PX"], -0.2);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR1_PY"], 0.2);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR1_KM"], 0.016);
  // Rotor 3 front left.
  EXPECT_DOUBLE_EQ(p["CA_ROTOR3_PY"], -0.2);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR3_AZ"], -1.0);
}

TEST(Px4Export, PlusFrameGeometryIsFrdWithPx4KmSign) {
  const Px4Export e = hoverlab::codegen::ExportPx4(Vehicle(kPlus, 8.0, 0.5, 0.016), "pd");
  auto p = ByName(e.parameters);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR0_PX"], 0.25);  // front, CCW
  EXPECT_DOUBLE_EQ(p["CA_ROTOR0_PY"], 0.0);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR0_KM"], 0.016);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR1_PY"], 0.25);  // right (FLU y < 0), CW
  EXPECT_DOUBLE_EQ(p["CA_ROTOR1_KM"], -0.016);
  EXPECT_DOUBLE_EQ(p["CA_ROTOR3_PY"], -0.25);  // left
  // The + frame's roll arm is the full 0.25 m on two rotors: |mix col 0| = 1 / (2 ct 0.25) on
  // those, so scale = sqrt(2 / (2 ct 0.25)^2 / 2) = 1 / (2 ct 0.25).
  EXPECT_NEAR(e.allocation.scale(0), 1.0 / (2 * 8.0 * 0.25), 1e-12);
}

TEST(Px4Export, NormalisationMatchesItsClosedFormOnAnXFrame) {
  const double ct = 8.0, a = 0.2, km = 0.016;
  const Px4Export e = hoverlab::codegen::ExportPx4(Vehicle(kX, ct, 0.5, km), "pd");
  // Symmetric X: mix col 0 = +-1 / (4 ct a), so scale = sqrt(4 / (4 ct a)^2 / 2) = 1 / (2 sqrt2 ct a);
  // yaw: 1 / (4 ct km); thrust: mean |mix row, Fz| = 1 / (4 ct).
  EXPECT_NEAR(e.allocation.scale(0), 1.0 / (2 * std::sqrt(2.0) * ct * a), 1e-12);
  EXPECT_NEAR(e.allocation.scale(1), e.allocation.scale(0), 1e-15);
  EXPECT_NEAR(e.allocation.scale(2), 1.0 / (4 * ct * km), 1e-12);
  EXPECT_NEAR(e.allocation.scale(5), 1.0 / (4 * ct), 1e-12);
  auto p = ByName(e.parameters);
  EXPECT_NEAR(p["MPC_THR_HOVER"], 9.81 / (4 * ct), 1e-12);
  EXPECT_NEAR(p["MC_ROLL_P"], 0.3 / 0.08, 1e-12);
  EXPECT_NEAR(p["MC_ROLLRATE_P"] * p["MC_ROLLRATE_K"], 0.08 * e.allocation.scale(0), 1e-12);
}

TEST(Px4Export, ThrustModelFactorAndCtFromTheCurve) {
  const Px4Export e = hoverlab::codegen::ExportPx4(Vehicle(kX, 8.0, 0.63, 0.016), "pd");
  auto p = ByName(e.parameters);
  EXPECT_NEAR(p["THR_MDL_FAC"], 0.63, 1e-9);
  EXPECT_NEAR(p["CA_ROTOR2_CT"], 8.0, 1e-9);
  EXPECT_LT(e.thrust_model_residual, 1e-12);
}

TEST(Px4Export, RateGainOutsideItsRangeGoesThroughTheControllerGain) {
  // kd scale = 0.08 / (2 sqrt2 40 0.2) = 0.0035 < MC_ROLLRATE_P's minimum 0.01: P = 0.01, K = 0.35.
  GainsFile g = Vehicle(kX, 40.0, 0.5, 0.016);
  g.hover_thrust_n = 20.0;  // keeps MPC_THR_HOVER (20 / 160) in its range
  const Px4Export e = hoverlab::codegen::ExportPx4(g, "pd");
  auto p = ByName(e.parameters);
  EXPECT_DOUBLE_EQ(p["MC_ROLLRATE_P"], 0.01);
  EXPECT_NEAR(p["MC_ROLLRATE_K"] * p["MC_ROLLRATE_P"], 0.08 / (2 * std::sqrt(2.0) * 40.0 * 0.2), 1e-12);
}

// The file read back: the allocation rebuilt from its CA_ parameters alone, and the physical
// gains recovered from the normalised ones, are the controller's to float precision.
TEST(Px4Export, RoundTripThroughTheFileGivesThePhysicalGains) {
  const GainsFile g = Vehicle(kX, 8.0, 0.5, 0.016, 0.15);
  const Px4Export e = hoverlab::codegen::ExportPx4(g, "pid");
  const std::string text = hoverlab::codegen::Px4ParameterFile(g, "pid", e);
  auto p = ByName(hoverlab::codegen::ParsePx4ParameterFile("f.params", text));
  std::vector<hoverlab::codegen::Px4Rotor> rotors(static_cast<size_t>(p["CA_ROTOR_COUNT"]));
  for (size_t i = 0; i < rotors.size(); ++i) {
    const std::string r = "CA_ROTOR" + std::to_string(i) + "_";
    rotors[i] = {p[r + "PX"], p[r + "PY"], p[r + "PZ"], p[r + "CT"], p[r + "KM"]};
  }
  const auto scale = hoverlab::codegen::Px4AllocationOf(rotors).scale;
  // kp^2 = 0.09 >= 4 kd ki = 0.048: the zeros are real and the cascade is exact, kd = rate P,
  // kp = rate P attitude P + rate I, ki = rate I attitude P (CascadeOf).
  const double kd = p["MC_ROLLRATE_P"] * p["MC_ROLLRATE_K"] / scale(0);
  const double rate_i = p["MC_ROLLRATE_I"] * p["MC_ROLLRATE_K"] / scale(0);
  EXPECT_NEAR(kd, 0.08, 1e-8);
  EXPECT_NEAR(p["MC_ROLL_P"], (0.3 + std::sqrt(0.09 - 4 * 0.08 * 0.15)) / (2 * 0.08), 1e-7);
  EXPECT_NEAR(p["MC_ROLL_P"] * kd + rate_i, 0.3, 1e-8);
  EXPECT_NEAR(rate_i * p["MC_ROLL_P"], 0.15, 1e-8);
  EXPECT_NEAR(p["MC_YAWRATE_P"] * p["MC_YAWRATE_K"] / scale(2), 0.1, 1e-8);
  EXPECT_NEAR(p["MC_RR_INT_LIM"] / scale(0), 0.2, 1e-8);
  EXPECT_NE(text.find("1\t1\tCA_ROTOR_COUNT\t4\t6\n"), std::string::npos);
  EXPECT_NE(text.find("# Note: roll: the PID's zeros are real, so PX4's cascade is exact"), std::string::npos);
  // Yaw (kp 0.2, kd 0.1): kp^2 = 0.04 < 4 kd ki = 0.06, approximated at sqrt(ki / kd).
  EXPECT_NEAR(p["MC_YAW_P"], std::sqrt(1.5), 1e-7);
  EXPECT_NE(text.find("# Note: yaw: PX4 integrates the rate error"), std::string::npos) << text;
  EXPECT_EQ(text.find("# Note: roll: PX4 integrates the rate error"), std::string::npos) << text;
}

// kp^2 = 0.09 < 4 kd ki = 0.128 (complex zeros): no attitude P matches. kd and ki are kept and
// kp' = kd P + ki / P is least at P = sqrt(ki / kd) = 2.236, kp' = 2 sqrt(kd ki) = 0.358: 19.3 %
// more than kp, which the note states (P = kp / kd would add ki kd / kp^2 = 35.6 %).
TEST(Px4Export, PidWithComplexZerosIsApproximatedWithTheLeastGrowthNoted) {
  const GainsFile g = Vehicle(kX, 8.0, 0.5, 0.016, 0.4);
  const Px4Export e = hoverlab::codegen::ExportPx4(g, "pid");
  auto p = ByName(e.parameters);
  const double s = e.allocation.scale(0);
  EXPECT_NEAR(p["MC_ROLL_P"], std::sqrt(0.4 / 0.08), 1e-12);
  const double kd = p["MC_ROLLRATE_P"] * p["MC_ROLLRATE_K"] / s, rate_i = p["MC_ROLLRATE_I"] * p["MC_ROLLRATE_K"] / s;
  EXPECT_NEAR(kd, 0.08, 1e-12);
  EXPECT_NEAR(rate_i * p["MC_ROLL_P"], 0.4, 1e-12);
  EXPECT_NEAR(kd * p["MC_ROLL_P"] + rate_i, 2 * std::sqrt(0.08 * 0.4), 1e-12);
  const std::string text = hoverlab::codegen::Px4ParameterFile(g, "pid", e);
  EXPECT_NE(text.find("# Note: roll: PX4 integrates the rate error, not the angle error, and the PID's zeros are "
                      "complex (kp^2 < 4 kd ki), so no MC_ROLL_P makes the cascade equal to it; kd and ki are kept "
                      "and MC_ROLL_P = 2.23606798 is the one in range of least proportional error: for a constant "
                      "setpoint it adds 19.3 % to the proportional action"),
            std::string::npos)
      << text;
}

TEST(Px4Export, RefusesWhatPx4CannotExpress) {
  GainsFile tilted = Vehicle(kX, 8.0, 0.5, 0.016);
  tilted.effectiveness[0][2] = 0.97;
  EXPECT_EQ(hoverlab::testing::InputErrorOf([&] { hoverlab::codegen::ExportPx4(tilted, "pd"); }).key,
            "vehicle.effectiveness[0][2]");
  const GainsFile g = Vehicle(kX, 8.0, 0.5, 0.016);
  EXPECT_EQ(hoverlab::testing::InputErrorOf([&] { hoverlab::codegen::ExportPx4(g, "lqr"); }).key, "controllers.lqr");
  EXPECT_EQ(hoverlab::testing::InputErrorOf([&] { hoverlab::codegen::ExportPx4(g, "pid"); }).key, "controllers.pid");
  // Overpowered: hover needs 9.81 / (4 * 200) = 0.012 of the thrust scale, below MPC_THR_HOVER's 0.1.
  EXPECT_EQ(hoverlab::testing::InputErrorOf([&] { hoverlab::codegen::ExportPx4(Vehicle(kX, 200.0, 0.5, 0.016), "pd"); })
                .key,
            "MPC_THR_HOVER");
  GainsFile no_kd = g;
  no_kd.controllers[0].axes[1].kd = 0;
  EXPECT_EQ(hoverlab::testing::InputErrorOf([&] { hoverlab::codegen::ExportPx4(no_kd, "pd"); }).key,
            "controllers.pd.axes.pitch.kd");
  GainsFile no_geometry = g;
  no_geometry.effectiveness.clear();
  EXPECT_EQ(hoverlab::testing::InputErrorOf([&] { hoverlab::codegen::ExportPx4(no_geometry, "pd"); }).key,
            "vehicle.effectiveness");
}

TEST(Px4Export, ParserNamesTheLineOfAMalformedEntry) {
  const auto failure = hoverlab::testing::InputErrorOf(
      [] { hoverlab::codegen::ParsePx4ParameterFile("v.params", "# header\n1\t1\tMC_ROLL_P\t2.5\t9\n1\t1\tX\tabc\t9\n"); });
  EXPECT_EQ(failure.line, 3);
  EXPECT_EQ(failure.key, "X");
}

}  // namespace
