// DiscreteLyapunov: analytic scalar case, agreement of the three methods,
// residual on random stable matrices, and every rejected input.
#include "design/lyapunov.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

Eigen::MatrixXd RandomStable(int n, double radius, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd A(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) A(i, j) = normal(rng);
  const double rho = Eigen::EigenSolver<Eigen::MatrixXd>(A).eigenvalues().cwiseAbs().maxCoeff();
  return A * (radius / rho);
}

Eigen::MatrixXd RandomSpd(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd G(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) G(i, j) = normal(rng);
  return G * G.transpose() + Eigen::MatrixXd::Identity(n, n);
}

class LyapunovMethods : public ::testing::TestWithParam<LyapunovMethod> {};

TEST_P(LyapunovMethods, ScalarMatchesGeometricSeries) {
  // p = a^2 p + q  ->  p = q / (1 - a^2)
  Eigen::MatrixXd A(1, 1), Q(1, 1);
  A << 0.9;
  Q << 2.0;
  LyapunovOptions options;
  options.method = GetParam();
  const LyapunovResult r = DiscreteLyapunov(A, Q, options);
  EXPECT_NEAR(r.P(0, 0), 2.0 / (1 - 0.81), 1e-12);
  EXPECT_NEAR(r.spectral_radius, 0.9, 1e-14);
}

TEST_P(LyapunovMethods, NonNormalMatrixMatchesTruncatedSeries) {
  // A Jordan-like block with complex eigenvalues: the series sum_k (A')^k Q A^k
  // converges fast for rho = 0.5, so it is an independent reference.
  Eigen::MatrixXd A(3, 3);
  A << 0.3, 0.4, 2.0,
      -0.4, 0.3, 1.0,
       0.0, 0.0, 0.5;
  Eigen::MatrixXd Q = RandomSpd(3, 7);
  Eigen::MatrixXd reference = Eigen::MatrixXd::Zero(3, 3);
  Eigen::MatrixXd Ak = Eigen::MatrixXd::Identity(3, 3);
  for (int k = 0; k < 200; ++k) {
    reference += Ak.transpose() * Q * Ak;
    Ak = Ak * A;
  }
  LyapunovOptions options;
  options.method = GetParam();
  const LyapunovResult r = DiscreteLyapunov(A, Q, options);
  EXPECT_LT((r.P - reference).norm() / reference.norm(), 1e-12);
}

TEST_P(LyapunovMethods, RandomStableResidualIsSmall) {
  for (int n : {2, 5, 9, 14}) {
    const Eigen::MatrixXd A = RandomStable(n, 0.97, 100 + n);
    const Eigen::MatrixXd Q = RandomSpd(n, 200 + n);
    LyapunovOptions options;
    options.method = GetParam();
    const LyapunovResult r = DiscreteLyapunov(A, Q, options);
    EXPECT_LT(r.residual, 1e-12) << "n = " << n;
    EXPECT_NEAR(r.spectral_radius, 0.97, 1e-10) << "n = " << n;
    EXPECT_LT((r.P - r.P.transpose()).norm(), 1e-12 * r.P.norm());
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(r.P).eigenvalues().minCoeff(), 0.0);
  }
}

TEST_P(LyapunovMethods, UnstableMatrixIsRejectedByName) {
  Eigen::MatrixXd A(2, 2);
  A << 1.0, 0.01,
       0.0, 0.5;  // eigenvalue exactly on the unit circle
  LyapunovOptions options;
  options.method = GetParam();
  try {
    DiscreteLyapunov(A, Eigen::MatrixXd::Identity(2, 2), options);
    FAIL() << "expected closed_loop_unstable";
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "closed_loop_unstable");
    EXPECT_EQ(e.subject(), "A");
  }
  A(0, 0) = -1.3;
  EXPECT_THROW(DiscreteLyapunov(A, Eigen::MatrixXd::Identity(2, 2), options), NumericalError);
}

INSTANTIATE_TEST_SUITE_P(AllMethods, LyapunovMethods,
                         ::testing::Values(LyapunovMethod::kSchur, LyapunovMethod::kKronecker,
                                           LyapunovMethod::kSparseKronecker,
                                           LyapunovMethod::kAuto));

TEST(Lyapunov, MethodsAgreeOnBlockDiagonalMatrix) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(8, 8);
  A.topLeftCorner(4, 4) = RandomStable(4, 0.9, 1);
  A.bottomRightCorner(4, 4) = RandomStable(4, 0.8, 2);
  const Eigen::MatrixXd Q = RandomSpd(8, 3);
  LyapunovOptions schur, kron, sparse;
  schur.method = LyapunovMethod::kSchur;
  kron.method = LyapunovMethod::kKronecker;
  sparse.method = LyapunovMethod::kSparseKronecker;
  const Eigen::MatrixXd Ps = DiscreteLyapunov(A, Q, schur).P;
  EXPECT_LT((DiscreteLyapunov(A, Q, kron).P - Ps).norm(), 1e-11 * Ps.norm());
  EXPECT_LT((DiscreteLyapunov(A, Q, sparse).P - Ps).norm(), 1e-11 * Ps.norm());
}

TEST(Lyapunov, AutoPicksKroneckerForSmallAndSchurForLarge) {
  const Eigen::MatrixXd small = RandomStable(kKroneckerMaxOrder, 0.5, 4);
  const Eigen::MatrixXd large = RandomStable(kKroneckerMaxOrder + 1, 0.5, 5);
  EXPECT_EQ(DiscreteLyapunov(small, RandomSpd(kKroneckerMaxOrder, 6)).method,
            LyapunovMethod::kKronecker);
  EXPECT_EQ(DiscreteLyapunov(large, RandomSpd(kKroneckerMaxOrder + 1, 7)).method,
            LyapunovMethod::kSchur);
}

TEST(Lyapunov, WrongShapeAndNonFiniteAreRejectedByName) {
  try {
    DiscreteLyapunov(Eigen::MatrixXd::Identity(2, 3) * 0.5, Eigen::MatrixXd::Identity(2, 2));
    FAIL();
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "wrong_shape");
  }
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(2, 2) * 0.5;
  A(0, 1) = std::nan("");
  try {
    DiscreteLyapunov(A, Eigen::MatrixXd::Identity(2, 2));
    FAIL();
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "not_finite");
    EXPECT_EQ(e.subject(), "A");
  }
}

}  // namespace
}  // namespace hoverlab::design
