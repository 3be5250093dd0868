// The streaming writer of the matrix commands against nlohmann::json's dump
// of the same values: the same text where both print the shortest digits,
// the same parsed values always.
#include "cli/json_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

namespace hoverlab::cli {
namespace {

using nlohmann::json;

std::string Written(double value) {
  std::string out;
  AppendJsonNumber(out, value);
  return out;
}

TEST(JsonWriter, NumbersInNlohmannsNotation) {
  // Values on each side of each of nlohmann's notation limits (fixed up to
  // 1e15, "0.000..." down to 1e-5), whole numbers, signs and zeros.
  const std::vector<double> values = {0.0,     -0.0,    1.0,      -2.0,     0.5,      123.25,
                                      1e15,    1e16,    1.5e15,   123456789012345.0,
                                      1e-4,    1e-5,    1.25e-5,  0.000123, 1e-300,   5e-324,
                                      1e300,   -1.7976931348623157e308, 3.0e-7,   42.0,
                                      0.1,     1.0 / 3.0, 2.0 / 3.0, 100.0, 1e21, 12345.678};
  for (const double v : values) {
    EXPECT_EQ(Written(v), json(v).dump()) << v;
  }
  EXPECT_EQ(Written(std::numeric_limits<double>::quiet_NaN()), "null");
  EXPECT_EQ(Written(std::numeric_limits<double>::infinity()), "null");
}

TEST(JsonWriter, RandomDoublesParseBackToTheSameValue) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> exponent(-320, 308);
  std::normal_distribution<double> mantissa;
  int same_text = 0;
  const int count = 20000;
  for (int i = 0; i < count; ++i) {
    const double v = mantissa(rng) * std::pow(10.0, exponent(rng));
    if (!std::isfinite(v)) continue;
    const std::string ours = Written(v);
    ASSERT_EQ(json::parse(ours).get<double>(), v) << ours;
    same_text += ours == json(v).dump() ? 1 : 0;
  }
  // grisu2 is shortest in all but rare cases: the texts agree nearly always.
  EXPECT_GT(same_text, count * 99 / 100);
}

// One document through both writers.
json Reference() {
  return json{{"K", {{1.5, -2.0}, {0.0, 3e-7}}},
              {"balanced", false},
              {"closed_loop_eigenvalues", {{{"im", 0.5}, {"re", -1.0}}, {{"im", -0.5}, {"re", -1.0}}}},
              {"diagnostics", {"method: \"doubling\"\tok\n", std::string("ctl\x01")}},
              {"empty", json::array()},
              {"iterations", 3},
              {"method", "doubling"}};
}

void WriteReference(JsonWriter& w) {
  Eigen::MatrixXd K(2, 2);
  K << 1.5, -2.0, 0.0, 3e-7;
  Eigen::VectorXcd ev(2);
  ev << std::complex<double>(-1.0, 0.5), std::complex<double>(-1.0, -0.5);
  w.BeginObject();
  w.Key("K");
  w.Rows(K);
  w.Key("balanced");
  w.Bool(false);
  w.Key("closed_loop_eigenvalues");
  w.ComplexList(ev);
  w.Key("diagnostics");
  w.Strings({"method: \"doubling\"\tok\n", std::string("ctl\x01")});
  w.Key("empty");
  w.Numbers(Eigen::VectorXd());
  w.Key("iterations");
  w.Integer(3);
  w.Key("method");
  w.String("doubling");
  w.EndObject();
}

TEST(JsonWriter, DocumentsAsNlohmannDumpsThemCompactAndIndented) {
  for (const int indent : {-1, 2, 4}) {
    std::string text;
    JsonWriter w(text, indent);
    w.BeginArray();
    WriteReference(w);
    WriteReference(w);
    w.EndArray();
    const json reference = json::array({Reference(), Reference()});
    EXPECT_EQ(text, reference.dump(indent)) << "indent " << indent;
  }
}

}  // namespace
}  // namespace hoverlab::cli
