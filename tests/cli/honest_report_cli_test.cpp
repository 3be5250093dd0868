// End to end, what the report claims and what the command shows while it
// works: a stiff motor is flown as instantaneous and said so (no controller
// blamed); a wiring fault that does not fit the rotor count exits 2 naming
// the scenario file, line and key; progress appears as one updating line on
// a terminal only, never with --quiet, and results stay on stdout.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "model/airframe_loader.h"
#include "tests/cli/cli_runner.h"
#include "tests/validate/test_gains.h"

namespace {

namespace fs = std::filesystem;
using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;

struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name) {
    dir = fs::path(::testing::TempDir()) / ("honest_cli_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
  std::string Write(const std::string& file, const std::string& text) const {
    const std::string path = (dir / file).string();
    std::ofstream(path) << text;
    return path;
  }
  std::string GainsFor(const std::string& airframe_path) const {
    const hoverlab::model::Airframe airframe = hoverlab::model::LoadAirframe(airframe_path);
    return Write("gains.json", hoverlab::validate::testing::MakeTestGains(airframe).dump(2));
  }
};

TEST(HonestReportCli, AMotorFarFasterThanTheStepIsFlownAsInstantaneousAndSaidSo) {
  const Scratch s("stiff");
  // An airframe file stating 1e-12 s is refused where it enters (the loader's range) ...
  std::string text = Slurp("airframes/dji-f450.toml");
  const std::string lag = "time_constant = { value = 50, unit = \"ms\" }";
  const std::size_t at = text.find(lag);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, lag.size(), "time_constant = { value = 1e-12, unit = \"s\" }");
  const std::string stiff_airframe = s.Write("stiff-f450.toml", text);
  const CliRun refused = RunCli("validate " + stiff_airframe + " --gains " + s.GainsFor("airframes/dji-f450.toml") +
                                " --scenario recovery-45deg --report " + (s.dir / "refused").string());
  EXPECT_EQ(refused.exit_status, 2) << refused.err;
  EXPECT_NE(refused.err.find("time_constant"), std::string::npos) << refused.err;
  // ... and a scenario that scales the lag far below the integration step
  // (50 ms x 2e-11 = 1e-12 s) flies those motors as instantaneous and says so.
  const std::string scale = "\n[effects.parameter_error]\nmotor_time_constant_scale = 2e-11\n";
  const std::string recovery =
      s.Write("recovery-45deg.toml", Slurp("validate/scenarios/recovery-45deg.toml") + scale);
  const std::string disturbance = s.Write("disturbance.toml", Slurp("validate/scenarios/disturbance.toml") + scale);
  const std::string airframe = "airframes/dji-f450.toml";
  const std::string report = (s.dir / "report").string();
  const CliRun r = RunCli("validate " + airframe + " --gains " + s.GainsFor(airframe) + " --scenario " + recovery +
                          " --scenario " + disturbance + " --report " + report);
  ASSERT_EQ(r.exit_status, 0) << r.err;
  EXPECT_EQ(r.out.find("Crashed"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("crashed;"), std::string::npos) << r.out;
  const std::string md = Slurp(report + "/report.md");
  EXPECT_NE(md.find("simulated as instantaneous (rotor speed = commanded speed)"), std::string::npos);
  EXPECT_NE(md.find("recovery-45deg, disturbance."), std::string::npos);
  const nlohmann::json m = nlohmann::json::parse(Slurp(report + "/metrics.json"));
  for (const char* controller : {"pd", "pid", "lqr"}) {
    EXPECT_EQ(m["crashes"][controller]["scenario_crashes"], 0) << controller;
    EXPECT_EQ(m["scenarios"]["recovery-45deg"][controller]["roll"]["diverged"], false) << controller;
  }
}

TEST(HonestReportCli, AFourEntryMotorOrderOnAHexaExitsTwoNamingFileLineAndKey) {
  const Scratch s("hexa_order");
  const std::string hexa = "tests/validate/airframes/test-hexa-x.toml";
  const std::string scenario = s.Write("swap.toml",
                                       "name = \"swap\"\n[[setpoint]]\nz_m = 1\n\n[effects.motor_wiring]\n"
                                       "motor_order = [2, 1, 3, 4]\n");
  const std::string report = (s.dir / "report").string();
  const CliRun r = RunCli("validate " + hexa + " --gains " + s.GainsFor(hexa) + " --scenario " + scenario +
                          " --report " + report);
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find(scenario + ":6: key 'effects.motor_wiring.motor_order'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("6 rotors"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(report));
  // The shipped fault (a swap of motors 1 and 2) flies on the hexa and the report says what it does.
  const CliRun shipped = RunCli("validate " + hexa + " --gains " + s.GainsFor(hexa) +
                                " --scenario fault-motor-order --report " + report);
  ASSERT_EQ(shipped.exit_status, 0) << shipped.err;
  EXPECT_NE(Slurp(report + "/report.md").find("Wiring fault: the commands for motors 1 and 2 are swapped."),
            std::string::npos);
}

// stderr through a pseudo-terminal (script(1)), stdout to a file.
struct TerminalRun {
  int exit_status = -1;
  std::string out, terminal;
};

TerminalRun RunOnTerminal(const Scratch& s, const std::string& arguments) {
  const std::string out = (s.dir / "stdout.txt").string(), term = (s.dir / "terminal.txt").string();
  const std::string inner = std::string(HOVERLAB_CLI) + " " + arguments + " >" + out;
  const std::string command = "script -qefc '" + inner + "' /dev/null >" + term + " 2>&1 </dev/null";
  const int raw = std::system(command.c_str());
  TerminalRun r;
  r.exit_status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = Slurp(out);
  r.terminal = Slurp(term);
  return r;
}

TEST(HonestReportCli, ProgressIsOneUpdatingLineOnATerminalAndNothingOtherwise) {
  if (std::system("command -v script >/dev/null 2>&1") != 0) GTEST_SKIP() << "script(1) not installed";
  const Scratch s("progress");
  const std::string gains = s.GainsFor("airframes/dji-f450.toml");
  const std::string args = "validate airframes/dji-f450.toml --gains " + gains +
                           " --scenario recovery-45deg --monte-carlo 200 --seed 2 --report " +
                           (s.dir / "report").string();
  const TerminalRun live = RunOnTerminal(s, args);
  ASSERT_EQ(live.exit_status, 0) << live.terminal;
  EXPECT_NE(live.terminal.find("\r\033[KMonte Carlo recovery-45deg: "), std::string::npos) << live.terminal;
  EXPECT_NE(live.terminal.find(" runs ("), std::string::npos) << live.terminal;
  EXPECT_NE(live.terminal.find(" left"), std::string::npos) << live.terminal;
  EXPECT_NE(live.terminal.find("simulated recovery-45deg"), std::string::npos);  // the lines stay
  EXPECT_EQ(live.out.find('\r'), std::string::npos);
  EXPECT_NE(live.out.find("report: "), std::string::npos) << live.out;

  const TerminalRun quiet = RunOnTerminal(s, args + " --quiet");
  ASSERT_EQ(quiet.exit_status, 0) << quiet.terminal;
  EXPECT_EQ(quiet.terminal.find('\r'), std::string::npos) << quiet.terminal;
  EXPECT_EQ(quiet.terminal.find("simulated"), std::string::npos) << quiet.terminal;
  EXPECT_EQ(quiet.out, live.out);  // --quiet silences progress, not results

  const CliRun piped = RunCli(args);  // stderr to a file: the lines, no updating line
  ASSERT_EQ(piped.exit_status, 0) << piped.err;
  EXPECT_EQ(piped.err.find('\r'), std::string::npos) << piped.err;
  EXPECT_NE(piped.err.find("simulated recovery-45deg"), std::string::npos) << piped.err;
  EXPECT_EQ(piped.out, live.out);
}

}  // namespace
