// Algebraic Riccati equations by structure-preserving doubling, with Laub's
// Schur method as the fallback, refined by Newton steps.
//
// Definition: see riccati.h (CARE and DARE with cross term S and descriptor E).
//
// Algorithm
//  1. Checks before any arithmetic: shapes, finiteness, symmetry of Q and R,
//     R positive definite (Cholesky), E nonsingular (LU rcond). The DARE
//     needs only R positive semidefinite: with a singular R the gain exists
//     when R + B'XB > 0, and the extended pencil of step 4, which never
//     inverts R, computes X (doubling is skipped; with a cross term S the
//     detectability test, which needs R^-1, is replaced by the check of the
//     returned closed loop).
//  1b. Exact decoupling (SolveDecoupled): if exact zeros make A, B, Q, R, S
//     block diagonal under a permutation, each block is solved on its own
//     by steps 2 to 7 (a symmetric quadrotor at hover: four blocks).
//  2. E = I and R well conditioned (the common case): structure-preserving
//     doubling (SDA; Chu, Fan, Lin, Wang 2004 for the DARE, Chu, Fan, Lin
//     2005 for the CARE through a Cayley transform; see SolveDoubling). Its
//     cost is about 15 n^3 flops a step and it converges quadratically (5
//     steps on a 12-state quadrotor CARE, 13 on a 500 Hz 16-state DARE),
//     where the Schur form of the 2n x 2n Hamiltonian costs about 25 (2n)^3.
//     The result is refined (step 6) and accepted only if it passes the
//     final check (step 8) and its closed loop A - B K is off the stability
//     boundary (the test of step 7), which also proves (A, B) stabilisable.
//     Detectability is implied when Q - S R^-1 S' is positive definite;
//     otherwise the staircase test of step 3 runs first. If doubling breaks
//     down, does not converge or its answer fails, steps 3 to 6 follow.
//  3. The PBH conditions by orthogonal staircase reduction (Van Dooren 1981,
//     as in SLICOT AB01OD): the uncontrollable part of (E^-1 A, E^-1 B) must
//     be stable (else "not_stabilizable") and the unobservable part of
//     (A - B R^-1 S', C) with C'C = Q - S R^-1 S' must have no mode on the
//     stability boundary (else "not_detectable": no stabilising solution
//     exists). An unobservable mode strictly outside is allowed: the
//     stabilising solution is computed and a diagnostic says it is not the
//     unique positive semidefinite one. The test is skipped, with a
//     diagnostic, when Q - S R^-1 S' is indefinite.
//  4. CARE, E = I, R well conditioned: the Hamiltonian
//        H = [F  -G; -Qf  -F'],  F = A - B R^-1 S', G = B R^-1 B', Qf = Q - S R^-1 S'
//     (R^-1 applied through its Cholesky factor), after the scalar scaling
//     X = s Y, s = sqrt(||Qf||/||G||), which balances the two off-diagonal
//     blocks without breaking the Hamiltonian structure. LAPACK dgees with a
//     selection function orders the n stable eigenvalues first (Laub 1979).
//     Otherwise (E != I, R ill conditioned, and every DARE): the extended
//     pencil of Arnold and Laub (1984), as in SLICOT SB02OD,
//        CARE: L = [A 0 B; -Q -A' -S; S' B' R],  M = diag(E, E', 0)
//        DARE: L = [A 0 B; -Q E' -S; S' 0 R],    M = [E 0 0; 0 A' 0; 0 -B' 0]
//     is compressed to 2n x 2n by the orthogonal complement (Householder QR)
//     of its last m columns [B; -S; R], so R is never inverted, and LAPACK
//     dgges with a selection function orders the stable generalized
//     eigenvalues (Re < 0, resp. |.| < 1) first. The cost terms Q, S, R are
//     scaled by 1/s, which scales X by 1/s.
//  5. With [U1; U2] the first n Schur vectors, X = U2 (E U1)^-1 from the LU
//     factorisation of (E U1)' (dgetrf/dgetrs); rcond is dgecon's 1-norm
//     estimate for that factorisation. X is symmetrised.
//  6. Refinement: Newton-Kleinman (CARE) / Hewer (DARE) corrections on the
//     residual, X <- X + D with (A-BK)'D E + E'D (A-BK) = -res(X) (CARE) or
//     (A-BK)'D (A-BK) - E'D E = -res(X) (DARE). D is first computed to a few
//     digits, which is all a correction of a residual near rounding needs, by
//     the squared Smith iteration (on the Cayley transform for the CARE; see
//     SmithCorrection); if that does not converge or does not lower the
//     residual, exactly by Bartels-Stewart on the real Schur form of
//     (A-BK) E^-1 (dgees + dtrsyl, resp. a block-triangular Stein
//     recursion). A step is kept only if it lowers the relative residual; at
//     most max_refinement_iterations steps, and none once the residual is
//     below refinement_target_residual.
//  7. Boundary: any Hamiltonian eigenvalue with |Re| <= tol ||H||_F (pencil:
//     relative to ||L||/||M||), or a count of stable eigenvalues != n, is
//     reported as "eigenvalues_on_imaginary_axis" ("..._unit_circle" for the
//     DARE: ||lambda| - 1| <= tol). The closed loop is checked for
//     stability at the end, so a returned X is always stabilising.
//
//     For the doubling path the same test is made on the eigenvalues of the
//     closed loop (the stable Hamiltonian eigenvalues) that step 8 computes:
//     |Re| <= tol ||H||_F, resp. 1 - |lambda| <= tol, sends the problem to
//     the Schur method, which names the failure.
//  8. Every answer is checked on the problem as given (CheckAnswer): the
//     residual normalised by the sizes of the equation's terms against
//     RiccatiOptions::max_normalized_residual, and the eigenvalues of the
//     returned K's closed loop, computed afresh by LAPACK dgeev (balanced),
//     inside the stable region by more than rounding. These are the
//     closed_loop_eigenvalues returned.
//
// Cost: doubling about 15 n^3 flops a step; the real Schur form of the
// 2n x 2n Hamiltonian about 25 (2n)^3 flops (QZ on the 2n pencil: about
// 66 (2n)^3), plus O(n^3) for the checks, the solve and each refinement step.
// Size limit (RiccatiOptions::max_states, 300): measured with `hoverlab care`
// on a random dense n = 300, m = 30 problem on a 2-core machine shared by
// other jobs (load about 14): 9.2 s and 35 MB by doubling, 43 s and 56 MB on
// the pencil path (E given); n = 500 took 57 s (CARE) and 62 s (DARE) by
// doubling, so about 200 s on the pencil path, which the limit rules out.
//
// References
//  E. K.-W. Chu, H.-Y. Fan, W.-W. Lin, C.-S. Wang, "Structure-preserving
//    algorithms for periodic discrete-time algebraic Riccati equations",
//    Int. J. Control 77(8), 767-788, 2004.
//  E. K.-W. Chu, H.-Y. Fan, W.-W. Lin, "A structure-preserving doubling
//    algorithm for continuous-time algebraic Riccati equations", Linear
//    Algebra Appl. 396, 55-80, 2005.
//  A. J. Laub, "A Schur method for solving algebraic Riccati equations",
//    IEEE Trans. Automat. Control 24(6), 913-921, 1979.
//  W. F. Arnold III and A. J. Laub, "Generalized eigenproblem algorithms and
//    software for algebraic Riccati equations", Proc. IEEE 72(12), 1746-1754, 1984.
//  D. L. Kleinman, "On an iterative technique for Riccati equation
//    computations", IEEE Trans. Automat. Control 13(1), 114-115, 1968.
//  G. A. Hewer, "An iterative technique for the computation of the steady
//    state gains for the discrete optimal regulator", IEEE TAC 16(4), 1971.
//  P. Van Dooren, "The generalized eigenstructure problem in linear system
//    theory", IEEE Trans. Automat. Control 26(1), 111-129, 1981.
#include "design/riccati.h"
#include "design/balance.h"
#include "design/dense_kernels.h"
#include "design/hessenberg_eigenvalues.h"
#include "design/staircase.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "common/errors.h"

extern "C" {
using LapackSelect2 = int (*)(const double*, const double*);
using LapackSelect3 = int (*)(const double*, const double*, const double*);
void dgees_(const char* jobvs, const char* sort, LapackSelect2 select, const int* n, double* a,
            const int* lda, int* sdim, double* wr, double* wi, double* vs, const int* ldvs,
            double* work, const int* lwork, int* bwork, int* info, std::size_t, std::size_t);
void dgges_(const char* jobvsl, const char* jobvsr, const char* sort, LapackSelect3 selctg,
            const int* n, double* a, const int* lda, double* b, const int* ldb, int* sdim,
            double* alphar, double* alphai, double* beta, double* vsl, const int* ldvsl,
            double* vsr, const int* ldvsr, double* work, const int* lwork, int* bwork, int* info,
            std::size_t, std::size_t, std::size_t);
void dgetrf_(const int* m, const int* n, double* a, const int* lda, int* ipiv, int* info);
void dgetrs_(const char* trans, const int* n, const int* nrhs, const double* a, const int* lda,
             const int* ipiv, double* b, const int* ldb, int* info, std::size_t);
void dgecon_(const char* norm, const int* n, const double* a, const int* lda,
             const double* anorm, double* rcond, double* work, int* iwork, int* info,
             std::size_t);
void dgebal_(const char* job, const int* n, double* a, const int* lda, int* ilo, int* ihi,
             double* scale, int* info, std::size_t);
void dgehrd_(const int* n, const int* ilo, const int* ihi, double* a, const int* lda, double* tau,
             double* work, const int* lwork, int* info);
void dhseqr_(const char* job, const char* compz, const int* n, const int* ilo, const int* ihi,
             double* h, const int* ldh, double* wr, double* wi, double* z, const int* ldz,
             double* work, const int* lwork, int* info, std::size_t, std::size_t);
double dlamch_(const char* cmach, std::size_t);
void dtrsyl_(const char* trana, const char* tranb, const int* isgn, const int* m, const int* n,
             const double* a, const int* lda, const double* b, const int* ldb, double* c,
             const int* ldc, double* scale, int* info, std::size_t, std::size_t);
}

