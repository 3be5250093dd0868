// End-to-end tests of `hoverlab export px4`: a designed vehicle exported, and the mistakes people
// make (a user's file as output, a directory, a trailing slash, a controller PX4 cannot run, a
// vehicle outside PX4's ranges, a file that is not gains.json) refused with exit 2, nothing
// written and nothing lost.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tests/cli/cli_runner.h"

namespace {

using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;
using hoverlab::testing::TempPath;
namespace fs = std::filesystem;

// gains.json of an airframe, designed once per process.
std::string Gains(const std::string& airframe) {
  const std::string path = TempPath("export_" + airframe) + ".json";
  if (!fs::exists(path)) {
    const auto run = RunCli("design airframes/" + airframe + ".toml -o " + path);
    EXPECT_EQ(run.exit_status, 0) << run.err;
  }
  return path;
}

TEST(ExportCli, Px4FileOfAPlusFrameAndARerunReplacesIt) {
  const std::string out = TempPath("plus") + ".params";
  fs::remove(out);
  auto run = RunCli("export px4 " + Gains("plus-quad") + " -o " + out);
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const std::string text = Slurp(out);
  EXPECT_NE(text.find("# Written by hoverlab export px4"), std::string::npos);
  EXPECT_NE(text.find("1\t1\tCA_ROTOR_COUNT\t4\t6\n"), std::string::npos);
  EXPECT_NE(text.find("1\t1\tCA_ROTOR0_PX\t0.225\t9\n"), std::string::npos);  // front rotor
  EXPECT_NE(text.find("1\t1\tCA_ROTOR1_PY\t0.225\t9\n"), std::string::npos);  // right rotor: FRD y > 0
  EXPECT_NE(text.find("1\t1\tCA_ROTOR0_KM\t0.268\t9\n"), std::string::npos);  // CCW: positive
  EXPECT_NE(text.find("1\t1\tCA_ROTOR1_KM\t-0.268\t9\n"), std::string::npos);
  run = RunCli("export px4 " + Gains("plus-quad") + " -o " + out + " --controller pid");
  EXPECT_EQ(run.exit_status, 0) << run.err;
  EXPECT_NE(Slurp(out).find("controller 'pid'"), std::string::npos);
  fs::remove(out);
}

TEST(ExportCli, RefusesOutputsThatAreNotAnEarlierExport) {
  const std::string user_file = TempPath("user") + ".params";
  {
    std::ofstream f(user_file);
    f << "my tuned parameters\n";
  }
  auto run = RunCli("export px4 " + Gains("plus-quad") + " -o " + user_file);
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("is not a file hoverlab wrote"), std::string::npos) << run.err;
  EXPECT_EQ(Slurp(user_file), "my tuned parameters\n");
  fs::remove(user_file);

  const std::string dir = TempPath("export_dir");
  fs::create_directories(dir);
  run = RunCli("export px4 " + Gains("plus-quad") + " -o " + dir);
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("is a directory"), std::string::npos) << run.err;
  run = RunCli("export px4 " + Gains("plus-quad") + " -o " + dir + "/");
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}

TEST(ExportCli, RefusesWhatPx4CannotExpressAndWritesNothing) {
  const std::string out = TempPath("refused") + ".params";
  fs::remove(out);
  // dji-f450 hovers at 5.6 % of its thrust scale: below MPC_THR_HOVER's documented 0.1.
  auto run = RunCli("export px4 " + Gains("dji-f450") + " -o " + out);
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("MPC_THR_HOVER"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out));
  run = RunCli("export px4 " + Gains("plus-quad") + " -o " + out + " --controller lqr");
  EXPECT_EQ(run.exit_status, 2);
  run = RunCli("export px4 airframes/plus-quad.toml -o " + out);  // not a gains file
  EXPECT_EQ(run.exit_status, 2) << run.err;
  run = RunCli("export px4 no-such-gains.json -o " + out);
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("no-such-gains.json"), std::string::npos) << run.err;
  run = RunCli("export px4 " + Gains("plus-quad") + " -o ''");
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("-o"), std::string::npos) << run.err;
  run = RunCli("export ardupilot " + Gains("plus-quad") + " -o " + out);  // not (yet) a stack we export
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
