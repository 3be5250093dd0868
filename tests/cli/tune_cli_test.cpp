// End to end: `hoverlab tune` with margin floors, for the PID (default) and
// the LQR (--controller lqr): the floors met in the written gains.json,
// lqr_tuned in the layout of lqr and flown by validate, and the failure paths
// (bad option, bad spec value, unreachable floor, LQR without floors): exit 2,
// a message naming the file, line and key or the binding constraint, and no
// output file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.h"

namespace {

using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;

std::string TempDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/tune_cli_" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::string WriteSpec(const std::string& dir, const std::string& text) {
  const std::string path = dir + "/spec.toml";
  std::ofstream(path) << text;
  return path;
}

TEST(TuneCli, PidWithFloorsMeetsThemInTheGainsFile) {
  const std::string dir = TempDir("pid");
  const std::string spec = WriteSpec(dir,
                                     "[samples]\ncount = 2\n[margins]\nenabled = true\nmin_disk_margin = 0.7\n"
                                     "min_gain_margin_db = 0\nmin_phase_margin_deg = 0\n");
  const std::string out = dir + "/gains.json";
  const CliRun r = RunCli("tune airframes/dji-f450.toml --spec " + spec + " -o " + out + " --quiet");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("active: disk_margin["), std::string::npos) << r.out;
  const nlohmann::json g = nlohmann::json::parse(Slurp(out));
  const nlohmann::json& c = g.at("controllers").at("pid_tuned");
  EXPECT_EQ(c.at("margin_floors").at("set_by"), "margins.min_disk_margin");
  ASSERT_EQ(c.at("margin_floors").at("exact").size(), 8u);  // 4 axes x 2 samples
  for (const auto& m : c.at("margin_floors").at("exact")) {
    EXPECT_GE(m.at("disk_margin").get<double>(), 0.7 * (1 - 1e-3)) << m.dump();
  }
  // The flight-loop margins, as gains.json gives pid, meet it on the nominal vehicle.
  for (const char* input : {"thrust", "tau_x", "tau_y", "tau_z"}) {
    EXPECT_GE(c.at("margins").at(input).at("disk_margin").get<double>(), 0.7 * (1 - 1e-3)) << input;
  }
}

TEST(TuneCli, LqrTunedHasTheLayoutOfLqrAndValidateFliesIt) {
  const std::string dir = TempDir("lqr");
  const std::string spec = WriteSpec(dir, "[samples]\ncount = 2\n[margins]\nenabled = true\nmin_disk_margin = 1.0\n");
  const std::string out = dir + "/gains.json";
  const CliRun r = RunCli("tune airframes/dji-f450.toml --controller lqr --spec " + spec + " -o " + out + " --quiet");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("J/J(default weights)"), std::string::npos) << r.out;
  const nlohmann::json g = nlohmann::json::parse(Slurp(out));
  const nlohmann::json& lqr = g.at("controllers").at("lqr");
  const nlohmann::json& tuned = g.at("controllers").at("lqr_tuned");
  EXPECT_EQ(tuned.at("type"), lqr.at("type"));
  for (const auto& [key, value] : lqr.items()) {
    EXPECT_TRUE(tuned.contains(key)) << key;
  }
  for (const auto& [key, value] : lqr.at("predictor").items()) {
    EXPECT_TRUE(tuned.at("predictor").contains(key)) << "predictor." << key;
  }
  EXPECT_EQ(tuned.at("K").size(), lqr.at("K").size());
  EXPECT_NE(tuned.at("K"), lqr.at("K"));  // a floor of 1.0 is above the default LQR's 0.96
  EXPECT_EQ(tuned.at("tuning").at("margin_floors").at("exact").size(), 8u);  // 4 inputs x 2 samples
  for (const auto& m : tuned.at("tuning").at("margin_floors").at("exact")) {
    EXPECT_GE(m.at("disk_margin").get<double>(), 1.0 * (1 - 1e-3)) << m.dump();
  }

  const CliRun v = RunCli("validate airframes/dji-f450.toml --gains " + out +
                          " --scenario recovery-45deg --quiet --report " + dir + "/report");
  ASSERT_EQ(v.exit_status, 0) << v.err;
  const nlohmann::json metrics = nlohmann::json::parse(Slurp(dir + "/report/metrics.json"));
  ASSERT_TRUE(metrics.at("scenarios").at("recovery-45deg").contains("lqr_tuned"));
  EXPECT_FALSE(metrics.at("crashes").at("lqr_tuned").at("crashed").get<bool>());
}

TEST(TuneCli, BadControllerOptionExitsTwoWithoutOutput) {
  const std::string dir = TempDir("bad_option");
  const std::string out = dir + "/gains.json";
  const CliRun r = RunCli("tune airframes/dji-f450.toml --controller lqi -o " + out);
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("--controller"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(TuneCli, BadMarginValuesNameFileLineAndKey) {
  const std::string dir = TempDir("bad_value");
  const std::string out = dir + "/gains.json";
  struct Bad {
    const char* text;
    const char* where;
  };
  for (const Bad& b : {Bad{"[margins]\nenabled = true\nmin_disk_margin = 2.5\n", ":3: key 'margins.min_disk_margin'"},
                       Bad{"[margins]\nmin_phase_margin_deg = 95\n", ":2: key 'margins.min_phase_margin_deg'"},
                       Bad{"[margins]\nenabled = \"yes\"\n", ":2: key 'margins.enabled'"},
                       Bad{"[margins]\nmin_gain_margin = 6\n", ":2: key 'margins.min_gain_margin'"}}) {
    const std::string spec = WriteSpec(dir, b.text);
    for (const char* controller : {"pid", "lqr"}) {
      const CliRun r = RunCli(std::string("tune airframes/dji-f450.toml --controller ") + controller + " --spec " +
                              spec + " -o " + out + " --quiet");
      EXPECT_EQ(r.exit_status, 2) << b.text;
      EXPECT_NE(r.err.find(spec + b.where), std::string::npos) << r.err;
      EXPECT_FALSE(std::filesystem::exists(out)) << b.text;
    }
  }
}

TEST(TuneCli, UnreachableFloorExitsTwoNamingTheConstraint) {
  const std::string dir = TempDir("infeasible");
  const std::string spec = WriteSpec(dir, "[samples]\ncount = 1\n[margins]\nenabled = true\nmin_disk_margin = 1.9\n"
                                          "[ipopt]\nmax_iter = 100\n");
  const std::string out = dir + "/gains.json";
  const CliRun r = RunCli("tune airframes/dji-f450.toml --spec " + spec + " -o " + out + " --quiet");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("tune_infeasible"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("margins.min_disk_margin"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(TuneCli, LqrWithoutFloorsIsRefusedBeforeAnyWork) {
  const std::string dir = TempDir("lqr_no_floors");
  const std::string out = dir + "/gains.json";
  const CliRun r = RunCli("tune airframes/dji-f450.toml --controller lqr -o " + out + " --quiet");
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_NE(r.err.find("margins.enabled"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
