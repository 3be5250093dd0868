#include "cli/matrix_problem.h"

#include <charconv>
#include <complex>
#include <cstddef>
#include <string>
#include <system_error>

#include "common/errors.h"

namespace hoverlab::cli {
namespace {

using Eigen::MatrixXd;
using nlohmann::json;

int LineOfOffset(const std::string& text, std::size_t offset) {
  int line = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) line += text[i] == '\n' ? 1 : 0;
  return line;
}

MatrixXd ReadMatrix(const json& problem, const std::string& key, const std::string& file,
                    const std::string& prefix) {
  const std::string path = prefix + key;
  const auto it = problem.find(key);
  if (it == problem.end()) throw InputError(file, 0, path, "missing matrix");
  const json& rows = *it;
  if (!rows.is_array() || rows.empty()) {
    throw InputError(file, 0, path, "must be a non-empty array of rows");
  }
  const std::size_t cols = rows[0].is_array() ? rows[0].size() : 0;
  if (cols == 0) throw InputError(file, 0, path, "rows must be non-empty arrays of numbers");
  MatrixXd M(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(cols));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const json& row = rows[i];
    if (!row.is_array() || row.size() != cols) {
      throw InputError(file, 0, path + "[" + std::to_string(i) + "]",
                       "expected a row of " + std::to_string(cols) + " numbers");
    }
    for (std::size_t j = 0; j < cols; ++j) {
      if (!row[j].is_number()) {
        throw InputError(file, 0, path + "[" + std::to_string(i) + "][" + std::to_string(j) + "]",
                         "expected a number");
      }
      M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = row[j].get<double>();
    }
  }
  return M;
}

std::optional<MatrixXd> ReadOptionalMatrix(const json& problem, const std::string& key,
                                           const std::string& file, const std::string& prefix) {
  if (!problem.contains(key) || problem.at(key).is_null()) return std::nullopt;
  return ReadMatrix(problem, key, file, prefix);
}

Eigen::VectorXcd ReadPoles(const json& problem, const std::string& file,
                           const std::string& prefix) {
  const std::string path = prefix + "poles";
  const auto it = problem.find("poles");
  if (it == problem.end() || !it->is_array()) {
    throw InputError(file, 0, path, "missing array of poles");
  }
  Eigen::VectorXcd poles(static_cast<Eigen::Index>(it->size()));
  for (std::size_t i = 0; i < it->size(); ++i) {
    const json& p = (*it)[i];
    const std::string here = path + "[" + std::to_string(i) + "]";
    if (p.is_number()) {
      poles(static_cast<Eigen::Index>(i)) = p.get<double>();
    } else if (p.is_object() && p.contains("re") && p["re"].is_number() &&
               (!p.contains("im") || p["im"].is_number())) {
      poles(static_cast<Eigen::Index>(i)) =
          std::complex<double>(p["re"].get<double>(), p.value("im", 0.0));
    } else {
      throw InputError(file, 0, here, "expected a number or {\"re\": x, \"im\": y}");
    }
  }
  return poles;
}

// Where a JSON text fails: json::parse reports a number too large for a
// double (1e999) as out_of_range without its position; the SAX pass gives it.
class FailurePosition : public nlohmann::json_sax<json> {
 public:
  std::size_t byte = 0;
  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override { return true; }
  bool key(string_t&) override { return true; }
  bool end_object() override { return true; }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception&) override {
    byte = position;
    return false;
  }
};


// ReadPlainMatrixProblems: a recursive-descent reader of the plain layout, straight into Eigen.
// Every method returns false at the first thing outside that layout; nothing is reported (the
// full reader does that).
class PlainReader {
 public:
  explicit PlainReader(std::string_view text) : p_(text.data()), end_(text.data() + text.size()) {}

