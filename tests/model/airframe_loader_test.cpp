// Airframe loader: the shipped airframes, unit conversion and overrides, the
// inertia sources, plausibility warnings, and one test per rejected input
// (key and line checked).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "model/airframe_loader.h"
#include "common/errors.h"
#include "model/mass_properties.h"
#include "model/mixer.h"

namespace hoverlab::model {
namespace {

constexpr double kRpm = 2.0 * std::numbers::pi / 60.0;

std::string Shipped(const std::string& name) {
  return std::string(HOVERLAB_SOURCE_DIR) + "/airframes/" + name;
}

bool HasWarning(const Airframe& airframe, const std::string& key, const std::string& text = "") {
  for (const Warning& w : airframe.warnings) {
    if (w.key == key && w.message.find(text) != std::string::npos) return true;
  }
  return false;
}

// Hover speeds estimated as the loader does: T = A [m g, 0, 0, 0].
Eigen::VectorXd HoverSpeeds(const Airframe& airframe) {
  const Mixer mixer = MixerFromGeometry(airframe);
  const Eigen::VectorXd thrust =
      mixer.allocation * Eigen::Vector4d(airframe.mass.mass_kg * airframe.gravity_m_s2, 0, 0, 0);
  Eigen::VectorXd speed(thrust.size());
  for (int i = 0; i < thrust.size(); ++i) {
    speed(i) = std::sqrt(thrust(i) / airframe.rotors[static_cast<size_t>(i)].thrust_coefficient);
  }
  return speed;
}

// A valid, deliberately asymmetric airframe; tests change single lines, so
// the line numbers below are part of the fixture.
const char* const kFixture =
    "name = \"fixture\"\n"                                                         // 1
    "[body]\n"                                                                     // 2
    "mass = { value = 1200, unit = \"g\" }\n"                                       // 3
    "inertia = [[0.02, 0.001, 0.0], [0.001, 0.03, 0.0], [0.0, 0.0, 0.045]]\n"      // 4
    "center_of_mass = { value = [10, -5, 0], unit = \"mm\" }\n"                     // 5
    "[rotor_defaults]\n"                                                           // 6
    "thrust_coefficient = { value = 1.0e-7, unit = \"N/rpm^2\" }\n"                 // 7
    "drag_to_thrust = { value = 15, unit = \"mm\" }\n"                              // 8
    "speed_max = { value = 12000, unit = \"rpm\" }\n"                               // 9
    "time_constant = 0.04\n"                                                       // 10
    "[[rotors]]\n"                                                                 // 11
    "position = [0.20, -0.25, 0.01]\n"                                             // 12
    "spin = \"ccw\"\n"                                                              // 13
    "[[rotors]]\n"                                                                 // 14
    "position = [-0.18, -0.22, 0]\n"                                               // 15
    "spin = \"cw\"\n"                                                               // 16
    "thrust_coefficient = 1.1e-5\n"                                                // 17
    "[[rotors]]\n"                                                                 // 18
    "position = [-0.21, 0.24, 0]\n"                                                // 19
    "spin = \"ccw\"\n"                                                              // 20
    "[[rotors]]\n"                                                                 // 21
    "position = [0.19, 0.23, 0]\n"                                                 // 22
    "spin = \"cw\"\n"                                                               // 23
    "[throttle_map]\n"                                                             // 24
    "type = \"linear\"\n"                                                           // 25
    "slope = { value = 120, unit = \"rpm/%\" }\n";                                  // 26

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string Join(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& line : lines) out += line + "\n";
  return out;
}

// The fixture with line `number` (1-based) replaced by `text` (may hold several lines).
std::string Replace(int number, const std::string& text) {
  std::vector<std::string> lines = Lines(kFixture);
  lines.at(static_cast<size_t>(number - 1)) = text;
  return Join(lines);
}

// The fixture with `text` appended.
std::string Append(const std::string& text) { return std::string(kFixture) + text; }

struct Rejection {
  std::string key;
  int line = 0;
  std::string message;
};

Rejection Reject(const std::string& text) {
  try {
    ParseAirframe(text, "fixture.toml");
  } catch (const InputError& error) {
    EXPECT_EQ(error.file(), "fixture.toml");
    EXPECT_GT(error.line(), 0) << error.what();
    return {error.key(), error.line(), error.what()};
  }
  ADD_FAILURE() << "expected InputError for:\n" << text;
  return {};
}

// --- shipped airframes -----------------------------------------------------

TEST(AirframeLoaderTest, AllShippedAirframesLoadWithFeasibleHoverAndAMixer) {
  for (const char* name : {"carbon-h.toml", "plus-quad.toml", "dji-f450.toml", "crazyflie2.toml"}) {
    SCOPED_TRACE(name);
    const Airframe airframe = LoadAirframe(Shipped(name));
    EXPECT_EQ(airframe.rotor_count(), 4);
    EXPECT_EQ(airframe.sha256.size(), 64u);
    EXPECT_EQ(airframe.source_path, Shipped(name));
    const Mixer mixer = MixerFromGeometry(airframe);
    EXPECT_LT(mixer.condition_number, 1e4);
    const Eigen::VectorXd speed = HoverSpeeds(airframe);
    for (int i = 0; i < speed.size(); ++i) {
      const Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
      EXPECT_GT(speed(i), rotor.speed_min_rad_s);
      EXPECT_LT(speed(i), rotor.speed_max_rad_s);
      EXPECT_GT(rotor.time_constant_s, 0.005);
      EXPECT_LT(rotor.time_constant_s, 0.2);
    }
  }
}

TEST(AirframeLoaderTest, AltitudeDesignBifilarMeasurementBeatsItsTable3AndWarns) {
  const Airframe airframe = LoadAirframe(Shipped("plus-quad.toml"));
  EXPECT_EQ(airframe.mass.inertia_source, "bifilar");
  EXPECT_NEAR(airframe.mass.inertia_kg_m2(0, 0), 0.01039, 0.000005);
  EXPECT_NEAR(airframe.mass.inertia_kg_m2(1, 1), 0.01039, 0.000005);
  EXPECT_NEAR(airframe.mass.inertia_kg_m2(2, 2), 0.01814, 0.000005);
  EXPECT_TRUE(HasWarning(airframe, "body.inertia", "bifilar")) << "tensor vs measurement";
  EXPECT_TRUE(HasWarning(airframe, "rotor_defaults.drag_coefficient", "0.268"));
}

TEST(AirframeLoaderTest, AltitudeDesignHoverIs361Point66RadPerSecond) {
  const Airframe airframe = LoadAirframe(Shipped("plus-quad.toml"));
  EXPECT_DOUBLE_EQ(airframe.gravity_m_s2, 9.81);
  const Eigen::VectorXd speed = HoverSpeeds(airframe);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(speed(i), 361.66, 0.005);
}

TEST(AirframeLoaderTest, DjiF450IsTheSumOfItsComponentsAndIsFlaggedImplausible) {
  const Airframe airframe = LoadAirframe(Shipped("dji-f450.toml"));
  EXPECT_NEAR(airframe.mass.mass_kg, 0.986, 1e-12);
  EXPECT_EQ(airframe.mass.inertia_source, "components");
  EXPECT_EQ(airframe.mass.center_of_mass_m, Eigen::Vector3d::Zero());
  EXPECT_NEAR(airframe.rotors[0].thrust_coefficient, 2.0e-6 / (kRpm * kRpm), 1e-15);
  EXPECT_NEAR(airframe.rotors[0].drag_coefficient, 2.1e-7 / (kRpm * kRpm), 1e-16);
  // Hover about 1100 rpm, about 24 % of the C_r = 46.48 rpm/% map (docs/references.md).
  const Eigen::VectorXd speed = HoverSpeeds(airframe);
  EXPECT_NEAR(speed(0) / kRpm, 1099.4, 0.5);
  EXPECT_NEAR(airframe.throttle_map.CommandFor(speed(0)), 0.2365, 0.0005);
  EXPECT_TRUE(HasWarning(airframe, "rotor_defaults.drag_coefficient", "0.105"));
  EXPECT_TRUE(HasWarning(airframe, "throttle_map", "4648 rpm"));
  EXPECT_TRUE(HasWarning(airframe, "rotors", "thrust-to-weight"));
  // Inertia: every component contributes (a hub-only or motors-only sum is far smaller).
  EXPECT_GT(airframe.mass.inertia_kg_m2(2, 2), 0.02);
  EXPECT_LT(airframe.mass.inertia_kg_m2(2, 2), 0.03);
}

TEST(AirframeLoaderTest, CrazyflieKeepsItsProductsOfInertiaAndIsPlausible) {
  const Airframe airframe = LoadAirframe(Shipped("crazyflie2.toml"));
  EXPECT_NEAR(airframe.mass.inertia_kg_m2(1, 2), 1.800197e-6, 1e-15);
  EXPECT_NEAR(airframe.mass.inertia_kg_m2(0, 0), 16.571710e-6, 1e-15);
  EXPECT_NEAR(airframe.rotors[0].drag_coefficient / airframe.rotors[0].thrust_coefficient, 0.005964552,
              1e-12);
  EXPECT_TRUE(airframe.warnings.empty()) << airframe.warnings.front().key << ": "
                                         << airframe.warnings.front().message;
}

// --- values, units, overrides ---------------------------------------------

TEST(AirframeLoaderTest, FixtureConvertsUnitsAndAppliesPerRotorOverrides) {
  const Airframe airframe = ParseAirframe(kFixture, "fixture.toml");
  EXPECT_DOUBLE_EQ(airframe.mass.mass_kg, 1.2);
  EXPECT_NEAR((airframe.mass.center_of_mass_m - Eigen::Vector3d(0.010, -0.005, 0)).norm(), 0, 1e-18);
  EXPECT_EQ(airframe.mass.inertia_source, "tensor");
  EXPECT_DOUBLE_EQ(airframe.mass.inertia_kg_m2(0, 1), 0.001);
  EXPECT_NEAR(airframe.rotors[0].thrust_coefficient, 1.0e-7 / (kRpm * kRpm), 1e-18);
  EXPECT_DOUBLE_EQ(airframe.rotors[1].thrust_coefficient, 1.1e-5);  // override
  // drag_to_thrust multiplies each rotor's own k_T.
  EXPECT_NEAR(airframe.rotors[1].drag_coefficient, 0.015 * 1.1e-5, 1e-20);
  EXPECT_NEAR(airframe.rotors[0].drag_coefficient, 0.015 * 1.0e-7 / (kRpm * kRpm), 1e-20);
  EXPECT_NEAR(airframe.rotors[2].speed_max_rad_s, 12000 * kRpm, 1e-9);
  EXPECT_DOUBLE_EQ(airframe.rotors[3].time_constant_s, 0.04);
  EXPECT_EQ(airframe.rotors[0].spin, 1);
  EXPECT_EQ(airframe.rotors[1].spin, -1);
  EXPECT_EQ(airframe.rotors[2].name, "m3");
  EXPECT_NEAR(airframe.throttle_map.speed_rad_s.back(), 12000 * kRpm, 1e-9);
  EXPECT_DOUBLE_EQ(airframe.gravity_m_s2, 9.80665);
}

TEST(AirframeLoaderTest, ComponentsGiveMassCentreAndInertiaByParallelAxis) {
  const std::string text = Replace(3, R"(components = [
  { shape = "box", mass = 0.6, size = [0.15, 0.05, 0.04], position = [0.02, 0.0, -0.02] },
  { shape = "cylinder", mass = 0.2, radius = 0.03, length = 0.05, axis = "z", position = [-0.05, 0.03, 0.0] },
  { shape = "rod", mass = 0.1, length = 0.4, axis = [1, 1, 0], position = [0.0, 0.0, 0.0] },
  { shape = "point", mass = 0.3, position = { value = [40, -60, 10], unit = "mm" } },
])");
  // Drop the stated tensor and centre (lines 4 and 5) so the components decide.
  std::vector<std::string> lines = Lines(text);
  std::vector<std::string> kept;
  for (const std::string& line : lines) {
    if (line.rfind("inertia = ", 0) == 0 || line.rfind("center_of_mass", 0) == 0) continue;
    kept.push_back(line);
  }
  const Airframe airframe = ParseAirframe(Join(kept), "fixture.toml");
  const CombinedMass expected = CombineMasses(
      {Box(0.6, Eigen::Vector3d(0.15, 0.05, 0.04), 0, Eigen::Vector3d(0.02, 0, -0.02)),
       SolidCylinder(0.2, 0.03, 0.05, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(-0.05, 0.03, 0)),
       ThinRod(0.1, 0.4, Eigen::Vector3d(1, 1, 0), Eigen::Vector3d::Zero()),
       PointMass(0.3, Eigen::Vector3d(0.04, -0.06, 0.01))});
  EXPECT_NEAR(airframe.mass.mass_kg, 1.2, 1e-15);
  EXPECT_EQ(airframe.mass.inertia_source, "components");
  EXPECT_LT((airframe.mass.center_of_mass_m - expected.center_of_mass_m).norm(), 1e-16);
  EXPECT_LT((airframe.mass.inertia_kg_m2 - expected.inertia_kg_m2).norm(), 1e-16);
  EXPECT_GT(airframe.mass.center_of_mass_m.norm(), 0.01);  // off the reference point
  // The mixer's arms are taken about that centre.
  const Mixer mixer = MixerFromGeometry(airframe);
  EXPECT_NEAR(mixer.effectiveness(1, 0), -0.25 - airframe.mass.center_of_mass_m.y(), 1e-15);
}

