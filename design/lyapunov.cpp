// Discrete Lyapunov equation P = A' P A + Q; the equations and references
// are in lyapunov.h.
#include "design/lyapunov.h"

#include <Eigen/Eigenvalues>
#include <Eigen/KLUSupport>
#include <Eigen/Sparse>
#include <cmath>
#include <sstream>
#include <vector>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

void CheckInput(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
  if (A.rows() != A.cols() || Q.rows() != A.rows() || Q.cols() != A.cols()) {
    std::ostringstream message;
    message << "A is " << A.rows() << "x" << A.cols() << ", Q is " << Q.rows() << "x" << Q.cols()
            << "; both must be n x n";
    throw NumericalError("wrong_shape", "(A, Q)", message.str());
  }
  if (!A.allFinite()) throw NumericalError("not_finite", "A", "A has a NaN or infinite entry");
  if (!Q.allFinite()) throw NumericalError("not_finite", "Q", "Q has a NaN or infinite entry");
}

void CheckStable(double rho, const LyapunovOptions& options) {
  if (!(rho < 1.0 - options.stability_margin)) {
    std::ostringstream message;
    message.precision(17);
    message << "spectral radius " << rho << " is not below 1 - " << options.stability_margin
            << ": the closed loop is not Schur stable, so the Lyapunov equation has no "
               "positive solution (the LQ cost is infinite)";
    throw NumericalError("closed_loop_unstable", "A", message.str());
  }
}

double SpectralRadius(const Eigen::MatrixXd& A) {
  if (A.rows() == 0) return 0;
  Eigen::EigenSolver<Eigen::MatrixXd> solver(A, /*computeEigenvectors=*/false);
  if (solver.info() != Eigen::Success) {
    throw NumericalError("no_convergence", "A", "eigenvalue iteration did not converge");
  }
  return solver.eigenvalues().cwiseAbs().maxCoeff();
}

Eigen::MatrixXd SolveSchur(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q,
                           const LyapunovOptions& options, double& rho) {
  const Eigen::Index n = A.rows();
  Eigen::ComplexSchur<Eigen::MatrixXcd> schur(A.cast<std::complex<double>>());
  if (schur.info() != Eigen::Success) {
    throw NumericalError("no_convergence", "A", "Schur iteration did not converge");
  }
  const Eigen::MatrixXcd& T = schur.matrixT();
  const Eigen::MatrixXcd& U = schur.matrixU();
  rho = n == 0 ? 0 : T.diagonal().cwiseAbs().maxCoeff();
  CheckStable(rho, options);
  // T* Y T - Y = -C, column j:
  //   (T_jj T* - I) Y(:,j) = -C(:,j) - T* sum_{l<j} Y(:,l) T_lj
  const Eigen::MatrixXcd C = U.adjoint() * Q.cast<std::complex<double>>() * U;
  const Eigen::MatrixXcd Tstar = T.adjoint();
  Eigen::MatrixXcd Y(n, n);
  Eigen::VectorXcd acc(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    acc.setZero();
    for (Eigen::Index l = 0; l < j; ++l) acc.noalias() += Y.col(l) * T(l, j);
    Eigen::VectorXcd rhs = -C.col(j);
    if (j > 0) rhs.noalias() -= Tstar.triangularView<Eigen::Lower>() * acc;
    Eigen::MatrixXcd M = T(j, j) * Tstar;
    M.diagonal().array() -= 1.0;
    Y.col(j) = M.triangularView<Eigen::Lower>().solve(rhs);
  }
  Eigen::MatrixXd P = (U * Y * U.adjoint()).real();
  return 0.5 * (P + P.transpose());
}

