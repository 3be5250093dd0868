// ArduPilot export (codegen/ardupilot_export.h): the frame, motor order and yaw sign matched on
// an X and a + quad against AP_MotorsMatrix's own definitions, the mixer's torque scale against
// its closed form, the thrust linearisation fit, the round trip through the .param file, and
// what ArduPilot cannot express.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "codegen/ardupilot_export.h"
#include "common/errors.h"
#include "tests/codegen/stack_vehicle.h"
#include "tests/test_support.h"

namespace {

using hoverlab::codegen::ArduPilotExport;
using hoverlab::codegen::ExportArduPilot;
using hoverlab::codegen::GainsFile;
using hoverlab::testing::ByName;
using hoverlab::testing::InputErrorOf;
using hoverlab::testing::kStackPlus;
using hoverlab::testing::kStackX;
using hoverlab::testing::StackRotor;
using hoverlab::testing::StackVehicle;

std::vector<StackRotor> Reversed(std::vector<StackRotor> rotors) {
  for (StackRotor& r : rotors) r.ccw = !r.ccw;
  return rotors;
}

// kStackX spins front right CW: ArduPilot's H (on a quad, X with the spins reversed), whose
// Motor1 is front right CW, Motor2 rear left, Motor3 front left, Motor4 rear right.
TEST(ArduPilotExport, XFrameWithFrontRightCwIsFrameTypeHInArduPilotsMotorOrder) {
  auto p = ByName(ExportArduPilot(StackVehicle(kStackX, 8.0, 0.5, 0.016), "pd").parameters);
  EXPECT_EQ(p["FRAME_CLASS"], 1);
  EXPECT_EQ(p["FRAME_TYPE"], 3);
  EXPECT_EQ(p["SERVO1_FUNCTION"], 33);  // front right: Motor1
  EXPECT_EQ(p["SERVO2_FUNCTION"], 36);  // rear right: Motor4
  EXPECT_EQ(p["SERVO3_FUNCTION"], 34);  // rear left: Motor2
  EXPECT_EQ(p["SERVO4_FUNCTION"], 35);  // front left: Motor3
  // The same geometry with every spin reversed is ArduPilot's X, same motor numbers.
  auto q = ByName(ExportArduPilot(StackVehicle(Reversed(kStackX), 8.0, 0.5, 0.016), "pd").parameters);
  EXPECT_EQ(q["FRAME_TYPE"], 1);
  EXPECT_EQ(q["SERVO2_FUNCTION"], 36);
}

// kStackPlus spins front CCW: ArduPilot's PLUSREV (Motor1 right CW, Motor2 left CW, Motor3 front
// CCW, Motor4 rear CCW); reversed it is PLUS.
TEST(ArduPilotExport, PlusFrameWithFrontCcwIsPlusRevInArduPilotsMotorOrder) {
  const ArduPilotExport e = ExportArduPilot(StackVehicle(kStackPlus, 8.0, 0.5, 0.016), "pd");
  auto p = ByName(e.parameters);
  EXPECT_EQ(p["FRAME_TYPE"], 6);
  EXPECT_EQ(p["SERVO1_FUNCTION"], 35);  // front: Motor3
  EXPECT_EQ(p["SERVO2_FUNCTION"], 33);  // right: Motor1
  EXPECT_EQ(p["SERVO3_FUNCTION"], 36);  // rear: Motor4
  EXPECT_EQ(p["SERVO4_FUNCTION"], 34);  // left: Motor2
  // Signs (FRD, ArduPilot's): a positive roll lowers the right rotor, a positive pitch (nose up)
  // raises the front one, a positive yaw (nose right) raises the CCW ones.
  EXPECT_DOUBLE_EQ(e.mixer.factors(1, 0), -0.5);
  EXPECT_DOUBLE_EQ(e.mixer.factors(3, 0), 0.5);
  EXPECT_NEAR(e.mixer.factors(0, 1), 0.5, 1e-15);
  EXPECT_NEAR(e.mixer.factors(0, 0), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(e.mixer.factors(0, 2), 0.5);
  EXPECT_DOUBLE_EQ(e.mixer.factors(1, 2), -0.5);
  EXPECT_EQ(ByName(ExportArduPilot(StackVehicle(Reversed(kStackPlus), 8.0, 0.5, 0.016), "pd").parameters)
                ["FRAME_TYPE"],
            0);
}

// Every factor is +-0.5 on an X, each rotor's thrust moves by 0.5 full per unit input: roll torque
// 4 * 0.5 * full * a = 2 full a, yaw 2 full km. On the + frame two rotors carry roll: full L.
TEST(ArduPilotExport, TorqueScaleMatchesTheNormalisedFactorsClosedForm) {
  const double ct = 8.0, a = 0.2, km = 0.016;
  const ArduPilotExport x = ExportArduPilot(StackVehicle(kStackX, ct, 0.5, km), "pd");
  EXPECT_NEAR(x.mixer.torque(0, 0), 2 * ct * a, 1e-12);
  EXPECT_NEAR(x.mixer.torque(1, 1), 2 * ct * a, 1e-12);
  EXPECT_NEAR(x.mixer.torque(2, 2), 2 * ct * km, 1e-12);
  EXPECT_NEAR(x.mixer.torque(1, 0), 0.0, 1e-12);
  auto p = ByName(x.parameters);
  EXPECT_NEAR(p["ATC_RAT_RLL_P"], 0.08 / (2 * ct * a), 1e-12);
  EXPECT_NEAR(p["ATC_RAT_YAW_P"], 0.05 / (2 * ct * km), 1e-12);
  EXPECT_NEAR(p["ATC_ANG_PIT_P"], 0.35 / 0.09, 1e-12);
  EXPECT_NEAR(p["ATC_RAT_RLL_FLTE"], 60 / (2 * M_PI), 1e-12);
  EXPECT_EQ(p["ATC_RAT_RLL_D"], 0);
  const ArduPilotExport plus = ExportArduPilot(StackVehicle(kStackPlus, ct, 0.5, km), "pd");
  EXPECT_NEAR(plus.mixer.torque(0, 0), ct * 0.25, 1e-12);
}

TEST(ArduPilotExport, ThrustLinearisationFromTheCurve) {
  const ArduPilotExport e = ExportArduPilot(StackVehicle(kStackX, 8.0, 0.63, 0.016), "pd");
  auto p = ByName(e.parameters);
  EXPECT_NEAR(p["MOT_SPIN_MIN"], 0.0, 1e-9);  // the curve's thrust is zero at u = 0
  EXPECT_NEAR(p["MOT_SPIN_MAX"], 1.0, 1e-12);
  EXPECT_NEAR(p["MOT_THST_EXPO"], 0.63, 1e-9);
  EXPECT_NEAR(e.full_thrust_n[2], 8.0, 1e-9);
  EXPECT_NEAR(p["MOT_THST_HOVER"], 9.81 / 32, 1e-9);
  EXPECT_LT(e.thrust_model_residual, 1e-9);
  // A curve whose thrust starts at u = 0.2: T = ct s (s = (u - 0.2) / 0.8), so MOT_SPIN_MIN 0.2, expo 0.
  GainsFile g = StackVehicle(kStackX, 8.0, 0.5, 0.016);
  for (size_t i = 0; i < 4; ++i) {
    for (size_t k = 0; k < g.curve_command[i].size(); ++k) {
      const double u = 0.25 + 0.05 * static_cast<double>(k);
      g.curve_command[i][k] = u;
      g.curve_thrust_n[i][k] = 8.0 * (u - 0.2) / 0.8;
    }
  }
  auto q = ByName(ExportArduPilot(g, "pd").parameters);
  EXPECT_NEAR(q["MOT_SPIN_MIN"], 0.2, 1e-9);
  EXPECT_NEAR(q["MOT_SPIN_ARM"], 0.2, 1e-9);
  EXPECT_NEAR(q["MOT_THST_EXPO"], 0.0, 1e-9);
}

TEST(ArduPilotExport, RoundTripThroughTheFileGivesThePhysicalGains) {
  const GainsFile g = StackVehicle(kStackX, 8.0, 0.5, 0.016, 0.15);
  const ArduPilotExport e = ExportArduPilot(g, "pid");
  const std::string text = hoverlab::codegen::ArduPilotParameterFile(g, "pid", e);
  const auto parsed = hoverlab::codegen::ParseArduPilotParameterFile("v.param", text);
  ASSERT_EQ(parsed.size(), e.parameters.size());
  auto p = ByName(parsed);
  // Real zeros (kp^2 = 0.09 >= 4 kd ki = 0.048), the larger root 3.156 in [3, 12]: exact.
  const double kd = p["ATC_RAT_RLL_P"] / e.scale(0);
  const double rate_i = p["ATC_RAT_RLL_I"] / e.scale(0);
  EXPECT_NEAR(kd, 0.08, 1e-8);
  EXPECT_NEAR(p["ATC_ANG_RLL_P"] * kd + rate_i, 0.3, 1e-8);
  EXPECT_NEAR(rate_i * p["ATC_ANG_RLL_P"], 0.15, 1e-8);
  EXPECT_NEAR(p["ATC_RAT_RLL_IMAX"] / e.scale(0), 0.2, 1e-8);
  EXPECT_NE(text.find("\nFRAME_CLASS,1\nFRAME_TYPE,3\nSERVO1_FUNCTION,33\n"), std::string::npos);
  EXPECT_NE(text.find("# Written by hoverlab export ardupilot"), std::string::npos);
  EXPECT_NE(text.find("# Note: roll: the PID's zeros are real, so ArduPilot's cascade is exact: ATC_ANG_RLL_P is the root"),
            std::string::npos);
  EXPECT_TRUE(parsed[0].integer);  // FRAME_CLASS
}

TEST(ArduPilotExport, RefusesWhatArduPilotCannotExpress) {
  const GainsFile g = StackVehicle(kStackX, 8.0, 0.5, 0.016);
  const auto key = [](const GainsFile& v, const char* controller) {
    return InputErrorOf([&] { ExportArduPilot(v, controller); }).key;
  };
  EXPECT_EQ(key(g, "lqr"), "controllers.lqr");
  GainsFile tilted = g;
  tilted.effectiveness[0][1] = 0.97;
  EXPECT_EQ(key(tilted, "pd"), "vehicle.effectiveness[0][1]");
  GainsFile hexa = StackVehicle({{0.2, 0, true}, {0.1, -0.17, false}, {-0.1, -0.17, true}, {-0.2, 0, false},
                                 {-0.1, 0.17, true}, {0.1, 0.17, false}},
                                8.0, 0.5, 0.016);
  EXPECT_EQ(key(hexa, "pd"), "vehicle.rotor_count");
  // All four turning the same way: no ArduPilot quad frame.
  std::vector<StackRotor> same = kStackX;
  for (StackRotor& r : same) r.ccw = true;
  EXPECT_EQ(key(StackVehicle(same, 8.0, 0.5, 0.016), "pd"), "vehicle.effectiveness");
  // A rotor moved off the symmetric layout (still within the match window): the X mixer couples axes.
  std::vector<StackRotor> skewed = kStackX;
  skewed[0] = {0.26, -0.15, false};
  const auto coupled = InputErrorOf([&] { ExportArduPilot(StackVehicle(skewed, 8.0, 0.5, 0.016), "pd"); });
  EXPECT_EQ(coupled.key, "vehicle.effectiveness");
  EXPECT_NE(coupled.message.find("couples"), std::string::npos) << coupled.message;
  EXPECT_EQ(key(StackVehicle(kStackX, 200.0, 0.5, 0.016), "pd"), "MOT_THST_HOVER");  // 9.81 / 800 < 0.125
  GainsFile soft = g;
  soft.controllers[0].axes[0].kp = 0.1;  // kp / kd = 1.25 < 3
  EXPECT_EQ(key(soft, "pd"), "ATC_ANG_RLL_P");
  // Every value outside its range is named in the one refusal, the first as its key.
  soft.controllers[0].axes[2].kp = 0.05;  // yaw kp / kd = 1 < 3
  const auto both = InputErrorOf([&] { ExportArduPilot(soft, "pd"); });
  EXPECT_EQ(both.key, "ATC_ANG_RLL_P");
  EXPECT_NE(both.message.find("would be 1.25,"), std::string::npos) << both.message;
  EXPECT_NE(both.message.find("; also outside theirs: ATC_ANG_YAW_P would be 1,"), std::string::npos)
      << both.message;
  EXPECT_EQ(both.message.find("ATC_ANG_PIT_P"), std::string::npos) << both.message;  // 3.89: in range
  GainsFile stiff = g;
  stiff.controllers[0].axes[1].kd = 3.0;  // kd over 3.2 N*m = 0.94 > 0.5
  stiff.controllers[0].axes[1].kp = 15.0;
  EXPECT_EQ(key(stiff, "pd"), "ATC_RAT_PIT_P");
  GainsFile no_kd = g;
  no_kd.controllers[0].axes[2].kd = 0;
  EXPECT_EQ(key(no_kd, "pd"), "controllers.pd.axes.yaw.kd");
}

TEST(ArduPilotExport, ParserNamesTheLineOfAMalformedEntry) {
  const auto failure = InputErrorOf(
      [] { hoverlab::codegen::ParseArduPilotParameterFile("v.param", "# header\nATC_RAT_RLL_P,0.1\nMOT_SPIN_MIN,x\n"); });
  EXPECT_EQ(failure.line, 3);
  EXPECT_EQ(failure.key, "MOT_SPIN_MIN");
  EXPECT_EQ(InputErrorOf([] { hoverlab::codegen::ParseArduPilotParameterFile("v.param", "lower_case,1\n"); }).key,
            "lower_case");
  EXPECT_EQ(InputErrorOf([] { hoverlab::codegen::ParseArduPilotParameterFile("v.param", "NO_VALUE\n"); }).line, 1);
}

}  // namespace