namespace hoverlab::design {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;

constexpr double kEps = std::numeric_limits<double>::epsilon();

enum class Kind { kContinuous, kDiscrete };

int SelectLeftHalfPlane(const double* wr, const double* /*wi*/) { return *wr < 0.0 ? 1 : 0; }

int SelectPencilLeftHalfPlane(const double* ar, const double* /*ai*/, const double* beta) {
  return (*beta > 0.0 && *ar < 0.0) ? 1 : 0;
}

int SelectPencilInsideUnitCircle(const double* ar, const double* ai, const double* beta) {
  return std::hypot(*ar, *ai) < *beta ? 1 : 0;
}

std::string ShapeOf(const MatrixXd& M) {
  return std::to_string(M.rows()) + "x" + std::to_string(M.cols());
}

// As an ostream of precision 6 writes v (the standard defines that as printf's "%.6g"),
// without constructing a stream: 682 calls took 3.9 million instructions in the refinement's
// diagnostics on 400 problems (callgrind).
std::string Num(double v) {
  char text[32];
  const int length = std::snprintf(text, sizeof text, "%.6g", v);
  return std::string(text, static_cast<std::size_t>(std::max(0, length)));
}

// The problem after validation: symmetric Q and R, optional parts made explicit.
struct Problem {
  Kind kind;
  int n = 0;
  int m = 0;
  MatrixXd A, B, Q, R, S, E;
  bool has_s = false;
  bool has_e = false;
  Eigen::LLT<MatrixXd> r_chol;  // not usable when r_singular
  double r_rcond = 0;           // 0 when r_singular
  // DARE only: R positive semidefinite and singular. The gain needs only
  // R + B'XB > 0, so the extended pencil (which never inverts R) solves it;
  // doubling and the explicit detectability test with a cross term need R^-1.
  bool r_singular = false;
  Eigen::PartialPivLU<MatrixXd> e_lu;   // of E
  Eigen::PartialPivLU<MatrixXd> et_lu;  // of E'
};

void CheckShape(const MatrixXd& M, Eigen::Index rows, Eigen::Index cols, const char* name) {
  if (M.rows() != rows || M.cols() != cols) {
    throw NumericalError("wrong_shape", name,
                         std::string("expected ") + std::to_string(rows) + "x" +
                             std::to_string(cols) + ", got " + ShapeOf(M));
  }
}

void CheckFinite(const MatrixXd& M, const char* name) {
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      if (!std::isfinite(M(i, j))) {
        throw NumericalError("not_finite", name,
                             "entry (" + std::to_string(i) + ", " + std::to_string(j) +
                                 ") is " + Num(M(i, j)));
      }
    }
  }
}

void CheckSymmetric(const MatrixXd& M, const char* name, double tolerance) {
  const double asym = (M - M.transpose()).norm();
  const double scale = M.norm();
  if (asym > tolerance * scale) {
    throw NumericalError("not_symmetric", name,
                         "||M - M'||_F / ||M||_F = " + Num(asym / scale) + " exceeds " +
                             Num(tolerance));
  }
}

Problem Validate(Kind kind, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                 const MatrixXd& R, const std::optional<MatrixXd>& S,
                 const std::optional<MatrixXd>& E, const RiccatiOptions& options) {
  Problem p;
  p.kind = kind;
  if (A.rows() != A.cols() || A.rows() == 0) {
    throw NumericalError("wrong_shape", "A", "must be square and non-empty, got " + ShapeOf(A));
  }
  p.n = static_cast<int>(A.rows());
  if (B.rows() != A.rows() || B.cols() == 0) {
    throw NumericalError("wrong_shape", "B",
                         "must have " + std::to_string(p.n) + " rows and at least one column, got " +
                             ShapeOf(B));
  }
  p.m = static_cast<int>(B.cols());
  if (p.n > options.max_states) {
    throw NumericalError("too_large", "A",
                         "is " + ShapeOf(A) + "; the Riccati solvers take at most " +
                             std::to_string(options.max_states) + " states (time grows as n^3)");
  }
  if (p.m > options.max_inputs) {
    throw NumericalError("too_large", "B",
                         "is " + ShapeOf(B) + "; the Riccati solvers take at most " +
                             std::to_string(options.max_inputs) + " inputs");
  }
  CheckShape(Q, p.n, p.n, "Q");
  CheckShape(R, p.m, p.m, "R");
  if (S) CheckShape(*S, p.n, p.m, "S");
  if (E) CheckShape(*E, p.n, p.n, "E");
  CheckFinite(A, "A");
  CheckFinite(B, "B");
  CheckFinite(Q, "Q");
  CheckFinite(R, "R");
  if (S) CheckFinite(*S, "S");
  if (E) CheckFinite(*E, "E");
  CheckSymmetric(Q, "Q", options.symmetry_tolerance);
  CheckSymmetric(R, "R", options.symmetry_tolerance);

  p.A = A;
  p.B = B;
  p.Q = 0.5 * (Q + Q.transpose());
  p.R = 0.5 * (R + R.transpose());
  p.has_s = S.has_value() && S->norm() > 0.0;
  p.S = p.has_s ? *S : MatrixXd::Zero(p.n, p.m);
  p.has_e = E.has_value() && !E->isIdentity(0.0);
  p.E = p.has_e ? *E : MatrixXd::Identity(p.n, p.n);

  p.r_chol.compute(p.R);
  const VectorXd r_diag = p.r_chol.matrixLLT().diagonal();
  if (p.r_chol.info() != Eigen::Success || r_diag.minCoeff() <= 0.0) {
    const VectorXd r_eig =
        Eigen::SelfAdjointEigenSolver<MatrixXd>(p.R, Eigen::EigenvaluesOnly).eigenvalues();
    const double scale = std::max(std::abs(r_eig.minCoeff()), std::abs(r_eig.maxCoeff()));
    const bool semidefinite = r_eig.minCoeff() >= -1e3 * kEps * p.m * scale;
    if (kind == Kind::kContinuous || !semidefinite) {
      throw NumericalError("r_not_positive_definite", "R",
                           std::string(kind == Kind::kContinuous
                                           ? "must be positive definite for the CARE (K = R^-1 (B'X E + S'))"
                                           : "must be positive semidefinite for the DARE") +
                               "; Cholesky factorisation failed, smallest eigenvalue " + Num(r_eig.minCoeff()));
    }
    p.r_singular = true;
    // R + B'XB > 0 needs every direction of u that R does not cost to act
    // on the state or be costed through S: [B; S; R] of full column rank
    // (otherwise the pencil is singular and has no eigenvalues to order).
    MatrixXd stacked(2 * p.n + p.m, p.m);
    stacked << p.B, p.S, p.R;
    Eigen::ColPivHouseholderQR<MatrixXd> qr(stacked);
    qr.setThreshold(1e3 * kEps * static_cast<double>(2 * p.n + p.m));
    if (qr.rank() < p.m) {
      throw NumericalError("gain_not_defined", "R + B'XB",
                           "R is singular and " + std::to_string(p.m - qr.rank()) +
                               " direction(s) of the input neither act on the state (B) nor cost anything (R, S): "
                               "R + B'XB is singular for every X, so no gain K exists");
    }
  }
  p.r_rcond = p.r_singular ? 0.0 : p.r_chol.rcond();
  if (p.has_e) {
    p.e_lu.compute(p.E);
    p.et_lu.compute(p.E.transpose());
    const double rc = p.e_lu.rcond();
    if (!(rc > static_cast<double>(p.n) * kEps)) {
      throw NumericalError("e_singular", "E", "reciprocal condition number " + Num(rc));
    }
  }
  return p;
}

// The uncontrollable part Au of (A, B) (possibly 0 x 0), design/staircase.h.
MatrixXd UncontrollablePart(const MatrixXd& A, const MatrixXd& B, double relative_tolerance) {
  return StaircaseReduction(A, B, relative_tolerance).uncontrollable;
}

// The eigenvalue of `part` that is furthest on the wrong side, or none.
std::optional<std::complex<double>> WorstMode(const MatrixXd& part, Kind kind, double threshold) {
  if (part.rows() == 0) return std::nullopt;
  const VectorXcd ev = Eigen::EigenSolver<MatrixXd>(part, false).eigenvalues();
  std::optional<std::complex<double>> worst;
  double worst_value = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    const double v = kind == Kind::kContinuous ? ev(i).real() : std::abs(ev(i)) - 1.0;
    if (v > threshold && v > worst_value) {
      worst_value = v;
      worst = ev(i);
    }
  }
  return worst;
}

std::string ComplexText(std::complex<double> z) {
  return Num(z.real()) + (z.imag() < 0 ? " - " : " + ") + Num(std::abs(z.imag())) + "i";
}

double MarginalThreshold(const Problem& p, const RiccatiOptions& options, const MatrixXd& A) {
  const double a_norm = std::max(1.0, A.norm());
  return p.kind == Kind::kContinuous ? -options.marginal_tolerance * a_norm
                                     : -options.marginal_tolerance;
}

// (E^-1 A, E^-1 B): the explicit system the PBH tests look at.
std::pair<MatrixXd, MatrixXd> ExplicitPair(const Problem& p) {
  if (!p.has_e) return {p.A, p.B};
  return {p.e_lu.solve(p.A), p.e_lu.solve(p.B)};
}

// PBH stabilisability through the staircase form. Adds diagnostics; throws on failure.
void CheckStabilizable(const Problem& p, const RiccatiOptions& options,
                       std::vector<std::string>& diagnostics) {
  const auto [A, B] = ExplicitPair(p);
  const double threshold = MarginalThreshold(p, options, A);
  const MatrixXd uncontrollable = UncontrollablePart(A, B, options.rank_tolerance);
  if (auto mode = WorstMode(uncontrollable, p.kind, threshold)) {
    throw NumericalError(
        "not_stabilizable", "(A, B)",
        "uncontrollable mode " + ComplexText(*mode) +
            (p.kind == Kind::kContinuous ? " is not in the open left half plane"
                                         : " is not inside the unit circle") +
            " (" + std::to_string(uncontrollable.rows()) + " uncontrollable modes)");
  }
  if (uncontrollable.rows() > 0) {
    diagnostics.push_back(std::to_string(uncontrollable.rows()) +
                          " uncontrollable modes, all stable");
  }
}

// Q - S R^-1 S' (E^-T (.) E^-1 for a descriptor system): the weight whose
// square root C enters the detectability test.
MatrixXd FreeStateWeight(const Problem& p) {
  HOVERLAB_CHECK(!(p.has_s && p.r_singular), "Q - S R^-1 S' needs a nonsingular R");
  MatrixXd Qf = p.Q;
  if (p.has_s) {
    const MatrixXd V = p.r_chol.matrixL().solve(p.S.transpose());  // L^-1 S'
    Qf -= V.transpose() * V;
  }
  if (p.has_e) {
    const MatrixXd W = p.et_lu.solve(Qf);
    Qf = p.et_lu.solve(W.transpose());
  }
  return 0.5 * (Qf + Qf.transpose());
}

// Qf positive definite (with rcond above the staircase's rank tolerance):
// then every mode is weighted and (Q, A) is observable, so detectable.
bool WeightPositiveDefinite(const Problem& p, const RiccatiOptions& options) {
  const Eigen::LLT<MatrixXd> llt(FreeStateWeight(p));
  return llt.info() == Eigen::Success && llt.rcond() > options.rank_tolerance;
}

