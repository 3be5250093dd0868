// Rules the product sources keep, checked by reading them.
//
// No assert() in model/ linearize/ design/ codegen/ firmware/ validate/ cli/:
// the product is built Release (NDEBUG), where assert() compiles to nothing.
// Host code states a precondition with HOVERLAB_CHECK (common/errors.h), which
// stays on; the firmware returns a status or proves the property with
// static_assert (docs/architecture.md, "Errors and outputs").
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <vector>

namespace hoverlab {
namespace {

namespace fs = std::filesystem;

const char* const kProductFolders[] = {"model", "linearize", "design", "codegen", "firmware", "validate", "cli"};

// An assert( call (also "assert (") that is not part of a longer name such as
// static_assert or HLG_STATIC_ASSERT, or an include of <cassert> / <assert.h>.
bool UsesAssert(const std::string& line) {
  static const std::regex call(R"((^|[^A-Za-z0-9_])assert\s*\()");
  static const std::regex include(R"(#\s*include\s*[<"](cassert|assert\.h)[>"])");
  return std::regex_search(line, call) || std::regex_search(line, include);
}

bool IsSource(const fs::path& path) {
  static const std::set<std::string> extensions = {".c", ".cc", ".cpp", ".cxx", ".h", ".hh", ".hpp", ".inc"};
  return extensions.count(path.extension().string()) > 0;
}

struct Scan {
  std::vector<fs::path> files;
  std::vector<std::string> findings;  // "folder/file.cpp:LINE: text"
};

Scan ScanProductSources() {
  Scan scan;
  const fs::path root(HOVERLAB_SOURCE_DIR);
  for (const char* folder : kProductFolders) {
    for (const fs::directory_entry& entry : fs::recursive_directory_iterator(root / folder)) {
      if (!entry.is_regular_file() || !IsSource(entry.path())) continue;
      scan.files.push_back(entry.path());
      std::ifstream in(entry.path());
      std::string line;
      for (int number = 1; std::getline(in, line); ++number) {
        if (UsesAssert(line)) {
          scan.findings.push_back(fs::relative(entry.path(), root).string() + ":" + std::to_string(number) +
                                  ": " + line);
        }
      }
    }
  }
  return scan;
}

TEST(SourceRules, ProductCodeHasNoAssert) {
  const Scan scan = ScanProductSources();
  std::string listing;
  for (const std::string& finding : scan.findings) listing += "\n  " + finding;
  EXPECT_TRUE(scan.findings.empty())
      << "assert() vanishes in the Release build; use HOVERLAB_CHECK (host) or a status / static_assert "
         "(firmware):"
      << listing;
}

// The scan must see the product: a wrong root or extension list would find
// nothing and pass. Files named here hold checks or static_asserts today.
TEST(SourceRules, ScanReadsEveryProductFolder) {
  const Scan scan = ScanProductSources();
  const fs::path root(HOVERLAB_SOURCE_DIR);
  for (const char* folder : kProductFolders) {
    int count = 0;
    for (const fs::path& file : scan.files) count += fs::relative(file, root).begin()->string() == folder;
    EXPECT_GE(count, 1) << folder;
  }
  for (const char* expected : {"model/dynamics.cpp", "common/errors.h", "firmware/core_dimensions.h",
                               "firmware/fixed_core.cpp", "validate/simulation.cpp", "cli/main.cpp"}) {
    bool seen = false;
    for (const fs::path& file : scan.files) seen = seen || fs::relative(file, root) == expected;
    EXPECT_TRUE(seen) << expected;
  }
}

// Negative and positive controls for the matcher itself.
TEST(SourceRules, MatcherFlagsAssertCallsAndIncludesOnly) {
  for (const char* line : {"assert(n > 0);", "  assert (x.size() == 3);", "if (ok) assert(false);",
                           "#include <cassert>", "# include <assert.h>", "  (void)assert(p);"}) {
    EXPECT_TRUE(UsesAssert(line)) << line;
  }
  for (const char* line : {"static_assert(sizeof(int) == 4, \"int\");", "HLG_STATIC_ASSERT(c, m)",
                           "HOVERLAB_CHECK(n > 0, \"at least one rotor\");", "// asserts that the table is sorted",
                           "my_assert(x);", "TOML_ASSERT_ASSUME(x)", "assertion_count += 1;"}) {
    EXPECT_FALSE(UsesAssert(line)) << line;
  }
}

}  // namespace
}  // namespace hoverlab
