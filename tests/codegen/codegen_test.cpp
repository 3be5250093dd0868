// codegen: round trip through the C compiler, determinism, fixed-point error
// bounds and accumulator proofs, and every refusal.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "codegen/header_writer.h"
#include "codegen/runtime_config.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "tests/codegen/predictor_fixture.h"

namespace {

namespace fs = std::filesystem;
using namespace hoverlab::codegen;
using nlohmann::json;

const std::string kFixture = std::string(HOVERLAB_SOURCE_DIR) + "/tests/codegen/data/gains-fixture.json";

fs::path TempDir(const std::string& tag) {
  fs::path p = fs::temp_directory_path() / ("hl_codegen_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string Shell(const std::string& command, int* status) {
  std::string out;
  FILE* pipe = ::popen(command.c_str(), "r");
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) out.append(buffer, n);
  *status = ::pclose(pipe);
  return out;
}

// A C99 program that prints, from the generated header alone, every field the
// round trip checks: one "name index value" line each.
const char* kDumpFloat = R"(#include <stdio.h>
#include "hoverlab_gains.h"
static void dump(const char* n, const hl_config* c) {
  int i, j;
  printf("%s loop_rate_hz 0 %.9g\n", n, (double)c->loop_rate_hz);
  printf("%s hover 0 %.9g\n", n, (double)c->hover_thrust_n);
  for (i = 0; i < HLG_ROTOR_COUNT; ++i) {
    for (j = 0; j < 4; ++j) printf("%s allocation %d %.9g\n", n, i * 4 + j, (double)c->mixer.allocation[i][j]);
    printf("%s tmin %d %.9g\n", n, i, (double)c->mixer.thrust_min_n[i]);
    printf("%s tmax %d %.9g\n", n, i, (double)c->mixer.thrust_max_n[i]);
    for (j = 0; j < HLG_CURVE_POINTS; ++j) {
      printf("%s curve_thrust %d %.9g\n", n, i * HLG_CURVE_POINTS + j, (double)c->mixer.curve_thrust_n[i][j]);
      printf("%s curve_command %d %.9g\n", n, i * HLG_CURVE_POINTS + j, (double)c->mixer.curve_command[i][j]);
    }
  }
  if (c->kind == HL_CONTROLLER_STATE_FEEDBACK) {
    for (i = 0; i < 4; ++i) {
      printf("%s u_trim %d %.9g\n", n, i, (double)c->lqr.u_trim[i]);
      for (j = 0; j < 12; ++j) printf("%s K %d %.9g\n", n, i * 12 + j, (double)c->lqr.K[i][j]);
      for (j = 0; j < c->lqr.integral_count; ++j) printf("%s Ki %d %.9g\n", n, i * c->lqr.integral_count + j, (double)c->lqr.Ki[i][j]);
    }
    for (j = 0; j < c->lqr.integral_count; ++j) printf("%s integrator_limit %d %.9g\n", n, j, (double)c->lqr.integrator_limit[j]);
  } else {
    for (i = 0; i < c->pid.axis_count; ++i) {
      printf("%s kp %d %.9g\n", n, i, (double)c->pid.axes[i].kp);
      printf("%s ki %d %.9g\n", n, i, (double)c->pid.axes[i].ki);
      printf("%s kd %d %.9g\n", n, i, (double)c->pid.axes[i].kd);
      printf("%s output_limit %d %.9g\n", n, i, (double)c->pid.axes[i].output_limit);
      printf("%s integrator_limit %d %.9g\n", n, i, (double)c->pid.axes[i].integrator_limit);
    }
  }
}
#define DUMP(name) dump(#name, &hlg_##name##_config);
int main(void) {
  const unsigned k[4] = { HLG_K_NONZERO_0, HLG_K_NONZERO_1, HLG_K_NONZERO_2, HLG_K_NONZERO_3 };
  const unsigned ki[4] = { HLG_KI_NONZERO_0, HLG_KI_NONZERO_1, HLG_KI_NONZERO_2, HLG_KI_NONZERO_3 };
  int j;
  for (j = 0; j < 4; ++j) printf("mask K_nonzero %d %u\nmask Ki_nonzero %d %u\n", j, k[j], j, ki[j]);
  printf("mask integral_states 0 %u\n", (unsigned)HLG_INTEGRAL_STATES);
  HLG_CONTROLLER_LIST(DUMP) return 0;
}
)";

