// End to end: `hoverlab identify rotor` on the shipped synthetic example logs
// (docs/examples/identify/): the JSON contract, the fragment -o writes (which
// the airframe loader accepts), and bad logs, which exit 2 naming the file,
// the line and the column, with nothing written.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/cli/cli_runner.h"
#include "tests/identify/synthetic_gyro.h"

namespace {

using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;
using hoverlab::testing::TempPath;

const std::string kExamples = std::string(HOVERLAB_SOURCE_DIR) + "/docs/examples/identify/";
const std::string kSweep = kExamples + "stand-sweep.csv";
const std::string kSteps = kExamples + "stand-steps.csv";

TEST(IdentifyCliTest, JsonCarriesEachEstimateWithUnitAndInterval) {
  const CliRun run = RunCli("identify rotor " + kSweep + " --steps " + kSteps + " --json");
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["hoverlab_version"].get<std::string>().empty(), false);
  const struct {
    const char* key;
    const char* unit;
    double truth, tolerance;  // the generator's coefficients (tests/identify/synthetic_stand.h)
  } expected[] = {{"thrust_coefficient", "N/(rad/s)^2", 1.2e-5, 0.02},
                  {"drag_coefficient", "N*m/(rad/s)^2", 1.9e-7, 0.05},
                  {"time_constant_up_s", "s", 0.045, 0.10},
                  {"time_constant_down_s", "s", 0.070, 0.10}};
  for (const auto& e : expected) {
    const nlohmann::json& v = j[e.key];
    EXPECT_EQ(v["unit"], e.unit) << e.key;
    const double value = v["value"], lo = v["ci95"][0], hi = v["ci95"][1];
    EXPECT_NEAR(value / e.truth, 1.0, e.tolerance) << e.key;
    EXPECT_LT(lo, value) << e.key;
    EXPECT_GT(hi, value) << e.key;
  }
  EXPECT_EQ(j["inputs"].size(), 2u);
  EXPECT_EQ(j["inputs"][0]["sha256"].get<std::string>().size(), 64u);
  EXPECT_TRUE(j["throttle_map"]["linear"].contains("slope"));
  EXPECT_EQ(j["throttle_map"]["table"]["command"].size(), j["throttle_map"]["table"]["speed_rad_s"].size());
  for (const char* key : {"thrust_rms_n", "torque_rms_n_m", "throttle_map_rms_rad_s"}) {
    EXPECT_TRUE(j["residuals"].contains(key)) << key;
  }
  EXPECT_TRUE(j["dead_time_s"]["present"].get<bool>());
}

TEST(IdentifyCliTest, WithoutStepsTheTimeConstantsAreNull) {
  const CliRun run = RunCli("identify rotor " + kSweep + " --json");
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_TRUE(j["time_constant_up_s"].is_null());
  EXPECT_TRUE(j["thrust_coefficient"].is_object());
}

TEST(IdentifyCliTest, FragmentLoadsAsPartOfAnAirframeAndIsReplacedOnlyWhenItsOwn) {
  const std::string fragment = TempPath("rotor") + ".toml";
  const CliRun run = RunCli("identify rotor " + kSweep + " --steps " + kSteps + " -o " + fragment);
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_NE(run.out.find("thrust coefficient k_T"), std::string::npos) << run.out;
  const std::string text = Slurp(fragment);
  EXPECT_EQ(text.rfind("# hoverlab identify rotor", 0), 0u);
  EXPECT_NE(text.find("[rotor_defaults]"), std::string::npos);
  EXPECT_NE(text.find("[throttle_map]"), std::string::npos);
  EXPECT_NE(text.find("sha256 "), std::string::npos);
  for (unsigned char c : text) EXPECT_LT(c, 0x80) << "the airframe loader takes ASCII only";
  const std::string airframe = TempPath("identified") + ".toml";
  std::ofstream(airframe) << Slurp(kExamples + "frame.toml") << "\n" << text;
  const CliRun loaded = RunCli("airframe " + airframe + " --json");
  EXPECT_EQ(loaded.exit_status, 0) << loaded.err;
  EXPECT_EQ(RunCli("identify rotor " + kSweep + " -o " + fragment).exit_status, 0) << "its own fragment is replaced";
  const std::string user = TempPath("user") + ".toml";
  std::ofstream(user) << "name = \"mine\"\n";
  const CliRun refused = RunCli("identify rotor " + kSweep + " -o " + user);
  EXPECT_EQ(refused.exit_status, 2);
  EXPECT_NE(refused.err.find("not a fragment hoverlab identify wrote"), std::string::npos) << refused.err;
  EXPECT_EQ(Slurp(user), "name = \"mine\"\n");
  for (const std::string& p : {fragment, airframe, user}) std::remove(p.c_str());
}