TEST(AirframeLoaderTest, CompoundPendulumMeasurementIsUsedAndRecorded) {
  const std::string text = Append(R"(
[body.inertia_measurement]
method = "compound_pendulum"
pivot_to_com = 0.30
x = { period = 1.12 }
y = { period = 1.13 }
z = { period = 1.15, pivot_to_com = 0.31 }
)");
  const Airframe airframe = ParseAirframe(text, "fixture.toml");
  EXPECT_EQ(airframe.mass.inertia_source, "compound_pendulum");
  EXPECT_NEAR(airframe.mass.inertia_kg_m2(0, 0), CompoundPendulumInertia(1.2, 9.80665, 1.12, 0.30), 1e-15);
  EXPECT_NEAR(airframe.mass.inertia_kg_m2(2, 2), CompoundPendulumInertia(1.2, 9.80665, 1.15, 0.31), 1e-15);
  EXPECT_EQ(airframe.mass.inertia_kg_m2(0, 1), 0.0);  // principal axes assumed
  EXPECT_TRUE(HasWarning(airframe, "body.inertia"));  // the stated tensor is far off
}

TEST(AirframeLoaderTest, TableThrottleMapWithPercentAndDeadBand) {
  const std::string text = Replace(25, "type = \"table\"\ndead_band = { value = 3, unit = \"%\" }");
  std::vector<std::string> lines = Lines(text);
  lines.back() = "command = { value = [5, 40, 100], unit = \"%\" }\nspeed = { value = [1000, 6000, 12000], unit = \"rpm\" }";
  const Airframe airframe = ParseAirframe(Join(lines), "fixture.toml");
  EXPECT_DOUBLE_EQ(airframe.throttle_map.dead_band, 0.03);
  ASSERT_EQ(airframe.throttle_map.command.size(), 3u);
  EXPECT_DOUBLE_EQ(airframe.throttle_map.command[1], 0.4);
  EXPECT_NEAR(airframe.throttle_map.speed_rad_s[1], 6000 * kRpm, 1e-9);
}

