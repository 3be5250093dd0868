// End to end: hoverlab never loses a user's file and never flies gains of
// another vehicle by accident.
//  - an output path that hoverlab did not make (a user's directory, a
//    regular file, the airframe itself) is refused with exit 2 before any
//    work and left byte for byte; one hoverlab made is replaced whole;
//  - trailing slashes and relative paths name the same output;
//  - `run` writes report, gains.json and headers as one set;
//  - an interrupted run leaves the previous outputs and no staging files;
//  - gains of another rotor count are always refused, gains of another
//    airframe file unless --allow-airframe-mismatch, which the report states.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "model/airframe_loader.h"
#include "common/file_io.h"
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
    dir = fs::path(::testing::TempDir()) / ("output_safety_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ec;
    fs::permissions(dir, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(dir, ec);
  }
  std::string Path(const std::string& name) const { return (dir / name).string(); }
  std::string Write(const std::string& name, const std::string& text) const {
    fs::create_directories((dir / name).parent_path());
    std::ofstream(dir / name, std::ios::binary) << text;
    return Path(name);
  }
  std::string Gains(const std::string& airframe, const std::string& name = "gains.json") const {
    const hoverlab::model::Airframe a = hoverlab::model::LoadAirframe(airframe);
    return Write(name, hoverlab::validate::testing::MakeTestGains(a).dump(2));
  }
  // Hidden staging or old siblings of `name` left in the directory.
  bool HasStagingOf(const std::string& name) const {
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string n = e.path().filename().string();
      if (n.rfind("." + name + ".", 0) == 0) return true;
    }
    return false;
  }
};

std::string Validate(const std::string& gains, const std::string& report, const std::string& extra = "") {
  return "validate airframes/dji-f450.toml --gains " + gains + " --scenario recovery-45deg " + extra +
         " --report " + report;
}

TEST(OutputSafety, AUsersDirectoryIsRefusedBeforeAnyWorkAndKeptByteForByte) {
  const Scratch s("user_dir");
  const std::string gains = s.Gains("airframes/dji-f450.toml");
  s.Write("mine/thesis.tex", "my thesis\n");
  s.Write("mine/data/flight.csv", "t,z\n0,1\n");
  const CliRun r = RunCli(Validate(gains, s.Path("mine")) + " --monte-carlo 50");
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find(s.Path("mine") + ": key '--report'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(".hoverlab-output"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("simulated"), std::string::npos) << "refused before any work: " << r.err;
  EXPECT_EQ(Slurp(s.Path("mine/thesis.tex")), "my thesis\n");
  EXPECT_EQ(Slurp(s.Path("mine/data/flight.csv")), "t,z\n0,1\n");
  EXPECT_FALSE(s.HasStagingOf("mine"));
}

TEST(OutputSafety, RunRefusesTheAirframeFileItselfAsItsOutput) {
  const Scratch s("airframe_as_output");
  const std::string airframe = s.Write("carbon-h.toml", Slurp("airframes/carbon-h.toml"));
  const CliRun r = RunCli("run " + airframe + " --monte-carlo 0 --report " + airframe);
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("which this command reads"), std::string::npos) << r.err;
  EXPECT_EQ(Slurp(airframe), Slurp("airframes/carbon-h.toml"));
  // Another user file as the output: refused as a file.
  const std::string notes = s.Write("notes.txt", "mine\n");
  const CliRun file = RunCli("run " + airframe + " --monte-carlo 0 --report " + notes);
  EXPECT_EQ(file.exit_status, 2) << file.err;
  EXPECT_NE(file.err.find("is a file"), std::string::npos) << file.err;
  EXPECT_EQ(Slurp(notes), "mine\n");
}

TEST(OutputSafety, TrailingSlashAndRelativePathsNameTheSameReport) {
  const Scratch s("slash");
  const std::string gains = s.Gains("airframes/dji-f450.toml");
  const CliRun first = RunCli(Validate(gains, s.Path("report") + "/"));
  ASSERT_EQ(first.exit_status, 0) << first.err;
  EXPECT_TRUE(fs::is_regular_file(s.dir / "report" / "report.html"));
  EXPECT_TRUE(fs::is_regular_file(s.dir / "report" / ".hoverlab-output"));
  // The same directory again, by a path with "./" and a trailing slash: ours, replaced.
  const fs::path relative = fs::relative(s.dir, fs::current_path());
  const CliRun second = RunCli(Validate(gains, "./" + (relative / "report").string() + "//"));
  EXPECT_EQ(second.exit_status, 0) << second.err;
  EXPECT_FALSE(s.HasStagingOf("report"));
}

