// Pole placement: Ackermann (m = 1) and Kautsky-Nichols-Van Dooren (m > 1).
//
// Definition: find K (m x n) with eig(A - B K) = the requested poles.
//
// Checks first: shapes, finiteness, every complex pole has its conjugate
// with the same multiplicity, (A, B) controllable (orthogonal staircase,
// Van Dooren 1981), and for m > 1 no pole repeated more than rank(B) times.
//
// m = 1, Ackermann in the controller-Hessenberg basis. An orthogonal Q with
// Q'b = beta e1 and H = Q'A Q upper Hessenberg (a Householder reflector
// for b followed by the Hessenberg reduction, which keeps e1) makes the
// controllability matrix of (H, beta e1) upper triangular with last
// diagonal entry beta h21 h32 ... h_n,n-1. Ackermann's formula
// k' = e_n' C^-1 p(H) then needs only that product: k' = e_n' p(H) /
// (beta prod h_i+1,i), with p(H) applied to the row vector e_n' one real
// (or real quadratic) factor at a time, and K = k' Q'. Cost O(n^3); no
// controllability matrix is formed or inverted (Ackermann 1972; the
// Hessenberg form as in Miminis and Paige 1982, Patel and Misra 1984).
//
// m > 1, robust placement, method 0 of Kautsky, Nichols and Van Dooren
// (1985). With B = [U0 U1] [Z; 0] (QR, after reducing B to rank(B)
// columns by its SVD), the closed-loop eigenvector x_j of pole lambda_j must
// lie in S_j = ker(U1'(A - lambda_j I)). Starting from a basis vector of
// each S_j (distinct ones for a repeated pole), each sweep replaces x_j by
// the normalised projection on S_j of the unit vector orthogonal to the
// other columns of X, which increases |det X| for unit columns; a complex
// pole's conjugate keeps the conjugate vector. Sweeps stop when |det X|
// grows by less than sweep_tolerance (relative) or after max_sweeps. Then
// A - B K = X Lambda X^-1, K = Z^-1 U0'(A - X Lambda X^-1) (LU solves, no
// explicit inverse). Cost O(n^4) per sweep (a QR per column update).
//
// conditioning = sigma_max / sigma_min of the eigenvector matrix with unit
// columns (capped at 1/eps for a defective closed loop).
//
// Size limit (PlacementOptions::max_states, 50): measured with `hoverlab
// place` on random dense problems, all 50 sweeps taken, on a 2-core machine
// shared by other jobs (load about 14): n = 50 took 13 to 14 s and 12 MB
// (m = 2 and m = 25); n = 100 took 178 to 207 s. The subspaces alone take
// 16 n^2 rank(B) bytes (8 GB at n = 1000, rank(B) = 500).
#include "design/place.h"
#include "design/balance.h"
#include "design/staircase.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;
using Complex = std::complex<double>;

constexpr double kEps = std::numeric_limits<double>::epsilon();

std::string Num(double v) {
  std::ostringstream out;
  out.precision(6);
  out << v;
  return out.str();
}

std::string ComplexText(Complex z) {
  return Num(z.real()) + (z.imag() < 0 ? " - " : " + ") + Num(std::abs(z.imag())) + "i";
}

bool SamePole(Complex a, Complex b, double tolerance) {
  return std::abs(a - b) <= tolerance * std::max({1.0, std::abs(a), std::abs(b)});
}


double EigenvectorConditioning(MatrixXcd X) {
  for (Eigen::Index j = 0; j < X.cols(); ++j) {
    const double nrm = X.col(j).norm();
    if (nrm > 0.0) X.col(j) /= nrm;
  }
  const VectorXd sv = Eigen::JacobiSVD<MatrixXcd>(X).singularValues();
  const double smax = sv(0);
  const double smin = sv(sv.size() - 1);
  return smax / std::max(smin, kEps * smax);
}

// Orders `achieved` like `requested` by greedy nearest matching.
VectorXcd MatchOrder(const VectorXcd& achieved, const VectorXcd& requested) {
  const Eigen::Index n = requested.size();
  std::vector<bool> used(static_cast<std::size_t>(n), false);
  VectorXcd out(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Index best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (Eigen::Index j = 0; j < n; ++j) {
      if (used[static_cast<std::size_t>(j)]) continue;
      const double d = std::abs(achieved(j) - requested(i));
      if (d < best_d) {
        best_d = d;
        best = j;
      }
    }
    used[static_cast<std::size_t>(best)] = true;
    out(i) = achieved(best);
  }
  return out;
}