TEST(AirframeLoaderTest, ImplausibleValuesWarnButLoad) {
  // k_Q / k_T = 0.2 m and a map whose full command barely lifts the vehicle.
  const std::string text = Replace(8, "drag_to_thrust = 0.2");
  const Airframe airframe =
      ParseAirframe(Replace(26, "slope = { value = 62, unit = \"rpm/%\" }"), "fixture.toml");
  EXPECT_TRUE(HasWarning(airframe, "rotors", "below 1.5"));
  EXPECT_TRUE(HasWarning(airframe, "throttle_map", "hover throttle"));
  EXPECT_TRUE(HasWarning(ParseAirframe(text, "fixture.toml"), "rotor_defaults.drag_to_thrust", "0.2 m"));
  EXPECT_TRUE(ParseAirframe(kFixture, "fixture.toml").warnings.empty());
}

// --- rejected input: one test per kind, key and line checked ---------------

TEST(AirframeLoaderRejectTest, MissingName) {
  const Rejection r = Reject(Replace(1, "# no name"));
  EXPECT_EQ(r.key, "name");
}

TEST(AirframeLoaderRejectTest, MissingSpin) {
  const Rejection r = Reject(Replace(16, ""));
  EXPECT_EQ(r.key, "rotors[1].spin");
  EXPECT_EQ(r.line, 14);
}

