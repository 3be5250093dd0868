// End to end, the Monte Carlo options of `hoverlab validate`:
// --monte-carlo-case I reruns vehicle I with its traces, and its metrics are
// those of run I inside the Monte Carlo; a case outside the runs, or with no
// scenario that has a Monte Carlo, exits 2 naming the option and writes
// nothing.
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

struct Scratch : hoverlab::testing::F450Scratch {
  explicit Scratch(const std::string& name) : F450Scratch("monte_carlo_cli_", name) {}
  std::string Validate(const std::string& options, const std::string& report) const {
    return "validate airframes/dji-f450.toml --gains " + gains + " --quiet " + options + " --report " +
           (dir / report).string();
  }
  nlohmann::json Metrics(const std::string& report) const {
    return nlohmann::json::parse(Slurp(dir / report / "metrics.json"));
  }
};

// With one run the Monte Carlo's distributions are that run's values
// (min = max = the value), which the case must reproduce exactly.
TEST(MonteCarloCli, ACaseRerunsThatVehicleWithItsTraces) {
  const Scratch s("case");
  ASSERT_EQ(RunCli(s.Validate("--scenario recovery-45deg --monte-carlo 1 --seed 7", "mc")).exit_status, 0);
  const CliRun r = RunCli(s.Validate("--scenario recovery-45deg --scenario fault-motor-order "
                                     "--monte-carlo-case 0 --seed 7", "case"));
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const nlohmann::json mc = s.Metrics("mc")["monte_carlo"]["recovery-45deg"];
  const nlohmann::json c = s.Metrics("case");
  EXPECT_FALSE(c.contains("monte_carlo"));
  EXPECT_FALSE(c["scenarios"].contains("fault-motor-order")) << "the Monte Carlo does not fly it";
  EXPECT_EQ(c["monte_carlo_case"]["index"], 0);
  EXPECT_EQ(c["monte_carlo_case"]["seed"], 7);
  int compared = 0;
  for (const char* controller : {"pd", "pid", "lqr"}) {
    EXPECT_TRUE(fs::is_regular_file(s.dir / "case" / "traces" / (std::string("recovery-45deg_") + controller + ".csv")));
    for (const auto& [output, metrics] : c["scenarios"]["recovery-45deg"][controller].items()) {
      for (const auto& [metric, value] : metrics.items()) {
        if (metric == "diverged") continue;
        const nlohmann::json& d = mc[controller][output][metric];
        if (value.is_null()) {
          EXPECT_EQ(d["count"], 0) << controller << " " << output << " " << metric;
          continue;
        }
        ASSERT_EQ(d["count"], 1) << controller << " " << output << " " << metric;
        EXPECT_EQ(d["min"], value) << controller << " " << output << " " << metric;
        EXPECT_EQ(d["max"], value) << controller << " " << output << " " << metric;
        ++compared;
      }
    }
    const nlohmann::json& verdicts = c["monte_carlo_case"]["scenarios"]["recovery-45deg"][controller];
    EXPECT_EQ(verdicts["success"].get<bool>() ? 1 : 0, mc[controller]["successes"]) << controller;
    EXPECT_EQ(verdicts["settled"].get<bool>() ? 1 : 0, mc[controller]["settled"]) << controller;
    EXPECT_EQ(verdicts["crashed"].get<bool>() ? 1 : 0, mc[controller]["crashes"]) << controller;
  }
  EXPECT_GT(compared, 30);
  EXPECT_NE(Slurp(s.dir / "case" / "report.md").find("Monte Carlo case 0 (seed 7)"), std::string::npos);
  EXPECT_EQ(r.out.find("nominal vehicle"), std::string::npos) << "the case is not the nominal vehicle: " << r.out;
}

