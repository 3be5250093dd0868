// Scenario files: the shipped ones parse; bad input names the file, the line
// and the key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/errors.h"
#include "validate/scenario.h"

namespace hoverlab::validate {
namespace {

TEST(Scenario, EveryShippedScenarioParses) {
  const auto names = BuiltinScenarioNames();
  for (const char* required : {"recovery-45deg", "takeoff-1m", "attitude-altitude-steps", "disturbance", "hover-noise"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  }
  for (const auto& name : names) {
    const Scenario s = FindScenario(name);
    EXPECT_EQ(s.name, name);
    EXPECT_FALSE(s.setpoints.empty()) << name;
  }
  EXPECT_EQ(names.front(), "recovery-45deg");
}

TEST(Scenario, FourRotorRobotStartsAtPiOverFourOnAllThreeAxes) {
  const Scenario s = FindScenario("recovery-45deg");
  EXPECT_DOUBLE_EQ(s.duration_s, 5.0);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(s.initial.euler_rad(i), std::numbers::pi / 4);
  EXPECT_TRUE(s.initial.motors_at_hover);
}

TEST(Scenario, EffectsAreReadWithTheirValues) {
  const Scenario s = ParseScenario(R"(
name = "x"
[[setpoint]]
z_m = 1
[effects.sensor_noise]
angle_std_rad = 0.01
rate_bias_rad_s = [0.1, 0.2, 0.3]
[effects.quantization]
steps = 256
[effects.motor_wiring]
motor_order = [2, 1, 4, 3]
reversed_spin = [3]
[effects.parameter_error]
mass_scale = 1.2
)", "inline.toml");
  EXPECT_TRUE(s.effects.sensor_noise.enabled);
  EXPECT_DOUBLE_EQ(s.effects.sensor_noise.angle_std_rad, 0.01);
  EXPECT_DOUBLE_EQ(s.effects.sensor_noise.rate_bias_rad_s.z(), 0.3);
  EXPECT_EQ(s.effects.quantization.steps, 256);
  EXPECT_EQ(s.effects.motor_wiring.motor_order, (std::vector<int>{1, 0, 3, 2}));
  EXPECT_EQ(s.effects.motor_wiring.reversed_spin, (std::vector<int>{2}));
  EXPECT_DOUBLE_EQ(s.effects.parameter_error.mass_scale, 1.2);
  EXPECT_FALSE(s.effects.output_delay.enabled);
}

void ExpectInputError(const std::string& text, int line, const std::string& key) {
  try {
    ParseScenario(text, "bad.toml");
    FAIL() << "accepted: " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "bad.toml");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
  }
}

TEST(Scenario, UnknownKeysAreRejectedWithTheirLine) {
  ExpectInputError("name = \"x\"\nduration = 5\n", 2, "duration");
  ExpectInputError("name = \"x\"\n[initial]\nroll_rad = 0.1\nrol_rad = 0.2\n", 4, "initial.rol_rad");
  ExpectInputError("name = \"x\"\n[effects.sensor_noise]\nangle_std = 0.1\n", 3, "effects.sensor_noise.angle_std");
  ExpectInputError("name = \"x\"\n[[setpoint]]\nz_m = 1\n[[setpoint]]\nz = 2\n", 5, "setpoint[1].z");
}

TEST(Scenario, WrongTypesAndRangesAreRejected) {
  ExpectInputError("name = \"x\"\nduration_s = \"long\"\n", 2, "duration_s");
  ExpectInputError("name = \"x\"\nduration_s = -1\n", 2, "duration_s");
  ExpectInputError("name = \"x\"\n[initial]\nposition_m = [0, 1]\n", 3, "initial.position_m");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nmotor_order = [1, 1, 2, 3]\n", 3,
                   "effects.motor_wiring.motor_order");
  ExpectInputError("name = \"x\"\n[[disturbance]]\nkind = \"tornado\"\n", 2, "disturbance[0].kind");
}

TEST(Scenario, WiringFaultsAreReadAndCheckedInTheFile) {
  const Scenario s = ParseScenario("name = \"x\"\n[effects.motor_wiring]\nswap = [2, 5]\nfailed_motor = 3\n", "w.toml");
  EXPECT_EQ(s.effects.motor_wiring.swap, (std::vector<int>{1, 4}));
  ASSERT_TRUE(s.effects.motor_wiring.failed_motor.has_value());
  EXPECT_EQ(*s.effects.motor_wiring.failed_motor, 2);
  EXPECT_EQ(s.effects.motor_wiring.swap_line, 3);
  EXPECT_EQ(s.effects.motor_wiring.failed_motor_line, 4);
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nswap = [1]\n", 3, "effects.motor_wiring.swap");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nswap = [2, 2]\n", 3, "effects.motor_wiring.swap");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nswap = [0, 1]\n", 3, "effects.motor_wiring.swap");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nmotor_order = [2, 1, 3, 4]\nswap = [1, 2]\n", 4,
                   "effects.motor_wiring.swap");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nfailed_motor = 0\n", 3, "effects.motor_wiring.failed_motor");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nfailed_motor = 1.5\n", 3,
                   "effects.motor_wiring.failed_motor");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nmotor_order = [1, 2, 4]\n", 3,
                   "effects.motor_wiring.motor_order");
}