MatrixXd Ackermann(const MatrixXd& A, const VectorXd& b, const VectorXcd& poles,
                   double rank_tolerance) {
  const Eigen::Index n = A.rows();
  Eigen::HouseholderQR<MatrixXd> qr_b(b);
  const MatrixXd Q1 = qr_b.householderQ();
  const double beta = qr_b.matrixQR()(0, 0);
  const MatrixXd A1 = Q1.transpose() * A * Q1;
  MatrixXd H = A1;
  MatrixXd Q = Q1;
  if (n > 1) {
    Eigen::HessenbergDecomposition<MatrixXd> hess(A1);
    H = hess.matrixH();
    Q = Q1 * MatrixXd(hess.matrixQ());
  }
  const double tol = rank_tolerance * std::max({1.0, A.norm(), b.norm()}) * static_cast<double>(n);
  // Denominators beta, h21, h32, ...: each one divides the row after one factor.
  std::vector<double> denominators{beta};
  for (Eigen::Index i = 0; i + 1 < n; ++i) denominators.push_back(H(i + 1, i));
  for (double d : denominators) {
    if (!(std::abs(d) > tol)) {
      throw NumericalError("not_controllable", "(A, B)",
                           "controller-Hessenberg form has a zero subdiagonal (" + Num(d) + ")");
    }
  }
  Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(n);
  r(n - 1) = 1.0;
  std::size_t next_denominator = denominators.size();  // divide from the last one backwards
  auto divide = [&] { r /= denominators[--next_denominator]; };
  for (Eigen::Index i = 0; i < n; ++i) {
    const Complex z = poles(i);
    if (z.imag() == 0.0) {
      r = r * H - z.real() * r;
      divide();
    } else if (z.imag() > 0.0) {
      const Eigen::RowVectorXd rH = r * H;
      r = rH * H - 2.0 * z.real() * rH + std::norm(z) * r;
      divide();
      divide();
    }
  }
  return r * Q.transpose();
}

// Orthonormal basis (n x r) of ker(U1'(A - lambda I)).
MatrixXcd AdmissibleSubspace(const MatrixXd& A, const MatrixXd& U1, Complex lambda, Eigen::Index r) {
  const Eigen::Index n = A.rows();
  if (U1.cols() == 0) return MatrixXcd::Identity(n, n);
  MatrixXcd M = (U1.transpose() * A).cast<Complex>();
  M -= lambda * U1.transpose().cast<Complex>();
  Eigen::HouseholderQR<MatrixXcd> qr(M.adjoint());
  const MatrixXcd Qf = qr.householderQ();
  return Qf.rightCols(r);
}

// A vector that is real up to a complex phase, made real and of unit norm:
// the phase is removed through its largest component.
Eigen::VectorXcd RealDirection(const Eigen::VectorXcd& x) {
  Eigen::Index k = 0;
  x.cwiseAbs().maxCoeff(&k);
  const Complex phase = std::conj(x(k)) / std::abs(x(k));
  const Eigen::VectorXd real = (x * phase).real();
  return (real / real.norm()).cast<Complex>();
}

double AbsDet(const MatrixXcd& X) { return std::abs(X.partialPivLu().determinant()); }

struct KnvOutcome {
  MatrixXd K;
  MatrixXcd X;
  int sweeps = 0;
};

// Conjugate partner of each complex pole, -1 for a real one (the first of a
// pair is the one with positive imaginary part; the second follows it).
std::vector<Eigen::Index> ConjugatePartners(const VectorXcd& poles) {
  const Eigen::Index n = poles.size();
  std::vector<Eigen::Index> partner(static_cast<std::size_t>(n), -1);
  std::vector<bool> taken(static_cast<std::size_t>(n), false);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (poles(i).imag() <= 0.0) continue;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (!taken[static_cast<std::size_t>(j)] && poles(j).imag() < 0.0 &&
          poles(j) == std::conj(poles(i))) {
        partner[static_cast<std::size_t>(i)] = j;
        partner[static_cast<std::size_t>(j)] = i;
        taken[static_cast<std::size_t>(j)] = true;
        break;
      }
    }
  }
  return partner;
}

