// Processor in the loop (validate --pil, validate/pil.h): the Cortex-M image
// of the gains, run under qemu-system-arm, flies the same flights bit for bit
// as the host library (every trace byte-identical to the SIL run's), reports
// its instruction counts, and a failing image or QEMU ends the run with exit
// status 1, a message naming what failed, and no report.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/cli/cli_runner.h"
#include "tests/cli/f450_scratch.h"

namespace hoverlab::testing {
namespace {

namespace fs = std::filesystem;

bool PilAvailable() {
  return std::system("command -v qemu-system-arm >/dev/null 2>&1 && command -v arm-none-eabi-gcc >/dev/null 2>&1") == 0;
}

std::string Validate(const F450Scratch& s, const std::string& report, const std::string& extra) {
  return "validate airframes/dji-f450.toml --gains " + s.gains +
         " --scenario recovery-45deg --scenario takeoff-1m --scenario hover-noise --quiet --report " + report +
         " " + extra;
}

// Every file under traces/ of both reports, byte for byte.
void ExpectSameTraces(const fs::path& sil, const fs::path& pil) {
  int files = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(sil / "traces")) {
    const fs::path other = pil / "traces" / e.path().filename();
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_TRUE(Slurp(e.path()) == Slurp(other)) << "trace differs: " << e.path().filename();
    ++files;
  }
  EXPECT_EQ(files, 9) << "3 scenarios x 3 controllers";
}

void ExpectPilIdenticalToSil(const std::string& name, const std::string& target, const std::string& numeric) {
  if (!PilAvailable()) GTEST_SKIP() << "qemu-system-arm or arm-none-eabi-gcc missing";
  F450Scratch s("pil_", name);
  const std::string sil = (s.dir / "sil").string(), pil = (s.dir / "pil").string();
  const CliRun a = RunCli(Validate(s, sil, "--numeric " + numeric));
  ASSERT_EQ(a.exit_status, 0) << a.err;
  const CliRun b = RunCli(Validate(s, pil, "--numeric " + numeric + " --pil " + target));
  ASSERT_EQ(b.exit_status, 0) << b.err;
  ExpectSameTraces(sil, pil);
  const nlohmann::json ms = nlohmann::json::parse(Slurp(fs::path(sil) / "metrics.json"));
  const nlohmann::json mp = nlohmann::json::parse(Slurp(fs::path(pil) / "metrics.json"));
  EXPECT_EQ(ms["scenarios"], mp["scenarios"]);
  EXPECT_FALSE(ms.contains("pil"));
  ASSERT_TRUE(mp.contains("pil"));
  const nlohmann::json& p = mp["pil"];
  EXPECT_EQ(p["target"], target);
  EXPECT_EQ(p["numeric"], numeric);
  EXPECT_GT(p["flash_bytes"].get<int>(), 1000);
  EXPECT_TRUE(fs::exists(fs::path(pil) / "pil" / "pil.elf"));
  ASSERT_EQ(p["runs"].size(), 9u);
  for (const nlohmann::json& r : p["runs"]) {
    // Every step of the flight counted (500 Hz), with counts of a real step: more than the
    // bracket, fewer than a soft-float step could take.
    const double duration = r["scenario"] == "recovery-45deg" ? 5.0 : r["scenario"] == "takeoff-1m" ? 6.0 : 10.0;
    EXPECT_EQ(r["steps"].get<int>(), static_cast<int>(duration * 500)) << r.dump();
    EXPECT_GT(r["median_instructions"].get<int>(), 100) << r.dump();
    EXPECT_LE(r["median_instructions"].get<int>(), r["max_instructions"].get<int>());
    EXPECT_LT(r["max_instructions"].get<int>(), 50000) << r.dump();
  }
  EXPECT_NE(Slurp(fs::path(pil) / "report.md").find("## Processor in the loop"), std::string::npos);
}

TEST(PilCli, FloatOnTheM4fFliesWhatSilFlies) { ExpectPilIdenticalToSil("float", "m4f", "float"); }
TEST(PilCli, Q15OnTheM0FliesWhatSilFlies) { ExpectPilIdenticalToSil("q15", "m0", "q15"); }
TEST(PilCli, Q31OnTheM0FliesWhatSilFlies) { ExpectPilIdenticalToSil("q31", "m0", "q31"); }

// A QEMU that stops answering, or dies, mid-flight: exit 1 naming the step, no report.
void ExpectImageFailure(const std::string& name, const std::string& signal, const std::string& expected) {
  if (!PilAvailable()) GTEST_SKIP() << "qemu-system-arm or arm-none-eabi-gcc missing";
  F450Scratch s("pil_", name);
  const fs::path wrapper = s.dir / "qemu.sh";
  // After 1.5 s the signal goes to QEMU itself (exec keeps the shell's pid).
  std::ofstream(wrapper) << "#!/bin/sh\n( sleep 1.5; kill -" << signal << " $$ ) &\nexec qemu-system-arm \"$@\"\n";
  fs::permissions(wrapper, fs::perms::owner_all);
  const std::string report = (s.dir / "report").string();
  const CliRun run = RunCommand("HOVERLAB_QEMU=" + wrapper.string() + " " + HOVERLAB_CLI + " " +
                                Validate(s, report, "--pil m4f --pil-timeout 3"));
  EXPECT_EQ(run.exit_status, 1) << run.err;
  EXPECT_NE(run.err.find("processor-in-the-loop"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("step "), std::string::npos) << run.err;
  EXPECT_NE(run.err.find(expected), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(report));
  EXPECT_EQ(run.err.find("internal error"), std::string::npos) << run.err;
}

TEST(PilCli, AnImageThatStopsAnsweringEndsTheRunNamingTheStep) {
  ExpectImageFailure("stopped", "STOP", "no answer within 3 s");
}
TEST(PilCli, AnImageThatCrashesEndsTheRunNamingTheStep) {
  ExpectImageFailure("killed", "KILL", "QEMU exited");
}

TEST(PilCli, AMissingQemuIsNamedAndNothingIsWritten) {
  if (!PilAvailable()) GTEST_SKIP() << "arm-none-eabi-gcc missing";
  F450Scratch s("pil_", "noqemu");
  const std::string report = (s.dir / "report").string();
  const CliRun run = RunCommand("HOVERLAB_QEMU=/nonexistent/qemu-system-arm " + std::string(HOVERLAB_CLI) + " " +
                                Validate(s, report, "--pil m4f"));
  EXPECT_EQ(run.exit_status, 1) << run.err;
  EXPECT_NE(run.err.find("HOVERLAB_QEMU=/nonexistent/qemu-system-arm"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(report));
}

TEST(PilCli, BadPilOptionsExitTwo) {
  F450Scratch s("pil_", "badopt");
  const std::string report = (s.dir / "report").string();
  CliRun run = RunCli(Validate(s, report, "--pil m7"));
  EXPECT_EQ(run.exit_status, 2) << run.err;
  EXPECT_NE(run.err.find("--pil"), std::string::npos) << run.err;
  run = RunCli(Validate(s, report, "--pil m4f --monte-carlo 4 --shard 1/2"));
  EXPECT_EQ(run.exit_status, 2) << run.err;
  EXPECT_NE(run.err.find("drop --shard"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(report));
}

}  // namespace
}  // namespace hoverlab::testing
