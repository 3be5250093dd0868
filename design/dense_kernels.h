#pragma once
// Dense kernels for the small matrices of the Riccati solvers (n up to a few
// dozen): products, an LU factorisation with partial pivoting, and the row
// combinations of its triangular solves.
//
// At these sizes Eigen's blocked products and LU spend most of their time
// packing and blocking: a 12 x 12 product takes about 6 300 instructions,
// 3.6 per multiply-add. These kernels keep blocks of the result (12 x 4 down
// to 4 x 4) in registers and stream the operands once: about 1 800. Each
// kernel is compiled twice, for the baseline x86-64 instruction set and for
// AVX2, and the loader picks the one the processor has (GCC's
// target_clones). Neither uses fused multiply-add and both add the terms of
// every element in the same order, so the two give bit-identical results:
// the same design on every x86-64 processor. Above kKernelLimit rows,
// columns or depth, Multiply hands over to Eigen, whose blocking then pays.
#include <Eigen/Dense>

#include <vector>

namespace hoverlab::design {

inline constexpr Eigen::Index kKernelLimit = 64;

// C = A B, or C += A B when accumulate. C must not overlap A or B; all three
// have unit inner stride (a column-major matrix or a block of one).
void Multiply(Eigen::Ref<Eigen::MatrixXd> C, const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::MatrixXd>& B, bool accumulate = false);

// P M = L U with partial pivoting (the largest magnitude in the column, the
// first of equals, as LAPACK's dgetf2 and Eigen's PartialPivLU choose):
// L unit lower triangular and U upper, stored together in lu() as LAPACK
// does. Row i of P M is row row_of()[i] of M. A zero pivot is kept, not
// raised: the caller judges the pivots (PivotsNonsingular in riccati.cpp).
// The factors are kept with three rows of padding below them, so that the
// elimination updates whole packets of four down to the last row.
class SmallLu {
 public:
  SmallLu() = default;
  explicit SmallLu(const Eigen::MatrixXd& M) { Compute(M); }
  void Compute(const Eigen::MatrixXd& M);

  Eigen::Index rows() const { return padded_.cols(); }
  Eigen::Block<const Eigen::MatrixXd> lu() const { return padded_.topRows(padded_.cols()); }
  const std::vector<int>& row_of() const { return row_of_; }
  // Y = M^-1 B for B and Y given as transposes (SolveTransposedFactors).
  void SolveTransposed(const Eigen::MatrixXd& Bt, Eigen::MatrixXd& Yt) const;

 private:
  Eigen::MatrixXd padded_;  // (n + 3) x n
  std::vector<int> row_of_;
};

// Y = M^-1 B from the factors of P M = L U (lu column-major n x n with leading
// dimension ld, as SmallLu and LAPACK store them; row i of P B is row
// row_of[i] of B), for B and Y given as their transposes (Bt, Yt: r x n, so
// that row i of B is the contiguous column i of Bt): forward and back
// substitution row by row.
void SolveTransposedFactors(const double* lu, Eigen::Index n, Eigen::Index ld, const int* row_of,
                            const Eigen::MatrixXd& Bt, Eigen::MatrixXd& Yt);

}  // namespace hoverlab::design