// The admissible subspace S_i of each pole and a first eigenvector x_i in it
// (unit norm, real for a real pole, conjugate within a pair).
struct KnvStart {
  std::vector<MatrixXcd> subspace;
  MatrixXcd X;
};

KnvStart InitialEigenvectors(const MatrixXd& A, const MatrixXd& U1, const VectorXcd& poles, Eigen::Index r,
                             const std::vector<Eigen::Index>& partner) {
  const Eigen::Index n = A.rows();
  KnvStart start_set{std::vector<MatrixXcd>(static_cast<std::size_t>(n)), MatrixXcd(n, n)};
  MatrixXcd& X = start_set.X;
  for (Eigen::Index i = 0; i < n; ++i) {
    const MatrixXcd& S = start_set.subspace[static_cast<std::size_t>(i)] =
        AdmissibleSubspace(A, U1, poles(i), r);
    // Start from the projection of e_i on S_i (distinct starts for repeated
    // poles); fall back to a basis vector when the projection is small.
    Eigen::VectorXcd start = Eigen::VectorXcd::Zero(n);
    start(i) = 1.0;
    if (poles(i).imag() != 0.0) start((i + 1) % n) = Complex(0.0, 1.0);
    Eigen::VectorXcd x = S * (S.adjoint() * start);
    if (x.norm() < 0.1) {
      Eigen::Index occurrence = 0;
      for (Eigen::Index k = 0; k < i; ++k) occurrence += poles(k) == poles(i) ? 1 : 0;
      x = S.col(occurrence % r);
    }
    X.col(i) = poles(i).imag() == 0.0 ? RealDirection(x) : Eigen::VectorXcd(x / x.norm());
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (poles(i).imag() < 0.0) X.col(i) = X.col(partner[static_cast<std::size_t>(i)]).conjugate();
  }
  return start_set;
}

// One KNV sweep: each x_j in turn (a pair together) is replaced by the
// projection on S_j of the direction orthogonal to the other columns.
void KnvSweep(const VectorXcd& poles, const std::vector<Eigen::Index>& partner,
              const std::vector<MatrixXcd>& subspace, MatrixXcd& X) {
  const Eigen::Index n = X.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    if (poles(j).imag() < 0.0) continue;  // set from its partner
    const Eigen::Index p = partner[static_cast<std::size_t>(j)];
    Eigen::VectorXcd y;
    if (p < 0) {
      // Unit vector orthogonal to all other columns.
      MatrixXcd others(n, n - 1);
      others << X.leftCols(j), X.rightCols(n - 1 - j);
      Eigen::HouseholderQR<MatrixXcd> qr_others(others);
      y = MatrixXcd(qr_others.householderQ()).col(n - 1);
    } else {
      // Complex pair: the columns other than x_j and its conjugate span a
      // conjugation-closed space whose complement has a real orthonormal
      // basis y1, y2; y1 + i y2 keeps x_j and conj(x_j) independent.
      MatrixXd others(n, 2 * (n - 2));
      Eigen::Index c = 0;
      for (Eigen::Index k = 0; k < n; ++k) {
        if (k == j || k == p) continue;
        others.col(c) = X.col(k).real();
        others.col(n - 2 + c) = X.col(k).imag();
        ++c;
      }
      MatrixXd complement;
      if (n == 2) {
        complement = MatrixXd::Identity(2, 2);
      } else {
        Eigen::JacobiSVD<MatrixXd> svd(others, Eigen::ComputeFullU);
        complement = svd.matrixU().rightCols(2);
      }
      y = complement.col(0).cast<Complex>() + Complex(0.0, 1.0) * complement.col(1).cast<Complex>();
      y /= std::sqrt(2.0);
    }
    const MatrixXcd& S = subspace[static_cast<std::size_t>(j)];
    Eigen::VectorXcd x = S * (S.adjoint() * y);
    const double nrm = x.norm();
    if (!(nrm > 1e3 * kEps)) continue;  // y nearly orthogonal to S_j: keep x_j
    X.col(j) = poles(j).imag() == 0.0 ? RealDirection(x) : Eigen::VectorXcd(x / nrm);
    if (p >= 0) X.col(p) = X.col(j).conjugate();
  }
}

