// The streaming writer of the matrix commands against nlohmann::json's dump
// of the same values: the same text where both print the shortest digits,
// the same parsed values always.
#include "cli/json_writer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdlib>
#include <cstring>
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

// The reference for the text, written for clarity, not speed: to_chars'
// scientific digits, reparsed and laid out case by case in nlohmann's notation.
std::string ReferenceText(double value) {
  if (!std::isfinite(value)) return "null";
  char buffer[40];
  const char* const end = std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::scientific).ptr;
  std::string text;
  const char* p = buffer;
  if (*p == '-') text += *p++;
  const char* const e = std::find(p, end, 'e');
  int exponent = 0;
  std::from_chars(e + 1 + (e[1] == '+' ? 1 : 0), end, exponent);
  const std::string digits = std::string(1, p[0]) + std::string(p + 2 < e ? p + 2 : e, e);
  const int len = static_cast<int>(digits.size());
  const int n = exponent + 1;
  if (len <= n && n <= 15) {
    text += digits + std::string(static_cast<std::size_t>(n - len), '0') + ".0";
  } else if (0 < n && n <= 15) {
    text += digits.substr(0, static_cast<std::size_t>(n)) + "." + digits.substr(static_cast<std::size_t>(n));
  } else if (-4 < n && n <= 0) {
    text += "0." + std::string(static_cast<std::size_t>(-n), '0') + digits;
  } else {
    text += digits.substr(0, 1);
    if (len > 1) text += "." + digits.substr(1);
    const int magnitude = std::abs(exponent);
    text += std::string("e") + (exponent < 0 ? "-" : "+") + (magnitude < 10 ? "0" : "") + std::to_string(magnitude);
  }
  return text;
}

// The same text as the reference, and it parses back to the same bits.
void ExpectSameTextAndValue(double v) {
  const std::string ours = Written(v);
  ASSERT_EQ(ours, ReferenceText(v)) << std::hexfloat << v;
  double back = 0;
  const std::from_chars_result r = std::from_chars(ours.data(), ours.data() + ours.size(), back);
  ASSERT_EQ(r.ptr, ours.data() + ours.size()) << ours;
  ASSERT_EQ(std::memcmp(&back, &v, sizeof v), 0) << ours;
}

TEST(JsonWriter, NumbersAtTheLimitsAsTheReferenceWritesThem) {
  const std::vector<double> values = {1e-320, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308, 0.0, 0.1,
                                      100.0, 1e15, 1e16, 999999999999999.9, 1e-5, 1e-4, 9.999999999999999e-5,
                                      123456789012345678.0, 123456789012345.0, 1.5e15, 0.000123, 3e-7, 1e21, 1e100,
                                      1.0 / 3.0, 12345.678, 9007199254740993.0, 4.35e-10};
  for (const double v : values) {
    ExpectSameTextAndValue(v);
    ExpectSameTextAndValue(-v);
  }
  EXPECT_EQ(Written(-0.0), "-0.0");
  EXPECT_EQ(Written(1e-320), "1e-320");
  EXPECT_EQ(Written(1e15), "1e+15");
  EXPECT_EQ(Written(123456789012345.0), "123456789012345.0");
  EXPECT_EQ(Written(1e-4), "0.0001");
  EXPECT_EQ(Written(1e-5), "1e-05");
  EXPECT_EQ(Written(-1.7976931348623157e308), "-1.7976931348623157e+308");
}

TEST(JsonWriter, RandomBitPatternsAsTheReferenceWritesThem) {
  // Every finite double is as likely as its bit pattern (most have large
  // exponents), plus doubles spread over the fixed notation and its limits,
  // and whole numbers there.
  std::mt19937_64 rng(20261218);
  std::uniform_int_distribution<int> exponent(-7, 18);
  std::uniform_real_distribution<double> mantissa(1.0, 10.0);
  for (int i = 0; i < 100000; ++i) {
    const std::uint64_t bits = rng();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    if (std::isfinite(v)) ExpectSameTextAndValue(v);
    const double spread = mantissa(rng) * std::pow(10.0, exponent(rng));
    ExpectSameTextAndValue(spread);
    ExpectSameTextAndValue(-std::round(spread));
  }
}

