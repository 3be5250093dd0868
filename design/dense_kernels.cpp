#include "design/dense_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "common/errors.h"

namespace hoverlab::design {
namespace {

using Eigen::Index;

// Each kernel twice, baseline x86-64 and AVX2, chosen once by the loader
// (an ifunc). AVX2 without FMA: no product is fused into a sum, so both give
// the same bits. Elsewhere, the one portable version.
#if defined(__x86_64__) && defined(__ELF__) && defined(__GNUC__)
#define HOVERLAB_KERNEL_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define HOVERLAB_KERNEL_CLONES
#endif

// Four doubles (a GCC/Clang vector extension): one AVX register in the AVX2
// clone, two SSE2 registers in the baseline one. Loaded and stored with
// memcpy, which compiles to unaligned moves.
typedef double Packet __attribute__((vector_size(4 * sizeof(double))));

// Four columns of B and the same four of C, for the blocks below.
struct FourColumns {
  const double* b0;
  const double* b1;
  const double* b2;
  const double* b3;
  double* c0;
  double* c1;
  double* c2;
  double* c3;
};

// A block's starting sums: C's entries when accumulating, else zero.
[[gnu::always_inline]] inline void Load(Packet& x, const double* p, bool accumulate) {
  if (accumulate) {
    std::memcpy(&x, p, sizeof x);
  } else {
    x = Packet{};
  }
}

// Rows i..i+4R-1 of the four columns: 4R x 4 sums in R x 4 packets, R loads
// of A and four broadcasts of B per p. Written out for R = 3, 2, 1 (12 of
// AVX2's 16 registers at R = 3): a generic version on arrays of packets kept
// them in memory.
[[gnu::always_inline]] inline void Block12(const FourColumns& q, Index i, Index k, const double* A, Index lda,
                                           bool accumulate) {
  Packet s0, s1, s2, s3, u0, u1, u2, u3, w0, w1, w2, w3;
  Load(s0, q.c0 + i, accumulate), Load(s1, q.c1 + i, accumulate), Load(s2, q.c2 + i, accumulate);
  Load(s3, q.c3 + i, accumulate), Load(u0, q.c0 + i + 4, accumulate), Load(u1, q.c1 + i + 4, accumulate);
  Load(u2, q.c2 + i + 4, accumulate), Load(u3, q.c3 + i + 4, accumulate), Load(w0, q.c0 + i + 8, accumulate);
  Load(w1, q.c1 + i + 8, accumulate), Load(w2, q.c2 + i + 8, accumulate), Load(w3, q.c3 + i + 8, accumulate);
  const double* a = A + i;
  for (Index p = 0; p < k; ++p, a += lda) {
    Packet ap, aq, ar;
    std::memcpy(&ap, a, sizeof ap);
    std::memcpy(&aq, a + 4, sizeof aq);
    std::memcpy(&ar, a + 8, sizeof ar);
    const double x0 = q.b0[p], x1 = q.b1[p], x2 = q.b2[p], x3 = q.b3[p];
    s0 += ap * x0, s1 += ap * x1, s2 += ap * x2, s3 += ap * x3;
    u0 += aq * x0, u1 += aq * x1, u2 += aq * x2, u3 += aq * x3;
    w0 += ar * x0, w1 += ar * x1, w2 += ar * x2, w3 += ar * x3;
  }
  std::memcpy(q.c0 + i, &s0, sizeof s0), std::memcpy(q.c1 + i, &s1, sizeof s1);
  std::memcpy(q.c2 + i, &s2, sizeof s2), std::memcpy(q.c3 + i, &s3, sizeof s3);
  std::memcpy(q.c0 + i + 4, &u0, sizeof u0), std::memcpy(q.c1 + i + 4, &u1, sizeof u1);
  std::memcpy(q.c2 + i + 4, &u2, sizeof u2), std::memcpy(q.c3 + i + 4, &u3, sizeof u3);
  std::memcpy(q.c0 + i + 8, &w0, sizeof w0), std::memcpy(q.c1 + i + 8, &w1, sizeof w1);
  std::memcpy(q.c2 + i + 8, &w2, sizeof w2), std::memcpy(q.c3 + i + 8, &w3, sizeof w3);
}

[[gnu::always_inline]] inline void Block8(const FourColumns& q, Index i, Index k, const double* A, Index lda,
                                          bool accumulate) {
  Packet s0, s1, s2, s3, u0, u1, u2, u3;
  Load(s0, q.c0 + i, accumulate), Load(s1, q.c1 + i, accumulate), Load(s2, q.c2 + i, accumulate);
  Load(s3, q.c3 + i, accumulate), Load(u0, q.c0 + i + 4, accumulate), Load(u1, q.c1 + i + 4, accumulate);
  Load(u2, q.c2 + i + 4, accumulate), Load(u3, q.c3 + i + 4, accumulate);
  const double* a = A + i;
  for (Index p = 0; p < k; ++p, a += lda) {
    Packet ap, aq;
    std::memcpy(&ap, a, sizeof ap);
    std::memcpy(&aq, a + 4, sizeof aq);
    const double x0 = q.b0[p], x1 = q.b1[p], x2 = q.b2[p], x3 = q.b3[p];
    s0 += ap * x0, s1 += ap * x1, s2 += ap * x2, s3 += ap * x3;
    u0 += aq * x0, u1 += aq * x1, u2 += aq * x2, u3 += aq * x3;
  }
  std::memcpy(q.c0 + i, &s0, sizeof s0), std::memcpy(q.c1 + i, &s1, sizeof s1);
  std::memcpy(q.c2 + i, &s2, sizeof s2), std::memcpy(q.c3 + i, &s3, sizeof s3);
  std::memcpy(q.c0 + i + 4, &u0, sizeof u0), std::memcpy(q.c1 + i + 4, &u1, sizeof u1);
  std::memcpy(q.c2 + i + 4, &u2, sizeof u2), std::memcpy(q.c3 + i + 4, &u3, sizeof u3);
}

[[gnu::always_inline]] inline void Block4(const FourColumns& q, Index i, Index k, const double* A, Index lda,
                                          bool accumulate) {
  Packet s0, s1, s2, s3;
  Load(s0, q.c0 + i, accumulate), Load(s1, q.c1 + i, accumulate), Load(s2, q.c2 + i, accumulate);
  Load(s3, q.c3 + i, accumulate);
  const double* a = A + i;
  for (Index p = 0; p < k; ++p, a += lda) {
    Packet ap;
    std::memcpy(&ap, a, sizeof ap);
    s0 += ap * q.b0[p], s1 += ap * q.b1[p], s2 += ap * q.b2[p], s3 += ap * q.b3[p];
  }
  std::memcpy(q.c0 + i, &s0, sizeof s0), std::memcpy(q.c1 + i, &s1, sizeof s1);
  std::memcpy(q.c2 + i, &s2, sizeof s2), std::memcpy(q.c3 + i, &s3, sizeof s3);
}

// One row of the four columns, one sum at a time.
[[gnu::always_inline]] inline void Row4(const FourColumns& q, Index i, Index k, const double* A, Index lda,
                                        bool accumulate) {
  double s0 = accumulate ? q.c0[i] : 0.0, s1 = accumulate ? q.c1[i] : 0.0;
  double s2 = accumulate ? q.c2[i] : 0.0, s3 = accumulate ? q.c3[i] : 0.0;
  for (Index p = 0; p < k; ++p) {
    const double a = A[i + p * lda];
    s0 += a * q.b0[p], s1 += a * q.b1[p], s2 += a * q.b2[p], s3 += a * q.b3[p];
  }
  q.c0[i] = s0, q.c1[i] = s1, q.c2[i] = s2, q.c3[i] = s3;
}

// C (m x n) = A (m x k) B (k x n), or C += A B, column-major with leading
// dimensions lda, ldb, ldc. Every element is summed over p in order, from
// zero or from its old value, whichever block it falls in: 12 x 4, 8 x 4 and
// 4 x 4 blocks keep their sums in registers, the edges are the same sums one
// at a time.
HOVERLAB_KERNEL_CLONES
void MultiplyKernel(Index m, Index n, Index k, const double* A, Index lda, const double* B,
                    Index ldb, double* C, Index ldc, bool accumulate) {
  const Index m4 = m - m % 4;
  Index j = 0;
  for (; j + 4 <= n; j += 4) {
    const FourColumns q{B + j * ldb,       B + (j + 1) * ldb, B + (j + 2) * ldb, B + (j + 3) * ldb,
                        C + j * ldc,       C + (j + 1) * ldc, C + (j + 2) * ldc, C + (j + 3) * ldc};
    Index i = 0;
    for (; i + 12 <= m; i += 12) Block12(q, i, k, A, lda, accumulate);
    for (; i + 8 <= m; i += 8) Block8(q, i, k, A, lda, accumulate);
    for (; i < m4; i += 4) Block4(q, i, k, A, lda, accumulate);
    for (; i < m; ++i) Row4(q, i, k, A, lda, accumulate);
  }
  for (; j < n; ++j) {  // the last one to three columns, one at a time
    const double* const b = B + j * ldb;
    double* const c = C + j * ldc;
    for (Index i = 0; i < m4; i += 4) {
      Packet s;
      Load(s, c + i, accumulate);
      const double* a = A + i;
      for (Index p = 0; p < k; ++p, a += lda) {
        Packet ap;
        std::memcpy(&ap, a, sizeof ap);
        s += ap * b[p];
      }
      std::memcpy(c + i, &s, sizeof s);
    }
    for (Index i = m4; i < m; ++i) {
      double s = accumulate ? c[i] : 0.0;
      for (Index p = 0; p < k; ++p) s += A[i + p * lda] * b[p];
      c[i] = s;
    }
  }
}

// y[0..r) -= sum_k c[k c_stride] rows[k r .. k r + r) for k < count, four rows per pass (and
// the last one to three in one), so that y is loaded and stored once a pass. y, rows and c do
// not overlap.
HOVERLAB_KERNEL_CLONES
void SubtractRowCombinationKernel(double* __restrict y, const double* __restrict rows,
                                  const double* __restrict c, Index c_stride, Index count, Index r) {
  Index k = 0;
  for (; k + 4 <= count; k += 4) {
    const double c0 = c[k * c_stride], c1 = c[(k + 1) * c_stride];
    const double c2 = c[(k + 2) * c_stride], c3 = c[(k + 3) * c_stride];
    const double* const r0 = rows + k * r;
    const double* const r1 = r0 + r;
    const double* const r2 = r1 + r;
    const double* const r3 = r2 + r;
    Index j = 0;
    for (; j + 4 <= r; j += 4) {  // the same sums in explicit packets: no vectoriser prologue
      Packet y4, x0, x1, x2, x3;
      std::memcpy(&y4, y + j, sizeof y4);
      std::memcpy(&x0, r0 + j, sizeof x0);
      std::memcpy(&x1, r1 + j, sizeof x1);
      std::memcpy(&x2, r2 + j, sizeof x2);
      std::memcpy(&x3, r3 + j, sizeof x3);
      y4 -= (c0 * x0 + c1 * x1) + (c2 * x2 + c3 * x3);
      std::memcpy(y + j, &y4, sizeof y4);
    }
    for (; j < r; ++j) y[j] -= (c0 * r0[j] + c1 * r1[j]) + (c2 * r2[j] + c3 * r3[j]);
  }
  // The last one to three rows in one pass, subtracted one after the other as separate passes
  // would (the same bits).
  const Index left = count - k;
  if (left == 0) return;
  const double* const r0 = rows + k * r;
  const double* const r1 = r0 + r;
  const double* const r2 = r1 + r;
  const double c0 = c[k * c_stride];
  const double c1 = left > 1 ? c[(k + 1) * c_stride] : 0.0;
  const double c2 = left > 2 ? c[(k + 2) * c_stride] : 0.0;
  if (left == 1) {
    for (Index j = 0; j < r; ++j) y[j] -= c0 * r0[j];
  } else if (left == 2) {
    for (Index j = 0; j < r; ++j) y[j] = (y[j] - c0 * r0[j]) - c1 * r1[j];
  } else {
    for (Index j = 0; j < r; ++j) y[j] = ((y[j] - c0 * r0[j]) - c1 * r1[j]) - c2 * r2[j];
  }
}

// y[0..r) /= u: the back substitution's divisions, four at a time in the AVX2 clone (a
// division's throughput, not its instruction, is what it costs).
HOVERLAB_KERNEL_CLONES
void DivideKernel(double* y, Index r, double u) {
  for (Index j = 0; j < r; ++j) y[j] /= u;
}

// Right-looking LU of the column-major n x n matrix a (leading dimension
// ld >= n + 3, the rows below n zero), in place (dgetf2's steps: pivot, swap
// whole rows, divide the column below the pivot by it, rank-one update of the
// rest). A zero pivot leaves its column as it is. The division and the update
// run in packets of four from row k + 1 on, into the padding: the rows below
// n stay zero and are never read.
HOVERLAB_KERNEL_CLONES
void LuKernel(Index n, Index ld, double* a, int* row_of) {
  for (Index i = 0; i < n; ++i) row_of[i] = static_cast<int>(i);
  for (Index k = 0; k < n; ++k) {
    double* const ck = a + k * ld;
    Index pivot_row = k;
    double largest = std::abs(ck[k]);
    for (Index i = k + 1; i < n; ++i) {
      const double v = std::abs(ck[i]);
      if (v > largest) {
        largest = v;
        pivot_row = i;
      }
    }
    if (pivot_row != k) {
      for (Index j = 0; j < n; ++j) std::swap(a[k + j * ld], a[pivot_row + j * ld]);
      std::swap(row_of[k], row_of[pivot_row]);
    }
    const double pivot = ck[k];
    if (pivot == 0.0) continue;
    for (Index i = k + 1; i < n; i += 4) {
      Packet l;
      std::memcpy(&l, ck + i, sizeof l);
      l /= pivot;
      std::memcpy(ck + i, &l, sizeof l);
    }
    for (Index j = k + 1; j < n; ++j) {
      double* const cj = a + j * ld;
      const double f = cj[k];
      for (Index i = k + 1; i < n; i += 4) {
        Packet l, u;
        std::memcpy(&l, ck + i, sizeof l);
        std::memcpy(&u, cj + i, sizeof u);
        u -= l * f;
        std::memcpy(cj + i, &u, sizeof u);
      }
    }
  }
}

}  // namespace

void Multiply(Eigen::Ref<Eigen::MatrixXd> C, const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::MatrixXd>& B, bool accumulate) {
  HOVERLAB_CHECK(A.rows() == C.rows() && B.cols() == C.cols() && A.cols() == B.rows(),
                 "Multiply: C = A B needs conforming shapes");
  const Index m = C.rows(), n = C.cols(), k = A.cols();
  if (std::max({m, n, k}) > kKernelLimit) {
    if (accumulate) {
      C.noalias() += A * B;
    } else {
      C.noalias() = A * B;
    }
    return;
  }
  MultiplyKernel(m, n, k, A.data(), A.outerStride(), B.data(), B.outerStride(), C.data(),
                 C.outerStride(), accumulate);
}

void SmallLu::Compute(const Eigen::MatrixXd& M) {
  HOVERLAB_CHECK(M.rows() == M.cols(), "SmallLu: the matrix must be square");
  const Index n = M.rows();
  padded_.resize(n + 3, n);
  padded_.topRows(n) = M;
  padded_.bottomRows(3).setZero();
  row_of_.resize(static_cast<std::size_t>(n));
  LuKernel(n, n + 3, padded_.data(), row_of_.data());
}

void SmallLu::SolveTransposed(const Eigen::MatrixXd& Bt, Eigen::MatrixXd& Yt) const {
  SolveTransposedFactors(padded_.data(), padded_.cols(), padded_.rows(), row_of_.data(), Bt, Yt);
}

void SolveTransposedFactors(const double* lu, Index n, Index ld, const int* row_of, const Eigen::MatrixXd& Bt,
                            Eigen::MatrixXd& Yt) {
  HOVERLAB_CHECK(Bt.cols() == n && Yt.rows() == Bt.rows() && Yt.cols() == n,
                 "SolveTransposed: Bt and Yt must be r x n");
  const Index r = Bt.rows();
  for (Index i = 0; i < n; ++i) Yt.col(i) = Bt.col(row_of[i]);
  double* const y = Yt.data();
  for (Index i = 1; i < n; ++i) {  // L Z = P B, L unit lower triangular: L(i, 0..i-1)
    SubtractRowCombinationKernel(y + i * r, y, lu + i, ld, i, r);
  }
  for (Index i = n - 1; i >= 0; --i) {  // U Y = Z: U(i, i+1..n-1), then U(i, i)
    double* const yi = y + i * r;
    SubtractRowCombinationKernel(yi, y + (i + 1) * r, lu + i + (i + 1) * ld, ld, n - 1 - i, r);
    DivideKernel(yi, r, lu[i + i * ld]);
  }
}

}  // namespace hoverlab::design
