// Tests of design/dense_kernels.h against Eigen and against the sums they
// promise: every element of a product is the sum over the inner index in
// order, bit for bit, whichever of the two compiled versions the loader
// picked (a reordered or fused sum would differ in the last bits on these
// random operands, so this test fails if a kernel stops keeping the order).
#include "design/dense_kernels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Eigen::Index;
using Eigen::MatrixXd;

constexpr double kEps = std::numeric_limits<double>::epsilon();

MatrixXd RandomMatrix(Index rows, Index cols, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  MatrixXd M(rows, cols);
  for (Index j = 0; j < cols; ++j) {
    for (Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  }
  return M;
}

// C(i, j) = start(i, j) + A(i, 0) B(0, j) + A(i, 1) B(1, j) + ..., one term at a time.
MatrixXd OrderedProduct(const MatrixXd& start, const MatrixXd& A, const MatrixXd& B) {
  MatrixXd C = start;
  for (Index j = 0; j < B.cols(); ++j) {
    for (Index i = 0; i < A.rows(); ++i) {
      volatile double s = C(i, j);  // volatile: no contraction, no reordering here either
      for (Index p = 0; p < A.cols(); ++p) s = s + A(i, p) * B(p, j);
      C(i, j) = s;
    }
  }
  return C;
}

TEST(Multiply, EveryShapeUpToTheLimitIsTheOrderedSumBitForBit) {
  std::mt19937 rng(7);
  for (Index m : {1, 2, 3, 4, 5, 7, 8, 12, 13, 24}) {
    for (Index n : {1, 3, 4, 5, 12, 17}) {
      for (Index k : {1, 2, 4, 9, 12, 24}) {
        const MatrixXd A = RandomMatrix(m, k, rng), B = RandomMatrix(k, n, rng), C0 = RandomMatrix(m, n, rng);
        MatrixXd C(m, n);
        Multiply(C, A, B);
        const MatrixXd expected = OrderedProduct(MatrixXd::Zero(m, n), A, B);
        ASSERT_TRUE(C == expected) << m << " x " << k << " times " << k << " x " << n;
        MatrixXd D = C0;
        Multiply(D, A, B, /*accumulate=*/true);
        ASSERT_TRUE(D == OrderedProduct(C0, A, B)) << "accumulated, " << m << " x " << k << " x " << n;
      }
    }
  }
}

TEST(Multiply, BlocksWithLeadingDimensionsAndTransposesAgreeWithEigen) {
  std::mt19937 rng(11);
  const MatrixXd big = RandomMatrix(30, 40, rng);
  const MatrixXd other = RandomMatrix(25, 25, rng);
  MatrixXd out = MatrixXd::Zero(20, 20);
  // A 9 x 7 block of big (leading dimension 30), times the transpose of a 9 x 7 block of other.
  Multiply(out.block(3, 2, 9, 9), big.block(5, 6, 9, 7), other.block(1, 2, 9, 7).transpose());
  const MatrixXd expected = big.block(5, 6, 9, 7) * other.block(1, 2, 9, 7).transpose();
  EXPECT_LE((out.block(3, 2, 9, 9) - expected).norm(), 10 * kEps * expected.norm());
  // Untouched outside the block.
  EXPECT_EQ(out.topRows(3).norm(), 0.0);
  EXPECT_EQ(out.leftCols(2).norm(), 0.0);
  EXPECT_EQ(out.bottomRows(8).norm(), 0.0);
}

TEST(Multiply, AboveTheLimitEigenDoesIt) {
  std::mt19937 rng(13);
  const MatrixXd A = RandomMatrix(kKernelLimit + 5, 30, rng), B = RandomMatrix(30, 8, rng);
  MatrixXd C(A.rows(), B.cols());
  Multiply(C, A, B);
  const MatrixXd expected = A * B;
  EXPECT_LE((C - expected).norm(), 10 * kEps * expected.norm());
  MatrixXd D = MatrixXd::Ones(A.rows(), B.cols());
  Multiply(D, A, B, /*accumulate=*/true);
  EXPECT_LE((D - expected - MatrixXd::Ones(A.rows(), B.cols())).norm(), 10 * kEps * expected.norm());
}

TEST(Multiply, ShapesThatDoNotConformAreAProgrammingError) {
  MatrixXd C(3, 3);
  EXPECT_THROW(Multiply(C, MatrixXd::Ones(3, 2), MatrixXd::Ones(3, 3)), InternalError);
  EXPECT_THROW(Multiply(C, MatrixXd::Ones(2, 3), MatrixXd::Ones(3, 3)), InternalError);
}

TEST(SmallLu, SamePivotsAsEigenAndFactorsThatReconstructTheMatrix) {
  std::mt19937 rng(17);
  for (Index n : {1, 2, 3, 5, 8, 12, 13, 24, 40}) {
    const MatrixXd M = RandomMatrix(n, n, rng);
    const SmallLu lu(M);
    const Eigen::PartialPivLU<MatrixXd> reference(M);
    const auto& to = reference.permutationP().indices();  // row i of M is row to(i) of P M
    for (Index i = 0; i < n; ++i) ASSERT_EQ(lu.row_of()[static_cast<std::size_t>(to(i))], i) << "n = " << n;
    const MatrixXd L = lu.lu().triangularView<Eigen::UnitLower>();
    const MatrixXd U = lu.lu().triangularView<Eigen::Upper>();
    MatrixXd PM(n, n);
    for (Index i = 0; i < n; ++i) PM.row(i) = M.row(lu.row_of()[static_cast<std::size_t>(i)]);
    EXPECT_LE((L * U - PM).norm(), 10 * n * kEps * M.norm()) << "n = " << n;
    EXPECT_LE((lu.lu() - reference.matrixLU()).norm(), 1e3 * n * kEps * reference.matrixLU().norm()) << "n = " << n;
  }
}

TEST(SmallLu, AZeroColumnKeepsAZeroPivotAndNoNaN) {
  MatrixXd M(3, 3);
  M << 1, 0, 2,  //
      4, 0, 5,   //
      7, 0, 9;
  const SmallLu lu(M);
  EXPECT_TRUE(lu.lu().allFinite());
  EXPECT_EQ(lu.lu()(1, 1), 0.0);
  EXPECT_EQ(lu.row_of()[0], 2);  // the largest of the first column, 7
}

TEST(SolveTransposedFactors, SolvesWithManyRightHandSides) {
  std::mt19937 rng(19);
  for (Index n : {1, 4, 12, 31}) {
    for (Index r : {1, 3, 24}) {
      const MatrixXd W = RandomMatrix(n, n, rng) + 2.0 * std::sqrt(static_cast<double>(n)) * MatrixXd::Identity(n, n);
      const MatrixXd B = RandomMatrix(n, r, rng);
      const SmallLu lu(W);
      MatrixXd Yt(r, n);
      lu.SolveTransposed(B.transpose(), Yt);
      const MatrixXd Y = Yt.transpose();
      EXPECT_LE((W * Y - B).norm(), 100 * n * kEps * W.norm() * Y.norm()) << n << " x " << r;
    }
  }
}

}  // namespace
}  // namespace hoverlab::design