// The rotor count is known only when the airframe is: a fault that cannot
// mean what it says on this vehicle is refused with the scenario's file,
// line and key (it used to be ignored, and the report said the vehicle survived).
void ExpectRefusedFor(const std::string& text, int rotors, int line, const std::string& key) {
  const Scenario s = ParseScenario(text, "fault.toml");
  try {
    CheckScenarioForRotorCount(s, rotors);
    FAIL() << "accepted for " << rotors << " rotors: " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "fault.toml");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(std::to_string(rotors) + " rotors"), std::string::npos) << e.what();
  }
}

TEST(Scenario, AWiringFaultThatDoesNotFitTheRotorCountIsRefused) {
  const std::string head = "name = \"x\"\n[effects.motor_wiring]\n";
  ExpectRefusedFor(head + "motor_order = [2, 1, 3, 4]\n", 6, 3, "effects.motor_wiring.motor_order");
  ExpectRefusedFor(head + "motor_order = [2, 1, 3, 4]\n", 8, 3, "effects.motor_wiring.motor_order");
  ExpectRefusedFor(head + "motor_order = [2, 1, 3, 4, 6, 5]\n", 4, 3, "effects.motor_wiring.motor_order");
  ExpectRefusedFor(head + "swap = [1, 7]\n", 6, 3, "effects.motor_wiring.swap");
  ExpectRefusedFor(head + "failed_motor = 9\n", 8, 3, "effects.motor_wiring.failed_motor");
  ExpectRefusedFor(head + "\nreversed_spin = [5]\n", 4, 4, "effects.motor_wiring.reversed_spin");
  // What fits is accepted; a disabled table is not checked.
  for (int rotors : {4, 6, 8}) {
    EXPECT_NO_THROW(CheckScenarioForRotorCount(ParseScenario(head + "swap = [1, 2]\nfailed_motor = 4\n", "f"), rotors));
  }
  EXPECT_NO_THROW(CheckScenarioForRotorCount(ParseScenario(head + "enabled = false\nmotor_order = [2, 1, 3, 4]\n", "f"), 6));
}

TEST(Scenario, TheShippedMotorOrderFaultSwapsMotorsOneAndTwoOnAnyRotorCount) {
  const Scenario s = FindScenario("fault-motor-order");
  EXPECT_EQ(CommandToRotor(s.effects.motor_wiring, 4), (std::vector<int>{1, 0, 2, 3}));  // as [2, 1, 3, 4] was
  EXPECT_EQ(CommandToRotor(s.effects.motor_wiring, 6), (std::vector<int>{1, 0, 2, 3, 4, 5}));
  EXPECT_EQ(CommandToRotor(s.effects.motor_wiring, 8), (std::vector<int>{1, 0, 2, 3, 4, 5, 6, 7}));
  for (int rotors : {4, 6, 8}) EXPECT_NO_THROW(CheckScenarioForRotorCount(s, rotors));
  EXPECT_NE(DescribeWiring(s.effects.motor_wiring).find("motors 1 and 2 are swapped"), std::string::npos)
      << DescribeWiring(s.effects.motor_wiring);
  Scenario correct = s;
  correct.effects.motor_wiring.enabled = false;
  EXPECT_EQ(DescribeWiring(correct.effects.motor_wiring), "");
}

