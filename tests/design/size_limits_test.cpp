// Size limits of the Riccati solvers and pole placement: refused before any
// arithmetic with the limit in the message ("too_large"), and the problem at
// the limit still solved. Distinct poles that KNV cannot condition are not
// blamed on multiplicities.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <string>

#include "design/place.h"
#include "design/riccati.h"
#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Eigen::MatrixXd;

template <typename F>
NumericalError Failure(F&& f) {
  try {
    f();
  } catch (const NumericalError& e) {
    return e;
  }
  ADD_FAILURE() << "no NumericalError";
  return NumericalError("none", "", "");
}

// A chain of integrators, n states, m inputs on the last states: controllable.
void Chain(int n, int m, MatrixXd& A, MatrixXd& B) {
  A = MatrixXd::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
  B = MatrixXd::Zero(n, m);
  for (int j = 0; j < m; ++j) B(n - 1 - j, m - 1 - j) = 1;
}

TEST(SizeLimits, RiccatiRefusesMoreStatesThanTheLimitBeforeAnyArithmetic) {
  const int n = kRiccatiMaxStates + 1;
  MatrixXd A, B;
  Chain(n, 1, A, B);
  const MatrixXd Q = MatrixXd::Identity(n, n), R = MatrixXd::Identity(1, 1);
  for (auto solve : {&ContinuousRiccati, &DiscreteRiccati, &LinearQuadraticRegulator,
                     &DiscreteLinearQuadraticRegulator}) {
    const NumericalError e = Failure([&] { solve(A, B, Q, R, std::nullopt, std::nullopt, RiccatiOptions{}); });
    EXPECT_EQ(e.failure(), "too_large");
    EXPECT_EQ(e.subject(), "A");
    EXPECT_NE(std::string(e.what()).find("at most " + std::to_string(kRiccatiMaxStates) + " states"),
              std::string::npos)
        << e.what();
  }
}

TEST(SizeLimits, RiccatiLimitIsAnOption) {
  MatrixXd A, B;
  Chain(6, 2, A, B);
  RiccatiOptions small;
  small.max_states = 5;
  EXPECT_EQ(Failure([&] {
              ContinuousRiccati(A, B, MatrixXd::Identity(6, 6), MatrixXd::Identity(2, 2), std::nullopt,
                                std::nullopt, small);
            }).failure(),
            "too_large");
  small.max_states = 6;
  small.max_inputs = 1;
  EXPECT_EQ(Failure([&] {
              ContinuousRiccati(A, B, MatrixXd::Identity(6, 6), MatrixXd::Identity(2, 2), std::nullopt,
                                std::nullopt, small);
            }).subject(),
            "B");
  small.max_inputs = 2;
  EXPECT_NO_THROW(ContinuousRiccati(A, B, MatrixXd::Identity(6, 6), MatrixXd::Identity(2, 2), std::nullopt,
                                    std::nullopt, small));
}

TEST(SizeLimits, PlaceRefusesMoreStatesThanTheLimit) {
  const int n = kPlacementMaxStates + 1;
  MatrixXd A, B;
  Chain(n, 2, A, B);
  Eigen::VectorXcd poles(n);
  for (int i = 0; i < n; ++i) poles(i) = -1.0 - i;
  const NumericalError e = Failure([&] { PlacePoles(A, B, poles); });
  EXPECT_EQ(e.failure(), "too_large");
  EXPECT_NE(std::string(e.what()).find("at most " + std::to_string(kPlacementMaxStates) + " states"),
            std::string::npos)
      << e.what();
}

TEST(SizeLimits, PlaceLimitIsAnOptionAndTheSizeBelowWorks) {
  MatrixXd A, B;
  Chain(8, 2, A, B);
  Eigen::VectorXcd poles(8);
  for (int i = 0; i < 8; ++i) poles(i) = -1.0 - 0.5 * i;
  PlacementOptions small;
  small.max_states = 7;
  EXPECT_EQ(Failure([&] { PlacePoles(A, B, poles, small); }).failure(), "too_large");
  small.max_states = 8;
  const PlacementResult r = PlacePoles(A, B, poles, small);
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(std::abs(r.achieved_poles(i) - poles(i)), 0, 1e-6);
}

TEST(SizeLimits, DistinctPolesThatCannotBeConditionedAreNotBlamedOnMultiplicities) {
  // Two inputs driving two chains of 10 integrators, every pole pushed to -100 .. -233:
  // the closed-loop eigenvector matrix is singular to working precision although
  // every pole is distinct.
  const int n = 20;
  MatrixXd A = MatrixXd::Zero(n, n), B = MatrixXd::Zero(n, 2);
  for (int i = 0; i + 1 < n / 2; ++i) A(i, i + 1) = 1, A(n / 2 + i, n / 2 + i + 1) = 1;
  B(n / 2 - 1, 0) = 1;
  B(n - 1, 1) = 1;
  Eigen::VectorXcd poles(n);
  for (int i = 0; i < n; ++i) poles(i) = -100.0 - 7.0 * i;
  const NumericalError e = Failure([&] { PlacePoles(A, B, poles); });
  EXPECT_EQ(e.failure(), "poles_ill_conditioned") << e.what();
  EXPECT_EQ(std::string(e.what()).find("multiplicit"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("condition number"), std::string::npos) << e.what();
}

TEST(SizeLimits, APlacementThatOverflowsIsRefusedNotReturned) {
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  Eigen::VectorXcd poles(2);
  poles << 1e300, -1;  // the closed loop came out with 0 instead of -1, exit 0
  const NumericalError e = Failure([&] { PlacePoles(A, B, poles); });
  EXPECT_EQ(e.failure(), "poles_not_achieved") << e.what();
  poles << -1e3, -1;  // large but fine
  EXPECT_NO_THROW(PlacePoles(A, B, poles));
}

}  // namespace
}  // namespace hoverlab::design