TEST(MonteCarloCli, ACaseOutsideTheRunsOrWithoutAMonteCarloExitsTwoWritingNothing) {
  const Scratch s("bad_case");
  CliRun r = RunCli(s.Validate("--scenario recovery-45deg --monte-carlo 10 --monte-carlo-case 10", "a"));
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("key '--monte-carlo-case': case 10 is not one of the 10 runs"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(s.dir / "a"));
  r = RunCli(s.Validate("--scenario fault-motor-order --monte-carlo-case 3", "b"));
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("--monte-carlo-case"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(s.dir / "b"));
  r = RunCli(s.Validate("--monte-carlo-case -1", "c"));
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_FALSE(fs::exists(s.dir / "c"));
}

// metrics.json without the fields that say how the work was spread.
nlohmann::json WithoutSpread(nlohmann::json m) {
  for (auto& [name, block] : m["monte_carlo"].items()) {
    block.erase("threads");
    block.erase("shards");
  }
  return m;
}

// One process and the shards merged write the same metrics.json (apart
// from threads and shards) and the same report.md, whatever order the
// partials are given in; the blocks of 7 runs over 3 shards are 0-1, 2-3, 4-6.
TEST(MonteCarloCli, ShardsMergedGiveWhatOneProcessWrites) {
  const Scratch s("shards");
  const std::string common = "--scenario recovery-45deg --scenario hover-noise --monte-carlo 7 --seed 5";
  ASSERT_EQ(RunCli(s.Validate(common, "one")).exit_status, 0);
  for (int k = 1; k <= 3; ++k) {
    const CliRun r = RunCli(s.Validate(common + " --threads 1 --shard " + std::to_string(k) + "/3",
                                       "shard" + std::to_string(k)));
    ASSERT_EQ(r.exit_status, 0) << r.err;
    EXPECT_TRUE(fs::is_regular_file(s.dir / ("shard" + std::to_string(k)) / "monte_carlo_partial.json"));
    EXPECT_FALSE(fs::exists(s.dir / ("shard" + std::to_string(k)) / "report.html")) << "a shard writes a partial only";
  }
  EXPECT_NE(RunCli(s.Validate(common + " --shard 3/3", "again")).out.find("runs 4 to 6 of 7"), std::string::npos);
  const std::string d = s.dir.string();
  const CliRun r = RunCli("merge " + d + "/shard3 " + d + "/shard1 " + d + "/shard2/monte_carlo_partial.json --quiet "
                          "--report " + d + "/merged");
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const nlohmann::json one = s.Metrics("one"), merged = s.Metrics("merged");
  EXPECT_EQ(merged["monte_carlo"]["recovery-45deg"]["shards"], 3);
  EXPECT_EQ(one["monte_carlo"]["recovery-45deg"]["shards"], 1);
  EXPECT_EQ(merged["monte_carlo"]["recovery-45deg"]["runs"], 7);
  EXPECT_EQ(WithoutSpread(one)["monte_carlo"].dump(), WithoutSpread(merged)["monte_carlo"].dump());
  EXPECT_EQ(WithoutSpread(one).dump(), WithoutSpread(merged).dump());
  EXPECT_EQ(Slurp(s.dir / "one" / "report.md"), Slurp(s.dir / "merged" / "report.md"));
  EXPECT_NE(r.out.find("report: " + d + "/merged/report.html"), std::string::npos) << r.out;
}

