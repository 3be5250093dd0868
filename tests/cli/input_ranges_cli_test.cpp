// End to end: every number entering through an option, a JSON problem or a
// file is range-checked there: exit 2, the option or key named, the accepted
// range in words, nothing written. One test per reported case.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/cli/cli_runner.h"

namespace {

namespace fs = std::filesystem;
using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;

const std::string kSource = HOVERLAB_SOURCE_DIR;
const std::string kF450 = kSource + "/airframes/dji-f450.toml";
const std::string kGains = kSource + "/tests/codegen/data/gains-fixture.json";

fs::path Scratch(const std::string& tag) {
  const fs::path p = fs::temp_directory_path() / ("hl_ranges_cli_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void ExpectUsageError(const CliRun& run, const std::string& option, const std::string& range) {
  EXPECT_EQ(run.exit_status, 2) << run.err;
  EXPECT_NE(run.err.find(option), std::string::npos) << run.err;
  EXPECT_NE(run.err.find(range), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("internal error"), std::string::npos) << run.err;
}

// ---- codegen options ----

TEST(InputRangesCli, CodegenStaleTimeoutMinusOneIsRefusedAndNothingIsWritten) {
  const fs::path dir = Scratch("stale");
  const CliRun run = RunCli("codegen " + kGains + " --stale-timeout -1 -o " + (dir / "out").string());
  ExpectUsageError(run, "--stale-timeout", "from 1e-06 to 10 s");
  EXPECT_FALSE(fs::exists(dir / "out"));
  fs::remove_all(dir);
}

TEST(InputRangesCli, CodegenRefusesEveryOtherOptionOutOfRange) {
  const fs::path dir = Scratch("codegen_opts");
  const std::string base = "codegen " + kGains + " --numeric q15 -o " + (dir / "out").string();
  ExpectUsageError(RunCli(base + " --failsafe-command nan"), "--failsafe-command", "from 0 to 1");
  ExpectUsageError(RunCli(base + " --failsafe-command 2"), "--failsafe-command", "from 0 to 1");
  ExpectUsageError(RunCli(base + " --position-error-range 0"), "--position-error-range", "32768 m");
  ExpectUsageError(RunCli(base + " --velocity-error-range -3"), "--velocity-error-range", "128 m/s");
  ExpectUsageError(RunCli(base + " --angle-error-range 7"), "--angle-error-range", "3.14159");
  ExpectUsageError(RunCli(base + " --rate-range 1e9"), "--rate-range", "64 rad/s");
  EXPECT_FALSE(fs::exists(dir / "out"));
  EXPECT_EQ(RunCli(base + " --stale-timeout 0.5 --failsafe-command 0.1").exit_status, 0);
  fs::remove_all(dir);
}

TEST(InputRangesCli, CodegenRefusesNegativeGainAndReversedCurveNamingTheKey) {
  const fs::path dir = Scratch("gains");
  nlohmann::json g = nlohmann::json::parse(Slurp(kGains));
  g["controllers"]["pd"]["axes"]["roll"]["kp"] = -3.28;
  std::ofstream(dir / "neg.json") << g.dump();
  CliRun run = RunCli("codegen " + (dir / "neg.json").string() + " -o " + (dir / "out").string());
  ExpectUsageError(run, "controllers.pd.axes.roll.kp", "must be >= 0");
  g = nlohmann::json::parse(Slurp(kGains));
  for (auto& row : g["vehicle"]["thrust_curve"]["command"]) {
    auto c = row.get<std::vector<double>>();
    std::reverse(c.begin(), c.end());
    row = c;
  }
  std::ofstream(dir / "rev.json") << g.dump();
  run = RunCli("codegen " + (dir / "rev.json").string() + " -o " + (dir / "out").string());
  ExpectUsageError(run, "vehicle.thrust_curve.command[0][1]", "must increase strictly");
  EXPECT_FALSE(fs::exists(dir / "out"));
  fs::remove_all(dir);
}

// ---- linearize ----

TEST(InputRangesCli, LinearizeRateZeroGivesAReadableRange) {
  const CliRun run = RunCli("linearize " + kF450 + " --rate 0");
  ExpectUsageError(run, "--rate", "from 1 to 100000 Hz");
  EXPECT_LT(run.err.size(), 300u) << run.err;  // not a 309-digit bound
  ExpectUsageError(RunCli("linearize " + kF450 + " --rate nan"), "--rate", "from 1 to 100000 Hz");
  ExpectUsageError(RunCli("linearize " + kF450 + " --rate 1e9"), "--rate", "from 1 to 100000 Hz");
  ExpectUsageError(RunCli("linearize " + kF450 + " --rate 250abc"), "--rate", "from 1 to 100000 Hz");
}

TEST(InputRangesCli, LinearizeDelaySamplesHundredThousandIsRefused) {
  const CliRun run = RunCli("linearize " + kF450 + " --rate 250 --delay-samples 100000");
  ExpectUsageError(run, "--delay-samples", "from 1 to 100");
  ExpectUsageError(RunCli("linearize " + kF450 + " --rate 250 --delay-samples 0"), "--delay-samples", "from 1 to 100");
  ExpectUsageError(RunCli("linearize " + kF450 + " --rate 250 --delay-samples 010"), "--delay-samples",
                   "integer from 1 to 100");
  EXPECT_EQ(RunCli("linearize " + kF450 + " --rate 250 --delay-samples 100").exit_status, 0);
}

// ---- airframe files ----

TEST(InputRangesCli, AbsurdMassIsRefusedByAirframeAndLinearizeWithFileLineKeyAndRange) {
  const fs::path dir = Scratch("mass");
  std::string text = Slurp(kSource + "/airframes/crazyflie2.toml");  // [body] mass is its first mass
  const size_t at = text.find("mass = ");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, text.find('\n', at) - at, "mass = 1e-300");
  std::ofstream(dir / "tiny.toml") << text;
  for (const char* command : {"airframe", "linearize"}) {
    const CliRun run = RunCli(std::string(command) + " " + (dir / "tiny.toml").string());
    ExpectUsageError(run, "key 'body.mass'", "must be from 0.001 to 10000 kg, is 1e-300 kg");
    EXPECT_NE(run.err.find("tiny.toml:"), std::string::npos) << run.err;
    EXPECT_EQ(run.err.find("%"), std::string::npos) << run.err;  // no "4.49e-149 %" warning
  }
  fs::remove_all(dir);
}

TEST(InputRangesCli, ADirectoryAsAirframeOrProblemIsNamedAsADirectory) {
  const fs::path dir = Scratch("dir");
  for (const std::string command : {"airframe ", "linearize ", "design ", "care "}) {
    const CliRun run =
        RunCli(command + dir.string() + (command == "design " ? " -o " + (dir / "g.json").string() : ""));
    EXPECT_EQ(run.exit_status, 2) << command << run.err;
    EXPECT_NE(run.err.find("is a directory"), std::string::npos) << command << run.err;
    EXPECT_EQ(run.err.find("'name'"), std::string::npos) << command << run.err;
  }
  fs::remove_all(dir);
}

// ---- rotor counts ----

TEST(InputRangesCli, FiveAndSevenRotorsGoThroughDesignAndEveryCodegen) {
  const fs::path dir = Scratch("odd");
  for (int n : {5, 7}) {
    std::ostringstream t;
    t << "name = \"ring" << n << "\"\n[body]\nmass = 1.5\ninertia = [0.02, 0.02, 0.035]\n[rotor_defaults]\n"
      << "thrust_coefficient = 1.66e-5\ndrag_to_thrust = 0.02\ntime_constant = 0.05\nspeed_max = 980\n";
    t.precision(9);
    for (int i = 0; i < n; ++i) {
      const double a = 2 * 3.14159265358979 * (i + 0.5) / n;
      t << "[[rotors]]\nposition = [" << std::fixed << 0.25 * std::cos(a) << ", " << 0.25 * std::sin(a)
        << ", 0]\nspin = \"" << (i % 2 ? "cw" : "ccw") << "\"\n";
    }
    const fs::path airframe = dir / ("ring" + std::to_string(n) + ".toml");
    std::ofstream(airframe) << t.str();
    const fs::path gains = dir / ("g" + std::to_string(n) + ".json");
    ASSERT_EQ(RunCli("design " + airframe.string() + " -o " + gains.string()).exit_status, 0) << n;
    for (const char* numeric : {"float", "q15", "q31"}) {
      const CliRun run = RunCli("codegen " + gains.string() + " --numeric " + numeric + " -o " +
                                (dir / (std::string(numeric) + std::to_string(n))).string());
      EXPECT_EQ(run.exit_status, 0) << n << " rotors, " << numeric << ": " << run.err;
    }
  }
  fs::remove_all(dir);
}

// ---- matrix commands ----

CliRun RunWithInput(const std::string& args, const std::string& input, const fs::path& dir) {
  std::ofstream(dir / "in.json") << input;
  return RunCli(args + " " + (dir / "in.json").string());
}

TEST(InputRangesCli, JsonNumberOverflowIsBadInputWithItsLine) {
  const fs::path dir = Scratch("overflow");
  const CliRun run = RunWithInput("care", "{\"A\": [[0]],\n \"B\": [[1e999]],\n \"Q\": [[1]], \"R\": [[1]]}", dir);
  EXPECT_EQ(run.exit_status, 2) << run.err;
  EXPECT_NE(run.err.find("in.json:2"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("does not fit a double"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("internal error"), std::string::npos) << run.err;
  fs::remove_all(dir);
}

std::string ChainProblem(int n, bool place) {
  nlohmann::json A = nlohmann::json::array(), B = nlohmann::json::array(), Q = nlohmann::json::array();
  for (int i = 0; i < n; ++i) {
    nlohmann::json row = nlohmann::json::array(), q = nlohmann::json::array();
    for (int j = 0; j < n; ++j) {
      row.push_back(j == i + 1 ? 1 : 0);
      q.push_back(i == j ? 1 : 0);
    }
    A.push_back(row);
    Q.push_back(q);
    B.push_back({i == n - 1 ? 1 : 0, i == n - 2 ? 1 : 0});
  }
  nlohmann::json p = {{"A", A}, {"B", B}};
  if (place) {
    nlohmann::json poles = nlohmann::json::array();
    for (int i = 0; i < n; ++i) poles.push_back(-1.0 - 0.1 * i);
    p["poles"] = poles;
  } else {
    p["Q"] = Q;
    p["R"] = {{1, 0}, {0, 1}};
  }
  return p.dump();
}

TEST(InputRangesCli, PlaceAndRiccatiRefuseSizesAboveTheirLimitWithTheLimit) {
  const fs::path dir = Scratch("size");
  CliRun run = RunWithInput("place", ChainProblem(51, true), dir);
  EXPECT_EQ(run.exit_status, 2) << run.err;
  EXPECT_NE(run.err.find("too_large"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("at most 50 states"), std::string::npos) << run.err;
  for (const char* command : {"care", "dare", "lqr", "dlqr"}) {
    run = RunWithInput(command, ChainProblem(301, false), dir);
    EXPECT_EQ(run.exit_status, 2) << command << run.err;
    EXPECT_NE(run.err.find("at most 300 states"), std::string::npos) << command << run.err;
  }
  fs::remove_all(dir);
}

// ---- design and validate options ----

TEST(InputRangesCli, DesignSpecLoopRateOfAGigahertzIsRefused) {
  const fs::path dir = Scratch("spec");
  std::ofstream(dir / "spec.toml") << "loop_rate_hz = 1e9\n";
  const CliRun run = RunCli("design " + kF450 + " --spec " + (dir / "spec.toml").string() + " -o " +
                            (dir / "gains.json").string());
  ExpectUsageError(run, "key 'loop_rate_hz'", "from 1 to 100000 Hz");
  EXPECT_FALSE(fs::exists(dir / "gains.json"));
  std::ofstream(dir / "spec.toml") << "[lqr.max_deviation]\nroll = 1e-300\n";
  ExpectUsageError(RunCli("design " + kF450 + " --spec " + (dir / "spec.toml").string() + " -o " +
                          (dir / "gains.json").string()),
                   "key 'lqr.max_deviation.roll'", "from 1e-06 to 1e+06");
  EXPECT_FALSE(fs::exists(dir / "gains.json"));
  fs::remove_all(dir);
}

TEST(InputRangesCli, ValidateAndRunRefuseBadCountsSeedsAndThreads) {
  const fs::path dir = Scratch("validate");
  const std::string base = "validate " + kF450 + " --gains " + kGains + " --report " + (dir / "r").string();
  ExpectUsageError(RunCli(base + " --threads 0"), "--threads", "from 1 to 64");
  ExpectUsageError(RunCli(base + " --seed -1"), "--seed", "integer from 0 to");
  ExpectUsageError(RunCli(base + " --monte-carlo 1e6"), "--monte-carlo", "from 0 to 1000000");
  ExpectUsageError(RunCli("run " + kF450 + " --report " + (dir / "r").string() + " --monte-carlo -5"),
                   "--monte-carlo", "from 0 to 1000000");
  EXPECT_FALSE(fs::exists(dir / "r"));
  fs::remove_all(dir);
}

}  // namespace
