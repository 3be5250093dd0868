// End to end: the built `hoverlab validate` (the command-line contract of docs/architecture.md):
// exit 0 with every output present; bad input (scenario key, gains file,
// scenario name, airframe) exits 2 naming the file, line and key and leaves
// no report at all, and a previous report untouched; a failure of the
// plotting tool exits 1, again without a partial report.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "model/airframe_loader.h"
#include "tests/cli/cli_runner.h"
#include "tests/cli/f450_scratch.h"
#include "tests/validate/test_gains.h"

namespace {

namespace fs = std::filesystem;
using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;

// The F450 scratch directory (tests/cli/f450_scratch.h) and this file's helpers.
struct Scratch : hoverlab::testing::F450Scratch {
  explicit Scratch(const std::string& name) : F450Scratch("validate_cli_", name) {}
  std::string Write(const std::string& file, const std::string& text) const {
    const std::string path = (dir / file).string();
    std::ofstream(path) << text;
    return path;
  }
  // Nothing named like the report, hidden temporary siblings included.
  bool NoTraceOf(const std::string& report) const {
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.path().filename().string().find(report) != std::string::npos) return false;
    }
    return true;
  }
};

TEST(ValidateCli, WritesTheWholeReportAndExitsZero) {
  const Scratch s("ok");
  const std::string report = (s.dir / "report").string();
  const CliRun r = RunCli("validate airframes/dji-f450.toml --gains " + s.gains +
                          " --scenario recovery-45deg --scenario disturbance --monte-carlo 6 --seed 3 --report " +
                          report);
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.out.find("report: " + report + "/report.html"), std::string::npos) << r.out;
  for (const char* file : {"report.html", "report.md", "metrics.json", "plots/recovery-45deg_time.png",
                           "plots/disturbance_time.png", "plots/mc_recovery-45deg.png"}) {
    EXPECT_TRUE(fs::is_regular_file(fs::path(report) / file)) << file;
    EXPECT_GT(fs::file_size(fs::path(report) / file), 0u) << file;
  }
  for (const char* scenario : {"recovery-45deg", "disturbance"}) {
    for (const char* controller : {"pd", "pid", "lqr"}) {
      const fs::path trace = fs::path(report) / "traces" / (std::string(scenario) + "_" + controller + ".csv");
      EXPECT_TRUE(fs::is_regular_file(trace)) << trace;
    }
  }
  const nlohmann::json m = nlohmann::json::parse(Slurp(report + "/metrics.json"));
  EXPECT_EQ(m.at("airframe_sha256").get<std::string>().size(), 64u);
  for (const char* controller : {"pd", "pid", "lqr"}) {
    EXPECT_TRUE(m["scenarios"]["disturbance"][controller]["roll"]["iae"].is_number()) << controller;
    const nlohmann::json& mc = m["monte_carlo"]["recovery-45deg"][controller];
    EXPECT_TRUE(mc["success_rate"].is_number()) << controller;
    EXPECT_TRUE(mc["settled_rate"].is_number()) << controller;
  }
  EXPECT_EQ(m["monte_carlo"]["recovery-45deg"]["runs"], 6);
  // The summary's verdict line is metrics.json's sentence.
  const std::string sentence = m["verdict"]["sentence"];
  EXPECT_EQ(sentence.rfind("Fly ", 0), 0u) << sentence;
  EXPECT_NE(r.out.find("  verdict: " + sentence + "\n"), std::string::npos) << r.out;
  // The plot scripts run from the report directory (relative paths).
  EXPECT_EQ(Slurp(report + "/plots/recovery-45deg_time.gp").find(s.dir.string()), std::string::npos);
}