TEST(Scenario, SyntaxErrorsCarryTheLine) {
  ExpectInputError("name = \"x\"\n\nduration_s = = 3\n", 3, "");
}

TEST(Scenario, TextTomlPlusPlusMishandlesIsRefusedBeforeParsing) {
  // Fuzzer findings (tests/validate/fuzz): toml++ 3.3 reaches undefined behaviour on a
  // non-ASCII byte where it tests for whitespace (here U+00A7 after a comment), on
  // control characters, and on a table header whose key is not on the '[' line.
  ExpectInputError("name = \"x\"\n# torque \xc2\xa7\n", 2, "");
  ExpectInputError("name = \"x\"\n\x1a = 1\n", 2, "");
  ExpectInputError("name = \"x\"\n[\ninitial]\n", 2, "");
  ExpectInputError("name = \"x\"\n[.initial]\n", 2, "");
  try {
    ParseScenario("name = \"caf\xc3\xa9\"\n", "bad.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scenario files must be plain ASCII"), std::string::npos) << e.what();
  }
}

TEST(Scenario, MotorNumbersBeyondIntRangeAreRejectedNotCast) {
  // Found by review of the fuzz target, reproduced with it under UBSan: the number was cast to
  // int before its range was checked (undefined behaviour for 1e10).
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nmotor_order = [1e10, 2]\n", 3,
                   "effects.motor_wiring.motor_order");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nmotor_order = [2, 1.5]\n", 3,
                   "effects.motor_wiring.motor_order");
  ExpectInputError("name = \"x\"\n[effects.motor_wiring]\nreversed_spin = [-1e300]\n", 3,
                   "effects.motor_wiring.reversed_spin");
  const Scenario s = ParseScenario("name = \"x\"\n[effects.motor_wiring]\nmotor_order = [2, 1]\nreversed_spin = [64]\n",
                                   "ok.toml");
  EXPECT_EQ(s.effects.motor_wiring.motor_order, (std::vector<int>{1, 0}));
  EXPECT_EQ(s.effects.motor_wiring.reversed_spin, (std::vector<int>{63}));
}

// The 0.1 names still find their scenarios, which carry the new names; every
// alias points at a shipped scenario and no alias shadows a current name.
TEST(Scenario, OldNamesResolveToTheRenamedScenarios) {
  EXPECT_EQ(FindScenario("seed001-recovery").name, "recovery-45deg");
  EXPECT_EQ(FindScenario("seed002-takeoff").name, "takeoff-1m");
  EXPECT_EQ(FindScenario("seed003-steps").name, "attitude-altitude-steps");
  const auto names = BuiltinScenarioNames();
  for (const ScenarioAlias& a : ScenarioAliases()) {
    EXPECT_NE(std::find(names.begin(), names.end(), a.name), names.end()) << a.name;
    EXPECT_EQ(std::find(names.begin(), names.end(), a.old_name), names.end()) << a.old_name;
    EXPECT_NE(ScenarioAliasWarning(a.old_name).find(std::string("now called \"") + a.name + "\""),
              std::string::npos);
  }
  EXPECT_EQ(CurrentScenarioName("recovery-45deg"), "recovery-45deg");
  EXPECT_EQ(CurrentScenarioName("my/seed001-recovery.toml"), "my/seed001-recovery.toml");
  EXPECT_EQ(ScenarioAliasWarning("hover-noise"), "");
}

TEST(Scenario, UnknownNameListsTheKnownOnes) {
  try {
    FindScenario("no-such-scenario");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("recovery-45deg"), std::string::npos);
  }
}

}  // namespace
}  // namespace hoverlab::validate
