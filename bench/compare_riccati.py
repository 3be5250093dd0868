#!/usr/bin/python3
"""Riccati benchmark against its peers, in one run.

  bench/compare_riccati.py BUILD_DIR

Builds nothing in CMake: expects BUILD_DIR/bench/riccati_bench (cmake --build
BUILD_DIR --target riccati_bench). It
  1. dumps the benchmark matrices (riccati_bench --dump-problems),
  2. runs riccati_bench (Google Benchmark, 21 repetitions, medians),
  3. times SciPy's solve_continuous_are / solve_discrete_are on the same
     matrices (timeit, 21 repeats of 50 calls, median),
All three are timed in process CPU time (Google Benchmark's cpu_time,
time.process_time, CLOCK_PROCESS_CPUTIME_ID), single-threaded, so a busy
machine inflates them less than wall time.
  4. builds and runs a small C++ caller of SLICOT SB02OD (libslicot, Fortran)
     on the same matrices (same timing scheme),
and prints medians, residuals ||res||_F / max(1, ||X||_F) and the ratios.
Uses /usr/bin/python3 because SciPy is the Debian package python3-scipy.
"""
import json
import os

# One thread for every peer (the comparison is per core).
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
import subprocess
import sys
import tempfile
import time
import timeit

import numpy as np
import scipy
import scipy.linalg as sla

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def read_problem(path):
    with open(path) as f:
        tokens = f.read().split()
    n, m = int(tokens[0]), int(tokens[1])
    vals = np.array([float(t) for t in tokens[2:]])
    k = 0
    mats = []
    for rows, cols in ((n, n), (n, m), (n, n), (m, m)):
        mats.append(vals[k:k + rows * cols].reshape(rows, cols))
        k += rows * cols
    return mats


def residual(kind, A, B, Q, R, X):
    if kind == "C":
        res = A.T @ X + X @ A - X @ B @ np.linalg.solve(R, B.T @ X) + Q
    else:
        XB = X @ B
        res = A.T @ X @ A - X - A.T @ XB @ np.linalg.solve(R + B.T @ XB, XB.T @ A) + Q
    return np.linalg.norm(res) / max(1.0, np.linalg.norm(X))


def scipy_time(kind, A, B, Q, R):
    solver = sla.solve_continuous_are if kind == "C" else sla.solve_discrete_are
    X = solver(A, B, Q, R)
    times = timeit.repeat(lambda: solver(A, B, Q, R), number=50, repeat=21,
                          timer=time.process_time)
    return 1e6 * float(np.median(times)) / 50, residual(kind, A, B, Q, R, X)


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "build-ric")
    bench = os.path.join(build, "bench", "riccati_bench")
    tmp = tempfile.mkdtemp(prefix="hoverlab_riccati_bench_")
    subprocess.run([bench, "--dump-problems=" + tmp], check=True)

    out = subprocess.run([bench, "--benchmark_repetitions=21",
                          "--benchmark_report_aggregates_only=true",
                          "--benchmark_format=json"], check=True,
                         capture_output=True, text=True).stdout
    ours = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            ours[b["run_name"]] = (b["cpu_time"], b.get("residual", b.get("conditioning")))

    slicot_bin = os.path.join(tmp, "sb02od_peer")
    subprocess.run(["g++", "-O2", "-std=c++20", "-I" + ROOT, "-I/usr/include/eigen3",
                    os.path.join(HERE, "compare_riccati_slicot.cpp"), "-o", slicot_bin,
                    "-lslicot", "-llapack", "-lblas", "-lgfortran"], check=True)

    rows = []
    for name, kind, file in (("BM_Care/n12_m4", "C", "care12.txt"),
                             ("BM_Care/n12_m4_rotated", "C", "care12r.txt"),
                             ("BM_Care/n16_m4", "C", "care16.txt"),
                             ("BM_Dare/n16_m4", "D", "dare16.txt")):
        A, B, Q, R = read_problem(os.path.join(tmp, file))
        sp_us, sp_res = scipy_time(kind, A, B, Q, R)
        sl = subprocess.run([slicot_bin, os.path.join(tmp, file), kind], check=True,
                            capture_output=True, text=True).stdout.split()
        sl_us, sl_res = float(sl[1]), float(sl[3])
        our_us, our_res = ours[name]
        rows.append((name, our_us, our_res, sp_us, sp_res, sl_us, sl_res))

    print("SciPy %s, NumPy %s; medians of 21 repetitions of process CPU time per call (single thread);"
          " residual = ||res||_F / max(1, ||X||_F)" % (scipy.__version__, np.__version__))
    print("%-22s %10s %9s | %10s %9s %7s | %10s %9s %7s" % (
        "problem", "ours us", "residual", "SciPy us", "residual", "ratio",
        "SB02OD us", "residual", "ratio"))
    for name, ou, orr, su, sr, lu, lr in rows:
        print("%-22s %10.1f %9.1e | %10.1f %9.1e %6.1fx | %10.1f %9.1e %6.1fx" % (
            name, ou, orr, su, sr, su / ou, lu, lr, lu / ou))
    if "BM_PlaceRobust/n12_m4" in ours:
        t, cond = ours["BM_PlaceRobust/n12_m4"]
        print("%-16s %10.1f us  (eigenvector conditioning %.3g)" % ("BM_PlaceRobust/n12_m4", t, cond))


if __name__ == "__main__":
    main()
