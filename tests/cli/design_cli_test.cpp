// End to end: the built `hoverlab design` on every shipped airframe, and the
// failure paths (bad spec key -> exit 2 naming file/line/key, no output).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

namespace {

struct CliRun {
  int status = -1;
  std::string err;  // stderr
  std::string out;  // stdout (the summary)
};

CliRun Hoverlab(const std::string& args, const std::string& dir) {
  const std::string err_path = dir + "/stderr.txt";
  const std::string out_path = dir + "/stdout.txt";
  const std::string command = std::string(HOVERLAB_CLI) + " " + args + " 2>" + err_path + " >" + out_path;
  const int raw = std::system(command.c_str());
  CliRun r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  for (auto [path, text] : {std::pair{err_path, &r.err}, std::pair{out_path, &r.out}}) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    *text = ss.str();
  }
  return r;
}

std::string TempDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/design_cli_" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(DesignCli, EveryShippedAirframeGivesStableGains) {
  for (const char* name : {"dji-f450", "plus-quad", "carbon-h", "crazyflie2"}) {
    SCOPED_TRACE(name);
    const std::string dir = TempDir(name);
    const std::string out = dir + "/gains.json";
    const CliRun r = Hoverlab(std::string("design airframes/") + name + ".toml -o " + out, dir);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_NE(r.out.find("spectral radius"), std::string::npos) << "the summary is a result: stdout";
    EXPECT_EQ(r.err.find("spectral radius"), std::string::npos);
    std::ifstream in(out);
    const nlohmann::json g = nlohmann::json::parse(in);
    EXPECT_EQ(g.at("format"), "hoverlab-gains-1");
    EXPECT_EQ(g.at("airframe_sha256").get<std::string>().size(), 64u);
    for (const char* c : {"pd", "pid", "lqr"}) {
      const auto& eig = g.at("controllers").at(c).at("closed_loop_eigenvalues");
      ASSERT_FALSE(eig.empty()) << c;
      for (const auto& e : eig) {
        const double re = e.at("re"), im = e.at("im");
        EXPECT_LT(std::hypot(re, im), 1.0) << c;
      }
    }
  }
}

TEST(DesignCli, SpecIsApplied) {
  const std::string dir = TempDir("spec");
  const std::string spec = dir + "/spec.toml";
  std::ofstream(spec) << "loop_rate_hz = 400\n[pd.roll]\nnatural_frequency_rad_s = 4.5\n";
  const std::string out = dir + "/gains.json";
  const CliRun r = Hoverlab("design airframes/dji-f450.toml --spec " + spec + " -o " + out, dir);
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream in(out);
  const nlohmann::json g = nlohmann::json::parse(in);
  EXPECT_EQ(g.at("loop_rate_hz"), 400);
  EXPECT_EQ(g.at("controllers").at("pd").at("design").at("targets").at("roll").at("omega_n_rad_s"), 4.5);
}

TEST(DesignCli, BadSpecKeyExitsTwoNamingFileLineKeyAndWritesNothing) {
  const std::string dir = TempDir("badkey");
  const std::string spec = dir + "/bad.toml";
  std::ofstream(spec) << "loop_rate_hz = 500\n[pid.yaw]\nnatural_frequency = 3\n";
  const std::string out = dir + "/gains.json";
  const CliRun r = Hoverlab("design airframes/dji-f450.toml --spec " + spec + " -o " + out, dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find(spec + ":3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("pid.yaw.natural_frequency"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(DesignCli, UnstableStatedTargetExitsTwoAndWritesNothing) {
  const std::string dir = TempDir("unstable");
  const std::string spec = dir + "/fast.toml";
  std::ofstream(spec) << "[pd.roll]\nnatural_frequency_rad_s = 150\n";
  const std::string out = dir + "/gains.json";
  const CliRun r = Hoverlab("design airframes/dji-f450.toml --spec " + spec + " -o " + out, dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("unstable_design"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(DesignCli, MissingAirframeExitsTwo) {
  const std::string dir = TempDir("missing");
  const CliRun r = Hoverlab("design airframes/no-such.toml -o " + dir + "/gains.json", dir);
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(std::filesystem::exists(dir + "/gains.json"));
}

}  // namespace
