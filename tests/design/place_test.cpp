// Tests of design/place.h: achieved poles match the requested ones on
// controllable systems (single input, MIMO, a 12-state 4-input hover model),
// conditioning is reported and sensible, and each rejection is named.
#include "design/place.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <functional>
#include <random>
#include <string>

#include "common/errors.h"
#include "tests/test_support.h"

namespace hoverlab::design {
namespace {

using hoverlab::testing::FailureOf;

using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Complex = std::complex<double>;

// Largest relative distance from a requested pole to its achieved counterpart,
// checked both ways via the sorted multisets of eig(A - B K).
double PoleError(const MatrixXd& A, const MatrixXd& B, const MatrixXd& K, const VectorXcd& poles) {
  const VectorXcd ev = Eigen::EigenSolver<MatrixXd>(A - B * K, false).eigenvalues();
  std::vector<bool> used(static_cast<std::size_t>(ev.size()), false);
  double worst = 0;
  for (Eigen::Index i = 0; i < poles.size(); ++i) {
    double best = 1e300;
    Eigen::Index best_j = 0;
    for (Eigen::Index j = 0; j < ev.size(); ++j) {
      if (used[static_cast<std::size_t>(j)]) continue;
      const double d = std::abs(ev(j) - poles(i)) / std::max(1.0, std::abs(poles(i)));
      if (d < best) {
        best = d;
        best_j = j;
      }
    }
    used[static_cast<std::size_t>(best_j)] = true;
    worst = std::max(worst, best);
  }
  return worst;
}

void QuadrotorHover(MatrixXd& A, MatrixXd& B) {
  const double g = 9.81, mass = 1.2, Ixx = 0.011, Iyy = 0.013, Izz = 0.021;
  A = MatrixXd::Zero(12, 12);
  B = MatrixXd::Zero(12, 4);
  for (int i = 0; i < 3; ++i) A(i, 3 + i) = 1;
  A(3, 7) = g;
  A(4, 6) = -g;
  for (int i = 0; i < 3; ++i) A(6 + i, 9 + i) = 1;
  B(5, 0) = 1 / mass;
  B(9, 1) = 1 / Ixx;
  B(10, 2) = 1 / Iyy;
  B(11, 3) = 1 / Izz;
}


TEST(PlacePolesAckermann, DoubleIntegratorGainIsAnalytic) {
  // Poles -1, -2: s^2 + 3 s + 2, so K = [2, 3].
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  VectorXcd poles(2);
  poles << -1.0, -2.0;
  const PlacementResult r = PlacePoles(A, B, poles);
  EXPECT_EQ(r.method, "ackermann");
  EXPECT_NEAR(r.K(0, 0), 2.0, 1e-14);
  EXPECT_NEAR(r.K(0, 1), 3.0, 1e-14);
  EXPECT_GE(r.conditioning, 1.0);
}

TEST(PlacePolesAckermann, RandomControllableSystemsWithComplexPoles) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 7;
    SCOPED_TRACE(trial);
    MatrixXd A(n, n), B(n, 1);
    for (double* p = A.data(); p != A.data() + A.size(); ++p) *p = g(rng);
    for (double* p = B.data(); p != B.data() + B.size(); ++p) *p = g(rng);
    VectorXcd poles(n);
    int i = 0;
    for (; i + 1 < n; i += 2) {
      const Complex z(-1.0 - 0.3 * i, 0.5 + 0.2 * i);
      poles(i) = z;
      poles(i + 1) = std::conj(z);
    }
    if (i < n) poles(i) = -0.7;
    const PlacementResult r = PlacePoles(A, B, poles);
    EXPECT_LE(PoleError(A, B, r.K, poles), 1e-8);
    EXPECT_LE((r.achieved_poles - poles).cwiseAbs().maxCoeff(), 1e-8 * 10);
  }
}

TEST(PlacePolesAckermann, RepeatedPoleIsPlacedAndReportedIllConditioned) {
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  VectorXcd poles(2);
  poles << -3.0, -3.0;
  const PlacementResult r = PlacePoles(A, B, poles);
  EXPECT_NEAR(r.K(0, 0), 9.0, 1e-12);
  EXPECT_NEAR(r.K(0, 1), 6.0, 1e-12);
  EXPECT_GT(r.conditioning, 1e6);  // a Jordan block: eigenvectors dependent
}

TEST(PlacePolesRobust, QuadrotorHoverTwelveStatesFourInputs) {
  MatrixXd A, B;
  QuadrotorHover(A, B);
  VectorXcd poles(12);
  poles << Complex(-2, 1), Complex(-2, -1), Complex(-3, 2), Complex(-3, -2), -1.5, -2.5, -4, -5,
      -6, -7, Complex(-8, 3), Complex(-8, -3);
  const PlacementResult r = PlacePoles(A, B, poles);
  EXPECT_EQ(r.method, "kautsky-nichols-van-dooren");
  EXPECT_LE(PoleError(A, B, r.K, poles), 1e-8);
  EXPECT_GE(r.conditioning, 1.0);
  EXPECT_LT(r.conditioning, 1e6);
  EXPECT_FALSE(r.diagnostics.empty());
}

