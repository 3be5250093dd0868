// libFuzzer target for the matrix JSON reader of `hoverlab care|dare|lqr|
// dlqr|place`: any input either parses or throws InputError, for each of the
// five commands, and every matrix read has the dimensions of its rows. Tiny
// problems (at most 4 states and 3 inputs) also go through their solver, which
// may refuse them with InputError or NumericalError; larger ones are only
// read, so a run stays fast. Any other exception, a crash or a sanitizer
// report is a bug.
//
// Differentially: whenever the plain-layout reader (ReadPlainMatrixProblems) accepts an input, the
// full reader must accept it too and read the same matrices, bit for bit.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "cli/matrix_problem.h"
#include "design/place.h"
#include "design/riccati.h"
#include "common/errors.h"

namespace {

using hoverlab::cli::MatrixCommand;
using hoverlab::cli::MatrixProblem;

bool Tiny(const MatrixProblem& p) {
  const auto small = [](const Eigen::MatrixXd& m) { return m.rows() <= 4 && m.cols() <= 4; };
  return small(p.A) && small(p.B) && small(p.Q) && small(p.R) && (!p.S || small(*p.S)) && (!p.E || small(*p.E)) &&
         p.poles.size() <= 4;
}

void Solve(MatrixCommand command, const MatrixProblem& p) {
  switch (command) {
    case MatrixCommand::kCare: hoverlab::design::ContinuousRiccati(p.A, p.B, p.Q, p.R, p.S, p.E); break;
    case MatrixCommand::kDare: hoverlab::design::DiscreteRiccati(p.A, p.B, p.Q, p.R, p.S, p.E); break;
    case MatrixCommand::kLqr: hoverlab::design::LinearQuadraticRegulator(p.A, p.B, p.Q, p.R, p.S, p.E); break;
    case MatrixCommand::kDlqr:
      hoverlab::design::DiscreteLinearQuadraticRegulator(p.A, p.B, p.Q, p.R, p.S, p.E);
      break;
    case MatrixCommand::kPlace: hoverlab::design::PlacePoles(p.A, p.B, p.poles); break;
  }
}

void OneProblem(MatrixCommand command, const nlohmann::json& problem, const std::string& prefix) {
  try {
    const MatrixProblem p = hoverlab::cli::ReadMatrixProblem(command, problem, "fuzz.json", prefix);
    if (p.A.size() == 0 || p.B.size() == 0) __builtin_trap();  // the reader refuses empty matrices
    if (Tiny(p)) Solve(command, p);
  } catch (const hoverlab::InputError&) {
  } catch (const hoverlab::NumericalError&) {
  }
}

bool Same(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(a.size())) == 0);
}
bool Same(const std::optional<Eigen::MatrixXd>& a, const std::optional<Eigen::MatrixXd>& b) {
  return a.has_value() == b.has_value() && (!a || Same(*a, *b));
}
bool Same(const MatrixProblem& a, const MatrixProblem& b) {
  const size_t poles = static_cast<size_t>(a.poles.size());
  return Same(a.A, b.A) && Same(a.B, b.B) && Same(a.Q, b.Q) && Same(a.R, b.R) && Same(a.S, b.S) &&
         Same(a.E, b.E) && a.poles.size() == b.poles.size() &&
         (poles == 0 || std::memcmp(a.poles.data(), b.poles.data(), sizeof(std::complex<double>) * poles) == 0);
}

// The plain reader's problems, if any, against the full reader's (which then must not throw).
void CompareReaders(MatrixCommand command, const std::string& text) {
  bool is_array = false;
  const std::optional<std::vector<MatrixProblem>> plain =
      hoverlab::cli::ReadPlainMatrixProblems(command, text, is_array);
  if (!plain) return;
  const nlohmann::json input = hoverlab::cli::ParseMatrixInput(text, "fuzz.json");
  if (input.is_array() != is_array) __builtin_trap();
  if (!is_array) {
    if (plain->size() != 1 || !Same((*plain)[0], hoverlab::cli::ReadMatrixProblem(command, input, "fuzz.json", "")))
      __builtin_trap();
    return;
  }
  if (plain->size() != input.size()) __builtin_trap();
  for (size_t i = 0; i < input.size(); ++i) {
    if (!Same((*plain)[i], hoverlab::cli::ReadMatrixProblem(command, input[i], "fuzz.json", "[i].")))
      __builtin_trap();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (MatrixCommand command : {MatrixCommand::kCare, MatrixCommand::kPlace}) CompareReaders(command, text);
  nlohmann::json input;
  try {
    input = hoverlab::cli::ParseMatrixInput(text, "fuzz.json");
  } catch (const hoverlab::InputError&) {
    return 0;  // not JSON: the expected outcome for most mutations
  }
  for (MatrixCommand command : {MatrixCommand::kCare, MatrixCommand::kDare, MatrixCommand::kLqr,
                                MatrixCommand::kDlqr, MatrixCommand::kPlace}) {
    if (!input.is_array()) {
      if (input.is_object()) OneProblem(command, input, "");
      continue;
    }
    for (size_t i = 0; i < input.size() && i < 8; ++i)
      if (input[i].is_object()) OneProblem(command, input[i], "[" + std::to_string(i) + "].");
  }
  return 0;
}
