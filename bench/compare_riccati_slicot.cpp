// SLICOT SB02OD (Arnold-Laub generalized Schur method, Fortran) on a problem
// file written by `riccati_bench --dump-problems`. Prints
// "median_us <t> residual <r>" for the CARE (argv[2] = "C") or DARE ("D").
// Built and run by bench/compare_riccati.py:
//   g++ -O2 -I. -I/usr/include/eigen3 bench/compare_riccati_slicot.cpp -lslicot -llapack -lblas -lgfortran
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <string>
#include <vector>

#include "bench/riccati_problems.h"

extern "C" void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo,
                        const char* jobl, const char* sort, const int* n, const int* m,
                        const int* p, const double* a, const int* lda, const double* b,
                        const int* ldb, const double* q, const int* ldq, const double* r,
                        const int* ldr, const double* l, const int* ldl, double* rcond, double* x,
                        const int* ldx, double* alfar, double* alfai, double* beta, double* s,
                        const int* lds, double* t, const int* ldt, double* u, const int* ldu,
                        const double* tol, int* iwork, double* dwork, const int* ldwork,
                        int* bwork, int* info, std::size_t, std::size_t, std::size_t, std::size_t,
                        std::size_t, std::size_t);

double CpuMicroseconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s PROBLEM.txt C|D\n", argv[0]);
    return 2;
  }
  const hoverlab::bench::Problem pr = hoverlab::bench::ReadProblem(argv[1]);
  const char dico = argv[2][0];
  const int n = static_cast<int>(pr.A.rows()), m = static_cast<int>(pr.B.cols()), p = 0;
  const int nn = 2 * n + m, n2 = 2 * n;
  std::vector<double> x(n * n), alfar(n2), alfai(n2), beta(n2), s(nn * nn), t(nn * nn),
      u(n2 * n2), l(n * m, 0.0);
  const int ldwork = std::max({7 * (2 * n + 1) + 16, 16 * n, 2 * n + m, 3 * m}) * 8;
  std::vector<double> dwork(ldwork);
  std::vector<int> iwork(std::max({1, m, n2})), bwork(n2);
  double rcond = 0, tol = 0;
  int info = 0;
  auto solve = [&] {
    sb02od_(&dico, "B", "N", "U", "Z", "S", &n, &m, &p, pr.A.data(), &n, pr.B.data(), &n,
            pr.Q.data(), &n, pr.R.data(), &m, l.data(), &n, &rcond, x.data(), &n, alfar.data(),
            alfai.data(), beta.data(), s.data(), &nn, t.data(), &nn, u.data(), &n2, &tol,
            iwork.data(), dwork.data(), &ldwork, bwork.data(), &info, 1, 1, 1, 1, 1, 1);
  };
  solve();
  if (info != 0) {
    std::fprintf(stderr, "SB02OD info = %d\n", info);
    return 1;
  }
  const int batch = 50;
  std::vector<double> per_call_us;
  for (int rep = 0; rep < 21; ++rep) {
    // Process CPU time: on a shared machine it is what the solver used,
    // not what the scheduler gave to others (riccati_bench and SciPy are
    // timed the same way by compare_riccati.py).
    const double t0 = CpuMicroseconds();
    for (int i = 0; i < batch; ++i) solve();
    const double t1 = CpuMicroseconds();
    per_call_us.push_back((t1 - t0) / batch);
  }
  std::sort(per_call_us.begin(), per_call_us.end());
  const Eigen::Map<const Eigen::MatrixXd> X(x.data(), n, n);
  Eigen::MatrixXd res;
  if (dico == 'C') {
    res = pr.A.transpose() * X + X * pr.A -
          X * pr.B * pr.R.llt().solve(pr.B.transpose() * X) + pr.Q;
  } else {
    const Eigen::MatrixXd XB = X * pr.B;
    const Eigen::MatrixXd W = pr.R + pr.B.transpose() * XB;
    res = pr.A.transpose() * X * pr.A - X -
          pr.A.transpose() * XB * W.llt().solve(XB.transpose() * pr.A) + pr.Q;
  }
  std::printf("median_us %.6g residual %.3g\n", per_call_us[per_call_us.size() / 2],
              res.norm() / std::max(1.0, X.norm()));
  return 0;
}