// An old scenario name still runs, warns on stderr, and the report and
// metrics.json use the new name.
TEST(ValidateCli, AnOldScenarioNameWarnsAndReportsUnderTheNewName) {
  const Scratch s("alias");
  const std::string report = (s.dir / "report").string();
  const CliRun r = RunCli("validate airframes/dji-f450.toml --gains " + s.gains +
                          " --scenario seed001-recovery --quiet --report " + report);
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_NE(r.err.find("warning: scenario \"seed001-recovery\" is now called \"recovery-45deg\""), std::string::npos)
      << r.err;
  const nlohmann::json m = nlohmann::json::parse(Slurp(report + "/metrics.json"));
  EXPECT_TRUE(m["scenarios"].contains("recovery-45deg")) << m["scenarios"].dump();
  EXPECT_FALSE(m["scenarios"].contains("seed001-recovery"));
}

TEST(ValidateCli, AnUnknownScenarioKeyExitsTwoNamingFileLineAndKeyWithoutOutput) {
  const Scratch s("bad_key");
  const std::string scenario = s.Write("typo.toml", "name = \"typo\"\nduration_s = 2.0\ndurashun_s = 3.0\n");
  const CliRun r = RunCli("validate airframes/dji-f450.toml --gains " + s.gains + " --scenario " + scenario +
                          " --report " + (s.dir / "report").string());
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find(scenario + ":3: key 'durashun_s'"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(s.NoTraceOf("report"));
}

TEST(ValidateCli, ABadGainsFileExitsTwoNamingItAndKeepsThePreviousReport) {
  const Scratch s("bad_gains");
  const std::string report = (s.dir / "report").string();
  ASSERT_EQ(RunCli("validate airframes/dji-f450.toml --gains " + s.gains + " --scenario recovery-45deg --report " +
                   report).exit_status, 0);
  const std::string before = Slurp(report + "/metrics.json");
  const std::string gains = s.Write("broken.json", "{\"format\": \"hoverlab-gains-1\"}\n");
  const CliRun r = RunCli("validate airframes/dji-f450.toml --gains " + gains +
                          " --scenario disturbance --report " + report);
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find(gains + ": key 'hoverlab_version'"), std::string::npos) << r.err;
  EXPECT_EQ(Slurp(report + "/metrics.json"), before);  // the old report, whole
  EXPECT_FALSE(fs::exists(report + "/traces/disturbance_pd.csv"));
}

TEST(ValidateCli, AnUnknownScenarioNameOrAirframeExitsTwo) {
  const Scratch s("bad_names");
  const CliRun name = RunCli("validate airframes/dji-f450.toml --gains " + s.gains +
                             " --scenario no-such-scenario --report " + (s.dir / "report").string());
  EXPECT_EQ(name.exit_status, 2) << name.err;
  EXPECT_NE(name.err.find("no-such-scenario"), std::string::npos) << name.err;
  const CliRun airframe = RunCli("validate airframes/no-such.toml --gains " + s.gains + " --report " +
                                 (s.dir / "report").string());
  EXPECT_EQ(airframe.exit_status, 2) << airframe.err;
  EXPECT_NE(airframe.err.find("airframes/no-such.toml"), std::string::npos) << airframe.err;
  EXPECT_TRUE(s.NoTraceOf("report"));
}

TEST(ValidateCli, AMissingPlottingToolIsAnInternalFailureWithoutAPartialReport) {
  const Scratch s("no_gnuplot");
  // std::system's /bin/sh is found by its absolute path; gnuplot is not on this PATH.
  const std::string command = std::string("env PATH=/nonexistent ") + HOVERLAB_CLI + " validate airframes/dji-f450.toml --gains " +
                              s.gains + " --scenario recovery-45deg --report " + (s.dir / "report").string() +
                              " >/dev/null 2>" + (s.dir / "err.txt").string();
  const int raw = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(raw));
  EXPECT_EQ(WEXITSTATUS(raw), 1) << Slurp((s.dir / "err.txt").string());
  EXPECT_NE(Slurp((s.dir / "err.txt").string()).find("gnuplot"), std::string::npos);
  EXPECT_TRUE(s.NoTraceOf("report"));
}

