// Algebraic Riccati equations (continuous and discrete) and the LQR gains.
//
// CARE:  A'X E + E'X A - (E'X B + S) R^-1 (B'X E + S') + Q = 0,  K = R^-1 (B'X E + S')
// DARE:  A'X A - E'X E - (A'X B + S)(R + B'X B)^-1 (B'X A + S') + Q = 0,
//        K = (R + B'X B)^-1 (B'X A + S')
// Sign convention: u = -K x, closed loop A - B K. E defaults to identity,
// S (the cross term, called N elsewhere) to zero. Dimensions: A, E, Q n x n;
// B, S n x m; R m x m. The method, its cost and its references are in the
// doc block of riccati.cpp.
//
// Failures throw NumericalError with failure() one of:
//   "too_large" (n or m above RiccatiOptions::max_states / max_inputs),
//   "wrong_shape", "not_finite", "not_symmetric" (Q or R),
//   "r_not_positive_definite" (CARE: R must be positive definite; DARE:
//   positive semidefinite, a singular R is solved), "e_singular", "not_stabilizable",
//   "not_detectable" (a mode Q does not weight lies on the stability
//   boundary; one strictly unstable is solved, with a diagnostic that X is
//   then not the unique positive semidefinite solution),
//   "eigenvalues_on_imaginary_axis" (CARE),
//   "eigenvalues_on_unit_circle" (DARE), "no_convergence", "pencil_singular"
//   (the extended pencil has an eigenvalue 0/0 and determines no X),
//   "solution_ill_conditioned" (the stable Schur vectors U1 are singular to
//   working precision: X would be of order 1 / rcond(U1)),
//   "inaccurate_solution" (the returned X fails its own residual check),
//   "closed_loop_not_stable" (the returned K does not stabilise, checked on
//   eig(A - B K) computed afresh), "gain_not_defined" (DARE: R + B'XB is not
//   positive definite for the computed X), and, from the LQR wrappers only,
//   "cost_not_positive_semidefinite".
// A returned result has passed those checks: X is stabilising, and
// closed_loop_eigenvalues are the eigenvalues of (A - B K, E) for the K
// returned.
#pragma once

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