std::map<std::string, double> Parse(const std::string& text) {
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string c, f;
  int i;
  double v;
  while (in >> c >> f >> i >> v) out[c + "." + f + "." + std::to_string(i)] = v;
  return out;
}

TEST(Codegen, FloatHeaderCompilesAsC99AndCxx17AndRoundTripsEveryGain) {
  const fs::path dir = TempDir("roundtrip");
  WriteCodegen(kFixture, Numeric::kFloat, dir.string());
  std::ofstream(dir / "dump.c") << kDumpFloat;
  int status = 0;
  const std::string flags = " -Wall -Wextra -Werror -Wdouble-promotion -pedantic -I" + std::string(HOVERLAB_SOURCE_DIR) +
                            " -I" + dir.string() + " ";
  Shell("cc -std=c99" + flags + (dir / "dump.c").string() + " -o " + (dir / "dump").string() + " 2>&1", &status);
  ASSERT_EQ(status, 0) << "generated header does not compile as C99";
  Shell("c++ -std=c++17 -x c++ -fsyntax-only" + flags + (dir / "dump.c").string() + " 2>&1", &status);
  ASSERT_EQ(status, 0) << "generated header does not compile as C++17";
  const auto got = Parse(Shell((dir / "dump").string(), &status));
  ASSERT_EQ(status, 0);

  const json g = json::parse(hoverlab::ReadFile(kFixture));
  const auto& v = g["vehicle"];
  int checked = 0;
  auto expect = [&](const std::string& key, double want) {
    ASSERT_TRUE(got.count(key)) << key;
    EXPECT_EQ(static_cast<float>(got.at(key)), static_cast<float>(want)) << key;  // %.9g round-trips a float
    ++checked;
  };
  for (const auto& [name, c] : g["controllers"].items()) {
    expect(name + ".loop_rate_hz.0", g["loop_rate_hz"]);
    expect(name + ".hover.0", v["hover_thrust_n"]);
    const int M = static_cast<int>(v["thrust_curve"]["thrust_n"][0].size());
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) expect(name + ".allocation." + std::to_string(i * 4 + j), v["allocation"][i][j]);
      expect(name + ".tmin." + std::to_string(i), v["rotor_thrust_min_n"][i]);
      expect(name + ".tmax." + std::to_string(i), v["rotor_thrust_max_n"][i]);
      for (int k = 0; k < M; ++k) {
        expect(name + ".curve_thrust." + std::to_string(i * M + k), v["thrust_curve"]["thrust_n"][i][k]);
        expect(name + ".curve_command." + std::to_string(i * M + k), v["thrust_curve"]["command"][i][k]);
      }
    }
    if (c["type"] == "state_feedback") {
      for (int i = 0; i < 4; ++i) {
        expect(name + ".u_trim." + std::to_string(i), c["u_trim"][i]);
        for (int j = 0; j < 12; ++j) expect(name + ".K." + std::to_string(i * 12 + j), c["K"][i][j]);
        for (int j = 0; j < 2; ++j) expect(name + ".Ki." + std::to_string(i * 2 + j), c["Ki"][i][j]);
      }
      for (int j = 0; j < 2; ++j) expect(name + ".integrator_limit." + std::to_string(j), c["integrator_limit"][j]);
    } else {
      int a = 0;
      for (const auto& [axis, ax] : c["axes"].items()) {
        for (const char* key : {"kp", "ki", "kd", "output_limit", "integrator_limit"})
          expect(name + "." + key + "." + std::to_string(a), ax[key]);
        ++a;
      }
    }
  }
  EXPECT_GT(checked, 300);

  // The sparse form: the masks are the nonzero pattern of the gains.json K and Ki (the
  // fixture has no entry below the drop threshold), and sparsity.json lists the same columns.
  const json sparsity = json::parse(hoverlab::ReadFile((dir / "sparsity.json").string()));
  const auto& lqr = g["controllers"]["lqr"];
  unsigned integral_states = 0;
  for (const auto& name : lqr["integral_outputs"]) integral_states |= 1u << StateIndex(name.get<std::string>());
  EXPECT_EQ(got.at("mask.integral_states.0"), integral_states);
  for (int j = 0; j < 4; ++j) {
    unsigned k = 0, ki = 0;
    std::vector<int> columns;
    for (int i = 0; i < 12; ++i)
      if (lqr["K"][j][i].get<double>() != 0) {
        k |= 1u << i;
        columns.push_back(i);
      }
    for (int m = 0; m < 2; ++m)
      if (lqr["Ki"][j][m].get<double>() != 0) ki |= 1u << m;
    EXPECT_EQ(got.at("mask.K_nonzero." + std::to_string(j)), k) << j;
    EXPECT_EQ(got.at("mask.Ki_nonzero." + std::to_string(j)), ki) << j;
    EXPECT_EQ(sparsity["controllers"]["lqr"]["K_nonzero_columns"][j].get<std::vector<int>>(), columns) << j;
    EXPECT_EQ(sparsity["masks"]["K_nonzero"][j].get<unsigned>(), k) << j;
  }
  EXPECT_TRUE(sparsity["controllers"]["lqr"]["dropped"].empty());
  fs::remove_all(dir);
}

