#include "cli/json_writer.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <system_error>

namespace hoverlab::cli {

namespace {

// Room WriteJsonNumber needs at `out`: its fixed-size copies reach 33 bytes
// past it; the text itself is at most 24 ("-1.2345678901234567e-308").
constexpr std::size_t kJsonNumberRoom = 40;

// Writes the finite `value` at `out` in nlohmann's notation and returns the
// end of the text. The digits come from std::to_chars' shortest scientific
// form [-]d[.ddd]e(+|-)XX[X], whose exponent already has nlohmann's layout
// (a sign, at least two digits); fixed notation moves the point. The copies
// have fixed sizes (bytes past the digits are overwritten or left beyond the
// returned end), so they compile to a few moves instead of loops.
char* WriteJsonNumber(char* out, double value) {
  char sci[40] = {};
  const char* const end = std::to_chars(sci, sci + 32, value, std::chars_format::scientific).ptr;
  const bool negative = sci[0] == '-';
  const char* const digits = sci + (negative ? 1 : 0);
  // The exponent's sign is 3 or 4 characters before the end.
  const bool three_digit_exponent = end[-4] == '+' || end[-4] == '-';
  const char* const e = end - (three_digit_exponent ? 5 : 4);
  const int magnitude =
      (three_digit_exponent ? (end[-3] - '0') * 100 : 0) + (end[-2] - '0') * 10 + (end[-1] - '0');
  const int exponent = e[1] == '-' ? -magnitude : magnitude;
  // digits[0], then digits[2] .. e when there is a point: len <= 17.
  const int len = e - digits == 1 ? 1 : static_cast<int>(e - digits) - 1;
  // value = 0.ddd x 10^n, n the position of the decimal point (nlohmann's
  // format_buffer with its limits -4 < n <= 15).
  const int n = exponent + 1;
  constexpr int kMinExp = -4, kMaxExp = 15;
  if (n <= kMinExp || n > kMaxExp) {
    std::memcpy(out, sci, 24);
    return out + (end - sci);
  }
  out[0] = '-';  // overwritten below unless negative
  char* const p = out + (negative ? 1 : 0);
  if (n > 0) {
    // All digits first, then the point at n (whole numbers: zeros to n, ".0").
    p[0] = digits[0];
    std::memcpy(p + 1, digits + 2, 16);
    if (len <= n) {
      std::memset(p + len, '0', 16);
      std::memcpy(p + n, ".0", 2);
      return p + n + 2;
    }
    std::memcpy(p + n + 1, digits + 1 + n, 16);
    p[n] = '.';
    return p + len + 1;
  }
  // "0." and -n zeros (at most 3), then the digits.
  std::memcpy(p, "0.000", 5);
  char* const q = p + 2 - n;
  q[0] = digits[0];
  std::memcpy(q + 1, digits + 2, 16);
  return q + len;
}

}  // namespace

void AppendJsonNumber(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  // Written in place at the end of `out`, then cut to its length.
  const std::size_t size = out.size();
  out.resize(size + kJsonNumberRoom);
  char* const end = WriteJsonNumber(out.data() + size, value);
  out.resize(static_cast<std::size_t>(end - out.data()));
}

void JsonWriter::NewLine() {
  out_ += '\n';
  out_.append(static_cast<std::size_t>(indent_) * has_element_.size(), ' ');
}

void JsonWriter::BeforeValue() {
  if (after_key_) {
    after_key_ = false;
    return;
  }
  if (has_element_.empty()) return;
  if (has_element_.back()) out_ += ',';
  has_element_.back() = true;
  if (indent_ >= 0) NewLine();
}

void JsonWriter::Open(char bracket) {
  BeforeValue();
  out_ += bracket;
  has_element_.push_back(false);
}

void JsonWriter::Close(char bracket) {
  const bool had = has_element_.back();
  has_element_.pop_back();
  if (had && indent_ >= 0) NewLine();
  out_ += bracket;
}

void JsonWriter::Key(std::string_view key) {
  BeforeValue();
  AppendEscaped(key);
  out_ += indent_ >= 0 ? ": " : ":";
  after_key_ = true;
}

void JsonWriter::Number(double value) {
  BeforeValue();
  AppendJsonNumber(out_, value);
}

void JsonWriter::Integer(long long value) {
  BeforeValue();
  out_ += std::to_string(value);
}

void JsonWriter::Bool(bool value) {
  BeforeValue();
  out_ += value ? "true" : "false";
}

void JsonWriter::String(std::string_view value) {
  BeforeValue();
  AppendEscaped(value);
}

void JsonWriter::AppendEscaped(std::string_view value) {
  out_ += '"';
  // Runs of characters that need no escape are appended whole.
  std::size_t run = 0;
  for (std::size_t i = 0; i < value.size(); ++i) {
    const char c = value[i];
    if (static_cast<unsigned char>(c) >= 0x20 && c != '"' && c != '\\') continue;
    out_.append(value.data() + run, i - run);
    run = i + 1;
    switch (c) {
      case '"': out_ += "\\\""; break;
      case '\\': out_ += "\\\\"; break;
      case '\b': out_ += "\\b"; break;
      case '\f': out_ += "\\f"; break;
      case '\n': out_ += "\\n"; break;
      case '\r': out_ += "\\r"; break;
      case '\t': out_ += "\\t"; break;
      default: {
        char escaped[8];
        std::snprintf(escaped, sizeof escaped, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
        out_ += escaped;
      }
    }
  }
  out_.append(value.data() + run, value.size() - run);
  out_ += '"';
}

void JsonWriter::Rows(const Eigen::MatrixXd& m) {
  // A square matrix's entry below the diagonal whose bits equal its mirror's above (a
  // symmetric X: 66 of 144 numbers at n = 12) copies the text written for that one instead of
  // formatting the same double again.
  const bool square = m.rows() == m.cols();
  if (square) upper_text_.assign(static_cast<std::size_t>(m.size()), {0, 0});
  BeginArray();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    BeginArray();
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      const double value = m(r, c);
      BeforeValue();
      if (square && c < r && std::memcmp(&value, &m(c, r), sizeof value) == 0) {
        const auto [offset, length] = upper_text_[static_cast<std::size_t>(c + r * m.rows())];
        out_.append(out_, offset, length);
        continue;
      }
      const std::size_t start = out_.size();
      AppendJsonNumber(out_, value);
      if (square && c > r) upper_text_[static_cast<std::size_t>(r + c * m.rows())] = {start, out_.size() - start};
    }
    EndArray();
  }
  EndArray();
}