// PBH detectability of (A - B R^-1 S', C), C'C = Qf, through the staircase
// form of the dual pair. Adds diagnostics; throws on failure. Returns false
// when an unstable mode is not weighted (the stabilising X is then not the
// unique positive semidefinite solution).
bool CheckDetectable(const Problem& p, const RiccatiOptions& options,
                     std::vector<std::string>& diagnostics) {
  if (p.has_s && p.r_singular) {
    diagnostics.push_back("R is singular with a cross term S: the detectability test (which needs R^-1) is "
                          "skipped; the closed loop of the returned X is checked instead");
    return true;
  }
  const auto [A, B] = ExplicitPair(p);
  const double threshold = MarginalThreshold(p, options, A);
  MatrixXd F = A;
  if (p.has_s) F -= B * p.r_chol.solve(p.S.transpose());
  // The observability test of a descriptor pair uses E^-T Qf E^-1 with E^-1 A.
  const MatrixXd Qf = FreeStateWeight(p);
  Eigen::SelfAdjointEigenSolver<MatrixXd> qe(Qf);
  const VectorXd lam = qe.eigenvalues();
  const double lam_max = std::max(std::abs(lam.minCoeff()), std::abs(lam.maxCoeff()));
  if (lam_max > 0.0 && lam.minCoeff() < -1e3 * kEps * p.n * lam_max) {
    diagnostics.push_back("Q - S R^-1 S' is indefinite (smallest eigenvalue " +
                          Num(lam.minCoeff()) + "); detectability test skipped");
    return true;
  }
  std::vector<Eigen::Index> keep;
  for (Eigen::Index i = 0; i < lam.size(); ++i) {
    if (lam(i) > 1e3 * kEps * p.n * lam_max) keep.push_back(i);
  }
  MatrixXd Ct(p.n, static_cast<Eigen::Index>(keep.size()));  // C'
  for (std::size_t j = 0; j < keep.size(); ++j) {
    Ct.col(static_cast<Eigen::Index>(j)) =
        qe.eigenvectors().col(keep[j]) * std::sqrt(lam(keep[j]));
  }
  const MatrixXd unobservable = UncontrollablePart(F.transpose(), Ct, options.rank_tolerance);
  if (unobservable.rows() == 0) return true;
  // A mode Q does not see on the stability boundary leaves the Hamiltonian
  // (symplectic pencil) with eigenvalues on it: no stabilising solution. An
  // unseen mode strictly outside does not: the stabilising solution exists
  // (the pair is stabilisable, tested first), but it is then not the only
  // positive semidefinite solution, since leaving that mode alone costs
  // nothing (Lancaster and Rodman, "Algebraic Riccati Equations", 1995).
  const double band = -threshold;
  std::optional<std::complex<double>> on_boundary, unstable;
  const VectorXcd modes = Eigen::EigenSolver<MatrixXd>(unobservable, false).eigenvalues();
  for (Eigen::Index i = 0; i < modes.size(); ++i) {
    const double v = p.kind == Kind::kContinuous ? modes(i).real() : std::abs(modes(i)) - 1.0;
    if (std::abs(v) <= band) on_boundary = modes(i);
    else if (v > band) unstable = modes(i);
  }
  if (on_boundary) {
    throw NumericalError(
        "not_detectable", "(Q, A)",
        "mode " + ComplexText(*on_boundary) + " is not weighted by Q - S R^-1 S' and lies " +
            (p.kind == Kind::kContinuous ? "on the imaginary axis" : "on the unit circle") +
            ", so no stabilising solution exists (" + std::to_string(unobservable.rows()) +
            " unobservable modes)");
  }
  if (unstable) {
    diagnostics.push_back("mode " + ComplexText(*unstable) + " is unstable and not weighted by Q - S R^-1 S': X is "
                          "the stabilising solution, not the unique positive semidefinite one (" +
                          std::to_string(unobservable.rows()) + " unobservable modes)");
    return false;
  }
  diagnostics.push_back(std::to_string(unobservable.rows()) + " modes not weighted by Q, all stable");
  return true;
}

// X = U2 (E U1)^-1 by LU of (E U1); returns rcond of that factorisation.
double SolveForX(const Problem& p, const MatrixXd& U1, const MatrixXd& U2, MatrixXd& X) {
  const int n = p.n;
  MatrixXd EU1 = p.has_e ? MatrixXd(p.E * U1) : U1;
  const double anorm = EU1.cwiseAbs().colwise().sum().maxCoeff();
  std::vector<int> ipiv(static_cast<std::size_t>(n));
  int info = 0;
  dgetrf_(&n, &n, EU1.data(), &n, ipiv.data(), &info);
  if (info > 0) return 0.0;
  double rcond = 0;
  std::vector<double> work(static_cast<std::size_t>(4 * n));
  std::vector<int> iwork(static_cast<std::size_t>(n));
  dgecon_("1", &n, EU1.data(), &n, &anorm, &rcond, work.data(), iwork.data(), &info, 1);
  // X (E U1) = U2  <=>  (E U1)' X' = U2'.
  MatrixXd Xt = U2.transpose();
  dgetrs_("T", &n, &n, EU1.data(), &n, ipiv.data(), Xt.data(), &n, &info, 1);
  X = 0.5 * (Xt + Xt.transpose());
  return rcond;
}

// K and the residual for the current X.
struct Evaluation {
  MatrixXd K;
  MatrixXd residual_matrix;
  double residual = 0;
  // The sum of the Frobenius norms of the equation's terms (CARE: A'XE,
  // E'XA, the quadratic term, Q; DARE: A'XA, E'XE, the quadratic term, Q):
  // the scale of the rounding in residual_matrix, and the divisor of the
  // normalised residual the answer is accepted on (CheckAnswer).
  double terms = 0;
  bool gain_defined = true;  // DARE: false when R + B'XB is not positive definite
};

Evaluation Evaluate(const Problem& p, const MatrixXd& X) {
  Evaluation e;
  e.terms = p.Q.norm();
  if (p.kind == Kind::kContinuous) {
    const MatrixXd XE = p.has_e ? MatrixXd(X * p.E) : X;
    MatrixXd BtXE_S = p.S.transpose();  // m x n
    Multiply(BtXE_S, p.B.transpose(), XE, /*accumulate=*/true);
    e.K = p.r_chol.solve(BtXE_S);
    MatrixXd AtXE(p.n, p.n), quadratic(p.n, p.n);
    Multiply(AtXE, p.A.transpose(), XE);
    Multiply(quadratic, BtXE_S.transpose(), e.K);
    e.residual_matrix = AtXE + AtXE.transpose() - quadratic + p.Q;
    e.terms += 2.0 * AtXE.norm() + quadratic.norm();
  } else {
    const MatrixXd XB = X * p.B;
    const MatrixXd XA = X * p.A;
    const MatrixXd BtXA_S = p.B.transpose() * XA + p.S.transpose();
    const MatrixXd RBXB = p.R + p.B.transpose() * XB;
    const Eigen::LLT<MatrixXd> rbxb(0.5 * (RBXB + RBXB.transpose()));
    e.gain_defined = rbxb.info() == Eigen::Success && rbxb.matrixLLT().diagonal().minCoeff() > 0.0;
    e.K = rbxb.solve(BtXA_S);
    const MatrixXd EXE = p.has_e ? MatrixXd(p.E.transpose() * X * p.E) : X;
    const MatrixXd AtXA = p.A.transpose() * XA;
    const MatrixXd quadratic = BtXA_S.transpose() * e.K;
    e.residual_matrix = AtXA - EXE - quadratic + p.Q;
    e.terms += AtXA.norm() + EXE.norm() + quadratic.norm();
  }
  e.residual_matrix = (0.5 * (e.residual_matrix + e.residual_matrix.transpose())).eval();
  e.residual = e.residual_matrix.norm() / std::max(1.0, X.norm());
  if (!e.gain_defined || !e.K.allFinite()) e.residual = std::numeric_limits<double>::infinity();
  return e;
}

// Real Schur form T = U' M U (no ordering). Returns false if QR failed.
bool RealSchur(const MatrixXd& M, MatrixXd& T, MatrixXd& U) {
  const int n = static_cast<int>(M.rows());
  T = M;
  U.resize(n, n);
  int sdim = 0;
  int info = 0;
  std::vector<double> wr(static_cast<std::size_t>(n)), wi(static_cast<std::size_t>(n));
  const int lwork = std::max(1, 6 * n);
  std::vector<double> work(static_cast<std::size_t>(lwork));
  dgees_("V", "N", nullptr, &n, T.data(), &n, &sdim, wr.data(), wi.data(), U.data(), &n,
         work.data(), &lwork, nullptr, &info, 1, 1);
  return info == 0;
}

// Solves T' Y + Y T = C (continuous) or T' Y T - Y = C (discrete), T upper
// quasi-triangular. Returns false when a diagonal block system is singular.
bool SolveTriangularLyapunov(const MatrixXd& T, MatrixXd& C, Kind kind) {
  const int n = static_cast<int>(T.rows());
  if (kind == Kind::kContinuous) {
    const int isgn = 1;
    double scale = 1.0;
    int info = 0;
    dtrsyl_("T", "N", &isgn, &n, &n, T.data(), &n, T.data(), &n, C.data(), &n, &scale, &info, 1,
            1);
    if (info < 0 || scale == 0.0) return false;
    if (scale != 1.0) C /= scale;
    return true;
  }
  // Discrete: blocks of T (1x1 or 2x2); sum_{k<=i,l<=j} T_ki' Y_kl T_lj - Y_ij = C_ij,
  // solved block by block, column-blocks left to right, rows top to bottom.
  std::vector<int> start;
  for (int i = 0; i < n;) {
    start.push_back(i);
    i += (i + 1 < n && T(i + 1, i) != 0.0) ? 2 : 1;
  }
  start.push_back(n);
  const int nb = static_cast<int>(start.size()) - 1;
  MatrixXd Y = MatrixXd::Zero(n, n);
  for (int bj = 0; bj < nb; ++bj) {
    const int j0 = start[static_cast<std::size_t>(bj)];
    const int q = start[static_cast<std::size_t>(bj) + 1] - j0;
    const int jend = j0 + q;
    // YT_j = Y[:, 0:jend] T[0:jend, j-block], updated as rows of Y become known.
    for (int bi = 0; bi < nb; ++bi) {
      const int i0 = start[static_cast<std::size_t>(bi)];
      const int pdim = start[static_cast<std::size_t>(bi) + 1] - i0;
      const int iend = i0 + pdim;
      // Known part: T[0:iend, i]' * Y[0:iend, 0:jend] * T[0:jend, j] with Y_ij still 0.
      const MatrixXd rhs = C.block(i0, j0, pdim, q) -
                           T.block(0, i0, iend, pdim).transpose() *
                               (Y.topLeftCorner(iend, jend) * T.block(0, j0, jend, q));
      // T_ii' Y_ij T_jj - Y_ij = rhs  ->  (T_jj' (x) T_ii' - I) vec(Y_ij) = vec(rhs).
      const MatrixXd Tii = T.block(i0, i0, pdim, pdim);
      const MatrixXd Tjj = T.block(j0, j0, q, q);
      MatrixXd kron(pdim * q, pdim * q);
      for (int a = 0; a < q; ++a) {
        for (int b = 0; b < q; ++b) {
          kron.block(a * pdim, b * pdim, pdim, pdim) = Tjj(b, a) * Tii.transpose();
        }
      }
      kron -= MatrixXd::Identity(pdim * q, pdim * q);
      Eigen::FullPivLU<MatrixXd> lu(kron);
      if (!lu.isInvertible()) return false;
      const VectorXd v = lu.solve(Eigen::Map<const VectorXd>(rhs.data(), pdim * q));
      Y.block(i0, j0, pdim, q) = Eigen::Map<const MatrixXd>(v.data(), pdim, q);
    }
  }
  C = Y;
  return true;
}

