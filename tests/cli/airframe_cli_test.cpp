// End to end: `hoverlab airframe FILE [--json]` on the shipped airframes and
// on bad input (exit status 2, nothing on stdout).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/cli/cli_runner.h"

namespace {

using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;
using hoverlab::testing::TempPath;


std::string Shipped(const std::string& name) {
  return std::string(HOVERLAB_SOURCE_DIR) + "/airframes/" + name;
}

TEST(AirframeCliTest, JsonHasTheContractKeysAndMyQuadcopterMixer) {
  const CliRun run = RunCli("airframe " + Shipped("carbon-h.toml") + " --json");
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  for (const char* key : {"hoverlab_version", "airframe_sha256", "name", "mass_kg", "inertia_kg_m2", "rotors",
                          "hover", "mixer", "warnings"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["name"], "carbon-h");
  EXPECT_EQ(j["airframe_sha256"].get<std::string>().size(), 64u);
  ASSERT_EQ(j["inertia_kg_m2"].size(), 3u);
  EXPECT_EQ(j["inertia_kg_m2"][0].size(), 3u);
  EXPECT_EQ(j["rotors"].size(), 4u);
  for (const char* key : {"rotor_speed_rad_s", "throttle", "thrust_to_weight"}) EXPECT_TRUE(j["hover"].contains(key)) << key;
  for (const char* key : {"effectiveness", "allocation", "normalized"}) EXPECT_TRUE(j["mixer"].contains(key)) << key;
  const int write_up_mixer[4][4] = {{1, -1, -1, -1}, {1, -1, 1, 1}, {1, 1, 1, -1}, {1, 1, -1, 1}};
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) EXPECT_EQ(j["mixer"]["normalized"][i][k].get<double>(), write_up_mixer[i][k]);
    const double throttle = j["hover"]["throttle"][i].get<double>();
    EXPECT_GT(throttle, 0.0);
    EXPECT_LT(throttle, 1.0);
  }
  EXPECT_GT(j["hover"]["thrust_to_weight"].get<double>(), 1.5);
}

TEST(AirframeCliTest, AltitudeDesignHoverAndWarningsInJsonAndOnStderr) {
  const CliRun run = RunCli("airframe " + Shipped("plus-quad.toml") + " --json");
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(j["hover"]["rotor_speed_rad_s"][i].get<double>(), 361.66, 0.005);
  EXPECT_NEAR(j["inertia_kg_m2"][0][0].get<double>(), 0.01039, 0.000005);
  bool inertia_warning = false;
  for (const auto& w : j["warnings"]) inertia_warning |= w["key"] == "body.inertia";
  EXPECT_TRUE(inertia_warning);
  EXPECT_NE(run.err.find("warning"), std::string::npos);
  EXPECT_NE(run.err.find("body.inertia"), std::string::npos);
}

TEST(AirframeCliTest, ReadableSummaryNamesUnits) {
  const CliRun run = RunCli("airframe " + Shipped("dji-f450.toml"));
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_NE(run.out.find("0.986 kg"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("rad/s"), std::string::npos);
  EXPECT_NE(run.out.find("thrust-to-weight"), std::string::npos);
  EXPECT_NE(run.out.find("drag-to-thrust"), std::string::npos) << "warnings listed";
}

TEST(AirframeCliTest, BadInputExitsTwoWithNothingOnStdout) {
  const std::string path = TempPath("bad") + ".toml";
  std::string text = Slurp(Shipped("carbon-h.toml"));
  const std::string good = "mass = { value = 320, unit = \"g\" }";
  ASSERT_NE(text.find(good), std::string::npos);
  const size_t at = text.find(good);
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
  text.replace(at, good.size(), "mass = { value = 320, unit = \"grams\" }");
  std::ofstream(path) << text;
  const CliRun run = RunCli("airframe " + path + " --json");
  std::remove(path.c_str());
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_TRUE(run.out.empty()) << run.out;
  EXPECT_NE(run.err.find("body.mass.unit"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find(":" + std::to_string(line) + ":"), std::string::npos)
      << "line " << line << " of the mass key: " << run.err;
}

TEST(AirframeCliTest, MissingFileExitsTwo) {
  const CliRun run = RunCli("airframe /nonexistent/none.toml");
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_TRUE(run.out.empty());
}

}  // namespace