// mpirun -np 2 spreads the runs over two ranks (rank r flies shard r+1 of 2) and rank 0 writes the
// report: the same metrics.json and report.md as one process, apart from threads and shards. A
// shard option under mpirun is refused by rank 0 alone, exit 2, nothing written. Needs a build with
// MPI (HOVERLAB_WITH_MPI, mpirun found); skipped otherwise.
TEST(MonteCarloCli, MpirunOverTwoRanksGivesWhatOneProcessWrites) {
  const std::string mpirun = HOVERLAB_MPIRUN;
  if (mpirun.empty()) GTEST_SKIP() << "built without MPI";
  const Scratch s("mpi");
  // As root (CI) Open MPI wants both variables; two ranks on any machine need --oversubscribe.
  const std::string launch = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " + mpirun +
                             " --oversubscribe -np 2 " + std::string(HOVERLAB_CLI) + " ";
  const std::string common = "--scenario recovery-45deg --scenario hover-noise --monte-carlo 7 --seed 5";
  ASSERT_EQ(RunCli(s.Validate(common, "one")).exit_status, 0);
  const CliRun r = hoverlab::testing::RunCommand(launch + s.Validate(common + " --threads 1", "ranks"));
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const nlohmann::json one = s.Metrics("one"), ranks = s.Metrics("ranks");
  EXPECT_EQ(ranks["monte_carlo"]["recovery-45deg"]["shards"], 2);
  EXPECT_EQ(ranks["monte_carlo"]["recovery-45deg"]["runs"], 7);
  EXPECT_EQ(WithoutSpread(one).dump(), WithoutSpread(ranks).dump());
  EXPECT_EQ(Slurp(s.dir / "one" / "report.md"), Slurp(s.dir / "ranks" / "report.md"));
  EXPECT_EQ(r.out.find("report: "), r.out.rfind("report: ")) << "one rank writes and speaks: " << r.out;

  const CliRun bad = hoverlab::testing::RunCommand(launch + s.Validate(common + " --shard 1/2", "bad"));
  EXPECT_EQ(bad.exit_status, 2) << bad.err;
  EXPECT_NE(bad.err.find("under mpirun the ranks are the shards"), std::string::npos) << bad.err;
  EXPECT_EQ(bad.err.find("hoverlab: error"), bad.err.rfind("hoverlab: error")) << "only rank 0 reports: " << bad.err;
  EXPECT_FALSE(fs::exists(s.dir / "bad"));
}

// A flight stack in the loop spreads over the ranks as the gains' controllers do: mpirun -np 2 with
// --stack px4 writes what one process writes (on the crazyflie2, which PX4 can express).
TEST(MonteCarloCli, MpirunWithAFlightStackGivesWhatOneProcessWrites) {
  const std::string mpirun = HOVERLAB_MPIRUN;
  if (mpirun.empty()) GTEST_SKIP() << "built without MPI";
  const Scratch s("mpi_stack");
  const std::string gains = (s.dir / "crazyflie2.json").string();
  std::ofstream(gains) << hoverlab::validate::testing::MakeTestGains(
                              hoverlab::model::LoadAirframe("airframes/crazyflie2.toml"))
                              .dump(2);
  const std::string launch = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " + mpirun +
                             " --oversubscribe -np 2 " + std::string(HOVERLAB_CLI) + " ";
  const auto validate = [&](const std::string& report) {
    return "validate airframes/crazyflie2.toml --gains " + gains +
           " --quiet --stack px4 --scenario recovery-45deg --monte-carlo 6 --seed 5 --threads 1 --report " +
           (s.dir / report).string();
  };
  const CliRun one = RunCli(validate("one"));
  ASSERT_EQ(one.exit_status, 0) << one.err;
  const CliRun r = hoverlab::testing::RunCommand(launch + validate("ranks"));
  ASSERT_EQ(r.exit_status, 0) << r.err;
  const nlohmann::json a = s.Metrics("one"), b = s.Metrics("ranks");
  ASSERT_TRUE(a["monte_carlo"]["recovery-45deg"].contains("px4")) << a["monte_carlo"].dump();
  EXPECT_EQ(b["monte_carlo"]["recovery-45deg"]["shards"], 2);
  EXPECT_EQ(WithoutSpread(a).dump(), WithoutSpread(b).dump());
  EXPECT_EQ(Slurp(s.dir / "one" / "report.md"), Slurp(s.dir / "ranks" / "report.md"));
}