// Issue 5's "done when": on dji-f450 and plus-quad the report of the whole
// pipeline (design's own gains) shows PD, PID and LQR on every scenario:
// traces, metrics and a table row for each.
TEST(ValidateCli, RunShowsAllThreeControllersOnEveryScenarioForBothSeedAirframes) {
  const char* scenarios[] = {"recovery-45deg", "takeoff-1m", "attitude-altitude-steps",
                             "disturbance",      "hover-noise",     "fault-motor-order"};
  for (const char* airframe : {"dji-f450", "plus-quad"}) {
    SCOPED_TRACE(airframe);
    const Scratch s(std::string("run_") + airframe);
    const std::string report = (s.dir / "report").string();
    const CliRun r = RunCli(std::string("run airframes/") + airframe + ".toml --monte-carlo 4 --report " + report);
    ASSERT_EQ(r.exit_status, 0) << r.err;
    EXPECT_TRUE(fs::is_regular_file(fs::path(report) / "gains.json"));
    const nlohmann::json m = nlohmann::json::parse(Slurp(report + "/metrics.json"));
    const std::string md = Slurp(report + "/report.md");
    for (const char* scenario : scenarios) {
      SCOPED_TRACE(scenario);
      ASSERT_TRUE(m["scenarios"].contains(scenario));
      const std::size_t section = md.find(std::string("## Scenario ") + scenario + "\n");
      ASSERT_NE(section, std::string::npos);
      EXPECT_NE(md.find("| output | metric | unit | pd | pid | lqr |", section), std::string::npos);
      EXPECT_TRUE(fs::is_regular_file(fs::path(report) / "plots" / (std::string(scenario) + "_time.png")));
      for (const char* controller : {"pd", "pid", "lqr"}) {
        for (const char* output : {"roll", "pitch", "yaw", "z"}) {
          EXPECT_TRUE(m["scenarios"][scenario][controller][output]["iae"].is_number()) << controller << " " << output;
        }
        EXPECT_TRUE(fs::is_regular_file(fs::path(report) / "traces" /
                                        (std::string(scenario) + "_" + controller + ".csv")))
            << controller;
      }
    }
    EXPECT_NE(r.out.find("\"Four-Rotor Aerial Robot\" claims LQR settles"), std::string::npos) << r.out;
  }
}

}  // namespace

namespace {

// The fixed-point cores run the flight-loop LQR's rotor-thrust predictor: a q15 and a q31
// validation of design's gains fly the LQR (no note that leaves it out), and it recovers and
// settles from "Four-Rotor Aerial Robot"'s upset in every axis, as the float core does.
TEST(ValidateCli, AFixedPointValidationFliesThePredictorLqr) {
  const Scratch s("q15_predictor");
  const std::string gains = (s.dir / "design.json").string();
  ASSERT_EQ(RunCli("design airframes/dji-f450.toml -o " + gains).exit_status, 0);
  for (const char* numeric : {"q15", "q31"}) {
    const std::string report = (s.dir / (std::string("report_") + numeric)).string();
    const CliRun r = RunCli("validate airframes/dji-f450.toml --gains " + gains + " --numeric " + numeric +
                            " --scenario recovery-45deg --report " + report);
    ASSERT_EQ(r.exit_status, 0) << r.err;
    const nlohmann::json m = nlohmann::json::parse(Slurp(report + "/metrics.json"));
    const nlohmann::json& scenario = m["scenarios"]["recovery-45deg"];
    ASSERT_TRUE(scenario.contains("lqr")) << numeric;
    for (const char* axis : {"roll", "pitch", "yaw"}) {
      EXPECT_FALSE(scenario["lqr"][axis]["diverged"].get<bool>()) << numeric << " " << axis;
      EXPECT_TRUE(scenario["lqr"][axis]["settling_time_s"].is_number()) << numeric << " " << axis;
    }
    EXPECT_EQ(Slurp(report + "/report.md").find("not flown with the fixed-point core"), std::string::npos);
  }
}

}  // namespace
