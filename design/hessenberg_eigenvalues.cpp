#include "design/hessenberg_eigenvalues.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace hoverlab::design {
namespace {

// LAPACK's machine constants for IEEE double: dlamch('S'), dlamch('P') = eps
// times the base, and dlamch('E').
constexpr double kSafeMinimum = 0x1p-1022;
constexpr double kPrecision = 0x1p-52;
constexpr double kRoundoff = 0x1p-53;
// dnrm2 (reference BLAS 3.10 and later) sums squares unscaled between these
// (2^ceil((minexponent - 1) / 2) and 2^floor((maxexponent - digits + 1) / 2)).
constexpr double kNormSmall = 0x1p-511;
constexpr double kNormBig = 0x1p486;
// dlarfg rescales a reflector below dlamch('S') / dlamch('E').
constexpr double kReflectorMinimum = kSafeMinimum / kRoundoff;
// dlanv2 rescales a 2 x 2 block beyond 2^(+-int(log2(safe minimum / precision) / 2)).
constexpr double kBlockSmall = 0x1p-485;
constexpr double kBlockBig = 0x1p485;

// Fortran's SIGN(a, b): |a| with the sign of b (gfortran: copysign).
double Sign(double a, double b) { return std::copysign(std::abs(a), b); }

// dlapy2 for finite x, y: sqrt(x^2 + y^2) without needless overflow.
double Pythag(double x, double y) {
  const double xa = std::abs(x), ya = std::abs(y);
  const double w = std::max(xa, ya), z = std::min(xa, ya);
  if (z == 0.0) return w;
  const double r = z / w;
  return w * std::sqrt(1.0 + r * r);
}

// dlarfg for the vector (alpha, x[0..count-1)): overwrites alpha with beta
// and x with the reflector's tail, sets tau; false where LAPACK would rescale.
// Inlined: the QR step calls it with two or three entries, where a call costs more than the work.
[[gnu::always_inline]] inline bool Reflector(int count, double& alpha, double* x, double& tau) {
  double sum = 0.0;
  for (int k = 0; k + 1 < count; ++k) {
    const double ax = std::abs(x[k]);
    if (!std::isfinite(ax) || (ax != 0.0 && (ax < kNormSmall || ax > kNormBig))) return false;
    sum += ax * ax;
  }
  const double xnorm = std::sqrt(sum);
  if (xnorm == 0.0) {
    tau = 0.0;
    return true;
  }
  if (!std::isfinite(alpha)) return false;
  const double beta = -Sign(Pythag(alpha, xnorm), alpha);
  if (std::abs(beta) < kReflectorMinimum) return false;
  tau = (beta - alpha) / beta;
  const double scale = 1.0 / (alpha - beta);
  for (int k = 0; k + 1 < count; ++k) x[k] *= scale;
  alpha = beta;
  return true;
}

// dlanv2's eigenvalues of the 2 x 2 block [a b; c d]; false where it would rescale.
bool BlockEigenvalues(double a, double b, double c, double d, double& rt1r, double& rt1i, double& rt2r,
                      double& rt2i) {
  constexpr double kMultiple = 4.0;
  if (c == 0.0) {
  } else if (b == 0.0) {
    std::swap(a, d);
    b = -c;
    c = 0.0;
  } else if ((a - d) == 0.0 && Sign(1.0, b) != Sign(1.0, c)) {
  } else {
    const double temp = a - d;
    double p = 0.5 * temp;
    const double bcmax = std::max(std::abs(b), std::abs(c));
    const double bcmis = std::min(std::abs(b), std::abs(c)) * Sign(1.0, b) * Sign(1.0, c);
    const double scale = std::max(std::abs(p), bcmax);
    double z = (p / scale) * p + (bcmax / scale) * bcmis;
    if (z >= kMultiple * kPrecision) {
      // Real eigenvalues.
      z = p + Sign(std::sqrt(scale) * std::sqrt(z), p);
      a = d + z;
      d = d - (bcmax / z) * bcmis;
      b = b - c;
      c = 0.0;
    } else {
      // Complex, or real and (almost) equal: make the diagonal elements equal.
      const double sigma = b + c;
      const double size = std::max(std::abs(temp), std::abs(sigma));
      if (!(size < kBlockBig) || !(size > kBlockSmall)) return false;
      p = 0.5 * temp;
      const double tau = Pythag(sigma, temp);
      const double cs = std::sqrt(0.5 * (1.0 + std::abs(sigma) / tau));
      const double sn = -(p / (tau * cs)) * Sign(1.0, sigma);
      const double aa = a * cs + b * sn;
      const double bb = -a * sn + b * cs;
      const double cc = c * cs + d * sn;
      const double dd = -c * sn + d * cs;
      b = bb * cs + dd * sn;
      c = -aa * sn + cc * cs;
      const double mid = 0.5 * ((aa * cs + cc * sn) + (-bb * sn + dd * cs));
      a = mid;
      d = mid;
      if (c != 0.0) {
        if (b != 0.0) {
          if (Sign(1.0, b) == Sign(1.0, c)) {
            // Real eigenvalues: the block is made upper triangular.
            const double sab = std::sqrt(std::abs(b));
            const double sac = std::sqrt(std::abs(c));
            p = Sign(sab * sac, c);
            a = mid + p;
            d = mid - p;
            b = b - c;
            c = 0.0;
          }
        } else {
          b = -c;
          c = 0.0;
        }
      }
    }
  }
  rt1r = a;
  rt2r = d;
  if (c == 0.0) {
    rt1i = 0.0;
    rt2i = 0.0;
  } else {
    rt1i = std::sqrt(std::abs(b)) * std::sqrt(std::abs(c));
    rt2i = -rt1i;
  }
  return true;
}

// ILADLC / ILADLR: the last column of the m x n matrix c (leading dimension
// ldc) with a nonzero, and its last row with a nonzero (1-based, 0 if none).
int LastNonzeroColumn(int m, int n, const double* c, int ldc) {
  const auto C = [c, ldc](int i, int j) { return c[(i - 1) + static_cast<std::ptrdiff_t>(j - 1) * ldc]; };
  if (n == 0) return n;
  if (C(1, n) != 0.0 || C(m, n) != 0.0) return n;
  for (int j = n; j >= 1; --j) {
    for (int i = 1; i <= m; ++i) {
      if (C(i, j) != 0.0) return j;
    }
  }
  return 0;
}

int LastNonzeroRow(int m, int n, const double* c, int ldc) {
  const auto C = [c, ldc](int i, int j) { return c[(i - 1) + static_cast<std::ptrdiff_t>(j - 1) * ldc]; };
  if (m == 0) return m;
  if (C(m, 1) != 0.0 || C(m, n) != 0.0) return m;
  int last = 0;
  for (int j = 1; j <= n; ++j) {
    int i = m;
    while (i >= 1 && C(i, j) == 0.0) --i;
    last = std::max(last, i);
  }
  return last;
}

// dlarf: C (m x nc, leading dimension ldc) := H C (left) or C H (right),
// H = I - tau v v', over the trailing zeros of v and the zero columns (left)
// or rows (right) of C left out, with reference BLAS's dgemv and dger loops.
void ApplyReflector(bool left, int m, int nc, const double* v, double tau, double* c, int ldc, double* work) {
  if (tau == 0.0) return;
  const auto C = [c, ldc](int i, int j) -> double& { return c[(i - 1) + static_cast<std::ptrdiff_t>(j - 1) * ldc]; };
  int lastv = left ? m : nc;
  while (lastv > 0 && v[lastv - 1] == 0.0) --lastv;
  const int lastc = left ? LastNonzeroColumn(lastv, nc, c, ldc) : LastNonzeroRow(m, lastv, c, ldc);
  if (lastv == 0 || lastc == 0) return;
  const double alpha = -tau;
  if (left) {
    // w = C(1:lastv, 1:lastc)' v, then C -= tau v w'.
    for (int j = 1; j <= lastc; ++j) {
      double temp = 0.0;
      for (int i = 1; i <= lastv; ++i) temp = temp + C(i, j) * v[i - 1];
      work[j - 1] = 0.0 + 1.0 * temp;
    }
    for (int j = 1; j <= lastc; ++j) {
      const double temp = alpha * work[j - 1];
      for (int i = 1; i <= lastv; ++i) C(i, j) = C(i, j) + v[i - 1] * temp;
    }
  } else {
    // w = C(1:lastc, 1:lastv) v, then C -= tau w v'.
    for (int i = 0; i < lastc; ++i) work[i] = 0.0;
    for (int j = 1; j <= lastv; ++j) {
      const double temp = 1.0 * v[j - 1];
      for (int i = 1; i <= lastc; ++i) work[i - 1] = work[i - 1] + temp * C(i, j);
    }
    for (int j = 1; j <= lastv; ++j) {
      const double temp = alpha * v[j - 1];
      for (int i = 1; i <= lastc; ++i) C(i, j) = C(i, j) + work[i - 1] * temp;
    }
  }
}

// dlahqr's iteration on the active block of a Hessenberg matrix, in LAPACK's
// 1-based indices so that each step can be read against it: H(i, j) is row i,
// column j, counted from 1. Each member is one of dlahqr's steps.
class FrancisQr {
 public:
  FrancisQr(double* h, int ldh, int ilo, int ihi)
      : h_(h), ldh_(ldh), ilo_(ilo), ihi_(ihi),
        smlnum_(kSafeMinimum * (static_cast<double>(ihi - ilo + 1) / kPrecision)) {}

