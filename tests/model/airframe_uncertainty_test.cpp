// [uncertainty] of the airframe file: what it accepts (table, inline table,
// bare number, "inertia" for all three axes) and one test per refused
// input, each naming the file, the line and the dotted key.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "common/errors.h"
#include "model/airframe_loader.h"

namespace hoverlab::model {
namespace {

std::string F450Text() {
  std::ifstream in(std::string(HOVERLAB_SOURCE_DIR) + "/airframes/dji-f450.toml");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

int LineCount(const std::string& text) {
  int lines = 0;
  for (char c : text) lines += c == '\n' ? 1 : 0;
  return lines;
}

const std::optional<StatedUncertainty>& Entry(const Airframe& a, UncertainParameter p) {
  return a.uncertainty[static_cast<std::size_t>(p)];
}

struct Refusal {
  std::string key;
  int line = 0;
  std::string message;
};

Refusal Refuse(const std::string& appended) {
  try {
    ParseAirframe(F450Text() + appended, "f450.toml");
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "f450.toml");
    return {e.key(), e.line(), e.what()};
  }
  ADD_FAILURE() << "expected an InputError for:\n" << appended;
  return {};
}

TEST(AirframeUncertainty, NoTableStatesNothing) {
  const Airframe a = ParseAirframe(F450Text(), "f450.toml");
  for (const auto& entry : a.uncertainty) EXPECT_FALSE(entry.has_value());
}

TEST(AirframeUncertainty, TablesInlineTablesAndBareNumbersAreRead) {
  const std::string base = F450Text();
  const int first = LineCount(base) + 1;
  const Airframe a = ParseAirframe(base +
                                       "[uncertainty.thrust_coefficient]\n"
                                       "rel_std = 0.0125\n"
                                       "source = \"stand \\\"A\\\", sweep.csv\"\n"
                                       "[uncertainty]\n"
                                       "mass = 0.004\n"
                                       "inertia_y = { rel_std = 0.03, source = \"bifilar\" }\n"
                                       "motor_time_constant = 0\n",
                                   "f450.toml");
  const auto& kt = Entry(a, UncertainParameter::kThrustCoefficient);
  ASSERT_TRUE(kt);
  EXPECT_EQ(kt->rel_std, 0.0125);
  EXPECT_EQ(kt->source, "stand \"A\", sweep.csv");
  EXPECT_EQ(kt->line, first);
  ASSERT_TRUE(Entry(a, UncertainParameter::kMass));
  EXPECT_EQ(Entry(a, UncertainParameter::kMass)->rel_std, 0.004);
  EXPECT_EQ(Entry(a, UncertainParameter::kMass)->source, "");
  ASSERT_TRUE(Entry(a, UncertainParameter::kInertiaY));
  EXPECT_EQ(Entry(a, UncertainParameter::kInertiaY)->source, "bifilar");
  EXPECT_FALSE(Entry(a, UncertainParameter::kInertiaX));
  EXPECT_FALSE(Entry(a, UncertainParameter::kDragCoefficient));
  ASSERT_TRUE(Entry(a, UncertainParameter::kMotorTimeConstant));
  EXPECT_EQ(Entry(a, UncertainParameter::kMotorTimeConstant)->rel_std, 0.0) << "0: known exactly";
}

TEST(AirframeUncertainty, InertiaStandsForAllThreeAxes) {
  const Airframe a = ParseAirframe(F450Text() + "[uncertainty]\ninertia = { rel_std = 0.3, source = \"CAD\" }\n",
                                   "f450.toml");
  for (auto p : {UncertainParameter::kInertiaX, UncertainParameter::kInertiaY, UncertainParameter::kInertiaZ}) {
    ASSERT_TRUE(Entry(a, p));
    EXPECT_EQ(Entry(a, p)->rel_std, 0.3);
    EXPECT_EQ(Entry(a, p)->source, "CAD");
  }
}

TEST(AirframeUncertainty, OutOfRangeValuesAreRefusedWithFileLineAndKey) {
  const int line = LineCount(F450Text()) + 2;
  for (const char* value : {"-0.01", "0.30001", "1.5", "nan", "inf", "-inf"}) {
    const Refusal r = Refuse(std::string("[uncertainty]\nmass = ") + value + "\n");
    EXPECT_EQ(r.key, "uncertainty.mass") << value << ": " << r.message;
    EXPECT_EQ(r.line, line) << value;
  }
  const Refusal r = Refuse("[uncertainty.drag_coefficient]\nrel_std = 2\n");
  EXPECT_EQ(r.key, "uncertainty.drag_coefficient.rel_std") << r.message;
  EXPECT_EQ(r.line, line);
  EXPECT_NE(r.message.find("from 0 to 0.3"), std::string::npos) << r.message;
}

TEST(AirframeUncertainty, UnknownKeysWrongTypesAndDoubleInertiaAreRefused) {
  const int line = LineCount(F450Text()) + 2;
  Refusal r = Refuse("[uncertainty]\nmas = 0.01\n");
  EXPECT_EQ(r.key, "uncertainty.mas");
  EXPECT_EQ(r.line, line);
  EXPECT_NE(r.message.find("accepted here: "), std::string::npos) << r.message;
  r = Refuse("[uncertainty.mass]\nrel_std = 0.01\nsigma = 0.01\n");
  EXPECT_EQ(r.key, "uncertainty.mass.sigma");
  r = Refuse("[uncertainty.mass]\nsource = \"scale\"\n");
  EXPECT_EQ(r.key, "uncertainty.mass.rel_std") << "rel_std is required: " << r.message;
  r = Refuse("[uncertainty.mass]\nrel_std = \"2 %\"\n");
  EXPECT_EQ(r.key, "uncertainty.mass.rel_std");
  r = Refuse("[uncertainty.mass]\nrel_std = 0.01\nsource = 3\n");
  EXPECT_EQ(r.key, "uncertainty.mass.source");
  try {
    ParseAirframe("uncertainty = 0.05\n" + F450Text(), "f450.toml");
    ADD_FAILURE() << "a bare number for [uncertainty]";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "uncertainty") << e.what();
    EXPECT_EQ(e.line(), 1);
  }
  r = Refuse("[uncertainty]\ninertia_x = 0.01\ninertia = 0.02\n");
  EXPECT_EQ(r.key, "uncertainty.inertia");
  EXPECT_EQ(r.line, line + 1);
  EXPECT_NE(r.message.find("inertia_x"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace hoverlab::model