TEST(OutputSafety, AnEmptyDirectoryIsUsedAndAHoverlabDirectoryWithAUserFileIsRefused) {
  const Scratch s("empty_then_added");
  const std::string gains = s.Gains("airframes/dji-f450.toml");
  fs::create_directories(s.dir / "report");
  ASSERT_EQ(RunCli(Validate(gains, s.Path("report"))).exit_status, 0);
  const std::string before = Slurp(s.Path("report/metrics.json"));
  s.Write("report/notes.txt", "keep me\n");
  const CliRun r = RunCli(Validate(gains, s.Path("report")));
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_NE(r.err.find("notes.txt"), std::string::npos) << r.err;
  EXPECT_EQ(Slurp(s.Path("report/notes.txt")), "keep me\n");
  EXPECT_EQ(Slurp(s.Path("report/metrics.json")), before);
}

TEST(OutputSafety, RunWritesReportGainsAndHeadersAsOneSet) {
  const Scratch s("run_set");
  const CliRun r = RunCli("run airframes/dji-f450.toml --monte-carlo 2 --report " + s.Path("out"));
  ASSERT_EQ(r.exit_status, 0) << r.err;
  for (const char* file : {"report.html", "metrics.json", "gains.json", "codegen-float/hoverlab_gains.h",
                           "codegen-q15/hoverlab_gains.h", "codegen-q31/quantization.json", ".hoverlab-output"}) {
    EXPECT_TRUE(fs::is_regular_file(s.dir / "out" / file)) << file;
  }
  // The report's provenance is the gains file of its own set.
  const nlohmann::json m = nlohmann::json::parse(Slurp(s.Path("out/metrics.json")));
  EXPECT_EQ(m.at("gains_sha256"), hoverlab::Sha256Hex(Slurp(s.Path("out/gains.json"))));
  const std::string gains_before = Slurp(s.Path("out/gains.json"));
  // A failing run (a broken airframe) changes nothing of the set.
  const std::string broken = s.Write("broken.toml", "name = \"broken\"\n[body]\nmass = -1\n");
  const CliRun bad = RunCli("run " + broken + " --report " + s.Path("out"));
  EXPECT_EQ(bad.exit_status, 2) << bad.err;
  EXPECT_EQ(Slurp(s.Path("out/gains.json")), gains_before);
  EXPECT_TRUE(fs::is_regular_file(s.dir / "out" / "codegen-q15" / "hoverlab_gains.h"));
  EXPECT_FALSE(s.HasStagingOf("out"));
  EXPECT_FALSE(fs::exists(s.dir / "out-build"));
}

