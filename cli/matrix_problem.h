// The input of `hoverlab care|dare|lqr|dlqr|place`: JSON text holding one
// problem object or an array of them (cli/cmd_matrix.cpp documents the keys).
// Matrices are arrays of rows; poles are numbers or {"re", "im"} objects.
//
// Both functions throw InputError(file, line, key) naming the matrix (with
// the problem's index as a prefix, "[3].B[1][0]") and the property that
// failed; dimensions between matrices are the solvers' to check.
#pragma once

#include <Eigen/Dense>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace hoverlab::cli {

enum class MatrixCommand { kCare, kDare, kLqr, kDlqr, kPlace };

struct MatrixProblem {
  Eigen::MatrixXd A, B;
  Eigen::MatrixXd Q, R;                 // Riccati commands only
  std::optional<Eigen::MatrixXd> S, E;  // Riccati commands, optional
  Eigen::VectorXcd poles;               // place only
};

// Parses the whole input text; `file` names it in messages.
nlohmann::json ParseMatrixInput(const std::string& text, const std::string& file);

// Reads the matrices `command` needs from one problem object. `prefix` is
// "" for a single problem, "[i]." for element i of an array.
MatrixProblem ReadMatrixProblem(MatrixCommand command, const nlohmann::json& problem, const std::string& file,
                                const std::string& prefix);

// The same problems read without building a JSON document, for the plain layout a program
// writes: one problem object or an array of them, each holding exactly the keys `command` reads
// (A, B, Q, R and optionally S and E as matrices or null; A, B and poles for place), every matrix a
// non-empty array of equally long rows of numbers, keys without escapes, each key once. Anything
// else (another key, a string, a malformed text, a number beyond double range) gives nullopt and
// the caller takes ParseMatrixInput and ReadMatrixProblem, which name what is wrong. When it
// returns problems, they are the values ReadMatrixProblem reads from the same text, bit for bit
// (the fuzz target tests/cli/fuzz/matrix_fuzz.cpp compares the two). `is_array` tells whether the
// text was an array.
std::optional<std::vector<MatrixProblem>> ReadPlainMatrixProblems(MatrixCommand command, std::string_view text,
                                                                  bool& is_array);

}  // namespace hoverlab::cli
