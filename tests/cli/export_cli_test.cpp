// End-to-end tests of `hoverlab export px4|ardupilot|betaflight`: designed vehicles exported (golden
// lines on an X and a + frame), and the mistakes people make (a user's file or another stack's
// export as output, a directory, a trailing slash, a controller the stack cannot run, a vehicle
// outside the stack's ranges, a file that is not gains.json) refused with exit 2, nothing written
// and nothing lost.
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
}

// ArduPilot on an X (carbon-h: front right CCW, ArduPilot's X, whose Motor4 is rear right) and
// the refusals of the + quad (its kp/kd is below ATC_ANG_RLL_P's 3), the F450 (hover below
// MOT_THST_HOVER's 0.125) and the Crazyflie (yaw rate P below ATC_RAT_YAW_P's 0.1); nothing
// written for those.
TEST(ExportCli, ArduPilotFileOfAnXFrameAndTheVehiclesItRefuses) {
  const std::string out = TempPath("ch") + ".param";
  fs::remove(out);
  auto run = RunCli("export ardupilot " + Gains("carbon-h") + " -o " + out);
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_NE(run.out.find("ArduPilot parameters for carbon-h"), std::string::npos) << run.out;
  const std::string text = Slurp(out);
  EXPECT_NE(text.find("# Written by hoverlab export ardupilot"), std::string::npos);
  EXPECT_NE(text.find("\nFRAME_CLASS,1\nFRAME_TYPE,1\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nSERVO1_FUNCTION,33\nSERVO2_FUNCTION,36\nSERVO3_FUNCTION,34\nSERVO4_FUNCTION,35\n"),
            std::string::npos);
  EXPECT_NE(text.find("\nATC_ANG_RLL_P,4.695587\n"), std::string::npos);
  EXPECT_NE(text.find("\nATC_RAT_RLL_D,0\n"), std::string::npos);
  run = RunCli("export ardupilot " + Gains("carbon-h") + " -o " + out + " --controller pid");  // replaces it
  EXPECT_EQ(run.exit_status, 0) << run.err;
  EXPECT_NE(Slurp(out).find("controller 'pid'"), std::string::npos);
  fs::remove(out);

  run = RunCli("export ardupilot " + Gains("plus-quad") + " -o " + out);
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("ATC_ANG_RLL_P"), std::string::npos) << run.err;
  // The PID's refusal names its yaw attitude P (2.22 < 3) and, in the same message, its yaw rate
  // P (0.0136 < 0.1): no attitude P alone would make plus-quad expressible.
  run = RunCli("export ardupilot " + Gains("plus-quad") + " -o " + out + " --controller pid");
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("key 'ATC_ANG_YAW_P'"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("also outside theirs: ATC_RAT_YAW_P would be 0.0136"), std::string::npos) << run.err;
  run = RunCli("export ardupilot " + Gains("dji-f450") + " -o " + out);
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("MOT_THST_HOVER"), std::string::npos) << run.err;
  run = RunCli("export ardupilot " + Gains("crazyflie2") + " -o " + out);
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("ATC_RAT_YAW_P"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out));
}