// One document through both writers.
json Reference() {
  return json{{"K", {{1.5, -2.0}, {0.0, 3e-7}}},
              {"balanced", false},
              {"closed_loop_eigenvalues", {{{"im", 0.5}, {"re", -1.0}}, {{"im", -0.5}, {"re", -1.0}}}},
              {"diagnostics", {"method: \"doubling\"\tok\n", std::string("ctl\x01"), "\\path\\ \u00fc\x1f\b\f\r", ""}},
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
  w.Strings({"method: \"doubling\"\tok\n", std::string("ctl\x01"), "\\path\\ \u00fc\x1f\b\f\r", ""});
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

// Rows copies the text of an entry above the diagonal for its mirror below only where the two
// doubles have the same bits: a symmetric matrix, one whose mirrors differ in the last bit, a
// signed zero against a zero, a NaN pair, and non-square ones all read as nlohmann writes them.
TEST(JsonWriter, RowsOfSymmetricAndNearlySymmetricMatricesAsNlohmannDumpsThem) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd symmetric(5, 5);
  for (Eigen::Index j = 0; j < 5; ++j) {
    for (Eigen::Index i = j; i < 5; ++i) symmetric(i, j) = symmetric(j, i) = normal(rng) * std::pow(10.0, i - 2.0 * j);
  }
  Eigen::MatrixXd nearly = symmetric;
  nearly(3, 1) = std::nextafter(nearly(1, 3), 1e300);
  nearly(0, 4) = 0.0;
  nearly(4, 0) = -0.0;
  nearly(2, 0) = nearly(0, 2) = std::numeric_limits<double>::quiet_NaN();
  for (const Eigen::MatrixXd& m :
       {symmetric, nearly, Eigen::MatrixXd(Eigen::MatrixXd::Ones(2, 3)), Eigen::MatrixXd(symmetric.leftCols(4))}) {
    for (const int indent : {-1, 2}) {
      std::string text;
      JsonWriter w(text, indent);
      w.BeginArray();
      w.Rows(m);
      w.Rows(m.transpose());
      w.EndArray();
      json reference = json::array();
      for (const Eigen::MatrixXd& part : {m, Eigen::MatrixXd(m.transpose())}) {
        json rows = json::array();
        for (Eigen::Index r = 0; r < part.rows(); ++r) {
          json row = json::array();
          for (Eigen::Index c = 0; c < part.cols(); ++c) row.push_back(part(r, c));
          rows.push_back(row);
        }
        reference.push_back(rows);
      }
      EXPECT_EQ(text, reference.dump(indent)) << m;
    }
  }
}

// ComplexList copies a conjugate's text from the element before it only when the real part's
// bits are the same and the imaginary part's are negated: pairs, a run of alternating signs,
// real repeated eigenvalues (+0 and +0 are not conjugate, +0 and -0 are), NaN and infinity.
TEST(JsonWriter, ComplexListsAsNlohmannDumpsThem) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const std::vector<std::complex<double>> values = {
      {-1.0, 0.5}, {-1.0, -0.5}, {-1.0, 0.5}, {-1.0, -0.5}, {-2.0, 0.0}, {-2.0, 0.0}, {-2.0, -0.0},
      {0.25, -3e-7}, {0.25, 3e-7}, {nan, 1.0}, {nan, -1.0}, {1.0, nan}, {1.0, -nan}, {1.0, nan}, {inf, 2.0},
      {inf, -2.0}, {-1.0, 1e300}, {-1.0, -1e300}, {3.0, 1.0 / 3.0}, {3.0, -1.0 / 3.0 + 1e-17}};
  Eigen::VectorXcd v(static_cast<Eigen::Index>(values.size()));
  json reference = json::array();
  for (std::size_t k = 0; k < values.size(); ++k) {
    v(static_cast<Eigen::Index>(k)) = values[k];
    reference.push_back({{"im", values[k].imag()}, {"re", values[k].real()}});
  }
  for (const int indent : {-1, 2}) {
    std::string text;
    JsonWriter w(text, indent);
    w.ComplexList(v);
    EXPECT_EQ(text, reference.dump(indent));
  }
}

}  // namespace
}  // namespace hoverlab::cli