struct BadLog {
  const char* name;
  std::string text;
  std::string where;  // "FILE:LINE: column N" expected on stderr (FILE replaced by the path)
};

TEST(IdentifyCliTest, BadLogsExitTwoNamingFileLineAndColumnAndWriteNothing) {
  const std::string header = "Time (s),ESC signal (us),Thrust (N),Torque (N*m),Motor Optical Speed (RPM)\n";
  const std::string good_rows = "0,1000,0,0,0\n1,1500,2,0.03,5000\n";
  std::string one_point = header;
  for (int i = 0; i < 40; ++i) one_point += std::to_string(0.1 * i) + ",1500,2,0.03,5000\n";
  const BadLog cases[] = {
      {"no-speed", "Time (s),ESC signal (us),Thrust (N),Torque (N*m)\n0,1000,0,0\n", ":1: column 5"},
      {"thrust-lbf", "Time (s),ESC signal (us),Thrust (lbf),Torque (N*m),Motor Optical Speed (RPM)\n" + good_rows,
       ":1: column 3 (Thrust (lbf))"},
      {"text", header + "0,1000,0,0,0\n0.5,1500,two,0.03,5000\n", ":3: column 3 (Thrust (N))"},
      {"one-point", one_point, ":41: column 2 (ESC signal (us)): 1 settled point"},
      {"time-backwards", header + "0,1000,0,0,0\n2,1500,2,0.03,5000\n1,1500,2,0.03,5000\n", ":4: column 1 (Time (s))"},
      {"empty", "", ":1: column 1"},
  };
  const std::string output = TempPath("never") + ".toml";
  for (const BadLog& c : cases) {
    const std::string path = TempPath(c.name) + ".csv";
    std::ofstream(path, std::ios::binary) << c.text;
    const CliRun run = RunCli("identify rotor " + path + " -o " + output);
    EXPECT_EQ(run.exit_status, 2) << c.name << ": " << run.err;
    EXPECT_NE(run.err.find("hoverlab: error: " + path + c.where), std::string::npos) << c.name << ": " << run.err;
    EXPECT_TRUE(run.out.empty()) << c.name;
    EXPECT_FALSE(std::filesystem::exists(output)) << c.name;
    std::remove(path.c_str());
  }
  for (const std::string& path : {std::string("/nonexistent/stand.csv"), std::string(HOVERLAB_SOURCE_DIR)}) {
    const CliRun run = RunCli("identify rotor " + path + " -o " + output);
    EXPECT_EQ(run.exit_status, 2) << path;
    EXPECT_NE(run.err.find("hoverlab: error: " + path), std::string::npos) << run.err;
    EXPECT_FALSE(std::filesystem::exists(output));
  }
}

TEST(IdentifyCliTest, AStepLogWithoutAStepExitsTwo) {
  const std::string path = TempPath("flat") + ".csv";
  std::string text = "time_s,command,speed_rad_s\n";
  for (int i = 0; i < 50; ++i) text += std::to_string(0.01 * i) + ",0.5,500\n";
  std::ofstream(path) << text;
  const CliRun run = RunCli("identify rotor " + kSweep + " --steps " + path + " --json");
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find(path + ":2: column 2 (command): no step"), std::string::npos) << run.err;
  EXPECT_TRUE(run.out.empty());
  std::remove(path.c_str());
}

