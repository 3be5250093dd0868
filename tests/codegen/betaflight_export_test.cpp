// Betaflight export (codegen/betaflight_export.h): the motor mix against Betaflight's own QUADX
// and QUADP tables (flight/mixer_init.c) on vehicles laid out and spinning as those tables
// assume, the integer gains against their closed form through PTERM_SCALE and the hover slope,
// the round trip through the CLI text, and what Betaflight cannot express.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "codegen/betaflight_export.h"
#include "common/errors.h"
#include "tests/codegen/stack_vehicle.h"
#include "tests/test_support.h"

namespace {

using hoverlab::codegen::BetaflightExport;
using hoverlab::codegen::ExportBetaflight;
using hoverlab::codegen::GainsFile;
using hoverlab::testing::ByName;
using hoverlab::testing::InputErrorOf;
using hoverlab::testing::kStackPlus;
using hoverlab::testing::kStackX;
using hoverlab::testing::StackRotor;
using hoverlab::testing::StackVehicle;
using Row = std::array<double, 4>;

void ExpectMix(const BetaflightExport& e, const std::vector<Row>& table) {
  ASSERT_EQ(e.mix.size(), table.size());
  for (size_t i = 0; i < table.size(); ++i) {
    for (size_t k = 0; k < 4; ++k) EXPECT_NEAR(e.mix[i][k], table[i][k], 1e-15) << "motor " << i << " column " << k;
  }
}

// Betaflight's QUADX is REAR_R, FRONT_R, REAR_L, FRONT_L (throttle, roll, pitch, yaw rows
// {1,-1,1,-1}, {1,-1,-1,1}, {1,1,1,1}, {1,1,-1,-1}) with REAR_R turning CW (ArduPilot's BF_X
// frame lists Betaflight's order and spins); its QUADP is REAR, RIGHT, LEFT, FRONT. A vehicle
// built that way must get exactly those tables: the signs of roll, pitch and yaw are Betaflight's.
TEST(BetaflightExport, ItsOwnQuadXAndQuadPLayoutsGiveItsOwnTables) {
  std::vector<StackRotor> quad_x = {{-0.2, -0.2, false}, {0.2, -0.2, true}, {-0.2, 0.2, true}, {0.2, 0.2, false}};
  const GainsFile gx = StackVehicle(quad_x, 8.0, 0.5, 0.016);
  const BetaflightExport x = ExportBetaflight(gx, "pd");
  ExpectMix(x, {{1, -1, 1, -1}, {1, -1, -1, 1}, {1, 1, 1, 1}, {1, 1, -1, -1}});
  EXPECT_EQ(x.mixer, "QUADX");
  EXPECT_FALSE(x.yaw_motors_reversed);
  const std::string text = hoverlab::codegen::BetaflightCliFile(gx, "pd", x);
  EXPECT_NE(text.find("\nmixer QUADX\nset yaw_motors_reversed = OFF\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("mmix"), std::string::npos);
  const std::vector<StackRotor> quad_p = {
      {-0.25, 0, false}, {0, -0.25, true}, {0, 0.25, true}, {0.25, 0, false}};
  const BetaflightExport p = ExportBetaflight(StackVehicle(quad_p, 8.0, 0.5, 0.016), "pd");
  ExpectMix(p, {{1, 0, 1, -1}, {1, -1, 0, 1}, {1, 1, 0, 1}, {1, 0, -1, -1}});
  EXPECT_EQ(p.mixer, "QUADP");
  // Every spin reversed: the same table with yaw_motors_reversed ON, and the same yaw torque sign.
  for (StackRotor& r : quad_x) r.ccw = !r.ccw;
  const BetaflightExport reversed = ExportBetaflight(StackVehicle(quad_x, 8.0, 0.5, 0.016), "pd");
  EXPECT_EQ(reversed.mixer, "QUADX");
  EXPECT_TRUE(reversed.yaw_motors_reversed);
  EXPECT_EQ(ByName(reversed.settings)["yaw_motors_reversed"], 1);
  EXPECT_NEAR(reversed.torque(2, 2), x.torque(2, 2), 1e-15);
}

// hoverlab's + quad (front CCW first) in its own order, which is no built-in table: the front rotor pitches nose up
// (negative Betaflight pitch), the right one rolls left-wing-down, the CCW ones carry the
// opposite yaw sign of Betaflight's default QUADP spins.
TEST(BetaflightExport, PlusAndXFramesInHoverlabsOrderGetACustomMix) {
  ExpectMix(ExportBetaflight(StackVehicle(kStackPlus, 8.0, 0.5, 0.016), "pd"),
            {{1, 0, -1, 1}, {1, -1, 0, -1}, {1, 0, 1, 1}, {1, 1, 0, -1}});
  const BetaflightExport x = ExportBetaflight(StackVehicle(kStackX, 8.0, 0.5, 0.016), "pd");
  ExpectMix(x, {{1, -1, -1, -1}, {1, -1, 1, 1}, {1, 1, 1, -1}, {1, 1, -1, 1}});
  EXPECT_EQ(x.mixer, "CUSTOM");
}

// X, T = 4u^2 + 4u, hover 9.81 / 4 N per rotor between the knots 0.40 and 0.46: slope
// (T(0.46) - T(0.40)) / 0.06; idle 0.1; torque per PID-sum unit 4 slope 0.9 0.2 / 1000;
// p = kd / torque / (PTERM_SCALE 180/pi), angle_p_gain = 10 kp / kd.
TEST(BetaflightExport, GainsFromTheHoverSlopeAndPidScalings) {
  const BetaflightExport e = ExportBetaflight(StackVehicle(kStackX, 8.0, 0.5, 0.016), "pd");
  const auto T = [](double u) { return 4 * u * u + 4 * u; };
  const double slope = (T(0.46) - T(0.40)) / 0.06;
  EXPECT_NEAR(e.hover_slope[1], slope, 1e-9);
  EXPECT_NEAR(e.motor_idle, 0.1, 1e-15);
  const double roll_torque = 4 * slope * 0.9 * 0.2 / 1000;
  EXPECT_NEAR(e.torque(0, 0), roll_torque, 1e-15);
  EXPECT_NEAR(e.torque(2, 2), 4 * slope * 0.9 * 0.016 / 1000, 1e-15);
  EXPECT_NEAR(e.torque(1, 0), 0.0, 1e-18);
  auto s = ByName(e.settings);
  const double p_roll = 0.08 / roll_torque / (0.032029 * 180 / M_PI);
  EXPECT_EQ(s["p_roll"], std::round(p_roll));
  EXPECT_EQ(s["angle_p_gain"], std::round(10 * 0.5 * (0.3 / 0.08 + 0.35 / 0.09)));
  EXPECT_EQ(s["motor_idle"], 1000);
  EXPECT_EQ(s["d_roll"], 0);
  EXPECT_EQ(s["f_yaw"], 0);
  EXPECT_EQ(s["i_pitch"], 0);
}

TEST(BetaflightExport, RoundTripThroughTheCliText) {
  const GainsFile g = StackVehicle(kStackPlus, 8.0, 0.5, 0.016, 0.15);
  const BetaflightExport e = ExportBetaflight(g, "pid");
  const std::string text = hoverlab::codegen::BetaflightCliFile(g, "pid", e);
  const auto cli = hoverlab::codegen::ParseBetaflightCliFile("bf.txt", text);
  EXPECT_EQ(cli.mixer, "CUSTOM");
  ASSERT_EQ(cli.settings.size(), e.settings.size());
  for (size_t i = 0; i < e.settings.size(); ++i) {
    EXPECT_EQ(cli.settings[i].name, e.settings[i].name);
    EXPECT_EQ(cli.settings[i].value, e.settings[i].value);
  }
  ASSERT_EQ(cli.mix.size(), 4u);
  EXPECT_EQ(cli.mix[1], e.mix[1]);
  EXPECT_GT(ByName(cli.settings)["i_roll"], 0);
  EXPECT_NE(text.find("\nmixer CUSTOM\nmmix reset\nmmix 0 1 0 -1 1\n"), std::string::npos);
  EXPECT_NE(text.find("\nset yaw_motors_reversed = OFF\n"), std::string::npos);
  EXPECT_NE(text.find("# Note: not derived"), std::string::npos);
  EXPECT_EQ(text.substr(text.size() - 5), "save\n");
}

TEST(BetaflightExport, RefusesWhatBetaflightCannotExpress) {
  const GainsFile g = StackVehicle(kStackX, 8.0, 0.5, 0.016);
  const auto key = [](const GainsFile& v) { return InputErrorOf([&] { ExportBetaflight(v, "pd"); }).key; };
  EXPECT_EQ(InputErrorOf([&] { ExportBetaflight(g, "lqr"); }).key, "controllers.lqr");
  GainsFile tilted = g;
  tilted.effectiveness[0][3] = 0.97;
  EXPECT_EQ(key(tilted), "vehicle.effectiveness[0][3]");
  std::vector<StackRotor> nine;
  for (int i = 0; i < 9; ++i) {
    const double a = 2 * M_PI * i / 9;
    nine.push_back({0.3 * std::cos(a), 0.3 * std::sin(a), i % 2 == 0});
  }
  EXPECT_EQ(key(StackVehicle(nine, 8.0, 0.5, 0.016)), "vehicle.rotor_count");
  GainsFile tiny = g;
  tiny.controllers[0].axes[0].kd = 0.004;  // p_roll 0.4: rounds to 0, the term would be off
  tiny.controllers[0].axes[0].kp = 0.015;
  EXPECT_EQ(key(tiny), "p_roll");
  GainsFile stiff = g;
  stiff.controllers[0].axes[0].kd = 3.0;  // p_roll about 305 > 250
  stiff.controllers[0].axes[0].kp = 12.0;
  EXPECT_EQ(key(stiff), "p_roll");
  GainsFile sharp = g;
  sharp.controllers[0].axes[0].kp = 2.0;  // kp / kd = 25: angle_p_gain 145 + ... > 200 with pitch
  sharp.controllers[0].axes[1].kp = 2.5;
  EXPECT_EQ(key(sharp), "angle_p_gain");
  GainsFile late = g;
  for (auto& u : late.curve_command) u.front() = 0.25;  // idle 25 % > motor_idle's 20 %
  EXPECT_EQ(key(late), "motor_idle");
  GainsFile heavy = g;
  heavy.hover_thrust_n = 100.0;  // 25 N per rotor, above the curve's 8 N
  EXPECT_EQ(key(heavy), "vehicle.thrust_curve");
}

TEST(BetaflightExport, ParserNamesTheLineOfAMalformedCommand) {
  const auto parse = [](const char* text) {
    return InputErrorOf([&] { hoverlab::codegen::ParseBetaflightCliFile("bf.txt", text); });
  };
  EXPECT_EQ(parse("# x\nset p_roll = 4\nset i_roll = x\n").line, 3);
  EXPECT_EQ(parse("set p_roll 4\n").line, 1);
  EXPECT_EQ(parse("mmix 0 1 1\n").key, "mmix 0");
  EXPECT_EQ(parse("mmix 1 1 1 1 1\n").key, "mmix 1");  // out of order
  EXPECT_EQ(parse("feature -AIRMODE\n").key, "feature");
}

}  // namespace
