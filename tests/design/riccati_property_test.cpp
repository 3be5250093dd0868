// A seeded random property suite for the CARE and DARE solvers: thousands of
// problems across the categories that break Riccati solvers (generic,
// rescaled by powers of ten, stiff, ill-conditioned R, descriptor E, cross
// terms, modes near the stability boundary, a quadrotor in rotated
// coordinates). Every problem is solvable by construction (stabilisable,
// detectable, [Q S; S' R] positive semidefinite with R > 0).
//
// The check is independent of the solver's own report: the residual is
// recomputed here in long double from the returned X and normalised by the
// sizes of the equation's terms; the gain is formed here from X; the
// closed-loop eigenvalues are computed here from that gain and compared
// with the reported ones. An answer returned without passing that check is
// a silent wrong answer: there must be none. A refusal must name a failure,
// and refusals of these solvable problems must stay rare.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <optional>
#include <unsupported/Eigen/MatrixFunctions>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "design/balance.h"
#include "design/riccati.h"
#include "common/errors.h"

namespace hoverlab::design {
namespace {

// The reference eigenvalues: LAPACK's dgeev (design/balance.h), which
// balances the matrix first and so computes the eigenvalues of a matrix whose
// states are in mixed units accurately; Eigen's EigenSolver does not balance,
// and on the rescaled problems it is off by more than the answer.
Eigen::VectorXcd LapackEigenvalues(const Eigen::MatrixXd& a) { return BalancedEigenvalues(a); }

using Eigen::MatrixXd;
using MatrixXl = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

struct Problem {
  std::string category;
  bool discrete = false;
  MatrixXd A, B, Q, R;
  std::optional<MatrixXd> S, E;
};

class Generator {
 public:
  explicit Generator(uint64_t seed) : rng_(seed) {}

  double Normal() { return normal_(rng_); }
  int Int(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }

  MatrixXd Random(int r, int c) {
    MatrixXd M(r, c);
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < r; ++i) M(i, j) = Normal();
    return M;
  }
  MatrixXd Orthogonal(int n) { return Eigen::HouseholderQR<MatrixXd>(Random(n, n)).householderQ(); }
  MatrixXd Spd(int n, double cond) {
    Eigen::VectorXd d(n);
    for (int i = 0; i < n; ++i) d(i) = std::pow(cond, -Uniform(0, 1));
    d(0) = 1;
    const MatrixXd U = Orthogonal(n);
    return U * d.asDiagonal() * U.transpose();
  }

  // The base problem: random A (some unstable modes), generic B, Q > 0, R > 0.
  Problem Generic(bool discrete) {
    Problem p;
    p.discrete = discrete;
    const int n = Int(2, 12), m = Int(1, std::min(4, n));
    p.A = Random(n, n) / std::sqrt(static_cast<double>(n));
    if (discrete) p.A *= Uniform(0.5, 1.3);
    p.B = Random(n, m);
    p.Q = Spd(n, 1e3);
    p.R = Spd(m, 1e2);
    return p;
  }

