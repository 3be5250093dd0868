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
#include "cli/json_writer.h"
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

// Solves one problem, then writes its result object (the layout in the
// comment at the top; keys in nlohmann's order, sorted). The solve comes
// first, so a failure leaves nothing half written.
void Solve(MatrixCommand command, const MatrixProblem& p, JsonWriter& out) {
  if (command == MatrixCommand::kPlace) {
    const design::PlacementResult r = design::PlacePoles(p.A, p.B, p.poles);
    out.BeginObject();
    out.Key("K");
    out.Rows(r.K);
    out.Key("achieved_poles");
    out.ComplexList(r.achieved_poles);
    out.Key("conditioning");
    out.Number(r.conditioning);
    out.Key("diagnostics");
    out.Strings(r.diagnostics);
    out.Key("hoverlab_version");
    out.String(Version());
    out.Key("method");
    out.String(r.method);
    out.EndObject();
    return;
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
  out.BeginObject();
  out.Key("K");
  out.Rows(r.K);
  out.Key("X");
  out.Rows(r.X);
  out.Key("balanced");
  out.Bool(r.balanced);
  out.Key("closed_loop_eigenvalues");
  out.ComplexList(r.closed_loop_eigenvalues);
  out.Key("diagnostics");
  out.Strings(r.diagnostics);
  out.Key("hoverlab_version");
  out.String(Version());
  out.Key("iterations");
  out.Integer(r.iterations);
  out.Key("method");
  out.String(design::ToString(r.method));
  out.Key("rcond");
  out.Number(r.rcond);
  out.Key("residual");
  out.Number(r.residual);
  out.Key("unique_positive_semidefinite");
  out.Bool(r.unique_positive_semidefinite);
  out.EndObject();
}

// The matrices of one problem read from its JSON object.
MatrixProblem ReadOne(MatrixCommand command, const json& problem, const std::string& file,
                      const std::string& prefix) {
  if (!problem.is_object()) {
    throw InputError(file, 0, prefix.empty() ? "" : prefix.substr(0, prefix.size() - 1),
                     "expected a JSON object with the matrices");
  }
  return ReadMatrixProblem(command, problem, file, prefix);
}

// The error object of a failed problem in an array.
void WriteError(JsonWriter& out, const std::string& message, const std::string& failure,
                const std::string& diagnostic) {
  out.BeginObject();
  out.Key("diagnostics");
  out.Strings({diagnostic});
  out.Key("error");
  out.String(message);
  out.Key("failure");
  out.String(failure);
  out.Key("hoverlab_version");
  out.String(Version());
  out.EndObject();
}

// An array of problems: each solved and written by solve(i, out); a failed one becomes its
// error object and the others still run (exit status 2).
// The results are written to stdout as they accumulate (text is the writer's string, emptied
// whenever it passes a few hundred kilobytes): the whole input was read and parsed before, so
// bad input still fails before anything is written, and the batch's output no longer grows one
// string of megabytes (copied as it grew and faulted in page by page: a 2000-problem `care` took
// 11923 page faults before, 5982 after).
template <class SolveIth>
int SolveEach(std::size_t count, const std::string& file, std::string& text, JsonWriter& out,
              SolveIth solve) {
  constexpr std::size_t kFlushBytes = std::size_t{1} << 18;
  int status = 0;
  out.BeginArray();
  for (std::size_t i = 0; i < count; ++i) {
    if (text.size() >= kFlushBytes) {
      std::cout.write(text.data(), static_cast<std::streamsize>(text.size()));
      text.clear();
    }
    try {
      solve(i, out);
    } catch (const NumericalError& e) {
      WriteError(out, e.what(), e.failure(),
                 "problem " + std::to_string(i) + ": " + e.subject() + " " + e.failure());
      std::cerr << "hoverlab: error: " << file << ": problem " << i << ": " << e.what() << "\n";
      status = 2;
    } catch (const InputError& e) {
      WriteError(out, e.what(), "bad_input", "key " + e.key());
      std::cerr << "hoverlab: error: " << e.what() << "\n";
      status = 2;
    }
  }
  out.EndArray();
  return status;
}

int Run(MatrixCommand command, const std::string& path, bool compact) {
  const Source source = ReadSource(path);
  std::string text;
  JsonWriter out(text, compact ? -1 : 2);
  int status = 0;
  // The plain layout a program writes is read straight into Eigen; anything else goes through
  // the JSON document, whose reader names what is wrong (cli/matrix_problem.h). A single
  // problem's errors propagate to main() (exit 2 with the message).
  bool is_array = false;
  if (const auto plain = ReadPlainMatrixProblems(command, source.text, is_array)) {
    if (!is_array) {
      Solve(command, plain->front(), out);
    } else {
      status = SolveEach(plain->size(), source.name, text, out,
                         [&](std::size_t i, JsonWriter& w) { Solve(command, (*plain)[i], w); });
    }
  } else {
    const json input = ParseMatrixInput(source.text, source.name);
    if (!input.is_array()) {
      Solve(command, ReadOne(command, input, source.name, ""), out);
    } else {
      status = SolveEach(input.size(), source.name, text, out, [&](std::size_t i, JsonWriter& w) {
        Solve(command, ReadOne(command, input[i], source.name, "[" + std::to_string(i) + "]."), w);
      });
    }
  }
  text += '\n';
  std::cout << text;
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