// An LU factorisation whose pivots (the diagonal of its U) do not show a (numerically) singular
// matrix: all above n eps times the largest.
bool PivotsNonsingular(const Eigen::Ref<const MatrixXd>& lu) {
  const auto pivots = lu.diagonal().cwiseAbs();
  return pivots.minCoeff() > static_cast<double>(lu.rows()) * kEps * pivots.maxCoeff();
}

double LogAbsDeterminant(const Eigen::Ref<const MatrixXd>& lu) { return lu.diagonal().cwiseAbs().array().log().sum(); }

// The closed loop of the Newton (Kleinman / Hewer) equation for the current X and its right-hand
// side, with a descriptor E taken out (Ac E^-1, E^-T rhs E^-1), so the equation has E = I:
//   CARE: Ac' D + D Ac = -res,   DARE: Ac' D Ac - D = -res.
struct NewtonEquation {
  MatrixXd Ac;
  MatrixXd rhs;  // -res
};

// A - B K, the closed loop of the gain K.
MatrixXd ClosedLoop(const Problem& p, const MatrixXd& K) {
  MatrixXd BK(p.n, p.n);
  Multiply(BK, p.B, K);
  return p.A - BK;
}

NewtonEquation NewtonEquationOf(const Problem& p, const Evaluation& e) {
  NewtonEquation q{ClosedLoop(p, e.K), -e.residual_matrix};
  if (p.has_e) {
    q.Ac = p.et_lu.solve(q.Ac.transpose()).transpose();
    const MatrixXd W = p.et_lu.solve(q.rhs);
    q.rhs = p.et_lu.solve(W.transpose());
  }
  return q;
}

// One Newton correction D for the current X by Bartels-Stewart on the real
// Schur form of the closed loop; false if the Lyapunov (Stein) solve failed.
bool NewtonCorrection(const Problem& p, const Evaluation& e, MatrixXd& D) {
  const NewtonEquation q = NewtonEquationOf(p, e);
  MatrixXd T, U;
  if (!RealSchur(q.Ac, T, U)) return false;
  MatrixXd C = U.transpose() * q.rhs * U;
  if (!SolveTriangularLyapunov(T, C, p.kind)) return false;
  D = U * C * U.transpose();
  D = (0.5 * (D + D.transpose())).eval();
  return D.allFinite();
}

// The same correction to a few digits, by the squared Smith iteration (R. A. Smith, "Matrix
// equation XA + BX = C", SIAM J. Appl. Math. 16(1), 1968): D = sum_k S'^k T S^k, summed 2^j
// terms at a time (D += S' D S, S = S^2), with
//   DARE: S = Ac, T = -rhs = res;
//   CARE: the Cayley transform S = (Ac - g I)^-1 (Ac + g I), T = 2 g (Ac - g I)^-T res (Ac - g I)^-1,
//         g the geometric mean of |eig(Ac)| (|det Ac|^(1/n)), which maps the closed loop's
//         eigenvalues into the unit disc (Ac' D + D Ac = -res is then D = S' D S + T).
// A residual already near rounding needs only a few digits of D: a relative error d in D leaves
// a residual of about d times the present one. So the sum stops once the next block is below
// kSmithTail of it (||S||_F^2 <= kSmithTail), after a few squarings of n x n products, which on
// dense 12-state problems cost less than half of the Schur form and its vectors (callgrind on
// bench/compare_riccati_cli.py's problems: the refinement went from 144 M to 65 M instructions).
// Returns false when it does not get there in kSmithMaxSquarings (a closed loop near the
// boundary, or a singular Cayley shift); Refine then takes the Schur form's exact correction, as
// it does when this step does not lower the residual.
constexpr double kSmithTail = 1e-4;
constexpr int kSmithMaxSquarings = 12;

bool SmithCorrection(const Problem& p, const Evaluation& e, MatrixXd& D) {
  const Eigen::Index n = p.n;
  const NewtonEquation q = NewtonEquationOf(p, e);
  MatrixXd S;
  if (p.kind == Kind::kContinuous) {
    const double g = std::exp(LogAbsDeterminant(SmallLu(q.Ac).lu()) / static_cast<double>(n));
    if (!std::isfinite(g) || !(g > 0.0)) return false;
    const SmallLu lu(q.Ac - g * MatrixXd::Identity(n, n));
    if (!PivotsNonsingular(lu.lu())) return false;
    MatrixXd inverse_t(n, n);  // (Ac - g I)^-T
    lu.SolveTransposed(MatrixXd::Identity(n, n), inverse_t);
    S.resize(n, n);
    Multiply(S, inverse_t.transpose(), q.Ac + g * MatrixXd::Identity(n, n));
    MatrixXd T(n, n);
    Multiply(T, inverse_t, q.rhs);
    D.resize(n, n);
    Multiply(D, T, inverse_t.transpose());
    D *= -2.0 * g;
  } else {
    S = q.Ac;
    D = -q.rhs;
  }
  MatrixXd SD(n, n), St(n, n), Next(n, n);
  for (int j = 0; j < kSmithMaxSquarings; ++j) {
    Multiply(SD, D, S);
    St = S.transpose();
    Multiply(D, St, SD, /*accumulate=*/true);
    Multiply(Next, S, S);
    S.swap(Next);
    if (!S.allFinite()) return false;
    if (S.squaredNorm() <= kSmithTail) {
      D = (0.5 * (D + D.transpose())).eval();
      return D.allFinite();
    }
  }
  return false;
}

double ScaleFactor(double q_norm, double g_norm) {
  if (!(q_norm > 0.0) || !(g_norm > 0.0)) return 1.0;
  return std::sqrt(q_norm / g_norm);
}

struct SchurSolution {
  MatrixXd X;
  VectorXcd stable_eigenvalues;
  double rcond = 0;
};

[[noreturn]] void ThrowBoundary(Kind kind, const std::string& detail) {
  if (kind == Kind::kContinuous) {
    throw NumericalError("eigenvalues_on_imaginary_axis", "Hamiltonian",
                         detail + "; no stabilising solution can be computed reliably");
  }
  throw NumericalError("eigenvalues_on_unit_circle", "symplectic pencil",
                       detail + "; no stabilising solution can be computed reliably");
}

// The equation without its cross term: F = A - B R^-1 S', G = B R^-1 B',
// Qf = Q - S R^-1 S', with R^-1 applied through its Cholesky factor L
// (G = W'W, W = L^-1 B'; V = L^-1 S').
struct FreeForm {
  MatrixXd F, G, Qf;
};

FreeForm CrossTermFree(const Problem& p) {
  const MatrixXd W = p.r_chol.matrixL().solve(p.B.transpose());
  FreeForm f{p.A, W.transpose() * W, p.Q};
  if (p.has_s) {
    const MatrixXd V = p.r_chol.matrixL().solve(p.S.transpose());
    f.F -= W.transpose() * V;
    f.Qf -= V.transpose() * V;
  }
  return f;
}

SchurSolution SolveHamiltonian(const Problem& p, const RiccatiOptions& options,
                               std::vector<std::string>& diagnostics) {
  const int n = p.n;
  const int n2 = 2 * n;
  const auto [F, G, Qf] = CrossTermFree(p);
  const double s = ScaleFactor(Qf.norm(), G.norm());
  MatrixXd H(n2, n2);
  H.topLeftCorner(n, n) = F;
  H.topRightCorner(n, n) = -s * G;
  H.bottomLeftCorner(n, n) = -Qf / s;
  H.bottomRightCorner(n, n) = -F.transpose();
  const double h_norm = H.norm();

  int sdim = 0;
  int info = 0;
  std::vector<double> wr(static_cast<std::size_t>(n2)), wi(static_cast<std::size_t>(n2));
  MatrixXd U(n2, n2);
  std::vector<int> bwork(static_cast<std::size_t>(n2));
  int lwork = -1;
  double wquery = 0;
  dgees_("V", "S", SelectLeftHalfPlane, &n2, H.data(), &n2, &sdim, wr.data(), wi.data(),
         U.data(), &n2, &wquery, &lwork, bwork.data(), &info, 1, 1);
  lwork = std::max(3 * n2, static_cast<int>(wquery));
  std::vector<double> work(static_cast<std::size_t>(lwork));
  dgees_("V", "S", SelectLeftHalfPlane, &n2, H.data(), &n2, &sdim, wr.data(), wi.data(),
         U.data(), &n2, work.data(), &lwork, bwork.data(), &info, 1, 1);
  if (info > 0 && info <= n2) {
    throw NumericalError("no_convergence", "Hamiltonian",
                         "the QR algorithm did not converge (dgees info " + std::to_string(info) +
                             ")");
  }
  double min_abs_re = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n2; ++i) min_abs_re = std::min(min_abs_re, std::abs(wr[static_cast<std::size_t>(i)]));
  if (info > n2 || sdim != n || min_abs_re <= options.boundary_tolerance * h_norm) {
    ThrowBoundary(Kind::kContinuous,
                  "smallest |Re(lambda)| = " + Num(min_abs_re) + " relative to ||H||_F = " +
                      Num(h_norm) + ", " + std::to_string(sdim) + " of " + std::to_string(n2) +
                      " eigenvalues stable");
  }
  SchurSolution sol;
  sol.stable_eigenvalues.resize(n);
  for (int i = 0; i < n; ++i) {
    sol.stable_eigenvalues(i) = {wr[static_cast<std::size_t>(i)], wi[static_cast<std::size_t>(i)]};
  }
  sol.rcond = SolveForX(p, U.topLeftCorner(n, n), U.bottomLeftCorner(n, n), sol.X);
  sol.X *= s;
  diagnostics.push_back("method: ordered real Schur form of the 2n x 2n Hamiltonian (scaling " +
                        Num(s) + ")");
  return sol;
}