void JsonWriter::Numbers(const Eigen::VectorXd& v) {
  BeginArray();
  for (Eigen::Index k = 0; k < v.size(); ++k) Number(v(k));
  EndArray();
}

void JsonWriter::Strings(const std::vector<std::string>& v) {
  BeginArray();
  for (const std::string& s : v) String(s);
  EndArray();
}

void JsonWriter::ComplexList(const Eigen::VectorXcd& v) {
  // The second of a complex-conjugate pair (the real part's bits the same, the imaginary part's
  // negated, both finite) copies the text of the element before it, with the sign of "im"
  // turned.
  const auto same_bits = [](double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; };
  std::size_t im_at = 0, im_length = 0, re_at = 0, re_length = 0;
  BeginArray();
  for (Eigen::Index k = 0; k < v.size(); ++k) {
    const double im = v(k).imag(), re = v(k).real();
    const bool conjugate = k > 0 && std::isfinite(im) && std::isfinite(re) && same_bits(re, v(k - 1).real()) &&
                           same_bits(im, -v(k - 1).imag());
    BeginObject();
    Key("im");
    BeforeValue();
    const std::size_t im_start = out_.size();
    if (!conjugate) {
      AppendJsonNumber(out_, im);
    } else if (out_[im_at] == '-') {
      out_.append(out_, im_at + 1, im_length - 1);
    } else {
      out_ += '-';
      out_.append(out_, im_at, im_length);
    }
    im_at = im_start;
    im_length = out_.size() - im_start;
    Key("re");
    BeforeValue();
    const std::size_t re_start = out_.size();
    if (conjugate) {
      out_.append(out_, re_at, re_length);
    } else {
      AppendJsonNumber(out_, re);
    }
    re_at = re_start;
    re_length = out_.size() - re_start;
    EndObject();
  }
  EndArray();
}

}  // namespace hoverlab::cli