// Betaflight on the + quad (hoverlab's order: front, right, rear, left, front CCW) and an X (the
// F450, front right CW): the custom mix rows carry the signs, the gains are integers.
TEST(ExportCli, BetaflightCommandsOfAPlusAndAnXFrame) {
  const std::string out = TempPath("bf") + ".txt";
  fs::remove(out);
  auto run = RunCli("export betaflight " + Gains("plus-quad") + " -o " + out);
  ASSERT_EQ(run.exit_status, 0) << run.err;
  std::string text = Slurp(out);
  EXPECT_NE(text.find("# Written by hoverlab export betaflight"), std::string::npos);
  EXPECT_NE(text.find("\nmixer CUSTOM\nmmix reset\nmmix 0 1 0 -1 1\nmmix 1 1 -1 0 -1\nmmix 2 1 0 1 1\n"
                      "mmix 3 1 1 0 -1\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("\nset motor_idle = 1250\n"), std::string::npos);
  EXPECT_NE(text.find("\nset p_roll = 10\nset i_roll = 0\nset d_roll = 0\nset f_roll = 0\n"), std::string::npos);
  EXPECT_NE(text.find("\nset angle_p_gain = 29\n"), std::string::npos);
  run = RunCli("export betaflight " + Gains("dji-f450") + " -o " + out);  // replaces the earlier export
  ASSERT_EQ(run.exit_status, 0) << run.err;
  text = Slurp(out);
  EXPECT_NE(text.find("\nmmix 0 1 -1 -1 -1\nmmix 1 1 -1 1 1\nmmix 2 1 1 1 -1\nmmix 3 1 1 -1 1\n"),
            std::string::npos)
      << text;
  fs::remove(out);
}

// hoverlab tune's per-axis PID exports like pid; a gains file without it is refused by name.
TEST(ExportCli, TunedPidExportsAndIsRefusedWhereThereIsNone) {
  const std::string tuned = TempPath("export_tuned_carbon-h") + ".json";
  fs::remove(tuned);
  auto run = RunCli("tune airframes/carbon-h.toml -o " + tuned);
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const std::string out = TempPath("tuned") + ".param";
  fs::remove(out);
  run = RunCli("export ardupilot " + tuned + " -o " + out + " --controller pid_tuned");
  ASSERT_EQ(run.exit_status, 0) << run.err;
  EXPECT_NE(Slurp(out).find("controller 'pid_tuned'"), std::string::npos);
  fs::remove(out);
  run = RunCli("export betaflight " + Gains("plus-quad") + " -o " + out + " --controller pid_tuned");
  EXPECT_EQ(run.exit_status, 2);
  EXPECT_NE(run.err.find("controllers.pid_tuned"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out));
  fs::remove(tuned);
}

// The mistakes of the ArduPilot and Betaflight commands: another stack's export, a user's file,
// a directory, a file that is not gains.json, a path that does not exist, a controller no
// stack runs. Exit 2, nothing written or changed.
TEST(ExportCli, ArduPilotAndBetaflightRefuseBadInputsAndOutputs) {
  const std::string px4 = TempPath("other-stack") + ".params";
  fs::remove(px4);
  ASSERT_EQ(RunCli("export px4 " + Gains("plus-quad") + " -o " + px4).exit_status, 0);
  const std::string px4_text = Slurp(px4);
  const std::string user_file = TempPath("user-bf") + ".txt";
  {
    std::ofstream f(user_file);
    f << "set p_roll = 45\n";
  }
  const std::string dir = TempPath("export_dir_bf");
  fs::create_directories(dir);
  const std::string out = TempPath("never") + ".txt";
  fs::remove(out);
  for (const std::string stack : {"ardupilot", "betaflight"}) {
    const std::string gains = Gains(stack == "ardupilot" ? "crazyflie2" : "plus-quad");
    auto run = RunCli("export " + stack + " " + gains + " -o " + px4);
    EXPECT_EQ(run.exit_status, 2) << stack;
    EXPECT_NE(run.err.find("is not a file hoverlab wrote"), std::string::npos) << run.err;
    run = RunCli("export " + stack + " " + gains + " -o " + user_file);
    EXPECT_EQ(run.exit_status, 2) << stack;
    run = RunCli("export " + stack + " " + gains + " -o " + dir);
    EXPECT_EQ(run.exit_status, 2) << stack;
    EXPECT_NE(run.err.find("is a directory"), std::string::npos) << run.err;
    run = RunCli("export " + stack + " airframes/plus-quad.toml -o " + out);  // not a gains file
    EXPECT_EQ(run.exit_status, 2) << stack << run.err;
    run = RunCli("export " + stack + " no-such-gains.json -o " + out);
    EXPECT_EQ(run.exit_status, 2);
    EXPECT_NE(run.err.find("no-such-gains.json"), std::string::npos) << run.err;
    run = RunCli("export " + stack + " " + gains + " -o " + out + " --controller lqr");
    EXPECT_EQ(run.exit_status, 2);
    EXPECT_FALSE(fs::exists(out));
  }
  EXPECT_EQ(Slurp(px4), px4_text);
  EXPECT_EQ(Slurp(user_file), "set p_roll = 45\n");
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove(px4);
  fs::remove(user_file);
  fs::remove_all(dir);
}

}  // namespace
