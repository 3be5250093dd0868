// Rules the product sources keep, checked by reading them.
//
// No function longer than kMaxFunctionLines (opening to closing brace): a
// function a reviewer can hold in view does one job.
//
// No assert() in model/ linearize/ design/ codegen/ firmware/ validate/ cli/:
// the product is built Release (NDEBUG), where assert() compiles to nothing.
// Host code states a precondition with HOVERLAB_CHECK (common/errors.h), which
// stays on; the firmware returns a status or proves the property with
// static_assert (docs/architecture.md, "Errors and outputs").
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <cctype>
#include <iterator>
#include <regex>
#include <sstream>
#include <set>
#include <string>
#include <vector>

namespace hoverlab {
namespace {

namespace fs = std::filesystem;

const char* const kProductFolders[] = {"common", "model", "identify", "linearize", "design", "codegen", "firmware", "validate", "cli"};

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
  std::vector<std::string> findings;        // "folder/file.cpp:LINE: text"
  std::vector<std::string> long_functions;  // "folder/file.cpp:LINE: N lines"
};

// ------------------------------------------------------------ function length

inline constexpr int kMaxFunctionLines = 120;

// The text with comments, string and character literals blanked (newlines
// kept, so line numbers stay), enough to count braces.
std::string Blank(const std::string& text) {
  std::string out = text;
  enum { kCode, kLine, kBlock, kString, kChar } mode = kCode;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const char c = text[i];
    const char next = i + 1 < text.size() ? text[i + 1] : '\0';
    switch (mode) {
      case kCode:
        if (c == '/' && next == '/') mode = kLine;
        else if (c == '/' && next == '*') mode = kBlock;
        else if (c == '"') mode = kString;
        else if (c == '\'' && !(i > 0 && std::isxdigit(static_cast<unsigned char>(text[i - 1])))) mode = kChar;
        else continue;
        if (mode != kString && mode != kChar) out[i] = ' ';
        continue;
      case kLine:
        if (c == '\n') mode = kCode;
        else out[i] = ' ';
        continue;
      case kBlock:
        if (c == '*' && next == '/') {
          out[i] = out[i + 1] = ' ';
          ++i;
          mode = kCode;
        } else if (c != '\n') {
          out[i] = ' ';
        }
        continue;
      case kString:
      case kChar:
        if (c == '\\') {
          out[i] = ' ';
          if (i + 1 < out.size()) out[++i] = ' ';
        } else if ((mode == kString && c == '"') || (mode == kChar && c == '\'')) {
          mode = kCode;
        } else if (c != '\n') {
          out[i] = ' ';
        }
        continue;
    }
  }
  return out;
}

struct LongFunction {
  int line = 0;   // of the opening brace
  int lines = 0;  // opening to closing brace, both included
};

// Function bodies outside other function bodies (member functions included)
// longer than `limit` lines. A brace opens a function body when the code
// before it ends in a parameter list, possibly followed by qualifiers or a
// trailing return type, and is not a control statement or a lambda bound by
// `=`; lambdas inside a function are part of that function.
std::vector<LongFunction> LongFunctions(const std::string& text, int limit) {
  static const std::regex function_head(R"(\)\s*(const|noexcept|override|final|mutable|->\s*[\w:<>,\s*&]+|\s)*$)");
  static const std::regex control(R"(\b(if|for|while|switch|catch)\s*\([^;{}]*\)\s*$)");
  static const std::regex bound_lambda(R"(=\s*\[[^\]]*\]\s*\([^)]*\)\s*(mutable|->[^{]*)?\s*$)");
  const std::string code = Blank(text);
  struct Open {
    bool function;
    int line;
  };
  std::vector<Open> open;
  int functions_open = 0;
  int line = 1;
  std::vector<LongFunction> found;
  for (std::size_t i = 0; i < code.size(); ++i) {
    const char c = code[i];
    if (c == '\n') ++line;
    if (c == '{') {
      const std::size_t from = i > 300 ? i - 300 : 0;
      const std::string before = code.substr(from, i - from);
      const bool function = std::regex_search(before, function_head) && !std::regex_search(before, control) &&
                            !std::regex_search(before, bound_lambda);
      if (function && functions_open == 0) {
        open.push_back({true, line});
        ++functions_open;
      } else {
        open.push_back({false, line});
      }
    } else if (c == '}' && !open.empty()) {
      const Open o = open.back();
      open.pop_back();
      if (o.function) {
        --functions_open;
        if (line - o.line + 1 > limit) found.push_back({o.line, line - o.line + 1});
      }
    }
  }
  return found;
}