  double& H(int i, int j) { return h_[(i - 1) + static_cast<std::ptrdiff_t>(j - 1) * ldh_]; }

  // The last k in l+1..i whose subdiagonal H(k, k-1) is negligible (Ahues and Tisseur's
  // criterion), l if none.
  [[gnu::always_inline]] int SmallSubdiagonal(int l, int i) {
    const double ulp = kPrecision;
    int k = i;
    for (; k >= l + 1; --k) {
      if (std::abs(H(k, k - 1)) <= smlnum_) break;
      double tst = std::abs(H(k - 1, k - 1)) + std::abs(H(k, k));
      if (tst == 0.0) {
        if (k - 2 >= ilo_) tst = tst + std::abs(H(k - 1, k - 2));
        if (k + 1 <= ihi_) tst = tst + std::abs(H(k + 1, k));
      }
      if (std::abs(H(k, k - 1)) <= ulp * tst) {
        const double ab = std::max(std::abs(H(k, k - 1)), std::abs(H(k - 1, k)));
        const double ba = std::min(std::abs(H(k, k - 1)), std::abs(H(k - 1, k)));
        const double aa = std::max(std::abs(H(k, k)), std::abs(H(k - 1, k - 1) - H(k, k)));
        const double bb = std::min(std::abs(H(k, k)), std::abs(H(k - 1, k - 1) - H(k, k)));
        const double s = aa + ab;
        if (ba * (ab / s) <= std::max(smlnum_, ulp * (bb * (aa / s)))) break;
      }
    }
    return k;
  }

