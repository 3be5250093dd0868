// Google Benchmark: CARE n=12,m=4 and n=16,m=4; DARE n=16,m=4 (500 Hz ZOH);
// robust pole placement n=12,m=4. `riccati_bench --dump-problems=DIR` writes
// the matrices for the SciPy and SLICOT peers (bench/compare_riccati.py)
// and prints our residuals, then exits.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "bench/riccati_problems.h"
#include "design/place.h"
#include "design/riccati.h"

namespace {

using hoverlab::bench::Problem;

const Problem& Care12() {
  static const Problem p = hoverlab::bench::Hover12();
  return p;
}
const Problem& Care12Coupled() {
  static const Problem p = hoverlab::bench::Rotated(hoverlab::bench::Hover12());
  return p;
}
const Problem& Care16() {
  static const Problem p = hoverlab::bench::Hover16();
  return p;
}
const Problem& Dare16() {
  static const Problem p = hoverlab::bench::ZeroOrderHold(hoverlab::bench::Hover16(), 500.0);
  return p;
}

void BM_Care(benchmark::State& state, const Problem& (*problem)()) {
  const Problem& p = problem();
  double residual = 0;
  for (auto _ : state) {
    const hoverlab::design::RiccatiResult r =
        hoverlab::design::ContinuousRiccati(p.A, p.B, p.Q, p.R);
    benchmark::DoNotOptimize(r.X.data());
    residual = r.residual;
  }
  state.counters["residual"] = residual;
}

void BM_Dare(benchmark::State& state) {
  const Problem& p = Dare16();
  double residual = 0;
  for (auto _ : state) {
    const hoverlab::design::RiccatiResult r = hoverlab::design::DiscreteRiccati(p.A, p.B, p.Q, p.R);
    benchmark::DoNotOptimize(r.X.data());
    residual = r.residual;
  }
  state.counters["residual"] = residual;
}

void BM_PlaceRobust12(benchmark::State& state) {
  const Problem& p = Care12();
  Eigen::VectorXcd poles(12);
  poles << std::complex<double>(-2, 1), std::complex<double>(-2, -1), std::complex<double>(-3, 2),
      std::complex<double>(-3, -2), -1.5, -2.5, -4, -5, -6, -7, std::complex<double>(-8, 3),
      std::complex<double>(-8, -3);
  double conditioning = 0;
  for (auto _ : state) {
    const hoverlab::design::PlacementResult r = hoverlab::design::PlacePoles(p.A, p.B, poles);
    benchmark::DoNotOptimize(r.K.data());
    conditioning = r.conditioning;
  }
  state.counters["conditioning"] = conditioning;
}

BENCHMARK_CAPTURE(BM_Care, n12_m4, Care12)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Care, n12_m4_rotated, Care12Coupled)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Care, n16_m4, Care16)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Dare)->Name("BM_Dare/n16_m4")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PlaceRobust12)->Name("BM_PlaceRobust/n12_m4")->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const char* flag = "--dump-problems=";
    if (std::strncmp(argv[i], flag, std::strlen(flag)) == 0) {
      const std::string dir = argv[i] + std::strlen(flag);
      hoverlab::bench::WriteProblem(Care12(), dir + "/care12.txt");
      hoverlab::bench::WriteProblem(Care12Coupled(), dir + "/care12r.txt");
      hoverlab::bench::WriteProblem(Care16(), dir + "/care16.txt");
      hoverlab::bench::WriteProblem(Dare16(), dir + "/dare16.txt");
      return 0;
    }
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
