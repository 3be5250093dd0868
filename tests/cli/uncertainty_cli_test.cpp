// End to end, the airframe's [uncertainty] and the Monte Carlo: identify
// rotor -o writes tables the loader reads back to the fitted intervals; a bad
// value exits 2 naming file, line and key; validate draws from the airframe's
// spreads and says so in metrics.json and report.md; shards merged still give
// what one process writes, and a partial whose spreads were changed is refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "model/airframe_loader.h"
#include "tests/cli/cli_runner.h"
#include "tests/identify/synthetic_gyro.h"
#include "tests/validate/test_gains.h"

namespace {

namespace fs = std::filesystem;
using hoverlab::testing::CliRun;
using hoverlab::testing::RunCli;
using hoverlab::testing::Slurp;
using hoverlab::model::UncertainParameter;

const std::string kExamples = std::string(HOVERLAB_SOURCE_DIR) + "/docs/examples/identify/";

// A scratch directory with the F450 plus `uncertainty`, and gains made for that file.
struct MeasuredF450 {
  fs::path dir;
  std::string airframe, gains;
  MeasuredF450(const std::string& name, const std::string& uncertainty) {
    dir = fs::path(::testing::TempDir()) / ("uncertainty_cli_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    airframe = (dir / "f450-measured.toml").string();
    std::ofstream(airframe) << Slurp("airframes/dji-f450.toml") << uncertainty;
    gains = (dir / "gains.json").string();
    std::ofstream(gains) << hoverlab::validate::testing::MakeTestGains(hoverlab::model::LoadAirframe(airframe)).dump(2);
  }
  ~MeasuredF450() { fs::remove_all(dir); }
  std::string Validate(const std::string& options, const std::string& report) const {
    return "validate " + airframe + " --gains " + gains + " --quiet " + options + " --report " + (dir / report).string();
  }
  nlohmann::json Metrics(const std::string& report) const {
    return nlohmann::json::parse(Slurp(dir / report / "metrics.json"));
  }
};

const char* kMeasured =
    "\n[uncertainty.thrust_coefficient]\nrel_std = 0.004\nsource = \"stand sweep | 2026-12-01\"\n"
    "[uncertainty.mass]\nrel_std = 0.001\n";

TEST(UncertaintyCli, ABadValueExitsTwoNamingFileLineAndKey) {
  const MeasuredF450 s("bad", "");
  const std::string bad = (s.dir / "bad.toml").string();
  const std::string text = Slurp("airframes/dji-f450.toml");
  const int line = static_cast<int>(std::count(text.begin(), text.end(), '\n')) + 2;
  for (const char* entry : {"mass = -0.01", "mass = nan", "mass = 0.5", "masss = 0.01"}) {
    std::ofstream(bad) << text << "[uncertainty]\n" << entry << "\n";
    const CliRun r = RunCli("airframe " + bad);
    EXPECT_EQ(r.exit_status, 2) << entry << "\n" << r.err;
    const std::string key = std::string(entry).substr(0, std::string(entry).find(' '));
    EXPECT_NE(r.err.find(bad + ":" + std::to_string(line) + ": key 'uncertainty." + key + "'"), std::string::npos)
        << entry << "\n" << r.err;
  }
}

TEST(UncertaintyCli, IdentifyFragmentRoundTripsThroughTheLoader) {
  const MeasuredF450 s("identify", "");
  const std::string fragment = (s.dir / "rotor.toml").string();
  const CliRun run = RunCli("identify rotor " + kExamples + "stand-sweep.csv --steps " + kExamples +
                            "stand-steps.csv --json -o " + fragment);
  ASSERT_EQ(run.exit_status, 0) << run.err;
  const nlohmann::json j = nlohmann::json::parse(run.out);
  const std::string airframe = (s.dir / "identified.toml").string();
  std::ofstream(airframe) << Slurp(kExamples + "frame.toml") << "\n" << Slurp(fragment);
  const hoverlab::model::Airframe a = hoverlab::model::LoadAirframe(airframe);
  const auto expect = [&](UncertainParameter p, const nlohmann::json& e, const char* what) {
    const auto& stated = a.uncertainty[static_cast<std::size_t>(p)];
    ASSERT_TRUE(stated) << what;
    const double lo = e["ci95"][0], hi = e["ci95"][1], value = e["value"];
    const double expected = (hi - lo) / 2 / 1.96 / value;
    EXPECT_NEAR(stated->rel_std / expected, 1.0, 5e-3) << what << ": three significant digits";
    EXPECT_NE(stated->source.find("hoverlab identify rotor"), std::string::npos) << stated->source;
    EXPECT_GT(stated->line, 0);
  };
  expect(UncertainParameter::kThrustCoefficient, j["thrust_coefficient"], "k_T");
  expect(UncertainParameter::kDragCoefficient, j["drag_coefficient"], "k_Q");
  // The fragment writes the slower lag (down, 0.070 s in the example) and its interval.
  expect(UncertainParameter::kMotorTimeConstant, j["time_constant_down_s"], "tau");
  EXPECT_NE(a.uncertainty[static_cast<std::size_t>(UncertainParameter::kThrustCoefficient)]->source.find(
                j["inputs"][0]["sha256"].get<std::string>().substr(0, 16)),
            std::string::npos);
  EXPECT_FALSE(a.uncertainty[static_cast<std::size_t>(UncertainParameter::kMass)]) << "not measured on a stand";
}

// The pendulum prints its [uncertainty.inertia_x] table; pasted into an
// airframe file it loads to the rel_std of --json.
TEST(UncertaintyCli, PendulumTablePastesIntoAnAirframe) {
  const MeasuredF450 s("pendulum", "");
  const std::string swing = (s.dir / "swing.csv").string();
  std::ofstream(swing) << hoverlab::testing::GyroCsv(hoverlab::testing::TrueSwing{}, 11);
  const std::string options = " --bifilar --mass 0.8 --wire-radius 0.2 --wire-length 1.5";
  const CliRun json = RunCli("identify pendulum " + swing + options + " --json");
  ASSERT_EQ(json.exit_status, 0) << json.err;
  const double rel_std = nlohmann::json::parse(json.out)["inertia_kg_m2"]["rel_std"];
  EXPECT_GT(rel_std, 0);
  const CliRun text = RunCli("identify pendulum " + swing + options);
  ASSERT_EQ(text.exit_status, 0) << text.err;
  const std::size_t table = text.out.find("[uncertainty.inertia_x]");
  ASSERT_NE(table, std::string::npos) << text.out;
  const std::string airframe = (s.dir / "swung.toml").string();
  std::ofstream(airframe) << Slurp("airframes/dji-f450.toml") << "\n" << text.out.substr(table);
  const hoverlab::model::Airframe a = hoverlab::model::LoadAirframe(airframe);
  const auto& stated = a.uncertainty[static_cast<std::size_t>(UncertainParameter::kInertiaX)];
  ASSERT_TRUE(stated);
  EXPECT_NEAR(stated->rel_std / rel_std, 1.0, 5e-3);
  EXPECT_NE(stated->source.find("swing.csv"), std::string::npos) << stated->source;
}

// metrics.json without the fields that say how the work was spread.
nlohmann::json WithoutThreadsAndShards(nlohmann::json m) {
  for (auto& [name, block] : m["monte_carlo"].items()) {
    block.erase("threads");
    block.erase("shards");
  }
  return m;
}

TEST(UncertaintyCli, ValidateReportsTheAirframeSpreadsAndShardsMergeToTheSameFiles) {
  const MeasuredF450 s("shards", kMeasured);
  const std::string common = "--scenario recovery-45deg --monte-carlo 5 --seed 9";
  ASSERT_EQ(RunCli(s.Validate(common, "one")).exit_status, 0);
  for (const char* k : {"1", "2"}) {
    const CliRun r = RunCli(s.Validate(common + " --threads 1 --shard " + std::string(k) + "/2", std::string("s") + k));
    ASSERT_EQ(r.exit_status, 0) << r.err;
  }
  const std::string d = s.dir.string() + "/";
  const CliRun merged = RunCli("merge " + d + "s2 " + d + "s1 --quiet --report " + d + "merged");
  ASSERT_EQ(merged.exit_status, 0) << merged.err;
  const nlohmann::json one = s.Metrics("one");
  EXPECT_EQ(WithoutThreadsAndShards(one).dump(), WithoutThreadsAndShards(s.Metrics("merged")).dump());
  EXPECT_EQ(Slurp(s.dir / "one" / "report.md"), Slurp(s.dir / "merged" / "report.md"));

  const nlohmann::json& spreads = one["monte_carlo"]["recovery-45deg"]["spreads"];
  EXPECT_EQ(spreads["thrust_coefficient"]["rel_std"], 0.05) << "rotor to rotor: the scenario's";
  EXPECT_EQ(spreads["rotor_common"]["thrust_coefficient"]["rel_std"], 0.004);
  EXPECT_EQ(spreads["rotor_common"]["thrust_coefficient"]["source"],
            "airframe " + s.airframe + ": stand sweep | 2026-12-01");
  EXPECT_EQ(spreads["mass"]["source"], "airframe " + s.airframe);
  EXPECT_EQ(spreads["drag_coefficient"]["rel_std"], 0.10);
  EXPECT_EQ(spreads["drag_coefficient"]["source"], "scenario recovery-45deg [monte_carlo]");
  const std::string md = Slurp(s.dir / "one" / "report.md");
  EXPECT_NE(md.find("| thrust_coefficient, common to all rotors | 0.4 % | airframe " + s.airframe +
                    ": stand sweep \\| 2026-12-01 |"),
            std::string::npos)
      << md;
  EXPECT_NE(Slurp(s.dir / "one" / "report.html").find("<td>scenario recovery-45deg [monte_carlo]</td>"),
            std::string::npos);

  // A partial whose spreads were edited is not a shard of this Monte Carlo.
  const std::string partial = d + "s2/monte_carlo_partial.json";
  nlohmann::json p = nlohmann::json::parse(Slurp(partial));
  p["monte_carlo"]["recovery-45deg"]["spreads"]["mass"]["rel_std"] = 0.2;
  std::ofstream(partial) << p.dump();
  const CliRun refused = RunCli("merge " + d + "s1 " + d + "s2 --quiet --report " + d + "refused");
  EXPECT_EQ(refused.exit_status, 2) << refused.err;
  EXPECT_NE(refused.err.find("key 'monte_carlo.recovery-45deg.spreads'"), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(d + "refused"));
  // Both edited alike: they agree, but not with what the airframe and scenario give now.
  const std::string first = d + "s1/monte_carlo_partial.json";
  nlohmann::json q = nlohmann::json::parse(Slurp(first));
  q["monte_carlo"]["recovery-45deg"]["spreads"]["mass"]["rel_std"] = 0.2;
  std::ofstream(first) << q.dump();
  const CliRun stale = RunCli("merge " + d + "s1 " + d + "s2 --quiet --report " + d + "refused");
  EXPECT_EQ(stale.exit_status, 2) << stale.err;
  EXPECT_NE(stale.err.find("key 'monte_carlo.recovery-45deg.spreads': differ from the spreads"), std::string::npos)
      << stale.err;
  EXPECT_FALSE(fs::exists(d + "refused"));
}

}  // namespace
