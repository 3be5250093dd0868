#pragma once
// The steps of LAPACK's dgeev after the balancing, for the eigenvalues only,
// without its calls: the reduction to Hessenberg form (dgehrd) and the
// eigenvalues of the Hessenberg matrix (dhseqr).
//
// Eigenvalues of an upper Hessenberg matrix by the implicit double-shift QR
// algorithm (J. G. F. Francis, "The QR transformation, a unitary analogue to
// the LR transformation", The Computer Journal 4, 1961-62), eigenvalues only:
// the same steps as LAPACK's dlahqr (version 3.11), with the deflation
// criterion of Ahues and Tisseur ("A new deflation criterion for the QR
// algorithm", LAPACK Working Note 122, 1997), exceptional shifts after 10
// and 20 steps without a deflation, and each 2 x 2 block's eigenvalues from
// its standardised Schur form (dlanv2).
//
// Why not dhseqr itself: on the 12-state closed loops of the Riccati answer
// check, reference LAPACK spends most of its 170 thousand instructions a
// matrix in the small routines each 3-element reflector calls (dlarfg,
// dnrm2, dlapy2, dlamch, lsame); inlined, the same arithmetic takes a
// fraction of that. The arithmetic is LAPACK's, operation for operation and
// in its order, so the eigenvalues are dhseqr's bit for bit (a test compares
// them on thousands of matrices). Where LAPACK would rescale (entries below
// 2^-511 or above 2^486 entering a reflector, a reflector below 2^-969, a
// 2 x 2 block beyond 2^±485) or would not converge in 30 max(10, n) steps,
// this returns kNeedsLapack and leaves the caller to call dhseqr on its own
// copy of the matrix.
//
// Cost: about 10 n^3 operations (n = ihi - ilo + 1).

namespace hoverlab::design {

enum class HessenbergQrStatus { kConverged, kNeedsLapack };

// h: column-major, leading dimension ldh, upper Hessenberg in rows and
// columns ilo..ihi (0-based, inclusive) and upper triangular outside them (as
// LAPACK's dgebal leaves a matrix); overwritten. wr, wi: the n eigenvalues'
// real and imaginary parts, in dhseqr's order; a complex pair is stored
// consecutively, positive imaginary part first.
HessenbergQrStatus HessenbergEigenvalues(double* h, int n, int ldh, int ilo, int ihi, double* wr,
                                         double* wi);

// The reduction to upper Hessenberg form by Householder reflectors that
// precedes it in dgeev: LAPACK's dgehrd on a matrix below 128 rows (its
// unblocked dgehd2), operation for operation, so the result is dgehrd's bit
// for bit (reflectors below the subdiagonal included). a: column-major n x n,
// leading dimension lda, balanced by dgebal with ilo..ihi (0-based,
// inclusive); overwritten. work: n doubles. kNeedsLapack where dlarfg would
// rescale (a reflector's entries beyond 2^-511 or 2^486, or its norm below
// 2^-969): the caller then calls dgehrd on its own copy of the matrix.
HessenbergQrStatus HessenbergReduction(double* a, int n, int lda, int ilo, int ihi, double* work);

}  // namespace hoverlab::design