SchurSolution SolvePencil(const Problem& p, const RiccatiOptions& options,
                          std::vector<std::string>& diagnostics) {
  const int n = p.n;
  const int m = p.m;
  const int n2 = 2 * n;
  const int N = n2 + m;
  const double b_norm = p.B.norm();
  const double s = b_norm > 0.0 ? ScaleFactor(p.Q.norm() * p.R.norm(), b_norm * b_norm) : 1.0;
  const MatrixXd Qs = p.Q / s;
  const MatrixXd Ss = p.S / s;
  const MatrixXd Rs = p.R / s;
  MatrixXd L = MatrixXd::Zero(N, N);
  MatrixXd M = MatrixXd::Zero(N, N);
  L.block(0, 0, n, n) = p.A;
  L.block(0, n2, n, m) = p.B;
  L.block(n, 0, n, n) = -Qs;
  L.block(n, n2, n, m) = -Ss;
  L.block(n2, 0, m, n) = Ss.transpose();
  L.block(n2, n2, m, m) = Rs;
  M.block(0, 0, n, n) = p.E;
  if (p.kind == Kind::kContinuous) {
    L.block(n, n, n, n) = -p.A.transpose();
    L.block(n2, n, m, n) = p.B.transpose();
    M.block(n, n, n, n) = p.E.transpose();
  } else {
    L.block(n, n, n, n) = p.E.transpose();
    M.block(n, n, n, n) = p.A.transpose();
    M.block(n2, n, m, n) = -p.B.transpose();
  }
  // Compress: rows orthogonal to the last m columns of L.
  Eigen::HouseholderQR<MatrixXd> qr(L.rightCols(m));
  const MatrixXd Qh = qr.householderQ();
  const MatrixXd Z = Qh.rightCols(n2);  // N x 2n, Z' L[:, 2n:] = 0
  MatrixXd Lc = Z.transpose() * L.leftCols(n2);
  MatrixXd Mc = Z.transpose() * M.leftCols(n2);
  const double l_norm = Lc.norm();
  const double m_norm = Mc.norm();

  int sdim = 0;
  int info = 0;
  std::vector<double> ar(static_cast<std::size_t>(n2)), ai(static_cast<std::size_t>(n2)),
      beta(static_cast<std::size_t>(n2));
  MatrixXd VSL(n2, n2), VSR(n2, n2);
  std::vector<int> bwork(static_cast<std::size_t>(n2));
  const LapackSelect3 select = p.kind == Kind::kContinuous ? SelectPencilLeftHalfPlane
                                                           : SelectPencilInsideUnitCircle;
  int lwork = -1;
  double wquery = 0;
  dgges_("V", "V", "S", select, &n2, Lc.data(), &n2, Mc.data(), &n2, &sdim, ar.data(), ai.data(),
         beta.data(), VSL.data(), &n2, VSR.data(), &n2, &wquery, &lwork, bwork.data(), &info, 1,
         1, 1);
  lwork = std::max(8 * n2 + 16, static_cast<int>(wquery));
  std::vector<double> work(static_cast<std::size_t>(lwork));
  dgges_("V", "V", "S", select, &n2, Lc.data(), &n2, Mc.data(), &n2, &sdim, ar.data(), ai.data(),
         beta.data(), VSL.data(), &n2, VSR.data(), &n2, work.data(), &lwork, bwork.data(), &info,
         1, 1, 1);
  if (info > 0 && info <= n2) {
    throw NumericalError("no_convergence", "Riccati pencil",
                         "the QZ algorithm did not converge (dgges info " + std::to_string(info) +
                             ")");
  }
  // A generalized eigenvalue 0/0 makes the pencil singular: det(L - lambda M)
  // vanishes for every lambda and no deflating subspace is determined (for
  // example a singular R with a Q that leaves the state uncosted).
  for (int i = 0; i < n2; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double alpha = std::hypot(ar[k], ai[k]);
    if (alpha <= 1e3 * kEps * n2 * std::max(l_norm, kEps) && std::abs(beta[k]) <= 1e3 * kEps * n2 * std::max(m_norm, kEps)) {
      throw NumericalError("pencil_singular", "Riccati pencil",
                           "has a generalized eigenvalue 0/0, so it does not determine X (a cost [Q S; S' R] that "
                           "leaves some direction of the state and input uncosted?)");
    }
  }
  // Distance of each generalized eigenvalue from the stability boundary.
  double closest = std::numeric_limits<double>::infinity();
  const double eig_scale = m_norm > 0.0 ? l_norm / m_norm : 1.0;
  for (int i = 0; i < n2; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (beta[k] <= 0.0) continue;  // infinite eigenvalue: far from any boundary
    const double d = p.kind == Kind::kContinuous
                         ? std::abs(ar[k] / beta[k]) / eig_scale
                         : std::abs(std::hypot(ar[k], ai[k]) / beta[k] - 1.0);
    closest = std::min(closest, d);
  }
  if (info > n2 || info == n2 + 3 || sdim != n || closest <= options.boundary_tolerance) {
    ThrowBoundary(p.kind, "closest eigenvalue at relative distance " + Num(closest) +
                              " from the boundary, " + std::to_string(sdim) + " of " +
                              std::to_string(n2) + " eigenvalues stable");
  }
  SchurSolution sol;
  sol.stable_eigenvalues.resize(n);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    sol.stable_eigenvalues(i) = std::complex<double>(ar[k], ai[k]) / beta[k];
  }
  sol.rcond = SolveForX(p, VSR.topLeftCorner(n, n), VSR.bottomLeftCorner(n, n), sol.X);
  sol.X *= s;
  diagnostics.push_back(std::string("method: ordered generalized Schur form of the compressed ") +
                        (p.kind == Kind::kContinuous ? "extended Hamiltonian" : "symplectic") +
                        " pencil (scaling " + Num(s) + ")");
  return sol;
}

// Structure-preserving doubling (SDA) for E = I. Both equations are first
// written in the first standard symplectic form
//    [E0 0; -P0 I] [I; X] = [I G0; 0 E0'] [I; X] S,   rho(S) < 1,
// and then doubled: with W = I + G P,
//    E <- E W^-1 E,   G <- G + E W^-1 G E',   P <- P + E' P W^-1 E,
// so that P -> X and E ~ S^(2^k) -> 0 quadratically.
//  DARE (Chu, Fan, Lin, Wang 2004): E0 = F, G0 = B R^-1 B', P0 = Qf; S is
//    the closed loop A - B K itself.
//  CARE (Chu, Fan, Lin 2005): the Cayley transform (H - g I)^-1 (H + g I) of
//    the scaled Hamiltonian H = [F -G; -Qf -F'] maps the stable eigenvalues
//    lambda to (lambda + g) / (lambda - g) inside the unit circle. With
//    Ag = F - g I and V = Ag' + Qf Ag^-1 G:
//    E0 = I + 2g V^-T,  G0 = 2g Ag^-1 G V^-1,  P0 = 2g V^-1 Qf Ag^-1.
//    g is the geometric mean of the moduli of the Hamiltonian's eigenvalues,
//    |det H|^(1/2n), which for the stable eigenvalues -b..-a (real) is the
//    optimal sqrt(ab) when they are symmetric on a log scale.
// Returns nothing when it breaks down (a singular W, Ag or V, non-finite
// values) or does not converge within max_doubling_iterations; the caller
// then uses the Schur method. rcond is the reciprocal condition estimate of
// V, the system the Cayley transform solves (CARE), resp. of the first
// W = I + G P (DARE); every other solve is only checked for a breakdown by
// its pivots.
// M <- (M + M') / 2 in place.
void Symmetrize(MatrixXd& M) {
  for (Eigen::Index j = 0; j < M.cols(); ++j) {
    for (Eigen::Index i = 0; i < j; ++i) {
      const double v = 0.5 * (M(i, j) + M(j, i));
      M(i, j) = v;
      M(j, i) = v;
    }
  }
}

struct DoublingSolution {
  MatrixXd X;
  double rcond = 1.0;
  int iterations = 0;
  double gamma = 0;
};

std::optional<DoublingSolution> SolveDoubling(const Problem& p, const RiccatiOptions& options,
                                              double& h_norm) {
  const Eigen::Index n = p.n;
  auto [F, G, Qf] = CrossTermFree(p);
  DoublingSolution sol;
  const auto rcond_of = [&sol](const Eigen::PartialPivLU<MatrixXd>& lu) {
    const double rc = lu.rcond();
    sol.rcond = std::min(sol.rcond, rc);
    return rc > static_cast<double>(lu.rows()) * kEps;
  };
  MatrixXd E, P;
  double s = 1.0;
  if (p.kind == Kind::kContinuous) {
    s = ScaleFactor(Qf.norm(), G.norm());
    G *= s;
    Qf /= s;
    const double f2 = F.squaredNorm();
    h_norm = std::sqrt(2.0 * f2 + G.squaredNorm() + Qf.squaredNorm());
    MatrixXd H(2 * n, 2 * n);
    H << F, -G, -Qf, -F.transpose();
    const double log_det = LogAbsDeterminant(SmallLu(H).lu());
    double gamma = std::exp(log_det / static_cast<double>(2 * n));
    if (!std::isfinite(gamma) || !(gamma > 1e-8 * h_norm)) return std::nullopt;
    sol.gamma = gamma;
    const SmallLu ag_lu(F - gamma * MatrixXd::Identity(n, n));
    if (!PivotsNonsingular(ag_lu.lu())) return std::nullopt;
    MatrixXd AgInvT(n, n);
    ag_lu.SolveTransposed(MatrixXd::Identity(n, n), AgInvT);
    MatrixXd AgInvG(n, n), QAgInv(n, n), V = F.transpose() - gamma * MatrixXd::Identity(n, n);
    Multiply(AgInvG, AgInvT.transpose(), G);
    Multiply(QAgInv, Qf, AgInvT.transpose());
    Multiply(V, Qf, AgInvG, /*accumulate=*/true);
    const SmallLu v_lu(V);
    if (!PivotsNonsingular(v_lu.lu())) return std::nullopt;
    MatrixXd VInvT(n, n);
    v_lu.SolveTransposed(MatrixXd::Identity(n, n), VInvT);
    // V's inverse is at hand, so its 1-norm condition is exact, not estimated: the 1-norm of
    // V^-1 is the largest row sum of |V^-T|.
    const double rc = 1.0 / (V.cwiseAbs().colwise().sum().maxCoeff() * VInvT.cwiseAbs().rowwise().sum().maxCoeff());
    sol.rcond = std::min(sol.rcond, rc);
    if (!(rc > static_cast<double>(n) * kEps)) return std::nullopt;
    E = MatrixXd::Identity(n, n) + 2.0 * gamma * VInvT;
    G = 2.0 * gamma * AgInvG * VInvT.transpose();
    // (V^-1 Qf Ag^-1)' = P' in place of P: P is symmetrised below, which is the same for both.
    P.resize(n, n);
    v_lu.SolveTransposed(QAgInv.transpose(), P);
    P *= 2.0 * gamma;
  } else {
    h_norm = 0.0;
    E = F;
    P = Qf;
  }
  Symmetrize(G);
  Symmetrize(P);

  // Buffers reused by every step; W's LU is checked by its pivots (a
  // breakdown), and for the DARE its rcond is estimated once, at the first step.
  // [E G]' and [W^-1 E, W^-1 G]' (SolveTransposed); EY = [E W^-1 E, E W^-1 G] in one product.
  // Y = Yt' = [W^-1 E, W^-1 G], and Bt's top rows are E' (the old E until the step ends).
  MatrixXd Wm(n, n), Bt(2 * n, n), Yt(2 * n, n), Y(n, 2 * n), EY(n, 2 * n), T(n, n), D(n, n);
  SmallLu w_lu;
  for (int k = 0; k < options.max_doubling_iterations; ++k) {
    Multiply(Wm, G, P);
    Wm.diagonal().array() += 1.0;
    w_lu.Compute(Wm);
    if (!PivotsNonsingular(w_lu.lu())) return std::nullopt;
    if (k == 0 && p.kind == Kind::kDiscrete) rcond_of(Eigen::PartialPivLU<MatrixXd>(Wm));
    Bt.topRows(n) = E.transpose();
    Bt.bottomRows(n) = G;  // G' = G
    w_lu.SolveTransposed(Bt, Yt);
    Y = Yt.transpose();
    // P W^-1 = W'^-1 P, so P + E' P W^-1 E = P + (E' P) (W^-1 E), and
    // likewise G + E W^-1 G E'; both are symmetrised from their lower
    // triangles (triangular products are slower at these sizes).
    // E is updated last: both use the old E.
    const auto Et = Bt.topRows(n);
    Multiply(T, Et, P);
    Multiply(D, T, Y.leftCols(n));
    Multiply(EY, E, Y);
    Multiply(G, EY.rightCols(n), Et, /*accumulate=*/true);
    E = EY.leftCols(n);
    double change2 = 0.0;
    double size2 = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) {
      for (Eigen::Index i = j; i < n; ++i) {
        const double w = i == j ? 1.0 : 2.0;
        P(i, j) += D(i, j);
        P(j, i) = P(i, j);
        G(j, i) = G(i, j);
        change2 += w * D(i, j) * D(i, j);
        size2 += w * P(i, j) * P(i, j);
      }
    }
    const double change = std::sqrt(change2);
    const double size = std::sqrt(size2);
    sol.iterations = k + 1;
    if (!std::isfinite(change) || !std::isfinite(size) || !std::isfinite(G.norm())) {
      return std::nullopt;
    }
    // Quadratic convergence: the change of this step is about the error of
    // P before it, and the error after it about that error squared, so a
    // relative change below doubling_tolerance (1e-10) leaves P at rounding
    // level.
    if (change <= options.doubling_tolerance * size) {
      if (!E.allFinite()) return std::nullopt;
      sol.X = s * P;
      return sol;
    }
  }
  return std::nullopt;
}