TEST(Codegen, FloatDropsOnlyEntriesBelowTheRelativeThresholdAndBoundsTheOutputChange) {
  json g = json::parse(hoverlab::ReadFile(kFixture));
  g["controllers"]["lqr"]["K"][1][0] = 3e-13;  // row 1's largest is 0.744: below 1e-9 of it
  g["controllers"]["lqr"]["K"][1][3] = 1e-6;   // above: kept
  g["controllers"]["lqr"]["Ki"][0][1] = -1e-12;
  const GainsFile gains = ParseGains("mem.json", g.dump());
  const hl_config cfg = BuildFloatConfig(gains, FindController(gains, "lqr"));
  EXPECT_EQ(cfg.lqr.K[1][0], 0.0f);
  EXPECT_EQ(cfg.lqr.K[1][3], 1e-6f);
  EXPECT_EQ(cfg.lqr.Ki[0][1], 0.0f);
  const auto files = RenderCodegen(gains, Numeric::kFloat);
  const json s = json::parse(files.at("sparsity.json"));
  const auto& c = s["controllers"]["lqr"];
  ASSERT_EQ(c["dropped"].size(), 2u);
  EXPECT_EQ(c["dropped"][0]["name"], "controllers.lqr.Ki[0][1]");  // row by row
  EXPECT_EQ(c["dropped"][1]["name"], "controllers.lqr.K[1][0]");
  const CodegenOptions o;
  EXPECT_DOUBLE_EQ(c["output_change_bound"][1].get<double>(), 3e-13 * o.position_error_range_m);
  EXPECT_DOUBLE_EQ(c["output_change_bound"][0].get<double>(), 1e-12 * FindController(gains, "lqr").integrator_limit[1]);
  EXPECT_EQ(c["K_nonzero_columns"][1].get<std::vector<int>>(), (std::vector<int>{1, 3, 4, 6, 9}));
  const std::string& header = files.at("hoverlab_gains.h");
  EXPECT_NE(header.find("set to 0: controllers.lqr.K[1][0] = 2.9999999999999998e-13"), std::string::npos);
  EXPECT_NE(header.find("#define HLG_K_NONZERO_1 0x25au"), std::string::npos);  // columns 1, 3, 4, 6, 9
  // With the threshold off, nothing is dropped.
  CodegenOptions keep;
  keep.structural_zero_relative = 0;
  EXPECT_EQ(BuildFloatConfig(gains, FindController(gains, "lqr"), keep).lqr.K[1][0], 3e-13f);
}