Eigen::MatrixXd SolveKronecker(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
  const Eigen::Index n = A.rows();
  const Eigen::Index n2 = n * n;
  // vec(A' P A) = (A' (x) A') vec(P), column-major vec.
  Eigen::MatrixXd M(n2, n2);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j) {
      M.block(i * n, j * n, n, n) = -A(j, i) * A.transpose();
    }
  }
  M.diagonal().array() += 1.0;
  Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), n2);
  Eigen::VectorXd p = M.partialPivLu().solve(q);
  Eigen::MatrixXd P = Eigen::Map<Eigen::MatrixXd>(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

Eigen::MatrixXd SolveSparseKronecker(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q) {
  const Eigen::Index n = A.rows();
  const Eigen::Index n2 = n * n;
  std::vector<std::pair<Eigen::Index, Eigen::Index>> nonzeros;  // (row, col) of A'
  std::vector<double> values;
  for (Eigen::Index c = 0; c < n; ++c) {
    for (Eigen::Index r = 0; r < n; ++r) {
      if (A(c, r) != 0.0) {
        nonzeros.emplace_back(r, c);
        values.push_back(A(c, r));
      }
    }
  }
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(nonzeros.size() * nonzeros.size() + static_cast<std::size_t>(n2));
  for (Eigen::Index k = 0; k < n2; ++k) triplets.emplace_back(k, k, 1.0);
  // (A' (x) A')(r1*n + r2, c1*n + c2) = A'(r1, c1) A'(r2, c2)
  for (std::size_t a = 0; a < nonzeros.size(); ++a) {
    for (std::size_t b = 0; b < nonzeros.size(); ++b) {
      triplets.emplace_back(nonzeros[a].first * n + nonzeros[b].first,
                            nonzeros[a].second * n + nonzeros[b].second, -values[a] * values[b]);
    }
  }
  Eigen::SparseMatrix<double> M(n2, n2);
  M.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::KLU<Eigen::SparseMatrix<double>> klu;
  klu.compute(M);
  if (klu.info() != Eigen::Success) {
    throw NumericalError("closed_loop_unstable", "A",
                         "KLU could not factor I - A' (x) A' (singular: an eigenvalue pair "
                         "with lambda_i lambda_j = 1)");
  }
  Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(Q.data(), n2);
  Eigen::VectorXd p = klu.solve(q);
  Eigen::MatrixXd P = Eigen::Map<Eigen::MatrixXd>(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

}  // namespace

std::string ToString(LyapunovMethod method) {
  switch (method) {
    case LyapunovMethod::kAuto: return "auto";
    case LyapunovMethod::kSchur: return "schur";
    case LyapunovMethod::kKronecker: return "kronecker";
    case LyapunovMethod::kSparseKronecker: return "sparse_kronecker_klu";
  }
  return "unknown";
}

LyapunovResult DiscreteLyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q,
                                const LyapunovOptions& options) {
  CheckInput(A, Q);
  LyapunovResult result;
  result.method = options.method;
  if (result.method == LyapunovMethod::kAuto) {
    result.method =
        A.rows() <= kKroneckerMaxOrder ? LyapunovMethod::kKronecker : LyapunovMethod::kSchur;
  }
  switch (result.method) {
    case LyapunovMethod::kSchur:
      result.P = SolveSchur(A, Q, options, result.spectral_radius);
      break;
    case LyapunovMethod::kKronecker:
      result.spectral_radius = SpectralRadius(A);
      CheckStable(result.spectral_radius, options);
      result.P = SolveKronecker(A, Q);
      break;
    case LyapunovMethod::kSparseKronecker:
      result.spectral_radius = SpectralRadius(A);
      CheckStable(result.spectral_radius, options);
      result.P = SolveSparseKronecker(A, Q);
      break;
    case LyapunovMethod::kAuto:
      HOVERLAB_CHECK(result.method != LyapunovMethod::kAuto, "kAuto is resolved to a solver above");
  }
  const Eigen::MatrixXd res = A.transpose() * result.P * A + Q - result.P;
  result.residual = res.norm() / std::max(1.0, result.P.norm());
  if (!result.P.allFinite()) {
    throw NumericalError("closed_loop_unstable", "A", "the Lyapunov solution is not finite");
  }
  return result;
}

}  // namespace hoverlab::design