  // The two shifts (rt1r + i rt1i, rt2r + i rt2i): Francis' double shift from the trailing
  // 2 x 2 block, or an exceptional one after 10 and 20 steps without a deflation.
  struct Shifts {
    double rt1r = 0.0, rt1i = 0.0, rt2r = 0.0, rt2i = 0.0;
  };
  [[gnu::always_inline]] Shifts ShiftsFor(int l, int i, int kdefl) {
    constexpr int kExceptionalShift = 10;
    constexpr double kDat1 = 3.0 / 4.0, kDat2 = -0.4375;
    double h11, h12, h21, h22;
    if (kdefl % (2 * kExceptionalShift) == 0) {
      const double s = std::abs(H(i, i - 1)) + std::abs(H(i - 1, i - 2));
      h11 = kDat1 * s + H(i, i);
      h12 = kDat2 * s;
      h21 = s;
      h22 = h11;
    } else if (kdefl % kExceptionalShift == 0) {
      const double s = std::abs(H(l + 1, l)) + std::abs(H(l + 2, l + 1));
      h11 = kDat1 * s + H(l, l);
      h12 = kDat2 * s;
      h21 = s;
      h22 = h11;
    } else {
      h11 = H(i - 1, i - 1);
      h21 = H(i, i - 1);
      h12 = H(i - 1, i);
      h22 = H(i, i);
    }
    Shifts r;
    const double s = std::abs(h11) + std::abs(h12) + std::abs(h21) + std::abs(h22);
    if (s == 0.0) return r;
    h11 = h11 / s;
    h21 = h21 / s;
    h12 = h12 / s;
    h22 = h22 / s;
    const double tr = (h11 + h22) / 2.0;
    const double det = (h11 - tr) * (h22 - tr) - h12 * h21;
    const double rtdisc = std::sqrt(std::abs(det));
    if (det >= 0.0) {
      r.rt1r = tr * s;
      r.rt2r = r.rt1r;
      r.rt1i = rtdisc * s;
      r.rt2i = -r.rt1i;
    } else {
      // Real shifts: the one closer to h22, twice.
      r.rt1r = tr + rtdisc;
      r.rt2r = tr - rtdisc;
      if (std::abs(r.rt1r - h22) <= std::abs(r.rt2r - h22)) {
        r.rt1r = r.rt1r * s;
        r.rt2r = r.rt1r;
      } else {
        r.rt2r = r.rt2r * s;
        r.rt1r = r.rt2r;
      }
    }
    return r;
  }

