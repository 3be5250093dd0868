#!/usr/bin/python3
"""The matrix CLI in batch against SciPy, in one run, JSON included.

  bench/compare_riccati_cli.py BUILD_DIR [N] [ROUNDS]

Writes N (default 400) dense CARE problems of n = 12 states and m = 4 inputs
(random A scaled to a spectral radius near one, generic B, Q and R symmetric
positive definite: no exact zeros, so nothing decouples) as one JSON array,
then times, in one run on the same machine, ROUNDS (default 5) rounds of:
  * `hoverlab care FILE --compact` on the whole array and on a one-problem
    file (process CPU time, user + system, 3 repetitions, median); per
    problem = (t_N - t_1) / (N - 1),
    which takes out process start-up and keeps reading, solving and writing;
  * SciPy's solve_continuous_are on 100 of the problems (process CPU time,
    median over the problems of the median of 3 calls), the matrices already
    in NumPy.
The two alternate, so a burst of load on a shared machine falls on both
sides of one round's ratio. Prints each round and the median ratio (and the
medians of both times). Single-threaded BLAS everywhere.
Uses /usr/bin/python3 because SciPy is the Debian package python3-scipy.
"""
import json
import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.linalg as sla


def problems(count, seed=12):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        A = rng.standard_normal((12, 12)) / np.sqrt(12)
        B = rng.standard_normal((12, 4))
        C = rng.standard_normal((12, 12))
        Q = C @ C.T / 12 + 0.1 * np.eye(12)
        D = rng.standard_normal((4, 4))
        R = D @ D.T / 4 + 0.5 * np.eye(4)
        out.append((A, B, Q, R))
    return out


def write(path, probs):
    with open(path, "w") as f:
        json.dump([{"A": A.tolist(), "B": B.tolist(), "Q": Q.tolist(), "R": R.tolist()}
                   for A, B, Q, R in probs], f)


def cpu(cmd, repeats=7):
    """Median user + system CPU time of the child process (a busy machine
    inflates wall time by the time spent waiting for a core)."""
    times = []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        times.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(times)


def main():
    build = sys.argv[1] if len(sys.argv) > 1 else "build"
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 400
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    hoverlab = os.path.join(build, "cli", "hoverlab")
    probs = problems(count)
    tmp = tempfile.mkdtemp(prefix="hoverlab_cli_bench_")
    many, one = os.path.join(tmp, "many.json"), os.path.join(tmp, "one.json")
    write(many, probs)
    write(one, probs[:1])
    size_kb = os.path.getsize(many) / 1024 / count
    print("SciPy %s, NumPy %s; %d problems n=12 m=4 dense, %.1f KB of JSON each" %
          (scipy.__version__, np.__version__, count, size_kb))
    ours, theirs, ratios = [], [], []
    for k in range(rounds):
        t_many = cpu([hoverlab, "care", many, "--compact"], 3)
        t_one = cpu([hoverlab, "care", one, "--compact"], 3)
        ours_us = 1e6 * (t_many - t_one) / (count - 1)
        scipy_times = []
        for A, B, Q, R in probs[:100]:
            calls = []
            for _ in range(3):
                t0 = time.process_time()
                sla.solve_continuous_are(A, B, Q, R)
                calls.append(time.process_time() - t0)
            scipy_times.append(statistics.median(calls))
        scipy_us = 1e6 * statistics.median(scipy_times)
        ours.append(ours_us)
        theirs.append(scipy_us)
        ratios.append(scipy_us / ours_us)
        print("round %d: hoverlab care %.1f us per problem, SciPy %.1f us, ratio %.1fx" %
              (k + 1, ours_us, scipy_us, ratios[-1]))
    print("hoverlab care (batch, JSON in and out): %.1f us per problem (CPU, median of the rounds)" %
          statistics.median(ours))
    print("SciPy solve_continuous_are:            %.1f us per problem (CPU, median of the rounds)" %
          statistics.median(theirs))
    print("ratio SciPy / hoverlab: median %.1fx (rounds %.1fx to %.1fx)" %
          (statistics.median(ratios), min(ratios), max(ratios)))


if __name__ == "__main__":
    main()