namespace hoverlab::design {

inline constexpr int kRiccatiMaxStates = 300;

struct RiccatiOptions {
  // Hamiltonian/symplectic eigenvalues closer than this (relative to the
  // pencil's norm) to the stability boundary are reported as on it.
  double boundary_tolerance = 1e-10;
  int max_refinement_iterations = 10;   // Newton(-Kleinman/-Hewer) steps
  double symmetry_tolerance = 1e-10;    // relative, for Q and R
  // Refinement steps are taken while the relative residual is above this
  // value and each step lowers it (at most max_refinement_iterations).
  double refinement_target_residual = 1e-14;
  // Relative rank tolerance of the staircase (PBH) tests for uncontrollable
  // and unobservable modes, scaled by the norm of [A B] (or [A; C]).
  double rank_tolerance = 1e-11;
  // An uncontrollable (unobservable) mode with real part above
  // -marginal_tolerance * max(1, ||A||) (modulus above 1 - marginal_tolerance
  // for the DARE) counts as not stabilisable (not detectable).
  double marginal_tolerance = 1e-8;
  // With E = I and rcond(R) at least this, doubling (and, for the CARE, the
  // 2n x 2n Hamiltonian) is used; otherwise the R-free extended pencil of
  // Arnold and Laub.
  double hamiltonian_min_rcond_r = 1e-8;
  // Structure-preserving doubling (E = I, R well conditioned): at most this
  // many doubling steps, stopping when the relative change of X is below
  // doubling_tolerance; otherwise the Schur method is used.
  int max_doubling_iterations = 60;
  double doubling_tolerance = 1e-10;
  bool use_doubling = true;
  // Split the problem into independent ones when exact zeros of A, B, Q, R
  // and S make it block diagonal under a permutation (riccati.cpp).
  bool decouple = true;
  // Every answer is checked before it is returned (riccati.cpp, CheckAnswer):
  // the residual of the returned X divided by the sum of the Frobenius norms
  // of the equation's terms (A'XE, E'XA, the quadratic term and Q for the
  // CARE) must be at most this, and the closed loop formed with the
  // returned K must be stable. A backward-stable solve gives about n * eps;
  // the default allows four orders of magnitude of conditioning above it.
  // With a descriptor E the bound is at least 10 n eps cond(E) (E enters
  // through its inverse).
  double max_normalized_residual = 1e-10;
  // When the problem as given fails, solve it again in balanced units
  // (design/balance.h: the diagonal state scaling, powers of two, that brings
  // the entries of A, B, Q and S nearest to one in the log domain; used when
  // it spans more than balance_min_spread; E = I only). The answer is checked on the problem as given; if both fail, the
  // first failure is reported.
  bool balance = true;
  double balance_min_spread = 1e3;
  // Largest n (states) and m (inputs) solved: the Schur method works on a
  // 2n x 2n matrix (the pencil on 2n + m), so time grows as n^3 and memory
  // as n^2. Bigger problems throw "too_large" before any arithmetic. The
  // time measured at the limit is in riccati.cpp ("Cost").
  int max_states = kRiccatiMaxStates;
  int max_inputs = kRiccatiMaxStates;
};

// How X was computed (riccati.cpp, "Algorithm").
enum class RiccatiMethod {
  kDoubling,         // structure-preserving doubling (E = I, R well conditioned)
  kHamiltonianSchur, // ordered real Schur form of the 2n x 2n Hamiltonian (CARE)
  kExtendedPencil,   // ordered QZ of the extended pencil (E, ill-conditioned or singular R, DARE)
  kDecoupled,        // split into independent problems, each solved by one of the above
};

// "doubling", "hamiltonian_schur", "extended_pencil", "decoupled".
const char* ToString(RiccatiMethod method);

struct RiccatiResult {
  Eigen::MatrixXd X;                    // stabilising solution, symmetric
  Eigen::MatrixXd K;                    // m x n gain, u = -K x
  Eigen::VectorXcd closed_loop_eigenvalues;  // of (A - B K, E)
  double residual = 0;                  // ||res||_F / max(1, ||X||_F)
  // ||res||_F / (sum of the Frobenius norms of the equation's terms): the
  // backward error the answer was accepted on (RiccatiOptions).
  double normalized_residual = 0;
  // Reciprocal condition (1-norm) of the solve for X: Schur method, LAPACK's
  // estimate for U1 in X = U2 U1^-1; doubling, the smallest over its linear
  // systems (the CARE's Cayley set-up exactly, from the inverse it forms; the
  // DARE's first step estimated).
  double rcond = 0;
  int iterations = 0;                   // refinement iterations taken
  RiccatiMethod method = RiccatiMethod::kDoubling;
  // Retries after the problem as given failed (the answer is still checked
  // on the problem as given): the solve in balanced state units, the
  // descriptor E eliminated (E^-1 A, E^-1 B).
  bool balanced = false;
  bool descriptor_eliminated = false;
  // False when X is known not to be the only positive semidefinite solution:
  // an unstable mode that Q does not weight (X is the stabilising one).
  bool unique_positive_semidefinite = true;
  // The diagonal state scaling x = D z used (empty: none); see RiccatiOptions.
  Eigen::VectorXd balancing_scale;
  std::vector<std::string> diagnostics; // human-readable notes on the solve
};

RiccatiResult ContinuousRiccati(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                const std::optional<Eigen::MatrixXd>& S = std::nullopt,
                                const std::optional<Eigen::MatrixXd>& E = std::nullopt,
                                const RiccatiOptions& options = {});

RiccatiResult DiscreteRiccati(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                              const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                              const std::optional<Eigen::MatrixXd>& S = std::nullopt,
                              const std::optional<Eigen::MatrixXd>& E = std::nullopt,
                              const RiccatiOptions& options = {});

// Continuous LQR: minimises  integral of x'Q x + 2 x'S u + u'R u  subject to
// E x' = A x + B u; u = -K x with K from the CARE above. Same as
// ContinuousRiccati, plus a check that the cost [Q S; S' R] is positive
// semidefinite (failure "cost_not_positive_semidefinite").
RiccatiResult LinearQuadraticRegulator(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                       const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                       const std::optional<Eigen::MatrixXd>& S = std::nullopt,
                                       const std::optional<Eigen::MatrixXd>& E = std::nullopt,
                                       const RiccatiOptions& options = {});

// Discrete LQR: minimises  sum of x'Q x + 2 x'S u + u'R u  subject to
// E x[k+1] = A x[k] + B u[k]; u = -K x with K from the DARE above.
RiccatiResult DiscreteLinearQuadraticRegulator(
    const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
    const Eigen::MatrixXd& R, const std::optional<Eigen::MatrixXd>& S = std::nullopt,
    const std::optional<Eigen::MatrixXd>& E = std::nullopt, const RiccatiOptions& options = {});

}  // namespace hoverlab::design
