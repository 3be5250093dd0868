// hoverlab care|dare|lqr|dlqr|place FILE|-: the design math on the user's own matrices.
//
// Input (FILE, or stdin for "-"): one JSON object or an array of them.
//   care, dare, lqr, dlqr: {"A", "B", "Q", "R", "S"?, "E"?}
//   place:                 {"A", "B", "poles": [number or {"re", "im"}, ...]}
// Matrices are arrays of rows. Output (stdout): the same shape, one result
// per problem in order, each carrying "hoverlab_version":
//   {"X", "K", "closed_loop_eigenvalues": [{"re", "im"}], "residual", "rcond",
//    "iterations", "method", "balanced", "unique_positive_semidefinite",
//    "diagnostics": [...]}   (design/riccati.h, RiccatiResult)
//   {"K", "achieved_poles", "method", "conditioning", "diagnostics"}   (place)
// A single bad object is an error (exit 2, the message names the matrix and
// the property). In an array, a failed problem becomes
// {"error", "failure", "diagnostics"} and the others still run; the exit
// status is then 2. lqr/dlqr are care/dare plus a check that the cost
// [Q S; S' R] is positive semidefinite.
// Sizes: care/dare/lqr/dlqr take at most 300 states and 300 inputs
// (design::kRiccatiMaxStates), place at most 50 states
// (design::kPlacementMaxStates); a bigger problem fails with "too_large" and
// the limit, before any arithmetic. A number that does not fit a double
// (1e999) is bad input with its line.
#include <complex>
#include <filesystem>
#include <iostream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "cli/commands.h"
#include "cli/json_matrix.h"
#include "cli/matrix_problem.h"
#include "design/place.h"
#include "design/riccati.h"
#include "common/errors.h"
#include "common/file_io.h"

namespace hoverlab::cli {
namespace {

using Eigen::MatrixXd;
using nlohmann::json;

struct Source {
  std::string name;  // file name for messages ("<stdin>" for "-")
  std::string text;
};

Source ReadSource(const std::string& path) {
  if (path == "-") {
    std::ostringstream buffer;
    buffer << std::cin.rdbuf();
    return {"<stdin>", buffer.str()};
  }
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw InputError(path, 0, "", "is a directory, not a JSON problem file");
  }
  return {path, ReadFile(path)};
}

json ComplexList(const Eigen::VectorXcd& v) {
  json out = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    out.push_back({{"re", v(i).real()}, {"im", v(i).imag()}});
  }
  return out;
}

// The result object of one problem (the layout in the comment at the top).
json Solve(MatrixCommand command, const MatrixProblem& p) {
  json out;
  out["hoverlab_version"] = Version();
  if (command == MatrixCommand::kPlace) {
    const design::PlacementResult r = design::PlacePoles(p.A, p.B, p.poles);
    out["K"] = Rows(r.K);
    out["achieved_poles"] = ComplexList(r.achieved_poles);
    out["method"] = r.method;
    out["conditioning"] = r.conditioning;
    out["diagnostics"] = r.diagnostics;
    return out;
  }
  design::RiccatiResult r;
  switch (command) {
    case MatrixCommand::kCare: r = design::ContinuousRiccati(p.A, p.B, p.Q, p.R, p.S, p.E); break;
    case MatrixCommand::kDare: r = design::DiscreteRiccati(p.A, p.B, p.Q, p.R, p.S, p.E); break;
    case MatrixCommand::kLqr: r = design::LinearQuadraticRegulator(p.A, p.B, p.Q, p.R, p.S, p.E); break;
    case MatrixCommand::kDlqr:
      r = design::DiscreteLinearQuadraticRegulator(p.A, p.B, p.Q, p.R, p.S, p.E);
      break;
    case MatrixCommand::kPlace: break;
  }
  out["X"] = Rows(r.X);
  out["K"] = Rows(r.K);
  out["closed_loop_eigenvalues"] = ComplexList(r.closed_loop_eigenvalues);
  out["residual"] = r.residual;
  out["rcond"] = r.rcond;
  out["iterations"] = r.iterations;
  out["method"] = design::ToString(r.method);
  out["balanced"] = r.balanced;
  out["unique_positive_semidefinite"] = r.unique_positive_semidefinite;
  out["diagnostics"] = r.diagnostics;
  return out;
}

