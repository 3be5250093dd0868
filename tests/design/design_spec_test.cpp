#include "design/design_spec.h"
#include "design/tune_spec.h"

#include <gtest/gtest.h>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

TEST(ParseDesignSpec, EmptySpecMeansAllDefaults) {
  const DesignSpec s = ParseDesignSpec("", "empty.toml");
  EXPECT_FALSE(s.loop_rate_hz.has_value());
  EXPECT_TRUE(s.pd.empty());
  EXPECT_FALSE(s.lqr.loops.has_value());
}

TEST(ParseDesignSpec, ReadsEverySection) {
  const DesignSpec s = ParseDesignSpec(R"(
loop_rate_hz = 400
computation_delay_samples = 0
[pd.roll]
damping_ratio = 0.8
natural_frequency_rad_s = 9
[pid.z]
natural_frequency_rad_s = 4
extra_pole_rad_s = 1.5
derivative_filter_rad_s = 40
[lqr]
loops = "full_hover"
integral_outputs = ["z", "yaw", "x"]
input_fraction = 0.4
[lqr.max_deviation]
roll = 0.1
z = 0.3
[lqr.max_input]
tau_z = 0.05
[lqr.max_integral]
z = 0.2
)", "spec.toml");
  EXPECT_EQ(*s.loop_rate_hz, 400);
  EXPECT_EQ(*s.computation_delay_samples, 0);
  EXPECT_EQ(*s.pd.at("roll").damping_ratio, 0.8);
  EXPECT_EQ(*s.pd.at("roll").natural_frequency_rad_s, 9);
  EXPECT_EQ(*s.pid.at("z").extra_pole_rad_s, 1.5);
  EXPECT_EQ(*s.lqr.loops, LqrLoops::kFullHover);
  EXPECT_EQ(s.lqr.integral_outputs->size(), 3u);
  EXPECT_EQ(s.lqr.max_deviation.at("roll"), 0.1);
  EXPECT_EQ(s.lqr.max_input.at("tau_z"), 0.05);
  EXPECT_EQ(s.lqr.max_integral.at("z"), 0.2);
  EXPECT_EQ(*s.lqr.input_fraction, 0.4);
}

void ExpectInputError(const std::string& text, int line, const std::string& key) {
  try {
    ParseDesignSpec(text, "bad.toml");
    FAIL() << "expected InputError for " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "bad.toml");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
  }
}

TEST(ParseDesignSpec, UnknownKeysNameFileLineAndKey) {
  ExpectInputError("loop_rate_hz = 500\nloop_rate = 400\n", 2, "loop_rate");
  ExpectInputError("[pd.roll]\ndamping_ratio = 0.7\nomega = 3\n", 3, "pd.roll.omega");
  ExpectInputError("[pd.roll]\nextra_pole_rad_s = 3\n", 2, "pd.roll.extra_pole_rad_s");
  ExpectInputError("[pd.elevator]\ndamping_ratio = 0.7\n", 1, "pd.elevator");
  ExpectInputError("[lqr.max_deviation]\nroll = 0.1\nalpha = 2\n", 3, "lqr.max_deviation.alpha");
  ExpectInputError("[lqr]\nweights = 1\n", 2, "lqr.weights");
}

TEST(ParseDesignSpec, BadValuesNameTheKey) {
  ExpectInputError("loop_rate_hz = -5\n", 1, "loop_rate_hz");
  ExpectInputError("loop_rate_hz = \"fast\"\n", 1, "loop_rate_hz");
  ExpectInputError("computation_delay_samples = 2\n", 1, "computation_delay_samples");
  ExpectInputError("[pid.yaw]\n\ndamping_ratio = 1.2\n", 3, "pid.yaw.damping_ratio");
  ExpectInputError("[lqr]\nloops = \"everything\"\n", 2, "lqr.loops");
  ExpectInputError("[lqr]\nintegral_outputs = [\"z\", \"altitude\"]\n", 2, "lqr.integral_outputs");
  ExpectInputError("[lqr]\ninput_fraction = 1.5\n", 2, "lqr.input_fraction");
  ExpectInputError("[lqr.max_input]\nthrust = 0\n", 2, "lqr.max_input.thrust");
}

TEST(ParseDesignSpec, SyntaxErrorNamesTheLine) {
  ExpectInputError("loop_rate_hz = 500\n[pd\n", 2, "");
}

// A no-break space (U+00A0) where TOML expects whitespace reaches undefined behaviour inside
// toml++ 3.3 (found by tests/design/fuzz/spec_fuzz.cpp): both spec readers refuse non-ASCII
// text with the file and line before parsing, as the airframe and scenario readers do.
TEST(ParseSpecs, NonAsciiTextIsRefusedWithFileAndLine) {
  const std::string text = "# design\nloop_rate_hz\xc2\xa0= 500\n";
  for (const bool tune : {false, true}) {
    try {
      if (tune) {
        (void)ParseTuneSpec(text, "nbsp.toml");
      } else {
        (void)ParseDesignSpec(text, "nbsp.toml");
      }
      ADD_FAILURE() << "accepted a no-break space";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "nbsp.toml");
      EXPECT_EQ(e.line(), 2);
      EXPECT_NE(std::string(e.what()).find("non-ASCII"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace hoverlab::design