// Throws "poles_not_assignable" (repeated poles) or "poles_ill_conditioned"
// when the eigenvectors X are too close to dependent for double precision.
void CheckEigenvectorConditioning(const MatrixXcd& X, const VectorXcd& poles, int sweeps) {
  const Eigen::Index n = X.rows();
  const double conditioning = EigenvectorConditioning(X);
  if (!(conditioning < 1.0 / (1e3 * kEps))) {
    bool repeated = false;
    for (Eigen::Index i = 0; i < n && !repeated; ++i)
      for (Eigen::Index j = i + 1; j < n && !repeated; ++j) repeated = poles(i) == poles(j);
    if (repeated) {
      throw NumericalError("poles_not_assignable", "poles",
                           "no independent closed-loop eigenvectors exist for these multiplicities "
                           "(the controllability indices of (A, B) limit them)");
    }
    // Distinct poles always have independent eigenvectors in exact arithmetic: what failed is
    // the conditioning, which grows with n / rank(B) and with the distance the poles move.
    throw NumericalError("poles_ill_conditioned", "poles",
                         "the best closed-loop eigenvectors found have condition number " + Num(conditioning) +
                             " after " + std::to_string(sweeps) +
                             " sweeps: placing these (distinct) poles with this (A, B) is too sensitive for "
                             "double precision; ask for poles nearer the open-loop ones or use more inputs");
  }
}

KnvOutcome KautskyNicholsVanDooren(const MatrixXd& A, const MatrixXd& B, const VectorXcd& poles,
                                   const PlacementOptions& options) {
  const Eigen::Index n = A.rows();
  const Eigen::Index r = B.cols();  // full column rank here
  Eigen::HouseholderQR<MatrixXd> qr(B);
  const MatrixXd Uf = qr.householderQ();
  const MatrixXd U0 = Uf.leftCols(r);
  const MatrixXd U1 = Uf.rightCols(n - r);
  const MatrixXd Z = qr.matrixQR().topRows(r).triangularView<Eigen::Upper>();

  const std::vector<Eigen::Index> partner = ConjugatePartners(poles);
  KnvStart start = InitialEigenvectors(A, U1, poles, r, partner);
  MatrixXcd X = std::move(start.X);

  KnvOutcome out;
  double det = AbsDet(X);
  for (int sweep = 0; sweep < options.max_sweeps; ++sweep) {
    KnvSweep(poles, partner, start.subspace, X);
    ++out.sweeps;
    const double det_new = AbsDet(X);
    const bool small_gain = det > 0.0 && det_new - det <= options.sweep_tolerance * det;
    det = det_new;
    if (small_gain) break;
  }
  CheckEigenvectorConditioning(X, poles, out.sweeps);

  // A - B K = X Lambda X^-1:  M X = X Lambda  <=>  X' M' = (X Lambda)'.
  const MatrixXcd XL = X * poles.asDiagonal();
  const MatrixXcd Mt = X.transpose().partialPivLu().solve(XL.transpose());
  const MatrixXd M = Mt.transpose().real();
  out.K = Z.triangularView<Eigen::Upper>().solve(U0.transpose() * (A - M));
  out.X = std::move(X);
  return out;
}

// Closed-loop poles of K on (A, B), their conditioning, and the pole error
// check: throws "poles_not_achieved" beyond options.max_relative_pole_error.
void CheckAchieved(const MatrixXd& A, const MatrixXd& B, const VectorXcd& poles,
                   const PlacementOptions& options, PlacementResult& result) {
  const Eigen::Index n = A.rows();
  const MatrixXd Ac = A - B * result.K;
  Eigen::EigenSolver<MatrixXd> eig(Ac, true);
  result.achieved_poles = MatchOrder(eig.eigenvalues(), poles);
  result.conditioning = EigenvectorConditioning(eig.eigenvectors());
  double worst = 0;
  Eigen::Index worst_at = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double error = std::abs(result.achieved_poles(i) - poles(i)) / std::max(1.0, std::abs(poles(i)));
    if (!std::isnan(worst) && (std::isnan(error) || error > worst)) {  // a NaN error is the worst
      worst = error;
      worst_at = i;
    }
  }
  if (!(worst <= options.max_relative_pole_error)) {
    throw NumericalError("poles_not_achieved", "poles",
                         "pole " + ComplexText(poles(worst_at)) + " came out at " +
                             ComplexText(result.achieved_poles(worst_at)) + " (relative error " + Num(worst) +
                             ", accepted " + Num(options.max_relative_pole_error) +
                             "; closed-loop eigenvector condition number " + Num(result.conditioning) +
                             "): the gain overflows or is too sensitive for double precision");
  }
  result.diagnostics.push_back("largest relative pole error " + Num(worst));
  if (result.conditioning > 1e8) {
    result.diagnostics.push_back("warning: closed-loop eigenvectors nearly dependent (condition " +
                                 Num(result.conditioning) + "); poles are sensitive");
  }
}