// "state_feedback_predictor" with per-rotor lags: the float config carries the predictor as
// gains.json states it (K_thrust per rotor, no shared lag); the q15 and q31 headers carry the LQR
// with its predictor tables (nothing "Not generated"), every entry within half an LSB and every
// accumulator bound within its limit; a decay outside [0, 1) is refused on parsing.
TEST(Codegen, PredictorControllerWithPerRotorLagsRunsInFloatAndFixedPoint) {
  json g = hl_test::FixtureWithPredictor(false);
  const GainsFile gains = ParseGains("mem.json", g.dump());
  const ControllerGains& c = FindController(gains, "lqr");
  EXPECT_TRUE(c.predictor);
  EXPECT_EQ(c.type, "state_feedback");
  const hl_config cfg = BuildFloatConfig(gains, c);
  EXPECT_EQ(cfg.lqr.predictor, 1);
  EXPECT_EQ(cfg.lqr.previous_command, 1);
  EXPECT_EQ(cfg.lqr.shared_lag, 0);
  EXPECT_EQ(cfg.lqr.lag_decay[1], static_cast<float>(c.rotor_lag_decay[1]));
  EXPECT_EQ(cfg.lqr.K_thrust[2][1], static_cast<float>(c.K_rotor_thrust[2][1]));
  EXPECT_EQ(cfg.lqr.K_previous[3][3], 0.04f);
  EXPECT_EQ(cfg.lqr.K_previous[3][1], static_cast<float>(-0.004));
  const std::string header = RenderCodegen(gains, Numeric::kFloat).at("hoverlab_gains.h");
  EXPECT_NE(header.find("#define HLG_PREDICTOR_MODE 1"), std::string::npos);
  for (Numeric numeric : {Numeric::kQ15, Numeric::kQ31}) {
    const auto files = RenderCodegen(gains, numeric);
    const std::string& q = files.at("hoverlab_gains.h");
    EXPECT_EQ(q.find("Not generated"), std::string::npos);
    EXPECT_NE(q.find("hlg_lqr_config"), std::string::npos);
    EXPECT_NE(q.find("#define HLG_PREDICTOR_MODE 1"), std::string::npos);
    const json report = json::parse(files.at("quantization.json"));
    std::set<std::string> tables;
    for (const auto& t : report["controllers"]["lqr"]["tables"]) {
      tables.insert(t["table"].get<std::string>());
      EXPECT_LE(t["max_error_lsb"].get<double>(), 0.5) << t["table"];
      if (t.contains("accumulator_bound"))
        EXPECT_LE(t["accumulator_bound"].get<double>(), t["accumulator_limit"].get<double>()) << t["table"];
    }
    for (const char* name : {"controllers.lqr.predictor.K_lag", "controllers.lqr.predictor.K_previous",
                             "controllers.lqr.predictor.lag"})
      EXPECT_EQ(tables.count(name), 1u) << name;
  }
  const FixedBuild b = BuildFixedConfig(gains, c, 15);
  EXPECT_EQ(b.config.lqr.predictor, 1);
  EXPECT_EQ(b.config.lqr.shared_lag, 0);
  // Rotor 2's decay in lag_frac bits, to the nearest integer.
  EXPECT_EQ(b.config.lqr.lag_decay[2], std::lround(std::ldexp(c.rotor_lag_decay[2], b.config.lqr.lag_frac)));
  // A previous-command gain so large that its table would need fewer than 2 fractional bits (the
  // firmware adds the two predictor sums in one word) is refused naming the entry.
  json huge = g;
  huge["controllers"]["lqr"]["predictor"]["K_previous_command"][2][2] = 2e4;
  const GainsFile huge_gains = ParseGains("mem.json", huge.dump());
  try {
    BuildFixedConfig(huge_gains, FindController(huge_gains, "lqr"), 15);
    FAIL() << "expected InputError";
  } catch (const hoverlab::InputError& e) {
    EXPECT_EQ(e.key(), "controllers.lqr.predictor.K_previous_command[2][2]");
    EXPECT_NE(std::string(e.what()).find("fixed-point predictor"), std::string::npos) << e.what();
  }
  g["controllers"]["lqr"]["predictor"]["rotor_lag_decay"][0] = 1.0;
  try {
    ParseGains("mem.json", g.dump());
    FAIL() << "expected InputError";
  } catch (const hoverlab::InputError& e) {
    EXPECT_EQ(e.key(), "controllers.lqr.predictor.rotor_lag_decay[0]");
  }
}