TEST(AirframeLoaderRejectTest, MissingSpeedMaxEverywhere) {
  EXPECT_EQ(Reject(Replace(9, "")).key, "rotors[0].speed_max");
}

TEST(AirframeLoaderRejectTest, WrongTypeForMass) {
  const Rejection r = Reject(Replace(3, "mass = \"heavy\""));
  EXPECT_EQ(r.key, "body.mass");
  EXPECT_EQ(r.line, 3);
  EXPECT_NE(r.message.find("expected a number"), std::string::npos) << r.message;
}

TEST(AirframeLoaderRejectTest, WrongTypeForPositionElement) {
  const Rejection r = Reject(Replace(19, "position = [-0.21, \"0.24\", 0]"));
  EXPECT_EQ(r.key, "rotors[2].position[1]");
  EXPECT_EQ(r.line, 19);
}

TEST(AirframeLoaderRejectTest, TypoInRotorDefaultsIsAnUnknownKey) {
  const Rejection r = Reject(Replace(10, "time_constnt = 0.04"));
  EXPECT_EQ(r.key, "rotor_defaults.time_constnt");
  EXPECT_EQ(r.line, 10);
  EXPECT_NE(r.message.find("time_constant"), std::string::npos) << "lists the accepted keys: " << r.message;
}

