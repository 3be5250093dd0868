// OutputDirectory and CheckReplaceableFile: hoverlab replaces only what it made.
#include "common/output_paths.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/errors.h"

namespace hoverlab {
namespace {

namespace fs = std::filesystem;

struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name)
      : dir(fs::path(::testing::TempDir()) / ("output_paths_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
  void Write(const fs::path& rel, const std::string& text) const {
    fs::create_directories((dir / rel).parent_path());
    std::ofstream(dir / rel) << text;
  }
  std::string Read(const fs::path& rel) const {
    std::ifstream in(dir / rel);
    std::ostringstream b;
    b << in.rdbuf();
    return b.str();
  }
  int Entries() const {
    int n = 0;
    for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
    return n;
  }
};

void Produce(const fs::path& target, const std::string& text) {
  OutputDirectory out(target.string(), "--report", "test");
  std::ofstream(out.staging() / "result.txt") << text;
  fs::create_directories(out.staging() / "plots");
  std::ofstream(out.staging() / "plots" / "a.png") << "png";
  out.Commit();
}

TEST(NormalOutputPath, TrailingSlashesAndDotsNameTheSameDirectory) {
  const fs::path cwd = fs::current_path();
  EXPECT_EQ(NormalOutputPath("report/"), cwd / "report");
  EXPECT_EQ(NormalOutputPath("./report//"), cwd / "report");
  EXPECT_EQ(NormalOutputPath("a/../report"), cwd / "report");
  EXPECT_EQ(NormalOutputPath("/tmp/x/"), fs::path("/tmp/x"));
  EXPECT_THROW(NormalOutputPath(""), InputError);
}

TEST(OutputDirectory, CreatesReplacesItsOwnAndCleansUp) {
  const Scratch s("own");
  Produce(s.dir / "report", "first");
  EXPECT_EQ(s.Read("report/result.txt"), "first");
  EXPECT_TRUE(fs::is_regular_file(s.dir / "report" / kOutputMarker));
  Produce(s.dir / "report", "second");
  EXPECT_EQ(s.Read("report/result.txt"), "second");
  EXPECT_EQ(s.Entries(), 1) << "no staging or old siblings left";
}

TEST(OutputDirectory, WithoutCommitTheTargetIsUntouchedAndStagingRemoved) {
  const Scratch s("no_commit");
  Produce(s.dir / "report", "kept");
  {
    OutputDirectory out((s.dir / "report").string(), "--report", "test");
    std::ofstream(out.staging() / "result.txt") << "lost";
    EXPECT_EQ(s.Entries(), 2);
  }
  EXPECT_EQ(s.Read("report/result.txt"), "kept");
  EXPECT_EQ(s.Entries(), 1);
}

TEST(OutputDirectory, ParentsCreatedForAFailedRunAreRemoved) {
  const Scratch s("parents");
  { OutputDirectory out((s.dir / "a" / "b" / "report").string(), "--report", "test"); }
  EXPECT_FALSE(fs::exists(s.dir / "a"));
  Produce(s.dir / "a" / "b" / "report", "x");
  EXPECT_EQ(s.Read("a/b/report/result.txt"), "x");
}

TEST(OutputDirectory, RefusesWhatItDidNotMake) {
  const Scratch s("refuse");
  s.Write("mine/notes.txt", "mine");
  s.Write("file.toml", "name = \"x\"\n");
  fs::create_symlink(s.dir / "mine", s.dir / "link");
  for (const char* name : {"mine", "file.toml", "link"}) {
    SCOPED_TRACE(name);
    try {
      OutputDirectory out((s.dir / name).string(), "--report", "test");
      ADD_FAILURE() << "accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.key(), "--report");
      EXPECT_EQ(e.file(), (s.dir / name).string());
    }
  }
  EXPECT_EQ(s.Read("mine/notes.txt"), "mine");
  EXPECT_EQ(s.Read("file.toml"), "name = \"x\"\n");
  EXPECT_EQ(s.Entries(), 3);
}

TEST(OutputDirectory, RefusesItsOwnDirectoryOnceAUserFileIsAdded) {
  const Scratch s("added");
  Produce(s.dir / "report", "x");
  s.Write("report/plots/mine.png", "user");
  EXPECT_THROW(OutputDirectory((s.dir / "report").string(), "--report", "test"), InputError);
  EXPECT_EQ(s.Read("report/plots/mine.png"), "user");
}

TEST(OutputDirectory, AForgedMarkerWithoutTheHeaderIsNotOurs) {
  const Scratch s("forged");
  s.Write(fs::path("d") / kOutputMarker, "anything\n");
  s.Write("d/data.csv", "1");
  EXPECT_THROW(OutputDirectory((s.dir / "d").string(), "--report", "test"), InputError);
}

TEST(OutputDirectory, AnotherKindOrADirectoryHoldingAnInputIsRefused) {
  const Scratch s("kind_and_inputs");
  Produce(s.dir / "report", "x");  // kind "test"
  EXPECT_THROW(OutputDirectory((s.dir / "report").string(), "-o", "codegen"), InputError);
  EXPECT_THROW(OutputDirectory((s.dir / "report").string(), "--report", "test",
                               {(s.dir / "report" / "result.txt").string()}),
               InputError);
  EXPECT_NO_THROW(OutputDirectory((s.dir / "report").string(), "--report", "test",
                                  {(s.dir / "report-other.toml").string()}));
  EXPECT_EQ(s.Read("report/result.txt"), "x");
}

TEST(OutputDirectory, AnEmptyDirectoryIsUsed) {
  const Scratch s("empty");
  fs::create_directories(s.dir / "report");
  Produce(s.dir / "report", "x");
  EXPECT_EQ(s.Read("report/result.txt"), "x");
}

TEST(OutputDirectory, StagingOfADeadProcessIsRemovedOnTheNextRun) {
  const Scratch s("stale");
  // A pid that cannot be alive (above the kernel's pid_max of 2^22).
  const fs::path stale = s.dir / ".report.tmp.99999999";
  fs::create_directories(stale);
  std::ofstream(stale / kOutputMarker) << "hoverlab-output 1\nkind: test\n";
  const fs::path foreign = s.dir / ".report.tmp.88888888";
  fs::create_directories(foreign);  // no marker: not ours, kept
  Produce(s.dir / "report", "x");
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(foreign));
}

TEST(CheckReplaceableFile, AcceptsAbsentAndHoverlabJsonOnly) {
  const Scratch s("file");
  EXPECT_NO_THROW(CheckReplaceableFile((s.dir / "new.json").string(), "-o"));
  s.Write("ours.json", "{\"hoverlab_version\": \"0.1.0\", \"K\": []}");
  EXPECT_NO_THROW(CheckReplaceableFile((s.dir / "ours.json").string(), "-o"));
  s.Write("theirs.json", "{\"mine\": 1}");
  s.Write("theirs.toml", "name = \"x\"");
  for (const std::string& bad : {(s.dir / "theirs.json").string(), (s.dir / "theirs.toml").string(),
                                 s.dir.string(), s.dir.string() + "/", (s.dir / "no" / "x.json").string()}) {
    SCOPED_TRACE(bad);
    EXPECT_THROW(CheckReplaceableFile(bad, "-o"), InputError);
  }
  EXPECT_EQ(s.Read("theirs.json"), "{\"mine\": 1}");
}

}  // namespace
}  // namespace hoverlab
