#include "design/balance.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <vector>

extern "C" void dgeev_(const char* jobvl, const char* jobvr, const int* n, double* a, const int* lda,
                       double* wr, double* wi, double* vl, const int* ldvl, double* vr, const int* ldvr,
                       double* work, const int* lwork, int* info, std::size_t, std::size_t);
extern "C" void dgebal_(const char* job, const int* n, double* a, const int* lda, int* ilo, int* ihi,
                        double* scale, int* info, std::size_t);

namespace hoverlab::design {

Eigen::VectorXd StateBalancingScale(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                    const Eigen::MatrixXd& Q, const Eigen::MatrixXd& S,
                                    double min_spread) {
  const Eigen::Index n = A.rows();
  if (n == 0 || !A.allFinite() || !B.allFinite() || !Q.allFinite() || !S.allFinite()) return {};
  // Normal equations N e = r of the least-squares problem in balance.h: each
  // term (l + c' e)^2 adds c c' to N and -l c to r.
  Eigen::MatrixXd N = 1e-3 * Eigen::MatrixXd::Identity(n, n);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    for (Eigen::Index i = 0; i < n; ++i) {
      if (i == j || A(i, j) == 0.0) continue;
      const double l = std::log2(std::abs(A(i, j)));  // c = e_j - e_i
      N(i, i) += 1;
      N(j, j) += 1;
      N(i, j) -= 1;
      N(j, i) -= 1;
      r(i) += l;
      r(j) -= l;
    }
  }
  auto add_input_like = [&](const Eigen::MatrixXd& M, double sign) {  // c = sign e_i
    for (Eigen::Index k = 0; k < M.cols(); ++k) {
      for (Eigen::Index i = 0; i < M.rows(); ++i) {
        if (M(i, k) == 0.0) continue;
        N(i, i) += 1;
        r(i) -= sign * std::log2(std::abs(M(i, k)));
      }
    }
  };
  add_input_like(B, -1.0);
  if (S.size() > 0) add_input_like(S, 1.0);
  if (Q.size() > 0) {
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = 0; i < n; ++i) {
        if (Q(i, j) == 0.0) continue;
        const double l = std::log2(std::abs(Q(i, j)));  // c = e_i + e_j
        N(i, i) += 1;
        N(j, j) += 1;
        N(i, j) += 1;
        N(j, i) += 1;
        r(i) -= l;
        r(j) -= l;
      }
    }
  }
  const Eigen::VectorXd e = N.ldlt().solve(r);
  if (!e.allFinite()) return {};
  Eigen::VectorXd d(n);
  for (Eigen::Index i = 0; i < n; ++i) d(i) = std::exp2(std::round(e(i)));
  if (!(d.maxCoeff() / d.minCoeff() >= min_spread)) return {};
  return d;
}

Eigen::VectorXcd BalancedEigenvalues(Eigen::MatrixXd M) {
  const int n = static_cast<int>(M.rows());
  const std::complex<double> nan(std::nan(""), std::nan(""));
  // LAPACK's xerbla stops the process on a NaN argument: never hand it one.
  if (!M.allFinite()) return Eigen::VectorXcd::Constant(n, nan);
  if (n == 0) return {};
  std::vector<double> wr(static_cast<std::size_t>(n)), wi(static_cast<std::size_t>(n));
  int lwork = -1, info = 0, one = 1;
  double query = 0, unused = 0;
  dgeev_("N", "N", &n, M.data(), &n, wr.data(), wi.data(), &unused, &one, &unused, &one, &query, &lwork,
         &info, 1, 1);
  lwork = std::max(3 * n, static_cast<int>(query));
  std::vector<double> work(static_cast<std::size_t>(lwork));
  dgeev_("N", "N", &n, M.data(), &n, wr.data(), wi.data(), &unused, &one, &unused, &one, work.data(),
         &lwork, &info, 1, 1);
  if (info != 0) return Eigen::VectorXcd::Constant(n, nan);
  Eigen::VectorXcd ev(n);
  for (int i = 0; i < n; ++i) ev(i) = {wr[static_cast<std::size_t>(i)], wi[static_cast<std::size_t>(i)]};
  return ev;
}

double BalancedNorm(Eigen::MatrixXd M) {
  if (!M.allFinite()) return std::nan("");
  const int n = static_cast<int>(M.rows());
  if (n == 0) return 0.0;
  int ilo = 0, ihi = 0, info = 0;
  std::vector<double> scale(static_cast<std::size_t>(n));
  dgebal_("B", &n, M.data(), &n, &ilo, &ihi, scale.data(), &info, 1);
  return M.norm();
}

}  // namespace hoverlab::design