  bool AtEnd() {
    SkipSpace();
    return p_ == end_;
  }
  bool Consume(char c) {
    SkipSpace();
    if (p_ == end_ || *p_ != c) return false;
    ++p_;
    return true;
  }
  bool Peek(char c) {
    SkipSpace();
    return p_ != end_ && *p_ == c;
  }
  // A key without escapes, and the colon after it.
  bool Key(std::string_view& key) {
    if (!Consume('"')) return false;
    const char* start = p_;
    while (p_ != end_ && *p_ != '"') {
      if (*p_ == '\\' || static_cast<unsigned char>(*p_) < 0x20) return false;
      ++p_;
    }
    if (p_ == end_) return false;
    key = std::string_view(start, static_cast<std::size_t>(p_ - start));
    ++p_;
    return Consume(':');
  }
  bool Null() {
    SkipSpace();
    if (end_ - p_ < 4 || std::string_view(p_, 4) != "null") return false;
    p_ += 4;
    return true;
  }
  // A JSON number (RFC 8259 grammar), correctly rounded as nlohmann::json's strtod is; an integer
  // literal is read as nlohmann reads it (an integer converted to double, so "-0" is +0). Beyond
  // double range: false.
  //
  // from_chars finds the token's end; only what it accepts beyond the grammar is checked here,
  // so the fraction and exponent digits are scanned once: "inf", "nan", ".5" (no digit first),
  // "01" (a leading zero), "1." and "1.e5" (no digit after the point). Where it stops before an
  // exponent without digits ("1e", "1e+"), the 'e' it leaves makes the caller's next token fail.
  bool Number(double& value) {
    SkipSpace();
    const std::from_chars_result r = std::from_chars(p_, end_, value);
    if (r.ec != std::errc()) return false;
    const char* q = p_ + (*p_ == '-' ? 1 : 0);
    if (q == r.ptr || !IsDigit(*q)) return false;
    if (*q == '0') {
      ++q;
      if (q != r.ptr && IsDigit(*q)) return false;
    } else {
      while (q != r.ptr && IsDigit(*q)) ++q;
    }
    const bool integer = q == r.ptr;
    if (!integer && *q == '.' && (q + 1 == r.ptr || !IsDigit(q[1]))) return false;
    if (integer && value == 0.0) value = 0.0;  // nlohmann: the integer 0, whatever its sign
    p_ = r.ptr;
    return true;
  }
  // [[x, ...], ...]: rows of one length, at least one row of at least one number.
  bool Matrix(Eigen::MatrixXd& m) {
    if (!Consume('[')) return false;
    values_.clear();
    Eigen::Index rows = 0, cols = -1;
    do {
      if (!Consume('[')) return false;
      Eigen::Index count = 0;
      do {
        double v;
        if (!Number(v)) return false;
        values_.push_back(v);
        ++count;
      } while (Consume(','));
      if (!Consume(']') || (cols >= 0 && count != cols)) return false;
      cols = count;
      ++rows;
    } while (Consume(','));
    if (!Consume(']')) return false;
    m = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(values_.data(),
                                                                                                 rows, cols);
    return true;
  }
  // [x or {"re": x, "im": y} (im optional), ...], possibly empty.
  bool Poles(Eigen::VectorXcd& poles) {
    if (!Consume('[')) return false;
    std::vector<std::complex<double>> list;
    if (!Consume(']')) {
      do {
        double re = 0, im = 0;
        if (Peek('{')) {
          if (!Pole(re, im)) return false;
        } else if (!Number(re)) {
          return false;
        }
        list.emplace_back(re, im);
      } while (Consume(','));
      if (!Consume(']')) return false;
    }
    poles = Eigen::Map<const Eigen::VectorXcd>(list.data(), static_cast<Eigen::Index>(list.size()));
    return true;
  }

 private:
  static bool IsDigit(char c) { return c >= '0' && c <= '9'; }
  // Most calls stop at once, at a character above ' '.
  void SkipSpace() {
    while (p_ != end_ && static_cast<unsigned char>(*p_) <= ' ' &&
           (*p_ == ' ' || *p_ == '\n' || *p_ == '\r' || *p_ == '\t')) {
      ++p_;
    }
  }
  bool Pole(double& re, double& im) {
    Consume('{');
    bool have_re = false, have_im = false;
    do {
      std::string_view key;
      if (!Key(key)) return false;
      bool& seen = key == "re" ? have_re : have_im;
      if ((key != "re" && key != "im") || seen || !Number(key == "re" ? re : im)) return false;
      seen = true;
    } while (Consume(','));
    return have_re && Consume('}');
  }