TEST(AirframeLoaderRejectTest, UnknownKeysAnywhere) {
  EXPECT_EQ(Reject(Append("colour = \"red\"\n")).key, "throttle_map.colour");
  EXPECT_EQ(Reject(Replace(1, "name = \"x\"\nnmae = \"y\"")).key, "nmae");
  EXPECT_EQ(Reject(Replace(13, "spin = \"ccw\"\nradius = 0.1")).key, "rotors[0].radius");
  EXPECT_EQ(Reject(Replace(3, "mass = { value = 1200, unit = \"g\", tolerance = 5 }")).key, "body.mass.tolerance");
}

TEST(AirframeLoaderRejectTest, UnknownUnit) {
  const Rejection r = Reject(Replace(3, "mass = { value = 1200, unit = \"grams\" }"));
  EXPECT_EQ(r.key, "body.mass.unit");
  EXPECT_EQ(r.line, 3);
}

TEST(AirframeLoaderRejectTest, UnitOfTheWrongQuantity) {
  const Rejection thrust = Reject(Replace(7, "thrust_coefficient = { value = 1.0e-7, unit = \"N*m/rpm^2\" }"));
  EXPECT_EQ(thrust.key, "rotor_defaults.thrust_coefficient.unit");
  EXPECT_EQ(thrust.line, 7);
  EXPECT_EQ(Reject(Replace(9, "speed_max = { value = 12000, unit = \"m\" }")).key, "rotor_defaults.speed_max.unit");
}

TEST(AirframeLoaderRejectTest, NonPositiveMass) {
  EXPECT_EQ(Reject(Replace(3, "mass = 0")).key, "body.mass");
  EXPECT_EQ(Reject(Replace(3, "mass = -1.2")).key, "body.mass");
  EXPECT_EQ(Reject(Replace(3, "mass = nan")).key, "body.mass");
}