  Problem Make(int category, bool discrete) {
    Problem p = Generic(discrete);
    const int n = static_cast<int>(p.A.rows()), m = static_cast<int>(p.B.cols());
    switch (category) {
      case 0:
        p.category = "generic";
        break;
      case 1: {  // the same problem in coordinates scaled by powers of ten
        p.category = "rescaled";
        Eigen::VectorXd t(n);
        for (int i = 0; i < n; ++i) t(i) = std::pow(10.0, Uniform(-5, 5));
        const MatrixXd T = t.asDiagonal(), Ti = t.cwiseInverse().asDiagonal();
        p.A = Ti * p.A * T;
        p.B = Ti * p.B * std::pow(10.0, Uniform(-3, 3));
        p.Q = T * p.Q * T;
        break;
      }
      case 2: {  // stable stiff modes spread over decades, one slow unstable mode
        p.category = "stiff";
        Eigen::VectorXd lam(n);
        const double decades = Uniform(3, 8);
        for (int i = 0; i < n; ++i) lam(i) = -std::pow(10.0, -1 + decades * i / std::max(1, n - 1));
        lam(0) = 0.3;
        const MatrixXd V = Orthogonal(n);
        p.A = V * lam.asDiagonal() * V.transpose();
        if (discrete) {
          for (int i = 0; i < n; ++i) lam(i) = i == 0 ? 1.2 : std::pow(10.0, -decades * i / std::max(1, n - 1));
          p.A = V * lam.asDiagonal() * V.transpose();
        }
        break;
      }
      case 3:
        p.category = "ill_conditioned_r";
        p.R = Spd(m, std::pow(10.0, Uniform(6, 12)));
        break;
      case 4: {
        p.category = "descriptor_e";
        const MatrixXd U = Orthogonal(n), W = Orthogonal(n);
        Eigen::VectorXd s(n);
        const double cond = std::pow(10.0, Uniform(0, 8));
        for (int i = 0; i < n; ++i) s(i) = std::pow(cond, -static_cast<double>(i) / std::max(1, n - 1));
        p.E = U * s.asDiagonal() * W.transpose();
        break;
      }
      case 5: {  // cross terms: [Q S; S' R] = [C D]'[C D] + small diagonal
        p.category = "cross_terms";
        const MatrixXd C = Random(n + m, n), D = Random(n + m, m);
        p.Q = C.transpose() * C + 1e-3 * MatrixXd::Identity(n, n);
        p.S = C.transpose() * D;
        p.R = D.transpose() * D + 1e-3 * MatrixXd::Identity(m, m);
        break;
      }
      case 6: {  // an open-loop mode close to the boundary (controllable)
        p.category = "near_boundary";
        const MatrixXd V = Orthogonal(n);
        Eigen::VectorXd lam(n);
        for (int i = 0; i < n; ++i) lam(i) = discrete ? Uniform(0.2, 0.9) : -Uniform(0.1, 3);
        const double gap = std::pow(10.0, -Uniform(3, 8));
        lam(0) = discrete ? 1.0 + (Int(0, 1) ? gap : -gap) : (Int(0, 1) ? gap : -gap);
        p.A = V * lam.asDiagonal() * V.transpose();
        break;
      }
      default: {  // a hover quadrotor (double integrators per axis with gravity coupling), rotated
        p.category = "quadrotor_rotated";
        MatrixXd A = MatrixXd::Zero(12, 12), B = MatrixXd::Zero(12, 4);
        const double g = 9.81, dt = 0.002;
        for (int i = 0; i < 3; ++i) A(i, 3 + i) = 1, A(6 + i, 9 + i) = 1;
        A(3, 7) = g, A(4, 6) = -g;
        B(5, 0) = 1 / Uniform(0.3, 2), B(9, 1) = 1 / Uniform(0.002, 0.05), B(10, 2) = 1 / Uniform(0.002, 0.05),
                  B(11, 3) = 1 / Uniform(0.004, 0.1);
        if (discrete) {
          MatrixXd M = MatrixXd::Zero(16, 16);
          M.topLeftCorner(12, 12) = A * dt;
          M.topRightCorner(12, 4) = B * dt;
          const MatrixXd Phi = (M).exp();
          A = Phi.topLeftCorner(12, 12);
          B = Phi.topRightCorner(12, 4);
        }
        const MatrixXd T = Orthogonal(12);
        p.A = T.transpose() * A * T;
        p.B = T.transpose() * B;
        p.Q = T.transpose() * Spd(12, 1e4) * T;
        p.R = Spd(4, 1e2);
        break;
      }
    }
    return p;
  }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

// The independent verdict on a returned answer: empty when it holds.
std::string Check(const Problem& p, const RiccatiResult& r) {
  const int n = static_cast<int>(p.A.rows());
  if (r.X.rows() != n || r.X.cols() != n || !r.X.allFinite()) return "X missing or not finite";
  if ((r.X - r.X.transpose()).norm() > 1e-10 * std::max(1.0, r.X.norm())) return "X not symmetric";
  const MatrixXl A = p.A.cast<long double>(), B = p.B.cast<long double>(), Q = p.Q.cast<long double>(),
                 R = p.R.cast<long double>(), X = r.X.cast<long double>();
  const MatrixXl S = p.S ? MatrixXl(p.S->cast<long double>()) : MatrixXl(MatrixXl::Zero(n, p.B.cols()));
  const MatrixXl E = p.E ? MatrixXl(p.E->cast<long double>()) : MatrixXl(MatrixXl::Identity(n, n));
  MatrixXl residual, K;
  long double terms = 0;
  if (!p.discrete) {
    const MatrixXl G = B.transpose() * X * E + S.transpose();
    K = R.ldlt().solve(G);
    const MatrixXl AXE = A.transpose() * X * E;
    residual = AXE + AXE.transpose() - G.transpose() * K + Q;
    terms = 2 * AXE.norm() + (G.transpose() * K).norm() + Q.norm();
  } else {
    const MatrixXl G = B.transpose() * X * A + S.transpose();
    K = (R + B.transpose() * X * B).ldlt().solve(G);
    residual = A.transpose() * X * A - E.transpose() * X * E - G.transpose() * K + Q;
    terms = (A.transpose() * X * A).norm() + (E.transpose() * X * E).norm() + (G.transpose() * K).norm() + Q.norm();
  }
  const double normalized = static_cast<double>(residual.norm() / terms);
  char text[160];
  // The reference residual is evaluated in long double (eps 1e-19) through
  // R^-1, so its own error grows with cond(R) (up to 1e12 here): the bound is
  // 1e-7 or 1e-17 cond(R). A wrong answer (the failures this suite exists
  // for) is off by 1e-3 and more.
  const Eigen::JacobiSVD<MatrixXd> r_svd(p.R);
  const double cond_r = r_svd.singularValues()(0) / r_svd.singularValues().tail(1)(0);
  if (!(normalized < std::max(1e-7, 1e-17 * cond_r))) {
    std::snprintf(text, sizeof text, "normalised residual %.3g", normalized);
    return text;
  }
  // K = W^-1 G with W = R (CARE) or R + B'XB (DARE): its accuracy is that of
  // the solve, eps * cond(W) relative.
  const MatrixXd Kd = K.cast<double>();
  const MatrixXd W = p.discrete ? MatrixXd(p.R + p.B.transpose() * r.X * p.B) : p.R;
  const Eigen::JacobiSVD<MatrixXd> svd(W);
  const double cond_w = svd.singularValues()(0) / svd.singularValues().tail(1)(0);
  if ((Kd - r.K).norm() > 1e-9 * std::max(1.0, cond_w) * std::max(1.0, Kd.norm())) return "K is not the gain of X";
  // The closed loop the user gets: the returned K.
  MatrixXd Ac = p.A - p.B * r.K;
  if (p.E) Ac = p.E->partialPivLu().solve(Ac);
  const Eigen::VectorXcd ev = LapackEigenvalues(Ac);
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    const bool stable = p.discrete ? std::abs(ev(i)) < 1.0 : ev(i).real() < 0.0;
    if (!stable) {
      std::snprintf(text, sizeof text, "closed loop not stable: %.6g%+.6gi", ev(i).real(), ev(i).imag());
      return text;
    }
  }
  // The reported eigenvalues are those of the returned closed loop.
  if (r.closed_loop_eigenvalues.size() != n) return "wrong number of reported eigenvalues";
  for (Eigen::Index i = 0; i < ev.size(); ++i) {
    double nearest = INFINITY;
    for (Eigen::Index j = 0; j < n; ++j) nearest = std::min(nearest, std::abs(ev(i) - r.closed_loop_eigenvalues(j)));
    if (nearest > 1e-6 * std::max(1.0, std::abs(ev(i)))) return "reported eigenvalues are not eig(A - B K)";
  }
  return "";
}

struct Tally {
  int solved = 0, refused = 0, wrong = 0;
  std::map<std::string, int> reasons;
};

TEST(RiccatiProperties, NoSilentWrongAnswerAndFewRefusalsOnTwoThousandSolvableProblems) {
  Generator gen(20261217);
  std::map<std::string, Tally> tallies;
  int total = 0, wrong = 0, refused = 0;
  for (int round = 0; round < 130; ++round) {
    for (int category = 0; category < 8; ++category) {
      for (bool discrete : {false, true}) {
        const Problem p = gen.Make(category, discrete);
        Tally& t = tallies[p.category + (discrete ? " dare" : " care")];
        ++total;
        try {
          const RiccatiResult r = discrete ? DiscreteRiccati(p.A, p.B, p.Q, p.R, p.S, p.E)
                                           : ContinuousRiccati(p.A, p.B, p.Q, p.R, p.S, p.E);
          const std::string verdict = Check(p, r);
          if (verdict.empty()) {
            ++t.solved;
          } else {
            ++t.wrong;
            ++wrong;
            ADD_FAILURE() << p.category << (discrete ? " DARE" : " CARE") << " n=" << p.A.rows()
                          << " round " << round << ": returned a wrong answer: " << verdict;
          }
        } catch (const NumericalError& e) {
          EXPECT_FALSE(e.failure().empty());
          if (std::getenv("HOVERLAB_RICCATI_SUITE_VERBOSE") != nullptr) {
            std::printf("refused %s %s n=%d: %s\n", p.category.c_str(), discrete ? "dare" : "care",
                        static_cast<int>(p.A.rows()), e.what());
          }
          ++t.refused;
          ++refused;
          ++t.reasons[e.failure()];
        }
      }
    }
  }
  for (const auto& [name, t] : tallies) {
    std::string reasons;
    for (const auto& [reason, count] : t.reasons) reasons += " " + reason + ":" + std::to_string(count);
    std::printf("%-24s solved %3d refused %3d wrong %d%s\n", name.c_str(), t.solved, t.refused, t.wrong,
                reasons.c_str());
  }
  std::printf("total %d problems: %d solved, %d refused (%.2f %%), %d silent wrong answers\n", total,
              total - refused - wrong, refused, 100.0 * refused / total, wrong);
  EXPECT_GE(total, 2000);
  EXPECT_EQ(wrong, 0);
  // Measured (2026-12-17): 2.45 % refused (51 of 2080): 47 descriptor DAREs
  // with cond(E) up to 1e8, whose X = E^-T Y E^-1 spans more than double
  // precision holds (rcond(E U1) ~ 1e-18, "solution_ill_conditioned"), and 4
  // stiff CAREs whose best residual is 1.1e-10 to 3e-10, just above the bound
  // of 1e-10 ("inaccurate_solution"). Before the log-domain balancing and the
  // balanced eigenvalue check (design/balance.h) it was 3.03 %: 12 rescaled
  // problems were refused as not detectable or not stabilisable. The target
  // is below 3 %.
  EXPECT_LT(refused, 0.03 * total) << "solvable problems refused";
}

// The check itself can fail: a perturbed X is caught (negative control).
TEST(RiccatiProperties, TheIndependentCheckCatchesAPerturbedAnswer) {
  Generator gen(7);
  const Problem p = gen.Make(0, false);
  RiccatiResult r = ContinuousRiccati(p.A, p.B, p.Q, p.R);
  ASSERT_EQ(Check(p, r), "");
  r.X(0, 0) *= 1.0 + 1e-5;
  EXPECT_NE(Check(p, r), "");
}

}  // namespace
}  // namespace hoverlab::design
