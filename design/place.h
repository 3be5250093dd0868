// Pole placement by state feedback, u = -K x, eig(A - B K) = poles.
// Ackermann for m = 1, robust MIMO (Kautsky-Nichols-Van Dooren) for m > 1.
// Failures throw NumericalError: "too_large" (n above
// PlacementOptions::max_states), "wrong_shape", "not_finite",
// "not_controllable", "multiplicity_exceeds_rank_b", "missing_conjugate",
// "poles_not_assignable" (m > 1: repeated poles whose multiplicities the
// controllability indices of (A, B) do not allow with independent eigenvectors)
// "poles_ill_conditioned" (m > 1, distinct poles: the eigenvector matrix
// KNV reaches is singular to working precision) and "poles_not_achieved"
// (the closed loop misses a requested pole by more than
// PlacementOptions::max_relative_pole_error; the message gives the error and
// the closed-loop eigenvector condition number). The rank-based failures
// and the pole error are tested again on the pair in balanced units
// (design/balance.h) before they are reported: a pair whose states are in
// very different units is placed, not refused.
//
// Dimensions: A n x n, B n x m, poles n (complex ones in conjugate pairs).
// m = 1: Ackermann's formula evaluated in the controller-Hessenberg basis of
// (A, b) (orthogonal reduction, so the controllability matrix there is
// triangular and never formed or inverted); repeated poles are allowed, the
// closed loop then has a Jordan block and `conditioning` reports it.
// m > 1: method 0 of Kautsky, Nichols and Van Dooren, "Robust pole
// assignment in linear state feedback", Int. J. Control 41(5), 1985: the
// closed-loop eigenvectors are chosen, one at a time, in their admissible
// subspaces to be as orthogonal as possible to the others, which minimises
// the eigenvalue sensitivity. A pole may be repeated at most rank(B) times.
// The method, cost and stopping rule are in place.cpp.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace hoverlab::design {

inline constexpr int kPlacementMaxStates = 50;

struct PlacementOptions {
  int max_sweeps = 50;                    // KNV sweeps over all eigenvectors
  double sweep_tolerance = 1e-6;          // stop when |det X| grows by less than this, relatively
  double rank_tolerance = 1e-11;          // relative, for rank(B) and controllability
  double pole_equality_tolerance = 1e-10; // relative distance at which two poles count as equal
  // A result whose achieved poles miss the requested ones by more than this
  // (relative, |achieved - requested| / max(1, |requested|)) throws
  // "poles_not_achieved" instead of being returned: overflow (poles near
  // 1e300) or extreme sensitivity. Loose enough for repeated poles, whose
  // Jordan blocks move by about eps^(1/multiplicity).
  double max_relative_pole_error = 1e-3;
  // Largest n placed. KNV keeps an n x rank(B) subspace per pole (memory
  // n^2 rank(B)) and costs O(n^4) a sweep; bigger problems throw "too_large"
  // before any arithmetic. The time and memory measured at the limit are in
  // place.cpp.
  int max_states = kPlacementMaxStates;
  // When the pair as given fails (not controllable to the rank tolerance, a
  // pole missed, an ill-conditioned eigenvector matrix), it is placed again in
  // balanced units (design/balance.h) if that scaling spans more than this;
  // the result is checked on the pair as given.
  double balance_min_spread = 1e3;
};

struct PlacementResult {
  Eigen::MatrixXd K;
  Eigen::VectorXcd achieved_poles;
  std::string method;                    // "ackermann" or "kautsky-nichols-van-dooren"
  double conditioning = 0;               // 2-norm condition number of the eigenvector matrix
  Eigen::VectorXd balancing_scale;       // D when placed in balanced units (x = D z), else empty
  std::vector<std::string> diagnostics;
};

PlacementResult PlacePoles(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                           const Eigen::VectorXcd& poles);

PlacementResult PlacePoles(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                           const Eigen::VectorXcd& poles, const PlacementOptions& options);

}  // namespace hoverlab::design
