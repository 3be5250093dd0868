// Diagonal state scaling for the solvers of design/: x = D z, the same system
// in other units. The problem in z has A_z = D^-1 A D, B_z = D^-1 B (and, for
// the Riccati equations, Q_z = D Q D, S_z = D S): the same poles, the same
// closed loop; a gain K_z of the scaled problem is K = K_z D^-1 on the given
// one.
//
// D = 2^e (powers of two, so the scaling itself is exact) with e the
// least-squares fit that brings every nonzero entry of the scaled matrices to
// magnitude one in the log domain:
//   minimise  sum over A_ij != 0, i != j   (log2|A_ij| + e_j - e_i)^2
//           + sum over B_ik != 0           (log2|B_ik| - e_i)^2
//           + sum over Q_ij != 0           (log2|Q_ij| + e_i + e_j)^2
//           + sum over S_ik != 0           (log2|S_ik| + e_i)^2
//           + 1e-3 |e|^2
// (the scaling of A. R. Curtis and J. K. Reid, "On the automatic scaling of
// matrices for Gaussian elimination", J. Inst. Maths Applics 10, 1972,
// restricted to a similarity and extended to the inputs and weights; the
// small last term fixes the units of states nothing connects). Unlike
// LAPACK's dgebal, which balances row against column norms of A alone, it
// scales a state whose column of A is zero (a position that nothing but its
// own velocity drives) and it sees how the inputs enter, which is what the
// rank tests of placement and of the Riccati solvers depend on.
//
// For the Riccati equations this is a symplectic scaling: the Hamiltonian
// H = [A -G; -Q -A'] of the scaled problem is T^-1 H T with T = diag(D, D^-1),
// a diagonal symplectic similarity (and likewise the extended pencils), so the
// stable invariant subspace, and with it the stabilising X, maps exactly; it
// is the diagonal balancing of the Hamiltonian that keeps its structure, as
// the symplectic scaling of P. Benner, "Symplectic balancing of Hamiltonian
// matrices" (SIAM J. Sci. Comput. 22, 2001) does. No scalar (Q against G)
// scaling is added here: the doubling method applies its own (riccati.cpp,
// ScaleFactor).
//
// The Riccati solvers (riccati.cpp) and pole placement (place.cpp) solve the
// problem as given first and use this only when that fails: a state vector in
// mixed units (m and mm, rad and mrad) misleads their rank tests and costs
// accuracy.
#pragma once

#include <Eigen/Dense>

namespace hoverlab::design {

// e as the vector D = 2^e, or an empty vector when an input is not finite or
// the scaling spans less than min_spread (max d / min d): a problem that is
// already balanced is left alone. Q and S may be empty (0 x 0): placement has
// no weights.
Eigen::VectorXd StateBalancingScale(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                    const Eigen::MatrixXd& Q, const Eigen::MatrixXd& S,
                                    double min_spread);

// The eigenvalues of M by LAPACK's dgeev, which balances M first (dgebal:
// permutation and scaling) and so computes the eigenvalues of a matrix whose
// states are in mixed units accurately (Eigen's EigenSolver does not balance).
// NaN entries when dgeev fails or M is not finite.
Eigen::VectorXcd BalancedEigenvalues(Eigen::MatrixXd M);

// The Frobenius norm of M after LAPACK's dgebal (permutation and scaling, the
// balancing dgeev applies): the scale of the rounding errors of
// BalancedEigenvalues. NaN when M is not finite.
double BalancedNorm(Eigen::MatrixXd M);

}  // namespace hoverlab::design