// One time constant for every rotor: the lag runs on the four virtual inputs, K_lagged =
// K_rotor_thrust allocation (here D, diagonal up to the rounding of effectiveness allocation = I),
// its off-diagonal rounding residue dropped as structural zeros (listed in sparsity.json) and the
// masks in the header; in fixed point the lag table holds a and 1 - a per lag state.
TEST(Codegen, SharedLagRunsTheProductOfThrustGainsAndAllocationOnFourLaggedInputs) {
  const GainsFile gains = ParseGains("mem.json", hl_test::FixtureWithPredictor(true).dump());
  const ControllerGains& c = FindController(gains, "lqr");
  const hl_config cfg = BuildFloatConfig(gains, c);
  ASSERT_EQ(cfg.lqr.shared_lag, 1);
  const double d[4] = {0.45, 2.4, 2.3, 1.0};
  for (int j = 0; j < 4; ++j)
    for (int m = 0; m < 4; ++m) {
      double product = 0;
      for (int i = 0; i < gains.rotor_count; ++i) product += c.K_rotor_thrust[j][i] * gains.allocation[i][m];
      EXPECT_NEAR(product, j == m ? d[j] : 0.0, 1e-9) << j << " " << m;
      EXPECT_EQ(cfg.lqr.K_lagged[j][m], std::fabs(product) <= 1e-9 * d[j] ? 0.0f : static_cast<float>(product)) << j << m;
    }
  const auto files = RenderCodegen(gains, Numeric::kFloat);
  const std::string& h = files.at("hoverlab_gains.h");
  EXPECT_NE(h.find("#define HLG_PREDICTOR_MODE 2"), std::string::npos);
  EXPECT_NE(h.find("#define HLG_KL_NONZERO_1 0x002u"), std::string::npos);
  EXPECT_NE(h.find("#define HLG_KP_NONZERO_1 0x00fu"), std::string::npos);  // off-diagonal K_previous kept
  for (int bits : {15, 31}) {
    const FixedBuild b = BuildFixedConfig(gains, c, bits);
    const hl_qlqr_config& l = b.config.lqr;
    ASSERT_EQ(l.shared_lag, 1);
    for (int t = 0; t < 4; ++t) {
      EXPECT_EQ(l.lag_decay[t], std::lround(std::ldexp(c.rotor_lag_decay[0], l.lag_frac))) << bits;
      // 1 - a as 2^frac - q(a): unit DC gain, still within half an LSB of 1 - a.
      EXPECT_EQ(l.lag_input[t][t], (int64_t{1} << l.lag_frac) - l.lag_decay[t]) << bits;
      EXPECT_LE(std::fabs(l.lag_input[t][t] - std::ldexp(1.0 - c.rotor_lag_decay[0], l.lag_frac)), 0.5) << bits;
      for (int j = 0; j < 4; ++j)
        if (j != t) EXPECT_EQ(l.lag_input[t][j], 0);
    }
    EXPECT_EQ(b.structure.predictor_mode, kPredictorModeShared);
    EXPECT_TRUE(hl_qconfig_guarantees(&b.config) & HL_QG_PREDICTOR_LAG_BOUNDED) << bits;
    EXPECT_EQ(b.structure.lag_nonzero[2], 0x4u);
  }
}

TEST(Codegen, FixedPointStructureIsTheQuantisedNonzeroPattern) {
  json g = json::parse(hoverlab::ReadFile(kFixture));
  g["controllers"]["lqr"]["K"][3][0] = 1e-9;  // quantises to 0 in Q15 (below min_significant)
  const GainsFile gains = ParseGains("mem.json", g.dump());
  const FixedBuild b = BuildFixedConfig(gains, FindController(gains, "lqr"), 15);
  EXPECT_EQ(b.config.lqr.K[3][0], 0);
  EXPECT_EQ(b.structure.k_nonzero[3], (1u << 8) | (1u << 11));
  ASSERT_EQ(b.structure.dropped.size(), 1u);
  EXPECT_EQ(b.structure.dropped[0].name, "controllers.lqr.K[3][0]");
  EXPECT_DOUBLE_EQ(b.structure.output_change_bound[3], 1e-9 * CodegenOptions{}.position_error_range_m);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 12; ++i)
      EXPECT_EQ(b.config.lqr.K[j][i] != 0, ((b.structure.k_nonzero[j] >> i) & 1u) != 0) << j << " " << i;
}

TEST(Codegen, HeaderStructEqualsTheRuntimeConfigTheSilRuns) {
  // The header is printed from BuildFloatConfig; compile it and compare bytes.
  const fs::path dir = TempDir("struct");
  WriteCodegen(kFixture, Numeric::kQ15, dir.string());
  std::ofstream(dir / "bytes.c") << R"(#include <stdio.h>
#include "hoverlab_gains.h"
int main(void) { const unsigned char* p = (const unsigned char*)&hlg_lqr_config; size_t i;
  for (i = 0; i < sizeof hlg_lqr_config; ++i) printf("%02x", p[i]); return 0; })";
  int status = 0;
  Shell("cc -std=c99 -I" + std::string(HOVERLAB_SOURCE_DIR) + " -I" + dir.string() + " " + (dir / "bytes.c").string() +
          " -o " + (dir / "bytes").string(),
      &status);
  ASSERT_EQ(status, 0);
  const std::string hex = Shell((dir / "bytes").string(), &status);
  const GainsFile g = LoadGains(kFixture);
  const FixedBuild b = BuildFixedConfig(g, FindController(g, "lqr"), 15);
  // Compare field by field through the bytes (padding is zero in both: static storage / value-initialised).
  std::string want;
  const auto* p = reinterpret_cast<const unsigned char*>(&b.config);
  char two[3];
  for (size_t i = 0; i < sizeof b.config; ++i) {
    std::snprintf(two, sizeof two, "%02x", p[i]);
    want += two;
  }
  EXPECT_EQ(hex, want);
  fs::remove_all(dir);
}