  const char* p_;
  const char* end_;
  std::vector<double> values_;
};

// One problem object with exactly the keys `command` reads, each once.
bool ReadPlainProblem(PlainReader& in, MatrixCommand command, MatrixProblem& p) {
  if (!in.Consume('{')) return false;
  const bool place = command == MatrixCommand::kPlace;
  unsigned seen = 0;
  const auto once = [&seen](unsigned bit) { return (seen & bit) == 0 && ((seen |= bit), true); };
  do {
    std::string_view key;
    if (!in.Key(key)) return false;
    bool ok = false;
    if (key == "A") {
      ok = once(1u) && in.Matrix(p.A);
    } else if (key == "B") {
      ok = once(2u) && in.Matrix(p.B);
    } else if (place && key == "poles") {
      ok = once(4u) && in.Poles(p.poles);
    } else if (!place && key == "Q") {
      ok = once(4u) && in.Matrix(p.Q);
    } else if (!place && key == "R") {
      ok = once(8u) && in.Matrix(p.R);
    } else if (!place && (key == "S" || key == "E")) {
      std::optional<Eigen::MatrixXd>& m = key == "S" ? p.S : p.E;
      ok = once(key == "S" ? 16u : 32u);
      if (ok && !in.Null()) {
        m.emplace();
        ok = in.Matrix(*m);
      }
    }
    if (!ok) return false;
  } while (in.Consume(','));
  const unsigned required = place ? 7u : 15u;
  return (seen & required) == required && in.Consume('}');
}

}  // namespace

json ParseMatrixInput(const std::string& text, const std::string& file) {
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(file, LineOfOffset(text, e.byte), "", std::string("not valid JSON: ") + e.what());
  } catch (const json::out_of_range& e) {
    // A literal beyond double range (1e999): nlohmann reports it as out_of_range 406.
    FailurePosition where;
    json::sax_parse(text, &where);
    throw InputError(file, LineOfOffset(text, where.byte), "",
                     std::string("a number does not fit a double (magnitude above 1.8e308: not finite in double "
                                 "precision): ") + e.what());
  }
}

MatrixProblem ReadMatrixProblem(MatrixCommand command, const json& problem, const std::string& file,
                                const std::string& prefix) {
  MatrixProblem p;
  p.A = ReadMatrix(problem, "A", file, prefix);
  p.B = ReadMatrix(problem, "B", file, prefix);
  if (command == MatrixCommand::kPlace) {
    p.poles = ReadPoles(problem, file, prefix);
    return p;
  }
  p.Q = ReadMatrix(problem, "Q", file, prefix);
  p.R = ReadMatrix(problem, "R", file, prefix);
  p.S = ReadOptionalMatrix(problem, "S", file, prefix);
  p.E = ReadOptionalMatrix(problem, "E", file, prefix);
  return p;
}

std::optional<std::vector<MatrixProblem>> ReadPlainMatrixProblems(MatrixCommand command, std::string_view text,
                                                                  bool& is_array) {
  PlainReader in(text);
  std::vector<MatrixProblem> problems;
  is_array = in.Peek('[');
  if (is_array) {
    in.Consume('[');
    if (!in.Consume(']')) {
      do {
        if (!ReadPlainProblem(in, command, problems.emplace_back())) return std::nullopt;
      } while (in.Consume(','));
      if (!in.Consume(']')) return std::nullopt;
    }
  } else if (!ReadPlainProblem(in, command, problems.emplace_back())) {
    return std::nullopt;
  }
  if (!in.AtEnd()) return std::nullopt;
  return problems;
}

}  // namespace hoverlab::cli
