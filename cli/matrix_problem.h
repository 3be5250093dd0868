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

}  // namespace hoverlab::cli