// Partials that are not the shards of one Monte Carlo, or of an older
// format: exit 2 naming the file (and key), no report written.
TEST(MonteCarloCli, MergeRefusesPartialsThatDoNotBelongTogether) {
  const Scratch s("refuse");
  const std::string common = "--scenario recovery-45deg --monte-carlo 4 --seed 5";
  for (const char* k : {"1", "2"}) {
    ASSERT_EQ(RunCli(s.Validate(common + " --shard " + std::string(k) + "/2", std::string("s") + k)).exit_status, 0);
  }
  ASSERT_EQ(RunCli(s.Validate("--scenario recovery-45deg --monte-carlo 4 --seed 6 --shard 2/2", "seed6")).exit_status, 0);
  ASSERT_EQ(RunCli(s.Validate("--scenario recovery-45deg --monte-carlo 6 --seed 5 --shard 2/2", "n6")).exit_status, 0);
  ASSERT_EQ(RunCli(s.Validate("--scenario hover-noise --monte-carlo 4 --seed 5 --shard 2/2", "other")).exit_status, 0);
  const std::string d = s.dir.string() + "/";
  const auto merge = [&](const std::string& dirs) { return RunCli("merge " + dirs + " --quiet --report " + d + "out"); };
  struct Case {
    std::string dirs, file, key;
  };
  const Case cases[] = {
      {d + "s1 " + d + "seed6", d + "seed6/monte_carlo_partial.json", "key 'seed'"},
      {d + "s1 " + d + "n6", d + "n6/monte_carlo_partial.json", "key 'monte_carlo_runs'"},
      {d + "s1 " + d + "other", d + "other/monte_carlo_partial.json", "key 'scenarios'"},
      {d + "s1 " + d + "s1", d + "s1/monte_carlo_partial.json", "key 'shard': shard 1/2 is also"},
      {d + "s2", d + "s2/monte_carlo_partial.json", "key 'shard': shard 1/2 is missing"},
      {d + "nowhere", d + "nowhere", ""},
      {s.gains, s.gains, "key 'format'"},
  };
  for (const Case& c : cases) {
    const CliRun r = merge(c.dirs);
    EXPECT_EQ(r.exit_status, 2) << c.dirs << "\n" << r.err;
    EXPECT_NE(r.err.find(c.file), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.key), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d + "out")) << c.dirs;
  }
  // A partial of the older format (2: every run kept) is refused naming the file and its version.
  fs::create_directories(d + "old");
  nlohmann::json old = nlohmann::json::parse(Slurp(d + "s2/monte_carlo_partial.json"));
  old["format"] = "hoverlab-monte-carlo-partial-2";
  std::ofstream(d + "old/monte_carlo_partial.json") << old.dump();
  const CliRun refused_old = merge(d + "s1 " + d + "old");
  EXPECT_EQ(refused_old.exit_status, 2) << refused_old.err;
  EXPECT_NE(refused_old.err.find(d + "old/monte_carlo_partial.json: key 'format': is hoverlab-monte-carlo-partial-2"),
            std::string::npos) << refused_old.err;
  EXPECT_FALSE(fs::exists(d + "out"));
  // The merge writes only where hoverlab may: a user's directory is refused and left as it was.
  fs::create_directories(d + "mine");
  std::ofstream(d + "mine/notes.txt") << "mine";
  const CliRun mine = RunCli("merge " + d + "s1 " + d + "s2 --quiet --report " + d + "mine");
  EXPECT_EQ(mine.exit_status, 2) << mine.err;
  EXPECT_EQ(Slurp(d + "mine/notes.txt"), "mine");
  EXPECT_FALSE(fs::exists(d + "mine/metrics.json"));
  // A shard needs a Monte Carlo with at least as many runs as shards, and k/n well formed.
  for (const char* bad : {"--monte-carlo 1 --shard 1/2", "--monte-carlo 4 --shard 3/2", "--monte-carlo 4 --shard 0/2",
                          "--monte-carlo 4 --shard 1/02", "--monte-carlo 4 --shard x", "--shard 1/1"}) {
    const CliRun r = RunCli(s.Validate(std::string("--scenario recovery-45deg ") + bad, "bad"));
    EXPECT_EQ(r.exit_status, 2) << bad << "\n" << r.err;
    EXPECT_NE(r.err.find("--shard"), std::string::npos) << bad << "\n" << r.err;
    EXPECT_FALSE(fs::exists(d + "bad")) << bad;
  }
}

}  // namespace