  // Where the step starts: the last m in l..i-2 after which two consecutive subdiagonal
  // elements are small, with the first column v of the shifted product there.
  [[gnu::always_inline]] int StartingRow(int l, int i, const Shifts& z, double* v) {
    const double ulp = kPrecision;
    int m = i - 2;
    for (;; --m) {
      double h21s = H(m + 1, m);
      double sm = std::abs(H(m, m) - z.rt2r) + std::abs(z.rt2i) + std::abs(h21s);
      h21s = H(m + 1, m) / sm;
      v[0] = h21s * H(m, m + 1) + (H(m, m) - z.rt1r) * ((H(m, m) - z.rt2r) / sm) - z.rt1i * (z.rt2i / sm);
      v[1] = h21s * (H(m, m) + H(m + 1, m + 1) - z.rt1r - z.rt2r);
      v[2] = h21s * H(m + 2, m + 1);
      sm = std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]);
      v[0] = v[0] / sm;
      v[1] = v[1] / sm;
      v[2] = v[2] / sm;
      if (m == l) break;
      const double h00 = std::abs(H(m, m - 1)) * (std::abs(v[1]) + std::abs(v[2]));
      const double h01 =
          ulp * std::abs(v[0]) * (std::abs(H(m - 1, m - 1)) + std::abs(H(m, m)) + std::abs(H(m + 1, m + 1)));
      if (h00 <= h01) break;
    }
    return m;
  }

  // The double-shift step on the active block l..i: a bulge from v at row m, chased down to
  // row i by 3-element reflectors. False where dlarfg would rescale.
  [[gnu::always_inline]] bool Sweep(int l, int i, int m, double* v) {
    for (int kk = m; kk <= i - 1; ++kk) {
      const int nr = std::min(3, i - kk + 1);
      if (kk > m) {
        for (int r = 0; r < nr; ++r) v[r] = H(kk + r, kk - 1);
      }
      double t1 = 0.0;
      if (!Reflector(nr, v[0], v + 1, t1)) return false;
      if (kk > m) {
        H(kk, kk - 1) = v[0];
        H(kk + 1, kk - 1) = 0.0;
        if (kk < i - 1) H(kk + 2, kk - 1) = 0.0;
      } else if (m > l) {
        // Not H(kk, kk - 1) = -H(kk, kk - 1), which is wrong when v[1] and v[2] underflow.
        H(kk, kk - 1) = H(kk, kk - 1) * (1.0 - t1);
      }
      Apply(l, i, kk, nr, v, t1);
    }
    return true;
  }

 private:
  // The reflector (1, v[1], v[2]) with t1 from the left on rows kk.. of columns kk..i and
  // from the right on columns kk.. of rows l..min(kk + 3, i): the active block only.
  [[gnu::always_inline]] void Apply(int l, int i, int kk, int nr, const double* v, double t1) {
    const double v2 = v[1];
    const double t2 = t1 * v2;
    if (nr == 3) {
      const double v3 = v[2];
      const double t3 = t1 * v3;
      for (int j = kk; j <= i; ++j) {
        const double sum = H(kk, j) + v2 * H(kk + 1, j) + v3 * H(kk + 2, j);
        H(kk, j) = H(kk, j) - sum * t1;
        H(kk + 1, j) = H(kk + 1, j) - sum * t2;
        H(kk + 2, j) = H(kk + 2, j) - sum * t3;
      }
      for (int j = l; j <= std::min(kk + 3, i); ++j) {
        const double sum = H(j, kk) + v2 * H(j, kk + 1) + v3 * H(j, kk + 2);
        H(j, kk) = H(j, kk) - sum * t1;
        H(j, kk + 1) = H(j, kk + 1) - sum * t2;
        H(j, kk + 2) = H(j, kk + 2) - sum * t3;
      }
    } else if (nr == 2) {
      for (int j = kk; j <= i; ++j) {
        const double sum = H(kk, j) + v2 * H(kk + 1, j);
        H(kk, j) = H(kk, j) - sum * t1;
        H(kk + 1, j) = H(kk + 1, j) - sum * t2;
      }
      for (int j = l; j <= i; ++j) {
        const double sum = H(j, kk) + v2 * H(j, kk + 1);
        H(j, kk) = H(j, kk) - sum * t1;
        H(j, kk + 1) = H(j, kk + 1) - sum * t2;
      }
    }
  }

  double* h_;
  int ldh_, ilo_, ihi_;
  double smlnum_;
};

}  // namespace