// The matrices of one problem read from its JSON object, then solved.
json SolveOne(MatrixCommand command, const json& problem, const std::string& file,
              const std::string& prefix) {
  if (!problem.is_object()) {
    throw InputError(file, 0, prefix.empty() ? "" : prefix.substr(0, prefix.size() - 1),
                     "expected a JSON object with the matrices");
  }
  return Solve(command, ReadMatrixProblem(command, problem, file, prefix));
}

// An array of problems: each solved by solve(i); a failed one becomes its error object and the
// others still run (exit status 2).
template <class SolveIth>
int SolveEach(std::size_t count, const std::string& file, json& output, SolveIth solve) {
  int status = 0;
  output = json::array();
  for (std::size_t i = 0; i < count; ++i) {
    try {
      output.push_back(solve(i));
    } catch (const NumericalError& e) {
      output.push_back({{"hoverlab_version", Version()},
                        {"error", e.what()},
                        {"failure", e.failure()},
                        {"diagnostics", json::array({"problem " + std::to_string(i) + ": " +
                                                     e.subject() + " " + e.failure()})}});
      std::cerr << "hoverlab: error: " << file << ": problem " << i << ": " << e.what() << "\n";
      status = 2;
    } catch (const InputError& e) {
      output.push_back({{"hoverlab_version", Version()},
                        {"error", e.what()},
                        {"failure", "bad_input"},
                        {"diagnostics", json::array({"key " + e.key()})}});
      std::cerr << "hoverlab: error: " << e.what() << "\n";
      status = 2;
    }
  }
  return status;
}

int Run(MatrixCommand command, const std::string& path, bool compact) {
  const Source source = ReadSource(path);
  const int indent = compact ? -1 : 2;
  // The plain layout a program writes is read straight into Eigen; anything else goes through
  // the JSON document, whose reader names what is wrong (cli/matrix_problem.h).
  bool is_array = false;
  if (const auto plain = ReadPlainMatrixProblems(command, source.text, is_array)) {
    if (!is_array) {
      std::cout << Solve(command, plain->front()).dump(indent) << "\n";
      return 0;
    }
    json output;
    const int status = SolveEach(plain->size(), source.name, output,
                                 [&](std::size_t i) { return Solve(command, (*plain)[i]); });
    std::cout << output.dump(indent) << "\n";
    return status;
  }
  const json input = ParseMatrixInput(source.text, source.name);
  if (!input.is_array()) {
    // A single problem: errors propagate to main() (exit 2 with the message).
    std::cout << SolveOne(command, input, source.name, "").dump(indent) << "\n";
    return 0;
  }
  json output;
  const int status = SolveEach(input.size(), source.name, output, [&](std::size_t i) {
    return SolveOne(command, input[i], source.name, "[" + std::to_string(i) + "].");
  });
  std::cout << output.dump(indent) << "\n";
  return status;
}

void Register(CLI::App& app, int& status, const std::string& name, const std::string& help,
              MatrixCommand command) {
  auto* sub = app.add_subcommand(name, help);
  auto path = std::make_shared<std::string>();
  auto compact = std::make_shared<bool>(false);
  sub->add_option("file", *path, "JSON problem (object or array of objects), '-' for stdin")
      ->required();
  sub->add_flag("--compact", *compact, "write the JSON on one line");
  sub->callback([&status, command, path, compact] { status = Run(command, *path, *compact); });
}

}  // namespace

void RegisterMatrixCommands(CLI::App& app, int& status) {
  Register(app, status, "care",
           "continuous algebraic Riccati equation: X, K, closed-loop eigenvalues, residual",
           MatrixCommand::kCare);
  Register(app, status, "dare", "discrete algebraic Riccati equation", MatrixCommand::kDare);
  Register(app, status, "lqr", "continuous LQR gain (CARE with a positive semidefinite cost)",
           MatrixCommand::kLqr);
  Register(app, status, "dlqr", "discrete LQR gain (DARE with a positive semidefinite cost)",
           MatrixCommand::kDlqr);
  Register(app, status, "place",
           "pole placement: Ackermann (one input) or Kautsky-Nichols-Van Dooren",
           MatrixCommand::kPlace);
}

}  // namespace hoverlab::cli