TEST(AirframeLoaderRejectTest, InertiaNotSymmetric) {
  const Rejection r = Reject(Replace(4, "inertia = [[0.02, 0.001, 0.0], [0.002, 0.03, 0.0], [0.0, 0.0, 0.045]]"));
  EXPECT_EQ(r.key, "body.inertia");
  EXPECT_EQ(r.line, 4);
  EXPECT_NE(r.message.find("symmetric"), std::string::npos);
}

TEST(AirframeLoaderRejectTest, InertiaNotPositiveDefinite) {
  // Symmetric with positive diagonal, but the products of inertia make it indefinite.
  const Rejection r = Reject(Replace(4, "inertia = [[0.02, 0.03, 0.0], [0.03, 0.03, 0.0], [0.0, 0.0, 0.045]]"));
  EXPECT_EQ(r.key, "body.inertia");
  EXPECT_NE(r.message.find("positive definite"), std::string::npos) << r.message;
  EXPECT_EQ(Reject(Replace(4, "inertia = [0.02, -0.03, 0.045]")).key, "body.inertia");
}

TEST(AirframeLoaderRejectTest, InertiaViolatingTheTriangleInequality) {
  const Rejection r = Reject(Replace(4, "inertia = [0.01, 0.02, 0.045]"));  // 0.01 + 0.02 < 0.045
  EXPECT_EQ(r.key, "body.inertia");
  EXPECT_NE(r.message.find("triangle"), std::string::npos) << r.message;
}

TEST(AirframeLoaderRejectTest, SingleComponentHasNoInertia) {
  const std::string text = Replace(4, "components = [{ shape = \"point\", mass = 1.2, position = [0, 0, 0] }]");
  EXPECT_EQ(Reject(text).key, "body.components");
}

