#include "cli/matrix_problem.h"

#include <complex>
#include <cstddef>
#include <string>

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

}  // namespace hoverlab::cli