TEST(IdentifyCliTest, BadOptionsAreUsageErrors) {
  EXPECT_EQ(RunCli("identify rotor " + kSweep + " --pwm-range 2000 1000").exit_status, 2);
  EXPECT_EQ(RunCli("identify rotor " + kSweep + " --settle -1").exit_status, 2);
  EXPECT_EQ(RunCli("identify rotor").exit_status, 2);
  EXPECT_EQ(RunCli("identify").exit_status, 2);
}

}  // namespace

namespace {

using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::TempPath;

// identify pendulum on a synthetic bifilar swing: the period of "Altitude
// Controller Design" (Table 2, 1.40 s) with its rig (m 0.8 kg, b 0.20 m,
// L 1.50 m) gives back the loader's 0.01039 kg*m^2 (docs/references.md).
TEST(IdentifyPendulumCliTest, BifilarSwingGivesTheLoadersInertiaWithAnInterval) {
  const std::string path = TempPath("swing") + ".csv";
  std::ofstream(path) << hoverlab::testing::GyroCsv(hoverlab::testing::TrueSwing{}, 11);
  const CliRun run = RunCli("identify pendulum " + path +
                            " --bifilar --mass 0.8 --wire-radius 0.2 --wire-length 1.5 --json");
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["axis"], "x");
  EXPECT_EQ(j["method"], "bifilar");
  EXPECT_EQ(j["inertia_kg_m2"]["unit"], "kg*m^2");
  const double inertia = j["inertia_kg_m2"]["value"], lo = j["inertia_kg_m2"]["ci95"][0],
               hi = j["inertia_kg_m2"]["ci95"][1];
  EXPECT_NEAR(inertia, 0.01039, 0.00005);
  EXPECT_LT(lo, inertia);
  EXPECT_GT(hi, inertia);
  EXPECT_NEAR(j["period_s"]["value"].get<double>(), 1.40, 0.003);
  EXPECT_FALSE(j["hoverlab_version"].get<std::string>().empty());
  const CliRun text = RunCli("identify pendulum " + path + " --bifilar --mass 0.8 --wire-radius 0.2 --wire-length 1.5");
  EXPECT_NE(text.out.find("x = { period = "), std::string::npos) << text.out;
  std::remove(path.c_str());
}

TEST(IdentifyPendulumCliTest, BadLogsAndOptionsExitTwo) {
  const std::string flat = TempPath("flat") + ".csv";
  hoverlab::testing::TrueSwing still;
  still.amplitude_rad_s = 0;
  std::ofstream(flat) << hoverlab::testing::GyroCsv(still, 12);
  const CliRun none = RunCli("identify pendulum " + flat + " --bifilar --mass 0.8 --wire-radius 0.2 --wire-length 1.5");
  EXPECT_EQ(none.exit_status, 2);
  EXPECT_NE(none.err.find(flat + ":1501: column 2 (Gyro X (deg/s)): no swing"), std::string::npos) << none.err;
  EXPECT_TRUE(none.out.empty());
  const CliRun both = RunCli("identify pendulum " + flat + " --bifilar --compound --mass 1 --pivot-to-com 0.2");
  EXPECT_EQ(both.exit_status, 2);
  EXPECT_NE(both.err.find("exactly one"), std::string::npos) << both.err;
  EXPECT_EQ(RunCli("identify pendulum " + flat + " --bifilar --mass 0.8 --wire-radius 0.2").exit_status, 2);
  EXPECT_EQ(RunCli("identify pendulum /nonexistent.csv --compound --mass 1 --pivot-to-com 0.2").exit_status, 2);
  std::remove(flat.c_str());
}

}  // namespace
