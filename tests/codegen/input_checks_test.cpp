// codegen's input checks: user text in the generated C is escaped (EscapeForC),
// physically absurd gains files and out-of-range options are refused with the
// key or option and the accepted range.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "codegen/c_text.h"
#include "codegen/header_writer.h"
#include "codegen/runtime_config.h"
#include "firmware/hl_controller.h"
#include "model/airframe_loader.h"
#include "common/errors.h"
#include "common/file_io.h"

namespace {

namespace fs = std::filesystem;
using namespace hoverlab::codegen;
using nlohmann::json;

const std::string kFixture = std::string(HOVERLAB_SOURCE_DIR) + "/tests/codegen/data/gains-fixture.json";

fs::path TempDir(const std::string& tag) {
  fs::path p = fs::temp_directory_path() / ("hl_codegen_checks_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

int Shell(const std::string& command, std::string* output = nullptr) {
  std::string out;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  const int status = ::pclose(pipe);
  if (output) *output = out;
  return status;
}

// Every kind of text that could break out of a comment or a string literal.
const std::string kHostile = std::string("evil */ int injected = 1; /* \n#define X 1\r\t??/\n??= \\ \" ' ") +
                             "\xC3\xA9 \x01\x7F end*";

TEST(EscapeForC, KeepsPlainTextAndEscapesEveryDangerousByte) {
  EXPECT_EQ(EscapeForC("dji-f450 (airframes/dji-f450.toml) 0.4.0"), "dji-f450 (airframes/dji-f450.toml) 0.4.0");
  EXPECT_EQ(EscapeForC(""), "");
  EXPECT_EQ(EscapeForC("a*/b"), "a\\052/b");
  EXPECT_EQ(EscapeForC("a/*b"), "a/\\052b");
  EXPECT_EQ(EscapeForC("??/"), "\\?\\?/");
  EXPECT_EQ(EscapeForC("back\\slash"), "back\\134slash");
  EXPECT_EQ(EscapeForC("\"q\""), "\\\"q\\\"");
  EXPECT_EQ(EscapeForC("line\nnext"), "line\\012next");
  EXPECT_EQ(EscapeForC("\xC3\xA9"), "\\303\\251");  // e-acute in UTF-8
  EXPECT_EQ(EscapeForC(std::string("nul\0x", 5)), "nul\\000x");
}

TEST(EscapeForC, OutputHasNoCommentEndNoTrigraphNoRawBackslashAtEndAndOnlyPrintableAscii) {
  const std::string e = EscapeForC(kHostile);
  EXPECT_EQ(e.find("*/"), std::string::npos);
  EXPECT_EQ(e.find("/*"), std::string::npos);
  EXPECT_EQ(e.find("??"), std::string::npos);
  EXPECT_NE(e.back(), '\\');
  for (char c : e) EXPECT_TRUE(c >= 0x20 && c < 0x7F) << static_cast<int>(static_cast<unsigned char>(c));
}

TEST(EscapeForC, IsAStringLiteralBodyThatDenotesTheOriginalBytes) {
  const fs::path dir = TempDir("literal");
  std::ofstream(dir / "p.c") << "#include <stdio.h>\n/* " << EscapeForC(kHostile) << " */\nstatic const char s[] = \""
                             << EscapeForC(kHostile)
                             << "\";\nint main(void) { fwrite(s, 1, sizeof s - 1, stdout); return 0; }\n";
  // -std=c99 turns trigraphs on: ??/ would otherwise be a backslash.
  ASSERT_EQ(Shell("cc -std=c99 -Wall -Wextra -Werror -pedantic " + (dir / "p.c").string() + " -o " +
                  (dir / "p").string()),
            0);
  std::string printed;
  ASSERT_EQ(Shell((dir / "p").string() + " 2>/dev/null", &printed), 0);
  EXPECT_EQ(printed, kHostile);
  fs::remove_all(dir);
}

TEST(EscapeForC, TheSameTextUnescapedBreaksTheCompileSoTheCheckAboveCanFail) {
  const fs::path dir = TempDir("negative");
  std::ofstream(dir / "p.c") << "/* " << kHostile << " */\nint main(void) { return 0; }\n";
  EXPECT_NE(Shell("cc -std=c99 -Wall -Werror -pedantic -c " + (dir / "p.c").string() + " -o " + (dir / "p.o").string()),
            0);
  fs::remove_all(dir);
}

TEST(CodegenUserText, HostileNamesInGainsJsonLeaveTheHeaderCompilableAndUninjected) {
  json g = json::parse(hoverlab::ReadFile(kFixture));
  g["airframe"]["name"] = kHostile;
  g["airframe"]["file"] = "dir*/x.toml\\\n??/";
  g["hoverlab_version"] = "1 */ #error injected /*";
  g["airframe_sha256"] = "*/ ??= \"";
  g["controllers"]["extra"] = {{"type", "*/ int injected_type; /*"}};  // skipped type, printed in the header
  const fs::path dir = TempDir("hostile");
  std::ofstream(dir / "gains.json") << g.dump(1);
  for (Numeric numeric : {Numeric::kFloat, Numeric::kQ15}) {
    const fs::path out = dir / NumericName(numeric);
    WriteCodegen((dir / "gains.json").string(), numeric, out.string());
    const std::string header = hoverlab::ReadFile((out / "hoverlab_gains.h").string());
    EXPECT_EQ(header.find("??"), std::string::npos);
    std::ofstream(out / "use.c") << "#include \"hoverlab_gains.h\"\nint main(void) { return HLG_ROTOR_COUNT == 4 ? 0 : 1; }\n";
    const std::string flags = " -Wall -Wextra -Werror -pedantic -I" + std::string(HOVERLAB_SOURCE_DIR) + " -I" +
                              out.string() + " ";
    std::string log;
    EXPECT_EQ(Shell("cc -std=c99" + flags + (out / "use.c").string() + " -o " + (out / "use").string(), &log), 0)
        << log;
    EXPECT_EQ(Shell("c++ -std=c++17 -x c++ -fsyntax-only" + flags + (out / "use.c").string(), &log), 0) << log;
    // No symbol the names tried to inject exists for the compiler.
    std::ofstream(out / "probe.c") << "#include \"hoverlab_gains.h\"\nint main(void) { return injected; }\n";
    EXPECT_NE(Shell("cc -std=c99 -fsyntax-only" + flags + (out / "probe.c").string()), 0);
  }
  fs::remove_all(dir);
}

// ---- gains.json: physically absurd values ----

void ExpectRefused(const std::function<void(json&)>& edit, const std::string& key, const std::string& words) {
  json g = json::parse(hoverlab::ReadFile(kFixture));
  edit(g);
  try {
    const GainsFile parsed = ParseGains("mem.json", g.dump());
    ADD_FAILURE() << "accepted; expected a refusal of " << key;
  } catch (const hoverlab::InputError& e) {
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(GainsChecks, RefusesNegativeKpKiKdNamingTheKey) {
  ExpectRefused([](json& g) { g["controllers"]["pd"]["axes"]["roll"]["kp"] = -3.28; }, "controllers.pd.axes.roll.kp",
                "must be >= 0");
  ExpectRefused([](json& g) { g["controllers"]["pid"]["axes"]["z"]["ki"] = -1.0; }, "controllers.pid.axes.z.ki",
                "positive feedback");
  ExpectRefused([](json& g) { g["controllers"]["pid"]["axes"]["yaw"]["kd"] = -1e-9; }, "controllers.pid.axes.yaw.kd",
                "must be >= 0");
}

TEST(GainsChecks, ZeroGainsStayAccepted) {
  json g = json::parse(hoverlab::ReadFile(kFixture));
  g["controllers"]["pd"]["axes"]["yaw"]["kp"] = 0.0;
  EXPECT_NO_THROW(ParseGains("mem.json", g.dump()));
}

TEST(GainsChecks, RefusesAReversedThrustCurve) {
  ExpectRefused(
      [](json& g) {
        for (auto& row : g["vehicle"]["thrust_curve"]["command"]) {
          std::vector<double> c = row.get<std::vector<double>>();
          std::reverse(c.begin(), c.end());
          row = c;
        }
      },
      "vehicle.thrust_curve.command[0][1]", "must increase strictly");
}

TEST(GainsChecks, RefusesANonMonotoneOrFlatThrustCurve) {
  ExpectRefused([](json& g) { g["vehicle"]["thrust_curve"]["command"][2][4] = 0.3; },
                "vehicle.thrust_curve.command[2][4]", "must increase strictly");
  ExpectRefused([](json& g) { g["vehicle"]["thrust_curve"]["command"][1][3] = 0.25; },
                "vehicle.thrust_curve.command[1][3]", "must increase strictly");
}

TEST(GainsChecks, RefusesLoopRateOutsideOneHertzToHundredKilohertz) {
  ExpectRefused([](json& g) { g["loop_rate_hz"] = 1e9; }, "loop_rate_hz", "from 1 to 100000 Hz");
  ExpectRefused([](json& g) { g["loop_rate_hz"] = 0.5; }, "loop_rate_hz", "from 1 to 100000 Hz");
}

TEST(GainsChecks, RefusesEmptyAndOverlongControllerNames) {
  ExpectRefused([](json& g) { g["controllers"][""] = g["controllers"]["pd"]; }, "controllers.", "1 to 40 characters");
  ExpectRefused([](json& g) { g["controllers"][std::string(41, 'a')] = g["controllers"]["pd"]; },
                "controllers." + std::string(41, 'a'), "1 to 40 characters");
}

// ---- odd rotor counts: numerical zeros of the allocation ----

TEST(GainsChecks, AnAllocationEntryThatIsRoundingNoiseDoesNotBlowUpTheFixedPointScale) {
  // A 5- or 7-rotor ring puts one rotor on the x axis; the pseudo-inverse leaves its roll
  // share at 1e-16 instead of 0, which made virtual_scale[1] = tmax / 1e-16 and the Q15
  // and Q31 mixer tables unrepresentable.
  json g = json::parse(hoverlab::ReadFile(kFixture));
  g["vehicle"]["allocation"][1][1] = 1.1e-16;
  const GainsFile gains = ParseGains("mem.json", g.dump());
  for (int bits : {15, 31}) {
    const FixedBuild b = BuildFixedConfig(gains, FindController(gains, "lqr"), bits);
    EXPECT_EQ(b.config.mixer.rotor[1].W[0], 0) << bits;  // stored as the zero it is
    EXPECT_NE(b.config.mixer.rotor[0].W[0], 0) << bits;
  }
  // A small but real share still sets the scale (and is refused when it cannot be represented).
  g["vehicle"]["allocation"][1][1] = 1e-6;
  const GainsFile real = ParseGains("mem.json", g.dump());
  EXPECT_THROW(BuildFixedConfig(real, FindController(real, "lqr"), 15), hoverlab::InputError);
}

// A ring of n rotors, alternating spins, as an airframe file.
std::string Ring(int n) {
  std::string t =
      "name = \"ring\"\n[body]\nmass = 1.5\ninertia = [0.02, 0.02, 0.035]\n[rotor_defaults]\n"
      "thrust_coefficient = 1.66e-5\ndrag_to_thrust = 0.02\ntime_constant = 0.05\nspeed_max = 980\n";
  for (int i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265358979 * (i + 0.5) / n;
    char line[160];
    std::snprintf(line, sizeof line, "[[rotors]]\nposition = [%.9f, %.9f, 0]\nspin = \"%s\"\n", 0.25 * std::cos(a),
                  0.25 * std::sin(a), i % 2 ? "cw" : "ccw");
    t += line;
  }
  return t;
}

TEST(GainsChecks, TheAirframeLoaderWarnsAtTheFirmwareRotorCapacity) {
  auto warns = [](int n) {
    for (const auto& w : hoverlab::model::ParseAirframe(Ring(n), "ring.toml").warnings)
      if (w.key == "rotors" && w.message.find("at most " + std::to_string(HL_MAX_ROTORS)) != std::string::npos)
        return true;
    return false;
  };
  EXPECT_FALSE(warns(HL_MAX_ROTORS));
  EXPECT_TRUE(warns(HL_MAX_ROTORS + 1));
}

// ---- codegen options ----

void ExpectOptionRefused(const std::function<void(CodegenOptions&)>& edit, const std::string& option,
                         const std::string& words) {
  const GainsFile g = LoadGains(kFixture);
  CodegenOptions o;
  edit(o);
  for (Numeric numeric : {Numeric::kFloat, Numeric::kQ15, Numeric::kQ31}) {
    try {
      RenderCodegen(g, numeric, o);
      ADD_FAILURE() << "accepted; expected a refusal of " << option;
    } catch (const hoverlab::InputError& e) {
      EXPECT_EQ(e.key(), option) << e.what();
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  }
}

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

TEST(CodegenOptionChecks, StaleTimeoutMustBeOneMicrosecondToTenSeconds) {
  for (double bad : {-1.0, 0.0, 4e-7, 10.5, 4295.0, kNan})
    ExpectOptionRefused([bad](CodegenOptions& o) { o.stale_timeout_s = bad; }, "--stale-timeout",
                        "from 1e-06 to 10 s");
  CodegenOptions ok;
  ok.stale_timeout_s = 10;
  EXPECT_NO_THROW(RenderCodegen(LoadGains(kFixture), Numeric::kFloat, ok));
}

TEST(CodegenOptionChecks, CommandsMustBeWithinZeroAndOne) {
  for (double bad : {-0.1, 1.5, kNan})
    ExpectOptionRefused([bad](CodegenOptions& o) { o.failsafe_command = bad; }, "--failsafe-command", "from 0 to 1");
}

TEST(CodegenOptionChecks, ErrorRangesMustBePositiveAndWithinTheInputScale) {
  for (double bad : {0.0, -8.0, 40000.0, kNan})
    ExpectOptionRefused([bad](CodegenOptions& o) { o.position_error_range_m = bad; }, "--position-error-range",
                        "at most the fixed-point input's full scale 32768 m");
  ExpectOptionRefused([](CodegenOptions& o) { o.velocity_error_range_m_s = 129; }, "--velocity-error-range", "128");
  ExpectOptionRefused([](CodegenOptions& o) { o.angle_error_range_rad = 4; }, "--angle-error-range", "3.14159");
  ExpectOptionRefused([](CodegenOptions& o) { o.rate_range_rad_s = -1; }, "--rate-range", "64");
}

}  // namespace
