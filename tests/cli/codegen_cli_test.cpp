// `hoverlab codegen` end to end: exit codes, files written whole or not at
// all, byte-identical re-runs.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/test_support.h"

namespace {

namespace fs = std::filesystem;

const std::string kFixture = std::string(HOVERLAB_SOURCE_DIR) + "/tests/codegen/data/gains-fixture.json";

struct Result {
  int status;
  std::string output;
};

Result Cli(const std::string& args) {
  const std::string command = std::string(HOVERLAB_CLI) + " " + args + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  std::string out;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  const int raw = ::pclose(pipe);
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, out};
}

using hoverlab::testing::Slurp;

fs::path Temp(const std::string& tag) {
  fs::path p = fs::temp_directory_path() / ("hl_cli_codegen_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

TEST(CodegenCli, WritesHeadersForEveryNumericAndRerunsAreByteIdentical) {
  const fs::path dir = Temp("ok");
  for (const char* numeric : {"float", "q15", "q31"}) {
    const fs::path a = dir / (std::string(numeric) + "_a"), b = dir / (std::string(numeric) + "_b");
    ASSERT_EQ(Cli("codegen " + kFixture + " --numeric " + numeric + " -o " + a.string()).status, 0);
    ASSERT_EQ(Cli("codegen " + kFixture + " --numeric " + numeric + " -o " + b.string()).status, 0);
    EXPECT_EQ(Slurp(a / "hoverlab_gains.h"), Slurp(b / "hoverlab_gains.h"));
    const std::string header = Slurp(a / "hoverlab_gains.h");
    EXPECT_NE(header.find("hlg_lqr_config"), std::string::npos);
    EXPECT_NE(header.find("HLG_ROTOR_COUNT 4"), std::string::npos);
    if (std::string(numeric) != "float") {
      EXPECT_EQ(Slurp(a / "quantization.json"), Slurp(b / "quantization.json"));
      const auto report = nlohmann::json::parse(Slurp(a / "quantization.json"));
      EXPECT_EQ(report["numeric"], numeric);
    } else {
      EXPECT_FALSE(fs::exists(a / "quantization.json"));
    }
  }
  fs::remove_all(dir);
}

TEST(CodegenCli, RefusalExitsTwoNamesTheEntryAndWritesNothing) {
  const fs::path dir = Temp("refuse");
  auto g = nlohmann::json::parse(Slurp(kFixture));
  g["controllers"]["lqr"]["K"][3][8] = 5e6;
  std::ofstream(dir / "big.json") << g.dump();
  const Result r = Cli("codegen " + (dir / "big.json").string() + " --numeric q15 -o " + (dir / "out").string());
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("controllers.lqr.K[3][8]"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out"));
  // The same file is fine in float: the refusal is about the format.
  EXPECT_EQ(Cli("codegen " + (dir / "big.json").string() + " --numeric float -o " + (dir / "out").string()).status, 0);
  fs::remove_all(dir);
}

TEST(CodegenCli, BadArgumentsExitTwo) {
  const fs::path dir = Temp("args");
  EXPECT_EQ(Cli("codegen " + kFixture + " --numeric q7 -o " + (dir / "o").string()).status, 2);
  EXPECT_EQ(Cli("codegen " + (dir / "missing.json").string() + " -o " + (dir / "o").string()).status, 2);
  std::ofstream(dir / "broken.json") << "{ not json";
  EXPECT_EQ(Cli("codegen " + (dir / "broken.json").string() + " -o " + (dir / "o").string()).status, 2);
  EXPECT_FALSE(fs::exists(dir / "o"));
  fs::remove_all(dir);
}

}  // namespace
