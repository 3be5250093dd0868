// End to end: `hoverlab validate --stack px4` flies PX4's controller structure with the exported
// parameters next to pd/pid/lqr, in metrics.json, the report, the traces and the Monte Carlo; a
// stack that does not exist or a vehicle the export refuses exit 2 naming the option or parameter
// and leave no report; shards carry the stacks to their merge.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/cli/cli_runner.h"
#include "tests/cli/f450_scratch.h"

namespace {

namespace fs = std::filesystem;
using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;

struct Scratch : hoverlab::testing::F450Scratch {
  explicit Scratch(const std::string& name) : F450Scratch("stack_cli_", name) {}
  // Nothing named like the report, hidden temporary siblings included.
  bool NoTraceOf(const std::string& report) const {
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().filename().string().find(report) != std::string::npos) return false;
    }
    return true;
  }
  // gains.json of `hoverlab design` for a shipped airframe PX4's export accepts.
  std::string DesignedGains(const std::string& airframe) const {
    const std::string path = (dir / "designed.json").string();
    const CliRun r = RunCli("design " + airframe + " -o " + path);
    EXPECT_EQ(r.exit_status, 0) << r.err;
    return path;
  }
};

TEST(StackCli, Px4FliesNextToTheGainsControllersInMetricsReportTracesAndMonteCarlo) {
  const Scratch s("px4");
  const std::string gains = s.DesignedGains("airframes/plus-quad.toml");
  const std::string report = (s.dir / "report").string();
  const CliRun r = RunCli("validate airframes/plus-quad.toml --gains " + gains +
                          " --stack px4 --scenario recovery-45deg --monte-carlo 4 --seed 1 --report " + report);
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("  px4: "), std::string::npos) << r.out;
  const nlohmann::json m = nlohmann::json::parse(Slurp(report + "/metrics.json"));
  for (const char* controller : {"pd", "pid", "lqr", "px4"}) {
    EXPECT_TRUE(m["scenarios"]["recovery-45deg"][controller]["roll"]["iae"].is_number()) << controller;
    EXPECT_TRUE(m["monte_carlo"]["recovery-45deg"][controller]["success_rate"].is_number()) << controller;
  }
  EXPECT_FALSE(m["scenarios"]["recovery-45deg"]["px4"]["roll"]["diverged"].get<bool>());
  EXPECT_TRUE(fs::is_regular_file(report + "/traces/recovery-45deg_px4.csv"));
  const std::string md = Slurp(report + "/report.md");
  EXPECT_NE(md.find("px4"), std::string::npos);
  EXPECT_NE(md.find("hoverlab export px4 --controller pid"), std::string::npos);  // the note says what flew
  EXPECT_NE(Slurp(report + "/report.html").find("px4"), std::string::npos);
}

TEST(StackCli, AStackThatDoesNotExistExitsTwoNamingTheOptionWithoutOutput) {
  const Scratch s("no_such_stack");
  const CliRun r = RunCli("validate airframes/dji-f450.toml --gains " + s.gains +
                          " --stack inav --scenario recovery-45deg --report " + (s.dir / "report").string());
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("--stack"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("inav"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(s.NoTraceOf("report"));
}

TEST(StackCli, AVehicleTheStackRefusesExitsTwoWithTheExportsMessageWithoutOutput) {
  const Scratch s("refused");  // dji-f450 hovers at 5.6 % of PX4's thrust scale
  const CliRun r = RunCli("validate airframes/dji-f450.toml --gains " + s.gains +
                          " --stack px4 --scenario recovery-45deg --report " + (s.dir / "report").string());
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("MPC_THR_HOVER"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("outside PX4's documented range"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(s.NoTraceOf("report"));
}

TEST(StackCli, ArduPilotAndPx4FlyTogetherOnTheVehicleBothAccept) {
  const Scratch s("both");
  const std::string gains = s.DesignedGains("airframes/carbon-h.toml");
  const std::string report = (s.dir / "report").string();
  const CliRun r = RunCli("validate airframes/carbon-h.toml --gains " + gains +
                          " --stack px4 --stack ardupilot --scenario hover-noise --report " + report);
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const nlohmann::json m = nlohmann::json::parse(Slurp(report + "/metrics.json"));
  for (const char* controller : {"px4", "ardupilot"}) {
    EXPECT_FALSE(m["scenarios"]["hover-noise"][controller]["z"]["diverged"].get<bool>()) << controller;
  }
  EXPECT_NE(Slurp(report + "/report.md").find("hoverlab export ardupilot --controller pid"), std::string::npos);
}

TEST(StackCli, ArduPilotRefusingTheVehicleExitsTwoNamingTheParameter) {
  const Scratch s("ardupilot_refused");
  const std::string gains = s.DesignedGains("airframes/plus-quad.toml");  // kp/kd 2.85 < ATC_ANG_RLL_P's 3
  const CliRun r = RunCli("validate airframes/plus-quad.toml --gains " + gains +
                          " --stack px4 --stack ardupilot --stack-controller pd --scenario recovery-45deg --report " +
                          (s.dir / "report").string());
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("ATC_ANG_RLL_P"), std::string::npos) << r.err;
  EXPECT_TRUE(s.NoTraceOf("report"));
}

// Shards carry the stacks in their partials: merged, they give the Monte Carlo one process gives.
TEST(StackCli, ShardsWithAStackMergeIntoTheMonteCarloOneProcessFlies) {
  const Scratch s("shards");
  const std::string gains = s.DesignedGains("airframes/plus-quad.toml");
  const std::string d = s.dir.string();
  const std::string common = "validate airframes/plus-quad.toml --gains " + gains +
                             " --stack px4 --scenario recovery-45deg --monte-carlo 6 --seed 2 --quiet ";
  ASSERT_EQ(RunCli(common + "--report " + d + "/one").exit_status, 0);
  for (const char* k : {"1", "2"}) {
    const CliRun r = RunCli(common + "--shard " + k + "/2 --report " + d + "/shard" + k);
    ASSERT_EQ(r.exit_status, 0) << r.err;
  }
  const CliRun r = RunCli("merge " + d + "/shard1 " + d + "/shard2 --quiet --report " + d + "/merged");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const nlohmann::json one = nlohmann::json::parse(Slurp(d + "/one/metrics.json"));
  const nlohmann::json merged = nlohmann::json::parse(Slurp(d + "/merged/metrics.json"));
  EXPECT_EQ(merged["monte_carlo"]["recovery-45deg"]["runs"], 6);
  EXPECT_EQ(merged["monte_carlo"]["recovery-45deg"]["px4"]["success_rate"],
            one["monte_carlo"]["recovery-45deg"]["px4"]["success_rate"]);
  EXPECT_EQ(merged["monte_carlo"]["recovery-45deg"]["px4"]["roll"]["iae"],
            one["monte_carlo"]["recovery-45deg"]["px4"]["roll"]["iae"]);
  // A shard flown without the stack does not merge with one flown with it.
  ASSERT_EQ(RunCli("validate airframes/plus-quad.toml --gains " + gains +
                   " --scenario recovery-45deg --monte-carlo 6 --seed 2 --quiet --shard 2/2 --report " + d + "/plain2")
                .exit_status,
            0);
  const CliRun mixed = RunCli("merge " + d + "/shard1 " + d + "/plain2 --quiet --report " + d + "/mixed");
  EXPECT_EQ(mixed.exit_status, 2) << mixed.err;
  EXPECT_NE(mixed.err.find("stacks"), std::string::npos) << mixed.err;
}

}  // namespace