TEST(Codegen, SameInputGivesByteIdenticalOutput) {
  for (Numeric n : {Numeric::kFloat, Numeric::kQ15, Numeric::kQ31}) {
    const fs::path a = TempDir(std::string("det_a_") + NumericName(n)), b = TempDir(std::string("det_b_") + NumericName(n));
    WriteCodegen(kFixture, n, a.string());
    WriteCodegen(kFixture, n, b.string());
    for (const auto& entry : fs::directory_iterator(a)) {
      const std::string name = entry.path().filename().string();
      EXPECT_EQ(hoverlab::ReadFile(entry.path().string()), hoverlab::ReadFile((b / name).string())) << name;
    }
    const std::string header = hoverlab::ReadFile((a / "hoverlab_gains.h").string());
    EXPECT_NE(header.find(hoverlab::Sha256Hex(hoverlab::ReadFile(kFixture))), std::string::npos) << "provenance";
    EXPECT_NE(header.find("airframe_sha256: 0000000000000000"), std::string::npos);
    // hoverlab_gains.h, sparsity.json, the .hoverlab-output marker (+ quantization.json)
    EXPECT_EQ(std::distance(fs::directory_iterator(a), fs::directory_iterator{}), n == Numeric::kFloat ? 3 : 4);
    fs::remove_all(a);
    fs::remove_all(b);
  }
}

TEST(Codegen, FixedPointEntriesWithinHalfLsbAndAccumulatorsProvenWithinRange) {
  const GainsFile g = LoadGains(kFixture);
  for (int bits : {15, 31}) {
    for (const ControllerGains& c : g.controllers) {
      const FixedBuild b = BuildFixedConfig(g, c, bits);
      ASSERT_FALSE(b.tables.empty());
      for (const QuantizedTable& t : b.tables) {
        EXPECT_LE(t.max_coefficient, t.coefficient_limit) << t.name;
        if (t.accumulator_limit > 0) EXPECT_LE(t.accumulator_bound, t.accumulator_limit) << t.name;
        for (const QuantizedEntry& e : t.entries) {
          EXPECT_LE(e.error_lsb, 0.5) << e.name;
          const double lsb = std::ldexp(1.0, -t.frac);
          // represented value differs from the physical one by at most half an LSB in table units
          if (e.value != 0) EXPECT_LE(std::fabs(e.represented - e.value) / std::fabs(e.value),
                                      0.5 * lsb / std::fabs(e.normalised) * (1 + 1e-4)) << e.name;  // commands: LSB 1/(2^B - 1)
        }
      }
    }
    // The side file carries the same numbers.
    const auto files = RenderCodegen(g, bits == 15 ? Numeric::kQ15 : Numeric::kQ31);
    const json report = json::parse(files.at("quantization.json"));
    for (const auto& [name, c] : report["controllers"].items())
      for (const auto& t : c["tables"]) EXPECT_LE(t["max_error_lsb"].get<double>(), 0.5) << t["table"];
    EXPECT_EQ(report["airframe_sha256"], g.airframe_sha256);
  }
}

// Helpers for the refusals: mutate the fixture, expect InputError naming the key, nothing written.
void ExpectRefused(const std::function<void(json&)>& mutate, Numeric numeric, const std::string& key,
                   const CodegenOptions& options = {}) {
  json g = json::parse(hoverlab::ReadFile(kFixture));
  mutate(g);
  const fs::path dir = TempDir("refuse");
  const fs::path in = dir / "gains.json";
  std::ofstream(in) << g.dump(1);
  const fs::path out = dir / "out";
  try {
    WriteCodegen(in.string(), numeric, out.string(), options);
    ADD_FAILURE() << "accepted; expected a refusal naming " << key;
  } catch (const hoverlab::InputError& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(out)) << "something was written";
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename(), "gains.json") << "leftover " << entry.path();
  fs::remove_all(dir);
}