TEST(OutputSafety, AnInterruptedRunLeavesThePreviousOutputsAndNoStagingFiles) {
  const Scratch s("interrupt");
  ASSERT_EQ(RunCli("run airframes/dji-f450.toml --monte-carlo 1 --report " + s.Path("out")).exit_status, 0);
  const std::string gains_before = Slurp(s.Path("out/gains.json"));
  const std::string metrics_before = Slurp(s.Path("out/metrics.json"));
  for (int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(sig);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      ::dup2(null, 2);
      const std::string report = s.Path("out");
      ::execl(HOVERLAB_CLI, HOVERLAB_CLI, "run", "airframes/dji-f450.toml", "--monte-carlo", "200000", "--report",
              report.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    // Wait until the run is past its checks and staging (its hidden sibling exists).
    for (int i = 0; i < 200 && !s.HasStagingOf("out"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(25));
    EXPECT_TRUE(s.HasStagingOf("out"));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ::kill(child, sig);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == sig) << status;
    EXPECT_EQ(Slurp(s.Path("out/gains.json")), gains_before);
    EXPECT_EQ(Slurp(s.Path("out/metrics.json")), metrics_before);
    EXPECT_FALSE(s.HasStagingOf("out"));
  }
}

TEST(OutputSafety, AnOutputThatHoldsItsInputOrIsAnotherCommandsSetIsRefused) {
  const Scratch s("overlap");
  ASSERT_EQ(RunCli("run airframes/dji-f450.toml --monte-carlo 1 --report " + s.Path("out")).exit_status, 0);
  const std::string gains_before = Slurp(s.Path("out/gains.json"));
  // codegen into the run's directory, reading the gains.json inside it.
  const CliRun codegen = RunCli("codegen " + s.Path("out/gains.json") + " --numeric q15 -o " + s.Path("out"));
  EXPECT_EQ(codegen.exit_status, 2) << codegen.err;
  EXPECT_NE(codegen.err.find("which this command reads"), std::string::npos) << codegen.err;
  // validate's report over the run's set (another kind of output).
  const CliRun validate = RunCli("validate airframes/dji-f450.toml --gains " + s.Path("out/gains.json") +
                                 " --scenario recovery-45deg --report " + s.Path("out"));
  EXPECT_EQ(validate.exit_status, 2) << validate.err;
  // codegen elsewhere into a run's set, reading another gains file: another kind, refused.
  const std::string gains = s.Gains("airframes/dji-f450.toml");
  EXPECT_EQ(RunCli("codegen " + gains + " -o " + s.Path("out")).exit_status, 2);
  EXPECT_EQ(Slurp(s.Path("out/gains.json")), gains_before);
  EXPECT_TRUE(fs::is_regular_file(s.dir / "out" / "report.html"));
  // An airframe inside the output directory of its own run.
  s.Write("set/af.toml", Slurp("airframes/dji-f450.toml"));
  const CliRun inside = RunCli("run " + s.Path("set/af.toml") + " --report " + s.Path("set"));
  EXPECT_EQ(inside.exit_status, 2) << inside.err;
  EXPECT_EQ(Slurp(s.Path("set/af.toml")), Slurp("airframes/dji-f450.toml"));
}

TEST(OutputSafety, FileOutputsReplaceOnlyWhatHoverlabWrote) {
  const Scratch s("file_outputs");
  const std::string notes = s.Write("notes.json", "{\"mine\": true}\n");
  const CliRun design = RunCli("design airframes/dji-f450.toml -o " + notes);
  EXPECT_EQ(design.exit_status, 2) << design.err;
  EXPECT_NE(design.err.find("hoverlab_version"), std::string::npos) << design.err;
  EXPECT_EQ(Slurp(notes), "{\"mine\": true}\n");
  const CliRun linearize = RunCli("linearize airframes/dji-f450.toml -o airframes/dji-f450.toml");
  EXPECT_EQ(linearize.exit_status, 2) << linearize.err;
  const CliRun dir = RunCli("design airframes/dji-f450.toml -o " + s.dir.string());
  EXPECT_EQ(dir.exit_status, 2) << dir.err;
  EXPECT_NE(dir.err.find("is a directory"), std::string::npos) << dir.err;
  const CliRun missing = RunCli("design airframes/dji-f450.toml -o " + s.Path("no/such/dir/gains.json"));
  EXPECT_EQ(missing.exit_status, 2) << missing.err;
  EXPECT_NE(missing.err.find("does not exist"), std::string::npos) << missing.err;
  // Its own earlier output is replaced.
  ASSERT_EQ(RunCli("design airframes/dji-f450.toml -o " + s.Path("gains.json")).exit_status, 0);
  EXPECT_EQ(RunCli("design airframes/dji-f450.toml -o " + s.Path("gains.json")).exit_status, 0);
}

TEST(OutputSafety, AnUnwritableOutputIsTheUsersToFixExitTwo) {
  if (::geteuid() == 0) {
    // root writes through permissions; a read-only path is still testable on /proc.
    const CliRun r = RunCli("linearize airframes/dji-f450.toml -o /proc/hoverlab-model.json");
    EXPECT_EQ(r.exit_status, 2) << r.err;
    EXPECT_NE(r.err.find("/proc/hoverlab-model.json"), std::string::npos) << r.err;
    return;
  }
  const Scratch s("unwritable");
  fs::create_directories(s.dir / "ro");
  fs::permissions(s.dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
  const CliRun r = RunCli("linearize airframes/dji-f450.toml -o " + s.Path("ro/model.json"));
  EXPECT_EQ(r.exit_status, 2) << r.err;
}

TEST(OutputSafety, CodegenRefusesAUsersDirectoryAndReplacesItsOwn) {
  const Scratch s("codegen");
  const std::string gains = s.Gains("airframes/dji-f450.toml");
  s.Write("src/main.c", "int main(void) { return 0; }\n");
  const CliRun r = RunCli("codegen " + gains + " --numeric q15 -o " + s.Path("src"));
  EXPECT_EQ(r.exit_status, 2) << r.err;
  EXPECT_EQ(Slurp(s.Path("src/main.c")), "int main(void) { return 0; }\n");
  ASSERT_EQ(RunCli("codegen " + gains + " --numeric q15 -o " + s.Path("gen")).exit_status, 0);
  ASSERT_TRUE(fs::is_regular_file(s.dir / "gen" / "quantization.json"));
  // Float replaces the q15 set whole: no stale quantization.json from before.
  ASSERT_EQ(RunCli("codegen " + gains + " --numeric float -o " + s.Path("gen/")).exit_status, 0);
  EXPECT_FALSE(fs::exists(s.dir / "gen" / "quantization.json"));
}

TEST(OutputSafety, GainsOfAnotherRotorCountAreRefusedEvenWhenMismatchIsAllowed) {
  const Scratch s("rotor_count");
  const std::string quad_gains = s.Gains("airframes/dji-f450.toml");
  nlohmann::json g = nlohmann::json::parse(Slurp(quad_gains));
  // The same file claims 8 rotors: every per-rotor array grown to match, so
  // only the cross-check can refuse it.
  auto& v = g["vehicle"];
  v["rotor_count"] = 8;
  for (const char* key : {"allocation", "rotor_thrust_min_n", "rotor_thrust_max_n"}) {
    for (int i = 0; i < 4; ++i) v[key].push_back(v[key][i]);
  }
  for (auto& row : v["effectiveness"]) {
    for (int i = 0; i < 4; ++i) row.push_back(row[i]);
  }
  for (const char* key : {"thrust_n", "command"}) {
    for (int i = 0; i < 4; ++i) v["thrust_curve"][key].push_back(v["thrust_curve"][key][i]);
  }
  const std::string octo_gains = s.Write("octo.json", g.dump(2));
  for (const char* extra : {"", "--allow-airframe-mismatch"}) {
    const CliRun r = RunCli(Validate(octo_gains, s.Path("report"), extra));
    EXPECT_EQ(r.exit_status, 2) << r.err;
    EXPECT_NE(r.err.find("8-rotor"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("4 rotors"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(s.dir / "report"));
  }
  const CliRun codegen = RunCli("codegen " + octo_gains + " --airframe airframes/dji-f450.toml -o " + s.Path("gen"));
  EXPECT_EQ(codegen.exit_status, 2) << codegen.err;
  EXPECT_FALSE(fs::exists(s.dir / "gen"));
}

TEST(OutputSafety, GainsOfAnotherAirframeFileNeedTheFlagAndTheReportSaysSo) {
  const Scratch s("other_airframe");
  const std::string gains = s.Gains("airframes/dji-f450.toml");
  const std::string same_vehicle =
      s.Write("f450-comment.toml", Slurp("airframes/dji-f450.toml") + "\n# edited after the design\n");
  const CliRun refused = RunCli("validate " + same_vehicle + " --gains " + gains +
                                " --scenario recovery-45deg --report " + s.Path("report"));
  EXPECT_EQ(refused.exit_status, 2) << refused.err;
  EXPECT_NE(refused.err.find("key 'airframe_sha256'"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("--allow-airframe-mismatch"), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(s.dir / "report"));
  // The other quad: the message lists what differs.
  const std::string other_gains = s.Gains("airframes/plus-quad.toml", "plus-quad.json");
  const CliRun other = RunCli(Validate(other_gains, s.Path("report")));
  EXPECT_EQ(other.exit_status, 2) << other.err;
  EXPECT_NE(other.err.find("mass"), std::string::npos) << other.err;
  EXPECT_NE(other.err.find("geometry"), std::string::npos) << other.err;
  // Deliberately: flown, and stated in the report.
  const CliRun allowed = RunCli(Validate(other_gains, s.Path("report"), "--allow-airframe-mismatch"));
  ASSERT_EQ(allowed.exit_status, 0) << allowed.err;
  const std::string md = Slurp(s.Path("report/report.md"));
  EXPECT_NE(md.find("flown here deliberately"), std::string::npos);
  // codegen with --airframe checks the same way.
  EXPECT_EQ(RunCli("codegen " + other_gains + " --airframe airframes/dji-f450.toml -o " + s.Path("gen")).exit_status, 2);
  EXPECT_EQ(RunCli("codegen " + gains + " --airframe airframes/dji-f450.toml -o " + s.Path("gen")).exit_status, 0);
}

}  // namespace
