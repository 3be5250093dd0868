#include "cli/json_writer.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <system_error>

namespace hoverlab::cli {

void AppendJsonNumber(std::string& out, double value) {
  if (!std::isfinite(value)) {
    out += "null";
    return;
  }
  // The shortest round-trip digits, in scientific form [-]d.ddde[+-]X, then
  // rearranged into `text` and appended once.
  char buffer[40];
  const char* const end = std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::scientific).ptr;
  char text[48];
  char* t = text;
  const char* p = buffer;
  if (*p == '-') *t++ = *p++;
  const char* const e = std::find(p, end, 'e');
  int exponent = 0;
  std::from_chars(e + 1 + (e[1] == '+' ? 1 : 0), end, exponent);
  // The digits without the point: p[0], then p[2] .. e (at most 17).
  char digits[24];
  int len = 0;
  digits[len++] = p[0];
  for (const char* q = p + 2; q < e; ++q) digits[len++] = *q;
  // value = 0.digits x 10^n, n the position of the decimal point (nlohmann's
  // format_buffer with its limits -4 < n <= 15).
  const int n = exponent + 1;
  constexpr int kMinExp = -4, kMaxExp = 15;
  const auto copy = [&t](const char* from, int count) {
    for (int i = 0; i < count; ++i) *t++ = from[i];
  };
  const auto zeros = [&t](int count) {
    for (int i = 0; i < count; ++i) *t++ = '0';
  };
  if (len <= n && n <= kMaxExp) {
    copy(digits, len);
    zeros(n - len);
    copy(".0", 2);
  } else if (0 < n && n <= kMaxExp) {
    copy(digits, n);
    *t++ = '.';
    copy(digits + n, len - n);
  } else if (kMinExp < n && n <= 0) {
    copy("0.", 2);
    zeros(-n);
    copy(digits, len);
  } else {
    *t++ = digits[0];
    if (len > 1) {
      *t++ = '.';
      copy(digits + 1, len - 1);
    }
    // nlohmann's exponent: 'e', a sign, at least two digits.
    *t++ = 'e';
    *t++ = exponent < 0 ? '-' : '+';
    const int magnitude = std::abs(exponent);
    if (magnitude < 10) *t++ = '0';
    t = std::to_chars(t, text + sizeof text, magnitude).ptr;
  }
  out.append(text, static_cast<std::size_t>(t - text));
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
  for (const char c : value) {
    switch (c) {
      case '"': out_ += "\\\""; break;
      case '\\': out_ += "\\\\"; break;
      case '\b': out_ += "\\b"; break;
      case '\f': out_ += "\\f"; break;
      case '\n': out_ += "\\n"; break;
      case '\r': out_ += "\\r"; break;
      case '\t': out_ += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char escaped[8];
          std::snprintf(escaped, sizeof escaped, "\\u%04x", static_cast<unsigned>(c));
          out_ += escaped;
        } else {
          out_ += c;
        }
    }
  }
  out_ += '"';
}

void JsonWriter::Rows(const Eigen::MatrixXd& m) {
  BeginArray();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    BeginArray();
    for (Eigen::Index c = 0; c < m.cols(); ++c) Number(m(r, c));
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
  BeginArray();
  for (Eigen::Index k = 0; k < v.size(); ++k) {
    BeginObject();
    Key("im");
    Number(v(k).imag());
    Key("re");
    Number(v(k).real());
    EndObject();
  }
  EndArray();
}

}  // namespace hoverlab::cli