TEST(Codegen, RefusesInfiniteGain) {
  // JSON has no Inf; 1e999 overflows the parser's double to Inf.
  json g = json::parse(hoverlab::ReadFile(kFixture));
  std::string text = g.dump(1);
  const std::string needle = "\"kp\": 3.28";
  text.replace(text.find(needle), needle.size(), "\"kp\": 1e999");
  const fs::path dir = TempDir("inf");
  std::ofstream(dir / "gains.json") << text;
  try {
    WriteCodegen((dir / "gains.json").string(), Numeric::kFloat, (dir / "out").string());
    ADD_FAILURE() << "accepted an infinite gain";
  } catch (const hoverlab::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("controllers.pd.axes.pitch.kp"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir / "out"));
  fs::remove_all(dir);
}

TEST(Codegen, RefusesNanWrittenAsString) {
  ExpectRefused([](json& g) { g["controllers"]["lqr"]["K"][1][6] = "NaN"; }, Numeric::kFloat, "controllers.lqr.K[1][6]");
}

TEST(Codegen, RefusesGainTooLargeForQ15) {
  ExpectRefused([](json& g) { g["controllers"]["lqr"]["K"][3][8] = 5e6; }, Numeric::kQ15, "controllers.lqr.K[3][8]");
}

TEST(Codegen, Q31AcceptsWhatQ15CannotRepresentPrecisely) {
  json g = json::parse(hoverlab::ReadFile(kFixture));
  g["controllers"]["lqr"]["K"][3][8] = 40.0;  // large but representable in both
  const GainsFile gains = ParseGains("mem.json", g.dump());
  EXPECT_NO_THROW(BuildFixedConfig(gains, FindController(gains, "lqr"), 31));
  EXPECT_NO_THROW(BuildFixedConfig(gains, FindController(gains, "lqr"), 15));
}

TEST(Codegen, RefusesSignificantGainThatRoundsToZero) {
  CodegenOptions strict;
  strict.min_significant = 1e-9;
  ExpectRefused([](json& g) { g["controllers"]["lqr"]["K"][0][5] = 1e-6; }, Numeric::kQ15, "controllers.lqr.K[0][5]",
                strict);
}

TEST(Codegen, RefusesOutputLimitBeyondWhatTheRotorsProduce) {
  ExpectRefused([](json& g) { g["controllers"]["pid"]["axes"]["roll"]["output_limit"] = 500.0; }, Numeric::kQ15,
                "controllers.pid.axes.roll.output_limit");
}

TEST(Codegen, RefusesNonIncreasingThrustCurveAndNegativeCollective) {
  ExpectRefused([](json& g) { g["vehicle"]["thrust_curve"]["thrust_n"][2][3] = 0.1; }, Numeric::kFloat,
                "vehicle.thrust_curve.thrust_n[2][3]");
  ExpectRefused([](json& g) { g["vehicle"]["allocation"][1][0] = -0.25; }, Numeric::kFloat, "vehicle.allocation[1][0]");
}

TEST(Codegen, RefusesWrongDimensionsAndUnknownNames) {
  ExpectRefused([](json& g) { g["controllers"]["lqr"]["K"][2].erase(0); }, Numeric::kFloat, "controllers.lqr.K[2]");
  ExpectRefused([](json& g) { g["controllers"]["pd"]["axes"]["roll"]["rate"] = "omega"; }, Numeric::kFloat,
                "controllers.pd.axes.roll.rate");
  ExpectRefused([](json& g) { g["format"] = "hoverlab-gains-0"; }, Numeric::kFloat, "format");
}

TEST(Codegen, ExistingOutputIsLeftAloneOnRefusal) {
  const fs::path dir = TempDir("keep");
  WriteCodegen(kFixture, Numeric::kQ15, (dir / "out").string());
  const std::string before = hoverlab::ReadFile((dir / "out" / "hoverlab_gains.h").string());
  json g = json::parse(hoverlab::ReadFile(kFixture));
  g["controllers"]["lqr"]["K"][3][8] = 5e6;
  std::ofstream(dir / "bad.json") << g.dump();
  EXPECT_THROW(WriteCodegen((dir / "bad.json").string(), Numeric::kQ15, (dir / "out").string()), hoverlab::InputError);
  EXPECT_EQ(hoverlab::ReadFile((dir / "out" / "hoverlab_gains.h").string()), before);
  fs::remove_all(dir);
}

}  // namespace