TEST(PlacePolesRobust, RepeatedPolesUpToRankB) {
  MatrixXd A, B;
  QuadrotorHover(A, B);
  // -2 four times = rank(B), the rest distinct.
  VectorXcd poles(12);
  poles << -2, -2, -2, -2, -3, -4, -5, -6, -7, -8, -9, -10;
  const PlacementResult r = PlacePoles(A, B, poles);
  EXPECT_LE(PoleError(A, B, r.K, poles), 1e-8);
  EXPECT_LT(r.conditioning, 1e6);
}

TEST(PlacePolesFailures, PolesNotAssignableWithIndependentEigenvectors) {
  // Controllability indices (4, 4, 2, 2): three poles each of multiplicity
  // four would need four invariant factors of degree 3 (Rosenbrock), which
  // the index 4 rules out, although each multiplicity equals rank(B).
  MatrixXd A, B;
  QuadrotorHover(A, B);
  VectorXcd poles(12);
  poles << -2, -2, -2, -2, -3, -3, -3, -3, -4, -4, -4, -4;
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, B, poles); }), "poles_not_assignable");
}

TEST(PlacePolesRobust, RandomMimoSystems) {
  std::mt19937 rng(17);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 3 + trial % 8;
    const int m = 2 + trial % 3;
    SCOPED_TRACE(trial);
    MatrixXd A(n, n), B(n, m);
    for (double* p = A.data(); p != A.data() + A.size(); ++p) *p = g(rng);
    for (double* p = B.data(); p != B.data() + B.size(); ++p) *p = g(rng);
    VectorXcd poles(n);
    int i = 0;
    for (; i + 1 < n && i < 4; i += 2) {
      poles(i) = Complex(-1.0 - i, 1.0 + i);
      poles(i + 1) = Complex(-1.0 - i, -1.0 - i);
    }
    for (; i < n; ++i) poles(i) = -0.5 - 0.75 * i;
    const PlacementResult r = PlacePoles(A, B, poles);
    EXPECT_LE(PoleError(A, B, r.K, poles), 1e-8);
  }
}

TEST(PlacePolesRobust, ConditioningImprovesOnTheStartingBasis) {
  // The KNV sweeps must not end worse conditioned than one sweep.
  MatrixXd A, B;
  QuadrotorHover(A, B);
  VectorXcd poles(12);
  for (int i = 0; i < 12; ++i) poles(i) = -1.0 - 0.5 * i;
  PlacementOptions one_sweep;
  one_sweep.max_sweeps = 1;
  const PlacementResult first = PlacePoles(A, B, poles, one_sweep);
  const PlacementResult full = PlacePoles(A, B, poles);
  EXPECT_LE(full.conditioning, first.conditioning * (1 + 1e-9));
  EXPECT_LE(PoleError(A, B, full.K, poles), 1e-8);
}

TEST(PlacePolesRobust, RankDeficientBStillPlaces) {
  MatrixXd A(3, 3), B(3, 2);
  A << 0, 1, 0, 0, 0, 1, 1, 2, 3;
  B << 0, 0, 0, 0, 1, 2;  // rank 1
  VectorXcd poles(3);
  poles << -1, -2, -3;
  const PlacementResult r = PlacePoles(A, B, poles);
  EXPECT_LE(PoleError(A, B, r.K, poles), 1e-8);
}

TEST(PlacePolesFailures, WrongShape) {
  const MatrixXd A = MatrixXd::Identity(3, 3);
  VectorXcd poles(2);
  poles << -1, -2;
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, MatrixXd::Ones(3, 1), poles); }), "wrong_shape");
  VectorXcd three(3);
  three << -1, -2, -3;
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, MatrixXd::Ones(2, 1), three); }), "wrong_shape");
}

TEST(PlacePolesFailures, NotFinite) {
  MatrixXd A = MatrixXd::Identity(2, 2);
  A(0, 1) = std::numeric_limits<double>::quiet_NaN();
  VectorXcd poles(2);
  poles << -1, -2;
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, MatrixXd::Ones(2, 1), poles); }), "not_finite");
}

TEST(PlacePolesFailures, NotControllable) {
  MatrixXd A(2, 2), B(2, 1);
  A << 1, 0, 0, 2;
  B << 1, 0;
  VectorXcd poles(2);
  poles << -1, -2;
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, B, poles); }), "not_controllable");
  MatrixXd A4 = MatrixXd::Identity(4, 4), B4 = MatrixXd::Zero(4, 2);
  B4(0, 0) = B4(1, 1) = 1;
  VectorXcd p4(4);
  p4 << -1, -2, -3, -4;
  EXPECT_EQ(FailureOf([&] { PlacePoles(A4, B4, p4); }), "not_controllable");
}

TEST(PlacePolesFailures, MultiplicityExceedsRankB) {
  MatrixXd A, B;
  QuadrotorHover(A, B);
  VectorXcd poles = VectorXcd::Constant(12, -2.0);
  poles(11) = -3;  // -2 eleven times, rank(B) = 4
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, B, poles); }), "multiplicity_exceeds_rank_b");
}