// The doubling solution with its gain and residual. Whether its closed loop
// is stable and off the boundary is decided after the refinement, on the
// eigenvalues CheckAnswer computes (SolveValidated), which falls back to the
// Schur method if not.
struct DoublingAttempt {
  DoublingSolution solution;
  Evaluation evaluation;
  double h_norm = 0;  // CARE: ||H||_F, the scale of the boundary test
};

const char* SchurFallback(Kind kind) {
  return kind == Kind::kContinuous ? "; ordered Schur form of the Hamiltonian used instead"
                                   : "; ordered generalized Schur form used instead";
}

std::optional<DoublingAttempt> TryDoubling(const Problem& p, const RiccatiOptions& options,
                                           std::vector<std::string>& diagnostics) {
  DoublingAttempt a;
  std::optional<DoublingSolution> sol = SolveDoubling(p, options, a.h_norm);
  if (!sol) {
    diagnostics.push_back(std::string("doubling broke down or did not converge in ") +
                          std::to_string(options.max_doubling_iterations) + " steps" + SchurFallback(p.kind));
    return std::nullopt;
  }
  a.evaluation = Evaluate(p, sol->X);
  if (!a.evaluation.residual_matrix.allFinite()) {
    diagnostics.push_back(std::string("doubling gave a solution whose residual is not finite") +
                          SchurFallback(p.kind));
    return std::nullopt;
  }
  std::string method = "method: structure-preserving doubling, " +
                       std::to_string(sol->iterations) + " steps";
  if (p.kind == Kind::kContinuous) method += " (Cayley parameter " + Num(sol->gamma) + ")";
  diagnostics.push_back(method);
  a.solution = std::move(*sol);
  return a;
}

// The relative distance of the closest closed-loop eigenvalue to the
// stability boundary (CARE: -Re z / ||H||_F; DARE: 1 - |z|).
double BoundaryDistance(Kind kind, const VectorXcd& eigenvalues, double h_norm) {
  double closest = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < eigenvalues.size(); ++i) {
    const std::complex<double> z = eigenvalues(i);
    closest = std::min(closest, kind == Kind::kContinuous ? -z.real() / h_norm : 1.0 - std::abs(z));
  }
  return closest;
}

void CheckCostPositiveSemidefinite(const Problem& p);

RiccatiResult Solve(Kind kind, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                    const MatrixXd& R, const std::optional<MatrixXd>& S,
                    const std::optional<MatrixXd>& E, const RiccatiOptions& options,
                    bool check_cost);