Scan ReadProductSources() {
  Scan scan;
  const fs::path root(HOVERLAB_SOURCE_DIR);
  for (const char* folder : kProductFolders) {
    for (const fs::directory_entry& entry : fs::recursive_directory_iterator(root / folder)) {
      if (!entry.is_regular_file() || !IsSource(entry.path())) continue;
      scan.files.push_back(entry.path());
      std::ifstream in(entry.path());
      const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
      for (const LongFunction& f : LongFunctions(text, kMaxFunctionLines)) {
        scan.long_functions.push_back(fs::relative(entry.path(), root).string() + ":" + std::to_string(f.line) +
                                      ": " + std::to_string(f.lines) + " lines");
      }
      std::istringstream lines(text);
      std::string line;
      for (int number = 1; std::getline(lines, line); ++number) {
        if (UsesAssert(line)) {
          scan.findings.push_back(fs::relative(entry.path(), root).string() + ":" + std::to_string(number) +
                                  ": " + line);
        }
      }
    }
  }
  return scan;
}

// Read once for all the tests of this file.
const Scan& ScanProductSources() {
  static const Scan scan = ReadProductSources();
  return scan;
}

TEST(SourceRules, ProductCodeHasNoAssert) {
  const Scan& scan = ScanProductSources();
  std::string listing;
  for (const std::string& finding : scan.findings) listing += "\n  " + finding;
  EXPECT_TRUE(scan.findings.empty())
      << "assert() vanishes in the Release build; use HOVERLAB_CHECK (host) or a status / static_assert "
         "(firmware):"
      << listing;
}

TEST(SourceRules, NoProductFunctionIsLongerThanTheLimit) {
  const Scan& scan = ScanProductSources();
  std::string listing;
  for (const std::string& f : scan.long_functions) listing += "\n  " + f;
  EXPECT_TRUE(scan.long_functions.empty())
      << "functions over " << kMaxFunctionLines << " lines (split them into steps with one job each):" << listing;
}

// Controls for the function-length scanner: what counts as a function body,
// and what does not (control blocks, lambdas, classes, initialisers, braces
// in comments and strings).
TEST(SourceRules, FunctionLengthCountsBodiesOnly) {
  const auto body = [](int n) {
    std::string s;
    for (int i = 0; i < n; ++i) s += "  x += 1;\n";
    return s;
  };
  // A 5-line function (brace to brace) at line 2.
  const std::string five = "// f\nint F(int x) const {\n" + body(3) + "}\n";
  ASSERT_EQ(LongFunctions(five, 4).size(), 1u);
  EXPECT_EQ(LongFunctions(five, 4)[0].line, 2);
  EXPECT_EQ(LongFunctions(five, 4)[0].lines, 5);
  EXPECT_TRUE(LongFunctions(five, 5).empty());
  // Trailing return type, member functions in a class, a lambda inside.
  EXPECT_EQ(LongFunctions("auto G() -> int {\n" + body(8) + "}\n", 5).size(), 1u);
  EXPECT_EQ(LongFunctions("struct S {\n  void M() {\n" + body(8) + "  }\n};\n", 5).size(), 1u);
  EXPECT_EQ(LongFunctions("void H() {\n  auto l = [&](int a) {\n" + body(8) + "  };\n}\n", 5).size(), 1u);
  // Not functions: control blocks and namespace-scope lambdas or tables.
  EXPECT_TRUE(LongFunctions("namespace n {\nconst int t[] = {\n" + body(8) + "};\n}\n", 5).empty());
  EXPECT_TRUE(LongFunctions("const auto k = [](int a) {\n" + body(8) + "};\n", 5).empty());
  // Braces in comments, strings and characters do not count.
  EXPECT_TRUE(LongFunctions("void F() {\n  // }\n  const char* s = \"}{\";\n  char c = '}';\n}\n" + body(8), 6).empty());
  // The digit separator ' is not a character literal.
  EXPECT_EQ(LongFunctions("void F() {\n  int n = 1'000;\n" + body(8) + "}\n", 5).size(), 1u);
}

// The scan must see the product: a wrong root or extension list would find
// nothing and pass. Files named here hold checks or static_asserts today.
TEST(SourceRules, ScanReadsEveryProductFolder) {
  const Scan& scan = ScanProductSources();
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