// Placement of validated, normalised poles (exact conjugates, shapes and
// finiteness checked): the controllability test, then Ackermann or KNV.
PlacementResult PlaceNormalised(const MatrixXd& A, const MatrixXd& B, VectorXcd poles,
                                const PlacementOptions& options) {
  const Eigen::Index n = A.rows();
  PlacementResult result;
  const ControllabilityStaircase staircase = StaircaseReduction(A, B, options.rank_tolerance);
  const MatrixXd& uncontrollable = staircase.uncontrollable;
  if (staircase.controllable_dimension < n) {
    const VectorXcd ev = Eigen::EigenSolver<MatrixXd>(uncontrollable, false).eigenvalues();
    std::string modes;
    for (Eigen::Index i = 0; i < ev.size() && i < 6; ++i) modes += (i ? ", " : "") + ComplexText(ev(i));
    throw NumericalError("not_controllable", "(A, B)",
                         std::to_string(uncontrollable.rows()) + " uncontrollable modes (" +
                             modes + ")");
  }

  Eigen::JacobiSVD<MatrixXd> svd_b(B, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const VectorXd sv = svd_b.singularValues();
  Eigen::Index rank_b = 0;
  while (rank_b < sv.size() && sv(rank_b) > options.rank_tolerance * sv(0) * static_cast<double>(n)) {
    ++rank_b;
  }

  if (B.cols() == 1) {
    result.method = "ackermann";
    result.K = Ackermann(A, B.col(0), poles, options.rank_tolerance);
  } else {
    // Each distinct pole needs as many independent eigenvectors as its multiplicity.
    for (Eigen::Index i = 0; i < n; ++i) {
      Eigen::Index count = 0;
      for (Eigen::Index j = 0; j < n; ++j) {
        count += SamePole(poles(j), poles(i), options.pole_equality_tolerance) ? 1 : 0;
      }
      if (count > rank_b) {
        throw NumericalError("multiplicity_exceeds_rank_b", "poles",
                             "pole " + ComplexText(poles(i)) + " is requested " +
                                 std::to_string(count) + " times but rank(B) = " +
                                 std::to_string(rank_b));
      }
      for (Eigen::Index j = 0; j < n; ++j) {
        if (SamePole(poles(j), poles(i), options.pole_equality_tolerance)) poles(j) = poles(i);
      }
    }
    result.method = "kautsky-nichols-van-dooren";
    KnvOutcome knv;
    if (rank_b < B.cols()) {
      // B = U S V': place with B~ = U_r S_r, then K = V_r K~ gives B K = B~ K~.
      const MatrixXd Br = svd_b.matrixU().leftCols(rank_b) * sv.head(rank_b).asDiagonal();
      knv = KautskyNicholsVanDooren(A, Br, poles, options);
      knv.K = svd_b.matrixV().leftCols(rank_b) * knv.K;
      result.diagnostics.push_back("B has rank " + std::to_string(rank_b) + " < " +
                                   std::to_string(B.cols()) + " columns; minimum-norm split");
    } else {
      knv = KautskyNicholsVanDooren(A, B, poles, options);
    }
    result.K = std::move(knv.K);
    result.diagnostics.push_back("KNV method 0: " + std::to_string(knv.sweeps) + " sweeps");
  }

  return result;
}

}  // namespace

PlacementResult PlacePoles(const MatrixXd& A, const MatrixXd& B, const VectorXcd& poles) {
  return PlacePoles(A, B, poles, PlacementOptions{});
}

