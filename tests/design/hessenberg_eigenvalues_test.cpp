// Tests of design/hessenberg_eigenvalues.h: on every matrix they take, the
// Hessenberg form is LAPACK dgehrd's and the eigenvalues dhseqr's, bit for bit (the promise that lets the
// Riccati answer check use it in dhseqr's place), on random matrices and on
// the structures that exercise each branch (exceptional shifts, deflation at
// zero, isolated eigenvalues, 2 x 2 blocks with real and complex
// eigenvalues, graded entries); where LAPACK would rescale it says so.
#include "design/hessenberg_eigenvalues.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

extern "C" {
void dgebal_(const char* job, const int* n, double* a, const int* lda, int* ilo, int* ihi, double* scale,
             int* info, std::size_t);
void dgehrd_(const int* n, const int* ilo, const int* ihi, double* a, const int* lda, double* tau, double* work,
             const int* lwork, int* info);
void dhseqr_(const char* job, const char* compz, const int* n, const int* ilo, const int* ihi, double* h,
             const int* ldh, double* wr, double* wi, double* z, const int* ldz, double* work, const int* lwork,
             int* info, std::size_t, std::size_t);
}

namespace hoverlab::design {
namespace {

using Eigen::MatrixXd;

struct Outcome {
  HessenbergQrStatus status = HessenbergQrStatus::kConverged;
  bool same_bits = true;
  std::string first_difference;
};

// Balances M as dgeev does, then compares HessenbergReduction with dgehrd
// (the whole matrix, bit for bit) and HessenbergEigenvalues with
// dhseqr("E", "N") on the two Hessenberg forms.
Outcome Compare(MatrixXd M) {
  const int n = static_cast<int>(M.rows());
  int ilo = 0, ihi = 0, info = 0, one = 1;
  std::vector<double> scale(static_cast<std::size_t>(n) + 1), tau(static_cast<std::size_t>(n) + 1),
      work(static_cast<std::size_t>(n) + 1);
  dgebal_("B", &n, M.data(), &n, &ilo, &ihi, scale.data(), &info, 1);
  MatrixXd lapack = M, ours = M;
  dgehrd_(&n, &ilo, &ihi, lapack.data(), &n, tau.data(), work.data(), &n, &info);
  Outcome out;
  out.status = HessenbergReduction(ours.data(), n, n, ilo - 1, ihi - 1, work.data());
  if (out.status != HessenbergQrStatus::kConverged) return out;
  for (int k = 0; k < n * n; ++k) {
    if (std::memcmp(lapack.data() + k, ours.data() + k, sizeof(double)) != 0) {
      out.same_bits = false;
      out.first_difference = "Hessenberg form, entry " + std::to_string(k % n) + ", " + std::to_string(k / n) +
                             ": dgehrd " + std::to_string(lapack.data()[k]) + ", here " +
                             std::to_string(ours.data()[k]);
      return out;
    }
  }
  std::vector<double> wr(static_cast<std::size_t>(n) + 1), wi(wr), wr2(wr), wi2(wr);
  double unused = 0;
  dhseqr_("E", "N", &n, &ilo, &ihi, lapack.data(), &n, wr.data(), wi.data(), &unused, &one, work.data(), &n,
          &info, 1, 1);
  out.status = HessenbergEigenvalues(ours.data(), n, n, ilo - 1, ihi - 1, wr2.data(), wi2.data());
  if (out.status != HessenbergQrStatus::kConverged) return out;
  EXPECT_EQ(info, 0);
  for (int i = 0; i < n; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    if (std::memcmp(&wr[k], &wr2[k], sizeof(double)) != 0 || std::memcmp(&wi[k], &wi2[k], sizeof(double)) != 0) {
      out.same_bits = false;
      out.first_difference = "eigenvalue " + std::to_string(i) + ": dhseqr " + std::to_string(wr[k]) + " " +
                             std::to_string(wi[k]) + "i, here " + std::to_string(wr2[k]) + " " +
                             std::to_string(wi2[k]) + "i";
      break;
    }
  }
  return out;
}

MatrixXd Random(int n, std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  MatrixXd M(n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) M(i, j) = normal(rng);
  }
  return M;
}

void ExpectDhseqrsBits(const MatrixXd& M, const std::string& what) {
  const Outcome o = Compare(M);
  ASSERT_EQ(o.status, HessenbergQrStatus::kConverged) << what;
  EXPECT_TRUE(o.same_bits) << what << ": " << o.first_difference;
}

TEST(HessenbergEigenvalues, DhseqrsBitsOnThousandsOfRandomMatrices) {
  std::mt19937_64 rng(2026);
  for (int trial = 0; trial < 3000; ++trial) {
    const int n = 1 + trial % 40;
    MatrixXd M = Random(n, rng);
    if (trial % 3 == 1) M -= 3.0 * MatrixXd::Identity(n, n);  // a stable closed loop's shape
    if (trial % 3 == 2) M = (M + M.transpose()).eval();      // real eigenvalues only
    ExpectDhseqrsBits(M, "trial " + std::to_string(trial) + ", n = " + std::to_string(n));
    if (HasFailure()) return;
  }
}

TEST(HessenbergEigenvalues, DhseqrsBitsOnTheStructuresThatTakeEachBranch) {
  std::mt19937_64 rng(7);
  for (const int n : {2, 3, 5, 8, 12, 20}) {
    const std::string size = ", n = " + std::to_string(n);
    // The cyclic shift: Francis' shifts stall on it until the exceptional ones.
    MatrixXd cyclic = MatrixXd::Zero(n, n);
    for (int i = 0; i < n; ++i) cyclic((i + 1) % n, i) = 1.0;
    ExpectDhseqrsBits(cyclic, "cyclic shift" + size);
    // A companion matrix (roots of unity scaled), a Jordan block, a nilpotent one.
    MatrixXd companion = MatrixXd::Zero(n, n);
    companion.bottomLeftCorner(n - 1, n - 1).setIdentity();
    companion(0, n - 1) = 0.5;
    ExpectDhseqrsBits(companion, "companion" + size);
    MatrixXd jordan = -2.0 * MatrixXd::Identity(n, n);
    jordan.topRightCorner(n - 1, n - 1).diagonal().setOnes();
    ExpectDhseqrsBits(jordan, "Jordan block" + size);
    ExpectDhseqrsBits(jordan + 2.0 * MatrixXd::Identity(n, n), "nilpotent" + size);
    // Graded entries (10^(i - j)), a zero matrix, a triangular one (all isolated by dgebal).
    MatrixXd graded = Random(n, rng);
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) graded(i, j) *= std::pow(10.0, i - j);
    }
    ExpectDhseqrsBits(graded, "graded" + size);
    ExpectDhseqrsBits(MatrixXd::Zero(n, n), "zero" + size);
    ExpectDhseqrsBits(MatrixXd(Random(n, rng).triangularView<Eigen::Upper>()), "triangular" + size);
    // Rotations: 2 x 2 blocks with complex eigenvalues, some repeated.
    MatrixXd rotations = MatrixXd::Zero(n, n);
    for (int i = 0; i + 1 < n; i += 2) {
      rotations(i, i + 1) = 1.0 + i;
      rotations(i + 1, i) = -(1.0 + i % 4);
    }
    const MatrixXd Q = Random(n, rng).householderQr().householderQ();
    ExpectDhseqrsBits(Q * rotations * Q.transpose(), "rotations" + size);
    // Mixed units: states scaled by 10^(+-4), as the Riccati closed loops of rescaled problems.
    MatrixXd mixed = Random(n, rng) - 2.0 * MatrixXd::Identity(n, n);
    for (int i = 0; i < n; ++i) {
      mixed.row(i) *= std::pow(10.0, 4 * (i % 3 - 1));
      mixed.col(i) /= std::pow(10.0, 4 * (i % 3 - 1));
    }
    ExpectDhseqrsBits(mixed, "mixed units" + size);
  }
}

TEST(HessenbergEigenvalues, WhereLapackWouldRescaleItLeavesTheMatrixToDhseqr) {
  std::mt19937_64 rng(3);
  // Entries near 1e-160: a reflector's norm would be summed by dnrm2 with scaling.
  const MatrixXd tiny = 1e-160 * Random(6, rng);
  EXPECT_EQ(Compare(tiny).status, HessenbergQrStatus::kNeedsLapack);
  const MatrixXd huge = 1e160 * Random(6, rng);
  EXPECT_EQ(Compare(huge).status, HessenbergQrStatus::kNeedsLapack);
}

}  // namespace
}  // namespace hoverlab::design