TEST(AirframeLoaderRejectTest, MeasurementThatGivesNegativeInertia) {
  const Rejection r = Reject(Append(R"(
[body.inertia_measurement]
method = "compound_pendulum"
pivot_to_com = 0.30
x = { period = 0.5 }
y = { period = 1.13 }
z = { period = 1.15 }
)"));
  EXPECT_EQ(r.key, "body.inertia_measurement.x");
}

TEST(AirframeLoaderRejectTest, BifilarMissingWireLength) {
  const Rejection r = Reject(Append(R"(
[body.inertia_measurement]
method = "bifilar"
wire_radius = 0.2
x = { period = 1.4 }
y = { period = 1.4 }
z = { period = 1.85 }
)"));
  EXPECT_EQ(r.key, "body.inertia_measurement.x.wire_length");
}

TEST(AirframeLoaderRejectTest, RotorsOnALineMakeTheMixerSingular) {
  std::string text = Replace(12, "position = [0.3, 0, 0]");
  std::vector<std::string> lines = Lines(text);
  lines[14] = "position = [0.1, 0, 0]";
  lines[18] = "position = [-0.1, 0, 0]";
  lines[21] = "position = [-0.3, 0, 0]";
  const Rejection r = Reject(Join(lines));
  EXPECT_EQ(r.key, "rotors");
  EXPECT_EQ(r.line, 11);
  EXPECT_NE(r.message.find("singular"), std::string::npos) << r.message;
}

TEST(AirframeLoaderRejectTest, SameSpinEverywhereMakesTheMixerSingular) {
  std::vector<std::string> lines = Lines(kFixture);
  lines[15] = "spin = \"ccw\"";
  lines[22] = "spin = \"ccw\"";
  EXPECT_EQ(Reject(Join(lines)).key, "rotors");
}

TEST(AirframeLoaderRejectTest, ThrottleMapTooLowForHover) {
  const Rejection r = Reject(Replace(26, "slope = { value = 40, unit = \"rpm/%\" }"));  // tops out at 4000 rpm
  EXPECT_EQ(r.key, "throttle_map");
  EXPECT_EQ(r.line, 24);
}

TEST(AirframeLoaderRejectTest, SpeedMaxTooLowForHover) {
  const Rejection r = Reject(Replace(9, "speed_max = { value = 4000, unit = \"rpm\" }"));
  EXPECT_EQ(r.key, "rotor_defaults.speed_max");
  EXPECT_EQ(r.line, 9);
}

TEST(AirframeLoaderRejectTest, PerRotorSpeedMaxTooLowNamesThatRotor) {
  const Rejection r = Reject(Replace(20, "spin = \"ccw\"\nspeed_max = { value = 3000, unit = \"rpm\" }"));
  EXPECT_EQ(r.key, "rotors[2].speed_max");
  EXPECT_EQ(r.line, 21);
}

TEST(AirframeLoaderRejectTest, CentreOfMassOutsideTheRotors) {
  const Rejection r = Reject(Replace(5, "center_of_mass = [0.5, 0, 0]"));
  EXPECT_EQ(r.key.rfind("rotors[", 0), 0u) << r.key;
}

TEST(AirframeLoaderRejectTest, BadSpinAndBothDragForms) {
  EXPECT_EQ(Reject(Replace(13, "spin = \"clockwise\"")).key, "rotors[0].spin");
  EXPECT_EQ(Reject(Replace(13, "spin = 2")).key, "rotors[0].spin");
  EXPECT_EQ(Reject(Replace(10, "drag_coefficient = 1e-8")).key, "rotor_defaults.drag_to_thrust");
}

TEST(AirframeLoaderRejectTest, BadThrottleTable) {
  std::vector<std::string> lines = Lines(kFixture);
  lines[24] = "type = \"table\"";
  lines[25] = "command = [0.0, 0.6, 0.5]\nspeed = [0, 600, 1300]";
  EXPECT_EQ(Reject(Join(lines)).key, "throttle_map.command");
  lines[25] = "command = [0.0, 0.5, 1.0]\nspeed = [0, 600]";
  EXPECT_EQ(Reject(Join(lines)).key, "throttle_map.speed");
}

TEST(AirframeLoaderRejectTest, TomlSyntaxErrorHasALine) {
  const Rejection r = Reject(Replace(12, "position = [0.20, -0.25,"));
  EXPECT_GE(r.line, 12);
}

TEST(AirframeLoaderRejectTest, UnknownComponentShape) {
  const std::string text = Replace(4, "components = [{ shape = \"sphere\", mass = 1.2, position = [0, 0, 0] }]");
  EXPECT_EQ(Reject(text).key, "body.components[0].shape");
}

TEST(AirframeLoaderRejectTest, NonAsciiBytesAreRefusedBeforeTomlPlusPlusSeesThem) {
  // toml++ 3.3 reaches __builtin_unreachable on some non-ASCII input
  // (marzer/tomlplusplus#190, #295); the fuzzer found it. "\xc2\xa7" is U+00A7.
  const Rejection in_comment = Reject(Replace(10, "time_constant = 0.04  # \xc2\xa7"));
  EXPECT_EQ(in_comment.line, 10);
  EXPECT_NE(in_comment.message.find("ASCII"), std::string::npos) << in_comment.message;
  EXPECT_EQ(Reject("s = \"\"\"\\\n\xc2\xa7\"\"\"\n").line, 2);  // issue #190's reproducer
}

TEST(AirframeLoaderRejectTest, TableHeaderSplitOverLinesIsRefusedBeforeTomlPlusPlusSeesIt) {
  // toml++ 3.3 assumes the key follows '[' on the same line (UB otherwise); fuzzer finding.
  const Rejection r = Reject(Replace(6, "[\nrotor_defaults]"));
  EXPECT_EQ(r.line, 6);
  EXPECT_NE(r.message.find("same line"), std::string::npos) << r.message;
  EXPECT_EQ(Reject(Replace(6, std::string("[[\x1a\0\0rotor_defaults]]", 20))).line, 6);  // control characters
  EXPECT_EQ(Reject(Replace(6, "[.rotor_defaults]")).line, 6);
}

TEST(AirframeLoaderRejectTest, MissingFileIsAnInputError) {
  EXPECT_THROW(LoadAirframe("/nonexistent/airframe.toml"), InputError);
}

}  // namespace
}  // namespace hoverlab::model