TEST(PlacePolesFailures, MissingConjugate) {
  MatrixXd A, B;
  QuadrotorHover(A, B);
  VectorXcd poles(12);
  for (int i = 0; i < 12; ++i) poles(i) = -1.0 - i;
  poles(0) = Complex(-1, 2);  // no -1 - 2i
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, B, poles); }), "missing_conjugate");
  MatrixXd A2(2, 2), B2(2, 1);
  A2 << 0, 1, 0, 0;
  B2 << 0, 1;
  VectorXcd p2(2);
  p2 << Complex(-1, 1), Complex(-1, 2);
  EXPECT_EQ(FailureOf([&] { PlacePoles(A2, B2, p2); }), "missing_conjugate");
}

// The same pair in other units, x = D z with D spanning 1e-5 .. 1e5
// (A_z = D^-1 A D, B_z = D^-1 B): as given it is refused as uncontrollable
// (its relative rank tests see entries of 1e-10), in balanced units it is
// placed, and the gain is checked on the pair as given.
TEST(PlacePolesBalancing, RescaledControllablePairsArePlaced) {
  MatrixXd A, B;
  QuadrotorHover(A, B);
  Eigen::VectorXd d(12);
  for (int i = 0; i < 12; ++i) d(i) = std::pow(10.0, (i % 2 ? 5.0 : -5.0) * (1.0 - (i / 2) / 6.0));
  const MatrixXd Az = d.cwiseInverse().asDiagonal() * A * d.asDiagonal();
  const MatrixXd Bz = d.cwiseInverse().asDiagonal() * B;
  VectorXcd poles(12);
  for (int i = 0; i < 12; ++i) poles(i) = -1.0 - 0.5 * i;
  PlacementOptions unbalanced;
  unbalanced.balance_min_spread = std::numeric_limits<double>::infinity();
  EXPECT_NE(FailureOf([&] { PlacePoles(Az, Bz, poles, unbalanced); }), "no error");
  const PlacementResult r = PlacePoles(Az, Bz, poles);
  EXPECT_EQ(r.balancing_scale.size(), 12);
  // The check in the original units, where the eigenvalues are computed accurately:
  // A_z - B_z K = D^-1 (A - B K D^-1) D.
  EXPECT_LE(PoleError(A, B, r.K * d.cwiseInverse().asDiagonal(), poles), 1e-6);

  // Single input: a chain of integrators, each state in units 1e5 apart.
  const int n = 5;
  MatrixXd A1 = MatrixXd::Zero(n, n), B1 = MatrixXd::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A1(i, i + 1) = 1;
  B1(n - 1, 0) = 1;
  Eigen::VectorXd d1(n);
  for (int i = 0; i < n; ++i) d1(i) = std::pow(10.0, 5.0 * (i - 2));
  const MatrixXd A1z = d1.cwiseInverse().asDiagonal() * A1 * d1.asDiagonal();
  const MatrixXd B1z = d1.cwiseInverse().asDiagonal() * B1;
  VectorXcd p1(n);
  p1 << -1.0, -2.0, -3.0, Complex(-1, 1), Complex(-1, -1);
  EXPECT_NE(FailureOf([&] { PlacePoles(A1z, B1z, p1, unbalanced); }), "no error");
  const PlacementResult r1 = PlacePoles(A1z, B1z, p1);
  EXPECT_LE(PoleError(A1, B1, r1.K * d1.cwiseInverse().asDiagonal(), p1), 1e-6);
}

// Balancing is a change of units, not of the system: a pair that is truly
// uncontrollable is still refused, with the reason found as given.
TEST(PlacePolesBalancing, UncontrollablePairsStayRefused) {
  MatrixXd A(3, 3), B(3, 1);
  A << 1, 1e4, 0, 0, 2, 0, 0, 0, 3;
  B << 0, 1e-4, 0;
  VectorXcd poles(3);
  poles << -1, -2, -3;
  EXPECT_EQ(FailureOf([&] { PlacePoles(A, B, poles); }), "not_controllable");
}

// A gain that misses its poles is refused with the error and the eigenvector
// conditioning in the message, never returned with the error as a diagnostic.
TEST(PlacePolesFailures, PoleErrorIsAFailureNamingTheConditioning) {
  // A 14-state integrator chain, single input, poles spread from -1 to -1e3:
  // Ackermann's gain grows like the product of the poles' magnitudes.
  const int n = 14;
  MatrixXd A = MatrixXd::Zero(n, n), B = MatrixXd::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
  B(n - 1, 0) = 1;
  VectorXcd poles(n);
  for (int i = 0; i < n; ++i) poles(i) = -std::pow(10.0, 3.0 * i / (n - 1));
  try {
    const PlacementResult r = PlacePoles(A, B, poles);
    ADD_FAILURE() << "placed with a pole error of " << PoleError(A, B, r.K, poles);
  } catch (const NumericalError& e) {
    EXPECT_EQ(e.failure(), "poles_not_achieved");
    EXPECT_NE(std::string(e.what()).find("condition number"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hoverlab::design