HessenbergQrStatus HessenbergEigenvalues(double* h, int n, int ldh, int ilo0, int ihi0, double* wr,
                                         double* wi) {
  // 1-based, as in FrancisQr.
  const auto WR = [wr](int i) -> double& { return wr[i - 1]; };
  const auto WI = [wi](int i) -> double& { return wi[i - 1]; };
  const int ilo = ilo0 + 1, ihi = ihi0 + 1;
  if (n == 0) return HessenbergQrStatus::kConverged;
  FrancisQr qr(h, ldh, ilo, ihi);
  // Eigenvalues isolated by the balancing (dhseqr).
  for (int i = 1; i <= n; ++i) {
    if (i >= ilo && i <= ihi) continue;
    WR(i) = qr.H(i, i);
    WI(i) = 0.0;
  }
  if (ilo == ihi) {
    WR(ilo) = qr.H(ilo, ilo);
    WI(ilo) = 0.0;
    return HessenbergQrStatus::kConverged;
  }
  for (int j = ilo; j <= ihi - 3; ++j) {
    qr.H(j + 2, j) = 0.0;
    qr.H(j + 3, j) = 0.0;
  }
  if (ilo <= ihi - 2) qr.H(ihi, ihi - 2) = 0.0;

  const int itmax = 30 * std::max(10, ihi - ilo + 1);
  int kdefl = 0;  // steps since the last deflation
  int i = ihi;
  while (i >= ilo) {
    int l = ilo;
    bool split = false;
    for (int its = 0; its <= itmax; ++its) {
      l = qr.SmallSubdiagonal(l, i);
      if (l > ilo) qr.H(l, l - 1) = 0.0;
      if (l >= i - 1) {  // a 1 x 1 or 2 x 2 block has split off
        split = true;
        break;
      }
      ++kdefl;
      const FrancisQr::Shifts shifts = qr.ShiftsFor(l, i, kdefl);
      double v[3];
      const int m = qr.StartingRow(l, i, shifts, v);
      if (!qr.Sweep(l, i, m, v)) return HessenbergQrStatus::kNeedsLapack;
    }
    if (!split) return HessenbergQrStatus::kNeedsLapack;  // no convergence in itmax steps
    if (l == i) {
      WR(i) = qr.H(i, i);
      WI(i) = 0.0;
    } else if (l == i - 1) {
      if (!BlockEigenvalues(qr.H(i - 1, i - 1), qr.H(i - 1, i), qr.H(i, i - 1), qr.H(i, i), WR(i - 1), WI(i - 1),
                            WR(i), WI(i))) {
        return HessenbergQrStatus::kNeedsLapack;
      }
    }
    kdefl = 0;
    i = l - 1;
  }
  return HessenbergQrStatus::kConverged;
}

}  // namespace hoverlab::design

namespace hoverlab::design {

HessenbergQrStatus HessenbergReduction(double* a, int n, int lda, int ilo0, int ihi0, double* work) {
  const auto A = [a, lda](int i, int j) -> double& { return a[(i - 1) + static_cast<std::ptrdiff_t>(j - 1) * lda]; };
  const int ilo = ilo0 + 1, ihi = ihi0 + 1;
  for (int i = ilo; i <= ihi - 1; ++i) {
    // The reflector that annihilates A(i+2:ihi, i), applied from the right to A(1:ihi, i+1:ihi)
    // and from the left to A(i+1:ihi, i+1:n).
    double tau = 0.0;
    if (!Reflector(ihi - i, A(i + 1, i), &A(std::min(i + 2, n), i), tau)) return HessenbergQrStatus::kNeedsLapack;
    const double aii = A(i + 1, i);
    A(i + 1, i) = 1.0;
    ApplyReflector(/*left=*/false, ihi, ihi - i, &A(i + 1, i), tau, &A(1, i + 1), lda, work);
    ApplyReflector(/*left=*/true, ihi - i, n - i, &A(i + 1, i), tau, &A(i + 1, i + 1), lda, work);
    A(i + 1, i) = aii;
  }
  return HessenbergQrStatus::kConverged;
}

}  // namespace hoverlab::design