PlacementResult PlacePoles(const MatrixXd& A, const MatrixXd& B, const VectorXcd& requested,
                           const PlacementOptions& options) {
  if (A.rows() != A.cols() || A.rows() == 0) {
    throw NumericalError("wrong_shape", "A",
                         "must be square and non-empty, got " + std::to_string(A.rows()) + "x" +
                             std::to_string(A.cols()));
  }
  const Eigen::Index n = A.rows();
  if (n > options.max_states) {
    throw NumericalError("too_large", "A",
                         "is " + std::to_string(n) + "x" + std::to_string(n) + "; pole placement takes at most " +
                             std::to_string(options.max_states) + " states (memory n^2 rank(B), time n^4 a sweep)");
  }
  if (B.rows() != n || B.cols() == 0) {
    throw NumericalError("wrong_shape", "B",
                         "must have " + std::to_string(n) + " rows and at least one column, got " +
                             std::to_string(B.rows()) + "x" + std::to_string(B.cols()));
  }
  if (requested.size() != n) {
    throw NumericalError("wrong_shape", "poles",
                         "expected " + std::to_string(n) + " poles, got " +
                             std::to_string(requested.size()));
  }
  if (!A.allFinite()) throw NumericalError("not_finite", "A", "has a NaN or infinite entry");
  if (!B.allFinite()) throw NumericalError("not_finite", "B", "has a NaN or infinite entry");
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!std::isfinite(requested(i).real()) || !std::isfinite(requested(i).imag())) {
      throw NumericalError("not_finite", "poles", "pole " + std::to_string(i) + " is not finite");
    }
  }
  // Poles with a negligible imaginary part are real; conjugates must pair up.
  VectorXcd poles = requested;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (std::abs(poles(i).imag()) <=
        options.pole_equality_tolerance * std::max(1.0, std::abs(poles(i)))) {
      poles(i) = poles(i).real();
    }
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (poles(i).imag() == 0.0) continue;
    int same = 0, conj = 0;
    for (Eigen::Index j = 0; j < n; ++j) {
      same += SamePole(poles(j), poles(i), options.pole_equality_tolerance) ? 1 : 0;
      conj += SamePole(poles(j), std::conj(poles(i)), options.pole_equality_tolerance) ? 1 : 0;
    }
    if (same != conj) {
      throw NumericalError("missing_conjugate", "poles",
                           "pole " + ComplexText(poles(i)) + " appears " + std::to_string(same) +
                               " times, its conjugate " + std::to_string(conj) + " times");
    }
  }
  // Make conjugates exact so the gain comes out real.
  for (Eigen::Index i = 0; i < n; ++i) {
    if (poles(i).imag() <= 0.0) continue;
    for (Eigen::Index j = 0; j < n; ++j) {
      if (poles(j).imag() < 0.0 && SamePole(poles(j), std::conj(poles(i)), options.pole_equality_tolerance)) {
        poles(j) = std::conj(poles(i));
      }
    }
  }

  try {
    PlacementResult result = PlaceNormalised(A, B, poles, options);
    CheckAchieved(A, B, poles, options, result);
    return result;
  } catch (const NumericalError& first_failure) {
    // A pair in mixed units (a state in mm beside one in km) misleads the
    // rank tests and the eigenvector choice: the same pair in balanced units
    // (design/balance.h; the poles do not change, K = K_z D^-1), checked on
    // the pair as given. Only after a failure, so a well-scaled problem is
    // placed exactly as without it; the reason found on the pair as given is
    // the one reported when balancing does not help.
    const std::string failure = first_failure.failure();
    if (failure != "not_controllable" && failure != "poles_not_achieved" &&
        failure != "poles_ill_conditioned" && failure != "poles_not_assignable") {
      throw;
    }
    const VectorXd d = StateBalancingScale(A, B, MatrixXd(), MatrixXd(), options.balance_min_spread);
    if (d.size() == 0) throw;
    const VectorXd di = d.cwiseInverse();
    PlacementResult result;
    try {
      // The pole check on the balanced pair: the same closed loop, D^-1 (A - B K) D, whose
      // eigenvalues are computed accurately (those of the unbalanced matrix are not).
      const MatrixXd Az = di.asDiagonal() * A * d.asDiagonal(), Bz = di.asDiagonal() * B;
      result = PlaceNormalised(Az, Bz, poles, options);
      CheckAchieved(Az, Bz, poles, options, result);
      result.K = result.K * di.asDiagonal();
    } catch (const NumericalError&) {
      throw first_failure;
    }
    result.diagnostics.push_back("balanced after the unscaled placement failed (" + failure +
                                 "): diagonal state scaling (powers of two, design/balance.h) from " +
                                 Num(d.minCoeff()) + " to " + Num(d.maxCoeff()));
    result.balancing_scale = d;
    return result;
  }
}

}  // namespace hoverlab::design
