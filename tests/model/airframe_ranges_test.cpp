// Airframe loader: the accepted range of every number (AcceptedRanges,
// docs/airframe-format.md "Accepted ranges"), the rotor-count limit and a
// directory given as the file. One rejected input per case, with the key,
// the line and the range in the message.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "model/airframe_loader.h"
#include "common/errors.h"

namespace hoverlab::model {
namespace {

// A valid quad; a test replaces one line, so the numbers are part of the fixture.
const char* const kFixture =
    "name = \"ranges\"\n"                                                  // 1
    "[body]\n"                                                              // 2
    "mass = 1.2\n"                                                          // 3
    "inertia = [0.02, 0.03, 0.045]\n"                                       // 4
    "center_of_mass = [0.01, -0.005, 0]\n"                                  // 5
    "[rotor_defaults]\n"                                                    // 6
    "thrust_coefficient = 1.0e-5\n"                                         // 7
    "drag_to_thrust = 0.015\n"                                              // 8
    "speed_max = 1200\n"                                                    // 9
    "time_constant = 0.04\n"                                                // 10
    "[[rotors]]\n"                                                          // 11
    "position = [0.20, -0.25, 0.01]\n"                                      // 12
    "spin = \"ccw\"\n"                                                       // 13
    "[[rotors]]\n"                                                          // 14
    "position = [-0.18, -0.22, 0]\n"                                        // 15
    "spin = \"cw\"\n"                                                        // 16
    "[[rotors]]\n"                                                          // 17
    "position = [-0.21, 0.24, 0]\n"                                         // 18
    "spin = \"ccw\"\n"                                                       // 19
    "[[rotors]]\n"                                                          // 20
    "position = [0.19, 0.23, 0]\n"                                          // 21
    "spin = \"cw\"\n"                                                        // 22
    "[throttle_map]\n"                                                      // 23
    "type = \"linear\"\n"                                                    // 24
    "slope = 1300\n";                                                       // 25

std::string Replace(int number, const std::string& text) {
  std::istringstream in(kFixture);
  std::string out;
  int k = 0;
  for (std::string line; std::getline(in, line);) out += (++k == number ? text : line) + "\n";
  return out;
}

struct Case {
  int line;
  std::string text;
  std::string key;
  std::string range;   // words expected in the message
  int error_line = 0;  // where the bad value is, when `text` adds lines (else `line`)
};

void ExpectRejected(const Case& c) {
  SCOPED_TRACE(c.text);
  try {
    ParseAirframe(Replace(c.line, c.text), "ranges.toml");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "ranges.toml");
    EXPECT_EQ(e.key(), c.key) << e.what();
    EXPECT_EQ(e.line(), c.error_line ? c.error_line : c.line) << e.what();
    EXPECT_NE(std::string(e.what()).find(c.range), std::string::npos) << e.what();
  }
}

TEST(AirframeRangesTest, TheFixtureLoads) { EXPECT_NO_THROW(ParseAirframe(kFixture, "ranges.toml")); }

TEST(AirframeRangesTest, AbsurdMassIsRefusedWithTheRange) {
  ExpectRejected({3, "mass = 1e-300", "body.mass", "must be from 0.001 to 10000 kg, is 1e-300 kg"});
  ExpectRejected({3, "mass = { value = 2e7, unit = \"g\" }", "body.mass", "from 0.001 to 10000 kg"});
}

TEST(AirframeRangesTest, AbsurdInertiaIsRefused) {
  ExpectRejected({4, "inertia = [2e-14, 3e-14, 4.5e-14]", "body.inertia", "from 1e-12 to 100000 kg*m^2"});
  ExpectRejected({4, "inertia = [2e6, 3e6, 4.5e6]", "body.inertia", "from 1e-12 to 100000 kg*m^2"});
}

TEST(AirframeRangesTest, CoordinatesBeyondTenMetresAreRefused) {
  ExpectRejected({5, "center_of_mass = [0, 11, 0]", "body.center_of_mass[1]", "from -10 to 10 m"});
  ExpectRejected({12, "position = [0.2, -0.25, -1e5]", "rotors[0].position[2]", "from -10 to 10 m"});
}

TEST(AirframeRangesTest, AbsurdRotorCoefficientsAreRefused) {
  ExpectRejected({7, "thrust_coefficient = 1e-300", "rotor_defaults.thrust_coefficient",
                  "from 1e-12 to 1 N/(rad/s)^2"});
  ExpectRejected({7, "thrust_coefficient = 5", "rotor_defaults.thrust_coefficient", "from 1e-12 to 1"});
  ExpectRejected({8, "drag_to_thrust = 3", "rotor_defaults.drag_to_thrust", "from 0.0001 to 1 m"});
  ExpectRejected({8, "drag_coefficient = 1e-20", "rotor_defaults.drag_coefficient", "from 1e-15 to 1 N*m/(rad/s)^2"});
}

TEST(AirframeRangesTest, MotorTimeConstantIsZeroOrAtLeastOneMillisecond) {
  ExpectRejected({10, "time_constant = 1e-12", "rotor_defaults.time_constant", "must be 0 or from 0.001 to 10 s"});
  ExpectRejected({10, "time_constant = 3600", "rotor_defaults.time_constant", "from 0.001 to 10 s"});
  EXPECT_NO_THROW(ParseAirframe(Replace(10, "time_constant = 0"), "ranges.toml"));
}

TEST(AirframeRangesTest, AbsurdSpeedsAreRefused) {
  ExpectRejected({9, "speed_max = 1e9", "rotor_defaults.speed_max", "from 1 to 50000 rad/s"});
  ExpectRejected({9, "speed_max = 1200\nspeed_min = -5", "rotor_defaults.speed_min", "from 0 to 50000 rad/s", 10});
}

TEST(AirframeRangesTest, AbsurdThrottleMapIsRefused) {
  ExpectRejected({25, "slope = 1e12", "throttle_map.slope", "from 1 to 50000 rad/s"});
  ExpectRejected({25, "slope = 1300\nintercept = -1e7", "throttle_map.intercept", "from -50000 to 50000 rad/s", 26});
}

TEST(AirframeRangesTest, AbsurdGravityAndLinearDragAreRefused) {
  ExpectRejected({1, "name = \"ranges\"\ngravity = 1e-3", "gravity", "from 0.1 to 100 m/s^2", 2});
  ExpectRejected({5, "center_of_mass = [0.01, -0.005, 0]\nlinear_drag = [0.1, 0.1, 1e9]", "body.linear_drag[2]",
                  "from 0 to 10000 N*s/m", 6});
}

TEST(AirframeRangesTest, ComponentsAndPendulumValuesAreRangeChecked) {
  const std::string component =
      "[[body.components]]\nshape = \"cylinder\"\nmass = 0.2\nposition = [0, 0, 0]\nradius = 1e3\nlength = 0.1\n"
      "axis = \"z\"";
  try {
    ParseAirframe(std::string(kFixture) + component + "\n", "ranges.toml");
    ADD_FAILURE() << "accepted a 1 km radius";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "body.components[0].radius") << e.what();
    EXPECT_NE(std::string(e.what()).find("from 0.0001 to 10 m"), std::string::npos) << e.what();
  }
  const std::string pendulum =
      "[body.inertia_measurement]\nmethod = \"bifilar\"\nwire_radius = 0.2\nwire_length = 1.0\n"
      "x = { period = 1e-6 }\ny = { period = 1.2 }\nz = { period = 1.5 }";
  try {
    ParseAirframe(std::string(kFixture) + pendulum + "\n", "ranges.toml");
    ADD_FAILURE() << "accepted a 1 us period";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "body.inertia_measurement.x.period") << e.what();
    EXPECT_NE(std::string(e.what()).find("from 0.001 to 1000 s"), std::string::npos) << e.what();
  }
}

TEST(AirframeRangesTest, MoreRotorsThanTheLimitAreRefusedAtLoad) {
  std::string text = std::string(kFixture);
  const AcceptedRanges limits;
  for (int i = 4; i <= limits.max_rotors; ++i) text += "[[rotors]]\nposition = [0.1, 0.1, 0]\nspin = \"cw\"\n";
  try {
    ParseAirframe(text, "many.toml");
    ADD_FAILURE() << "accepted " << limits.max_rotors + 1 << " rotors";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "rotors") << e.what();
    EXPECT_NE(std::string(e.what()).find("at most " + std::to_string(limits.max_rotors) + " rotors"),
              std::string::npos)
        << e.what();
  }
}

TEST(AirframeRangesTest, ADirectoryIsNamedAsADirectory) {
  const std::string dir = std::filesystem::temp_directory_path() / ("hl_dir_airframe_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  try {
    LoadAirframe(dir);
    ADD_FAILURE() << "accepted a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("name"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace hoverlab::model