// Exact decoupling. When a permutation makes A, B, Q, R and S block diagonal
// (no nonzero entry couples two groups of states and inputs, E = I), the
// equation splits into independent smaller ones and X, K are block diagonal:
// a symmetric quadrotor at hover with diagonal weights splits into four
// (x-vx-pitch-q with tau_y, y-vy-roll-p with tau_x, z-vz with thrust,
// yaw-r with tau_z), which cuts the cost by an order of magnitude. Only
// entries that are exactly zero separate groups, so the result is the same
// equation solved, not an approximation; the residual is recomputed on the
// whole problem. Groups without an input, or with nothing to split, leave
// the problem whole.
std::optional<RiccatiResult> SolveDecoupled(const Problem& p, const RiccatiOptions& options) {
  if (p.has_e) return std::nullopt;
  const int n = p.n, m = p.m, N = n + m;
  std::vector<int> parent(static_cast<std::size_t>(N));
  for (int i = 0; i < N; ++i) parent[static_cast<std::size_t>(i)] = i;
  const auto find = [&parent](int i) {
    while (parent[static_cast<std::size_t>(i)] != i) {
      parent[static_cast<std::size_t>(i)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
      i = parent[static_cast<std::size_t>(i)];
    }
    return i;
  };
  int components = N;
  const auto join = [&](int a, int b) {
    const int ra = find(a), rb = find(b);
    if (ra != rb) {
      parent[static_cast<std::size_t>(ra)] = rb;
      --components;
    }
  };
  // A dense problem is one block after its first column or so: the scan stops there.
  for (int j = 0; j < n && components > 1; ++j) {
    for (int i = 0; i < n; ++i) {
      if (i != j && (p.A(i, j) != 0.0 || p.Q(i, j) != 0.0)) join(i, j);
    }
    for (int k = 0; k < m; ++k) {
      if (p.B(j, k) != 0.0 || p.S(j, k) != 0.0) join(j, n + k);
    }
  }
  for (int k = 0; k < m && components > 1; ++k) {
    for (int l = 0; l < m; ++l) {
      if (k != l && p.R(k, l) != 0.0) join(n + k, n + l);
    }
  }
  if (components == 1) return std::nullopt;
  std::vector<std::vector<int>> states, inputs;
  std::vector<int> group_of(static_cast<std::size_t>(N), -1);
  for (int i = 0; i < N; ++i) {
    const int root = find(i);
    if (group_of[static_cast<std::size_t>(root)] < 0) {
      group_of[static_cast<std::size_t>(root)] = static_cast<int>(states.size());
      states.emplace_back();
      inputs.emplace_back();
    }
    const auto g = static_cast<std::size_t>(group_of[static_cast<std::size_t>(root)]);
    (i < n ? states[g] : inputs[g]).push_back(i < n ? i : i - n);
  }
  std::size_t groups_with_states = 0;
  for (std::size_t g = 0; g < states.size(); ++g) {
    if (states[g].empty()) continue;
    if (inputs[g].empty()) return std::nullopt;  // an unactuated group: solved whole
    ++groups_with_states;
  }
  if (groups_with_states < 2) return std::nullopt;

  RiccatiOptions sub_options = options;
  sub_options.decouple = false;
  RiccatiResult r;
  r.method = RiccatiMethod::kDecoupled;
  r.X = MatrixXd::Zero(n, n);
  r.K = MatrixXd::Zero(m, n);
  r.closed_loop_eigenvalues.resize(n);
  r.rcond = std::numeric_limits<double>::infinity();
  Eigen::Index filled = 0;
  double residual2 = 0;
  std::string sizes;
  std::vector<std::string> notes;
  for (std::size_t g = 0; g < states.size(); ++g) {
    const std::vector<int>& st = states[g];
    const std::vector<int>& in = inputs[g];
    if (st.empty()) continue;  // inputs that act on nothing: zero rows of K
    const auto ns = static_cast<Eigen::Index>(st.size()), ni = static_cast<Eigen::Index>(in.size());
    MatrixXd a(ns, ns), b(ns, ni), q(ns, ns), rr(ni, ni), sc(ns, ni);
    for (Eigen::Index i = 0; i < ns; ++i) {
      for (Eigen::Index j = 0; j < ns; ++j) {
        a(i, j) = p.A(st[static_cast<std::size_t>(i)], st[static_cast<std::size_t>(j)]);
        q(i, j) = p.Q(st[static_cast<std::size_t>(i)], st[static_cast<std::size_t>(j)]);
      }
      for (Eigen::Index k = 0; k < ni; ++k) {
        b(i, k) = p.B(st[static_cast<std::size_t>(i)], in[static_cast<std::size_t>(k)]);
        sc(i, k) = p.S(st[static_cast<std::size_t>(i)], in[static_cast<std::size_t>(k)]);
      }
    }
    for (Eigen::Index k = 0; k < ni; ++k) {
      for (Eigen::Index l = 0; l < ni; ++l) {
        rr(k, l) = p.R(in[static_cast<std::size_t>(k)], in[static_cast<std::size_t>(l)]);
      }
    }
    const std::optional<MatrixXd> s_block = p.has_s ? std::optional<MatrixXd>(sc) : std::nullopt;
    const RiccatiResult sub = Solve(p.kind, a, b, q, rr, s_block, std::nullopt, sub_options, false);
    for (Eigen::Index i = 0; i < ns; ++i) {
      for (Eigen::Index j = 0; j < ns; ++j) {
        r.X(st[static_cast<std::size_t>(i)], st[static_cast<std::size_t>(j)]) = sub.X(i, j);
      }
      for (Eigen::Index k = 0; k < ni; ++k) {
        r.K(in[static_cast<std::size_t>(k)], st[static_cast<std::size_t>(i)]) = sub.K(k, i);
      }
    }
    r.closed_loop_eigenvalues.segment(filled, ns) = sub.closed_loop_eigenvalues;
    filled += ns;
    r.rcond = std::min(r.rcond, sub.rcond);
    const double x_scale = std::max(1.0, sub.X.norm());
    residual2 += (sub.residual * x_scale) * (sub.residual * x_scale);
    r.iterations = std::max(r.iterations, sub.iterations);
    r.balanced = r.balanced || sub.balanced;
    r.unique_positive_semidefinite = r.unique_positive_semidefinite && sub.unique_positive_semidefinite;
    sizes += (sizes.empty() ? "" : ", ") + std::to_string(ns) + "x" + std::to_string(ni);
    for (const std::string& d : sub.diagnostics) {
      if (std::find(notes.begin(), notes.end(), d) == notes.end()) notes.push_back(d);
    }
  }
  r.diagnostics.push_back("decoupled exactly into " + std::to_string(groups_with_states) +
                          " independent problems (states x inputs: " + sizes + ")");
  for (const std::string& d : notes) r.diagnostics.push_back("block: " + d);
  // The residual is block diagonal too (every cross term is an exact zero),
  // so its norm adds up from the blocks' absolute residuals.
  r.residual = std::sqrt(residual2) / std::max(1.0, r.X.norm());
  return r;
}

// The eigenvalues of M (no vectors) as LAPACK's dgeev computes them, and the Frobenius norm of M
// as dgebal balances it (BalancedNorm): dgeev's own steps (dgebal "B", dgehrd, dhseqr "E") are
// called here directly, so the balancing is done once for both, where dgeev and BalancedNorm
// did it twice. Only below 75 states, where dhseqr always takes dlahqr and dgehrd its unblocked
// code, so that neither result depends on the workspace dgeev would hand over; and only for a
// matrix dgeev would not first scale (its rule: largest entry in [smlnum, 1 / smlnum],
// smlnum = sqrt(safe minimum) / precision). Anything else goes through BalancedEigenvalues and
// BalancedNorm as before.
struct BalancedSpectrum {
  VectorXcd eigenvalues;  // NaN when the QR algorithm failed
  double balanced_norm = 0;
};

constexpr int kDirectSpectrumMaxStates = 74;

BalancedSpectrum SpectrumOf(MatrixXd M) {
  const int n = static_cast<int>(M.rows());
  static const double smlnum = std::sqrt(dlamch_("S", 1)) / dlamch_("P", 1);
  const double largest = M.allFinite() && n > 0 ? M.cwiseAbs().maxCoeff() : std::nan("");
  if (n > kDirectSpectrumMaxStates || !(largest >= 0.0) || (largest > 0.0 && largest < smlnum) ||
      largest > 1.0 / smlnum) {
    return {BalancedEigenvalues(M), BalancedNorm(M)};
  }
  BalancedSpectrum out;
  int ilo = 0, ihi = 0, info = 0, one = 1;
  std::vector<double> scale(static_cast<std::size_t>(n)), tau(static_cast<std::size_t>(n)),
      work(static_cast<std::size_t>(n)), wr(static_cast<std::size_t>(n)), wi(static_cast<std::size_t>(n));
  double unused = 0;
  dgebal_("B", &n, M.data(), &n, &ilo, &ihi, scale.data(), &info, 1);
  out.balanced_norm = M.norm();
  // dgehrd and dhseqr's steps without their calls (design/hessenberg_eigenvalues.h), LAPACK's
  // own routines where those would rescale or not converge.
  MatrixXd copy = M;
  if (HessenbergReduction(M.data(), n, n, ilo - 1, ihi - 1, work.data()) != HessenbergQrStatus::kConverged) {
    M = copy;
    dgehrd_(&n, &ilo, &ihi, M.data(), &n, tau.data(), work.data(), &n, &info);
  }
  copy = M;
  if (HessenbergEigenvalues(M.data(), n, n, ilo - 1, ihi - 1, wr.data(), wi.data()) !=
      HessenbergQrStatus::kConverged) {
    M = copy;
    dhseqr_("E", "N", &n, &ilo, &ihi, M.data(), &n, wr.data(), wi.data(), &unused, &one, work.data(), &n, &info, 1,
            1);
  }
  out.eigenvalues.resize(n);
  if (info != 0) {
    out.eigenvalues.setConstant(std::complex<double>(std::nan(""), std::nan("")));
    return out;
  }
  for (int i = 0; i < n; ++i) out.eigenvalues(i) = {wr[static_cast<std::size_t>(i)], wi[static_cast<std::size_t>(i)]};
  return out;
}

// The answer is checked by what it claims, independently of how it was
// computed (doubling, Schur, decoupled blocks, refinement): K is formed from
// the returned X exactly as the user gets it, the eigenvalues of the closed
// loop (A - B K, E) are computed afresh and must be stable, and the residual
// normalised by the sizes of the equation's terms must be below the bound.
// An answer that fails is refused, never returned.
void CheckAnswer(const Problem& p, RiccatiResult& r, const RiccatiOptions& options) {
  if (!r.X.allFinite()) throw NumericalError("inaccurate_solution", "X", "the computed X is not finite");
  const Evaluation e = Evaluate(p, r.X);
  if (!e.gain_defined) {
    throw NumericalError("gain_not_defined", "R + B'XB",
                         "is not positive definite for the computed X, so K = (R + B'XB)^-1 (B'XA + S') does not "
                         "exist" + std::string(p.r_singular ? " (R is singular; B'XB must make up for it)" : ""));
  }
  const double normalized = e.residual_matrix.norm() / std::max(e.terms, std::numeric_limits<double>::min());
  // A descriptor E enters through its inverse: rounding grows with cond(E).
  const double e_condition = p.has_e ? 1.0 / std::max(p.e_lu.rcond(), kEps) : 1.0;
  const double bound = std::max(options.max_normalized_residual, 10.0 * p.n * kEps * e_condition);
  if (!(normalized <= bound)) {
    throw NumericalError("inaccurate_solution", "X",
                         "the residual of the returned X, normalised by the sizes of the equation's terms, is " +
                             Num(normalized) + ", above the bound " + Num(bound) + " (rcond of the solve " +
                             Num(r.rcond) + "): no answer accurate in double precision was found");
  }
  MatrixXd Ac = ClosedLoop(p, e.K);
  if (p.has_e) Ac = p.e_lu.solve(Ac);
  // The closed loop's eigenvalues by LAPACK's dgeev, which balances first: those of a matrix
  // whose states are in mixed units are otherwise computed inaccurately. The noise floor
  // below is taken on the matrix as dgeev balances it, whose norm mixed units do not inflate.
  const BalancedSpectrum spectrum = SpectrumOf(Ac);
  const VectorXcd& closed_loop = spectrum.eigenvalues;
  if (!closed_loop.allFinite()) {
    throw NumericalError("no_convergence", "A - B K", "the closed loop's eigenvalues could not be computed");
  }
  // Eigenvalues within rounding of the boundary are not proof of stability.
  // dgebal can over-balance a matrix with entries at rounding level (a deadbeat closed loop),
  // so the smaller of the two norms is the scale.
  const double noise = 100.0 * p.n * kEps * std::max(1.0, std::min(Ac.norm(), spectrum.balanced_norm));
  for (Eigen::Index i = 0; i < closed_loop.size(); ++i) {
    const std::complex<double> z = closed_loop(i);
    const bool stable = p.kind == Kind::kContinuous ? z.real() < -noise : std::abs(z) < 1.0 - noise;
    if (!stable) {
      throw NumericalError("closed_loop_not_stable", "A - B K",
                           "the gain formed from the computed X leaves the closed-loop eigenvalue " +
                               ComplexText(z) + (p.kind == Kind::kContinuous ? " (not in Re < 0)" : " (not in |z| < 1)") +
                               ": the problem is at the limit of stabilisability in double precision");
    }
  }
  r.K = e.K;
  r.residual = e.residual;
  r.normalized_residual = normalized;
  r.closed_loop_eigenvalues = closed_loop;
}

RiccatiResult SolveValidated(const Problem& p, const RiccatiOptions& options, bool& checked);

// Diagonal state scaling x = D z (design/balance.h): the problem in z is
//   A_z = D^-1 A D, B_z = D^-1 B, Q_z = D Q D, S_z = D S, X = D^-1 X_z D^-1,
//   K = K_z D^-1,
// the same equation in other units. Used (Solve) when the problem as given
// fails, E = I and the scaling spans more than options.balance_min_spread;
// returns an empty vector otherwise.
VectorXd BalancingScale(const Problem& p, const RiccatiOptions& options) {
  if (!options.balance || p.has_e) return {};
  return StateBalancingScale(p.A, p.B, p.Q, p.has_s ? p.S : MatrixXd(), options.balance_min_spread);
}

RiccatiResult Solve(Kind kind, const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                    const MatrixXd& R, const std::optional<MatrixXd>& S,
                    const std::optional<MatrixXd>& E, const RiccatiOptions& options,
                    bool check_cost) {
  const Problem p = Validate(kind, A, B, Q, R, S, E, options);
  if (check_cost) CheckCostPositiveSemidefinite(p);
  // The problem as given first; only when that fails, the same problem in
  // balanced units (a state vector in mixed units, m and mm, misleads the
  // rank tests and the Schur method's accuracy). A well-scaled problem is
  // solved exactly as without balancing.
  std::optional<NumericalError> first_failure;
  try {
    bool checked = false;
    RiccatiResult r = SolveValidated(p, options, checked);
    if (!checked) CheckAnswer(p, r, options);
    return r;
  } catch (const NumericalError& e) {
    first_failure = e;
  }
  if (p.has_e) {
    // E x' = A x + B u is x' = E^-1 A x + E^-1 B u: with Y = E'X E the
    // equation in (E^-1 A, E^-1 B) is the standard one (E = I), whose
    // doubling and balancing are more robust than the pencil when E is ill
    // conditioned; X = E^-T Y E^-1, K unchanged. Rounding grows with cond(E),
    // which the check on the problem as given allows for.
    try {
      const MatrixXd Ae = p.e_lu.solve(p.A), Be = p.e_lu.solve(p.B);
      const std::optional<MatrixXd> Se = p.has_s ? std::optional<MatrixXd>(p.S) : std::nullopt;
      RiccatiResult r = Solve(kind, Ae, Be, p.Q, p.R, Se, std::nullopt, options, false);
      const MatrixXd W = p.et_lu.solve(r.X);                 // E^-T Y
      r.X = p.et_lu.solve(MatrixXd(W.transpose())).transpose();  // E^-T Y E^-1
      Symmetrize(r.X);
      r.diagnostics.push_back("descriptor E eliminated (E^-1 A, E^-1 B; X = E^-T Y E^-1) after the pencil failed (" +
                              first_failure->failure() + ")");
      r.descriptor_eliminated = true;
      CheckAnswer(p, r, options);  // on the problem as given
      return r;
    } catch (const NumericalError&) {
      throw *first_failure;
    }
  }
  const VectorXd d = BalancingScale(p, options);
  if (d.size() == 0) throw *first_failure;
  const VectorXd di = d.cwiseInverse();
  const MatrixXd Az = di.asDiagonal() * p.A * d.asDiagonal();
  const MatrixXd Bz = di.asDiagonal() * p.B;
  const MatrixXd Qz = d.asDiagonal() * p.Q * d.asDiagonal();
  const std::optional<MatrixXd> Sz =
      p.has_s ? std::optional<MatrixXd>(d.asDiagonal() * p.S) : std::nullopt;
  try {
    const Problem pz = Validate(kind, Az, Bz, Qz, p.R, Sz, std::nullopt, options);
    bool checked_in_balanced_units = false;  // the check that counts is on p, below
    RiccatiResult r = SolveValidated(pz, options, checked_in_balanced_units);
    r.X = di.asDiagonal() * r.X * di.asDiagonal();
    r.K = r.K * di.asDiagonal();
    r.diagnostics.push_back("balanced after the unscaled solve failed (" + first_failure->failure() +
                            "): diagonal state scaling (powers of two, design/balance.h) from " + Num(d.minCoeff()) +
                            " to " + Num(d.maxCoeff()));
    r.balancing_scale = d;
    r.balanced = true;
    CheckAnswer(p, r, options);  // on the problem as given
    return r;
  } catch (const NumericalError&) {
    throw *first_failure;  // the reason found on the problem as given
  }
}

// Newton (Kleinman / Hewer) refinement of X in place, with its evaluation:
// steps are taken while the relative residual is above
// refinement_target_residual and each step lowers it (at most
// max_refinement_iterations). Counts the steps in result.iterations.
void Refine(const Problem& p, const RiccatiOptions& options, MatrixXd& X, Evaluation& eval,
            RiccatiResult& result) {
  bool refined = false;
  const double initial_residual = eval.residual;
  while (result.iterations < options.max_refinement_iterations &&
         eval.residual > options.refinement_target_residual) {
    // The few-digit correction first; the exact one when it fails or does not lower the residual.
    MatrixXd D;
    const bool inexact = SmithCorrection(p, eval, D);
    if (!inexact && !NewtonCorrection(p, eval, D)) break;
    MatrixXd X_new = X + D;
    Evaluation eval_new = Evaluate(p, X_new);
    if (!(eval_new.residual < eval.residual) && inexact) {
      if (!NewtonCorrection(p, eval, D)) break;
      X_new = X + D;
      eval_new = Evaluate(p, X_new);
    }
    if (!(eval_new.residual < eval.residual)) break;
    X = std::move(X_new);
    eval = std::move(eval_new);
    ++result.iterations;
    refined = true;
  }
  if (refined) {
    result.diagnostics.push_back("refinement: " + std::to_string(result.iterations) + " " +
                                 (p.kind == Kind::kContinuous ? "Newton-Kleinman" : "Hewer") +
                                 " steps lowered the residual from " + Num(initial_residual) +
                                 " to " + Num(eval.residual));
  }
  if (result.rcond < 1e-8) {
    result.diagnostics.push_back("warning: the solve for X is ill conditioned (rcond " +
                                 Num(result.rcond) + ")");
  }
  result.X = std::move(X);
  result.K = std::move(eval.K);
  result.residual = eval.residual;
}

// The doubling answer, refined and checked by CheckAnswer (which computes the
// closed loop's eigenvalues) and accepted only when that closed loop is also
// off the stability boundary by boundary_tolerance (as the Schur method's
// eigenvalue test would require); otherwise false, with a diagnostic in
// result, and the caller uses the Schur method, which names a failure.
bool AcceptDoubling(const Problem& p, const RiccatiOptions& options, DoublingAttempt attempt,
                    RiccatiResult& result) {
  // A stabilising K exists, so (A, B) is stabilisable: no staircase needed.
  result.method = RiccatiMethod::kDoubling;
  result.rcond = attempt.solution.rcond;
  Refine(p, options, attempt.solution.X, attempt.evaluation, result);
  try {
    CheckAnswer(p, result, options);
  } catch (const NumericalError& e) {
    result.diagnostics.push_back("the doubling answer failed its check (" + e.failure() + ")" +
                                 SchurFallback(p.kind));
    return false;
  }
  const double closest = BoundaryDistance(p.kind, result.closed_loop_eigenvalues, attempt.h_norm);
  if (!(closest > options.boundary_tolerance)) {
    result.diagnostics.push_back("doubling gave no stabilising solution off the boundary (closest "
                                 "closed-loop eigenvalue at relative distance " + Num(closest) + ")" +
                                 SchurFallback(p.kind));
    return false;
  }
  return true;
}

// X by the ordered Schur form (Hamiltonian or extended pencil), after the
// staircase tests that name a problem with no stabilising solution; then
// refined. The eigenvalues in the result are the method's (before
// refinement), for the boundary test here; CheckAnswer replaces them.
RiccatiResult SolveBySchur(const Problem& p, const RiccatiOptions& options, RiccatiResult result,
                           bool detectability_checked) {
  const Kind kind = p.kind;
  CheckStabilizable(p, options, result.diagnostics);
  if (!detectability_checked) result.unique_positive_semidefinite = CheckDetectable(p, options, result.diagnostics);
  const bool hamiltonian = kind == Kind::kContinuous && !p.has_e && p.r_rcond >= options.hamiltonian_min_rcond_r;
  if (kind == Kind::kContinuous && !p.has_e && !hamiltonian) {
    result.diagnostics.push_back("R is ill conditioned (rcond " + Num(p.r_rcond) + "): extended pencil used");
  }
  result.method = hamiltonian ? RiccatiMethod::kHamiltonianSchur : RiccatiMethod::kExtendedPencil;
  SchurSolution sol = hamiltonian ? SolveHamiltonian(p, options, result.diagnostics)
                                  : SolvePencil(p, options, result.diagnostics);
  if (!(sol.rcond > kEps) || !sol.X.allFinite()) {
    throw NumericalError("solution_ill_conditioned", "X",
                         "X = U2 U1^-1 cannot be formed in double precision: the stable Schur vectors give "
                         "rcond(U1) = " + Num(sol.rcond) + " (X would be of order 1 / rcond)");
  }
  for (Eigen::Index i = 0; i < sol.stable_eigenvalues.size(); ++i) {
    const std::complex<double> z = sol.stable_eigenvalues(i);
    const bool stable = kind == Kind::kContinuous ? z.real() < 0.0 : std::abs(z) < 1.0;
    if (!stable) ThrowBoundary(kind, "closed-loop eigenvalue " + ComplexText(z) + " is not stable");
  }
  result.rcond = sol.rcond;
  Evaluation eval = Evaluate(p, sol.X);
  Refine(p, options, sol.X, eval, result);
  result.closed_loop_eigenvalues = std::move(sol.stable_eigenvalues);
  return result;
}

// The solve of the problem as given (no balancing, no elimination of E).
// Sets checked when the result has already passed CheckAnswer on p.
RiccatiResult SolveValidated(const Problem& p, const RiccatiOptions& options, bool& checked) {
  checked = false;
  if (options.decouple) {
    if (std::optional<RiccatiResult> split = SolveDecoupled(p, options)) return *std::move(split);
  }
  RiccatiResult result;
  // Doubling forms B R^-1 B'; with an ill-conditioned R (or a descriptor E)
  // the R-free extended pencil is the accurate method.
  const bool standard = !p.has_e && p.r_rcond >= options.hamiltonian_min_rcond_r;
  bool detectability_checked = false;
  if (options.use_doubling && standard) {
    if (!WeightPositiveDefinite(p, options)) {
      result.unique_positive_semidefinite = CheckDetectable(p, options, result.diagnostics);
      detectability_checked = true;
    }
    if (std::optional<DoublingAttempt> attempt = TryDoubling(p, options, result.diagnostics)) {
      RiccatiResult doubled = result;  // the diagnostics and flags so far
      if (AcceptDoubling(p, options, std::move(*attempt), doubled)) {
        checked = true;
        return doubled;
      }
      result.diagnostics = std::move(doubled.diagnostics);  // with why doubling was not used
    }
  }
  return SolveBySchur(p, options, std::move(result), detectability_checked);
}

// The LQR cost [Q S; S' R] must be positive semidefinite.
void CheckCostPositiveSemidefinite(const Problem& p) {
  const Eigen::Index n = p.n;
  const Eigen::Index m = p.m;
  MatrixXd cost(n + m, n + m);
  cost << p.Q, p.S, p.S.transpose(), p.R;
  const VectorXd ev =
      Eigen::SelfAdjointEigenSolver<MatrixXd>(cost, Eigen::EigenvaluesOnly).eigenvalues();
  const double scale = std::max(std::abs(ev.minCoeff()), std::abs(ev.maxCoeff()));
  if (ev.minCoeff() < -1e3 * kEps * static_cast<double>(n + m) * scale) {
    throw NumericalError("cost_not_positive_semidefinite", "[Q S; S' R]",
                         "smallest eigenvalue " + Num(ev.minCoeff()));
  }
}

}  // namespace

const char* ToString(RiccatiMethod method) {
  switch (method) {
    case RiccatiMethod::kDoubling: return "doubling";
    case RiccatiMethod::kHamiltonianSchur: return "hamiltonian_schur";
    case RiccatiMethod::kExtendedPencil: return "extended_pencil";
    case RiccatiMethod::kDecoupled: return "decoupled";
  }
  return "unknown";
}

RiccatiResult ContinuousRiccati(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                                const MatrixXd& R, const std::optional<MatrixXd>& S,
                                const std::optional<MatrixXd>& E, const RiccatiOptions& options) {
  return Solve(Kind::kContinuous, A, B, Q, R, S, E, options, false);
}

RiccatiResult DiscreteRiccati(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                              const MatrixXd& R, const std::optional<MatrixXd>& S,
                              const std::optional<MatrixXd>& E, const RiccatiOptions& options) {
  return Solve(Kind::kDiscrete, A, B, Q, R, S, E, options, false);
}

RiccatiResult LinearQuadraticRegulator(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                                       const MatrixXd& R, const std::optional<MatrixXd>& S,
                                       const std::optional<MatrixXd>& E,
                                       const RiccatiOptions& options) {
  return Solve(Kind::kContinuous, A, B, Q, R, S, E, options, true);
}

RiccatiResult DiscreteLinearQuadraticRegulator(const MatrixXd& A, const MatrixXd& B,
                                               const MatrixXd& Q, const MatrixXd& R,
                                               const std::optional<MatrixXd>& S,
                                               const std::optional<MatrixXd>& E,
                                               const RiccatiOptions& options) {
  return Solve(Kind::kDiscrete, A, B, Q, R, S, E, options, true);
}

}  // namespace hoverlab::design
