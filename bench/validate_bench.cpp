// Validation speed (issue 5): run from the repository root,
//   build/bench/validate_bench --benchmark_min_time=2
// Targets: 10 s of flight at 1 kHz in <= 5 ms on one core (>= 2000x real
// time); 1000 Monte Carlo runs of recovery-45deg, each flown by PD, PID and
// LQR, on two threads in <= 5 s including the report.
// Gains: tests/validate/test_gains.h (independent of design/, same format).
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>

#include <filesystem>

#include "model/airframe_loader.h"
#include "tests/validate/test_gains.h"
#include "validate/report.h"
#include "validate/validation.h"

namespace {

using namespace hoverlab;
using namespace hoverlab::validate;

const model::Airframe& F450() {
  static const model::Airframe airframe = model::LoadAirframe(HOVERLAB_SOURCE_DIR "/airframes/dji-f450.toml");
  return airframe;
}

// 10 s of recovery-45deg at 1 kHz with controller range(0) of pd, pid, lqr.
struct TenSecondFlight {
  explicit TenSecondFlight(int index)
      : name(kNames[index]),
        gains(testing::ParseTestGains(F450(), 1000.0)),
        scenario(TenSeconds()),
        plant(MakePlant(F450(), gains, scenario)),
        controller(gains, codegen::FindController(gains, name), Numeric::kFloat) {}
  static Scenario TenSeconds() {
    Scenario s = FindScenario("recovery-45deg");
    s.duration_s = 10.0;
    return s;
  }
  static constexpr const char* kNames[] = {"pd", "pid", "lqr"};
  std::string name;
  codegen::GainsFile gains;
  Scenario scenario;
  PlantSetup plant;
  SilController controller;
};

void BM_TenSecondsAt1kHz(benchmark::State& state) {
  TenSecondFlight f(static_cast<int>(state.range(0)));
  int substeps = 0;
  for (auto _ : state) {
    RunResult r = Simulate(f.scenario, f.plant, f.controller);
    substeps = r.substeps;
    benchmark::DoNotOptimize(r.trace.state.back());
  }
  state.SetLabel(f.name + ", 16 states, RK4 " + std::to_string(substeps) + " step(s) per 1 ms tick");
  state.counters["realtime_factor"] = benchmark::Counter(10.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TenSecondsAt1kHz)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

// The same flight into one RunResult kept across iterations, as a Monte
// Carlo worker does: the 1.8 MB trace is written into buffers that already
// exist, so the figure leaves out first-touch page faults of a fresh trace.
void BM_TenSecondsAt1kHzReusedTrace(benchmark::State& state) {
  TenSecondFlight f(static_cast<int>(state.range(0)));
  RunResult r;
  for (auto _ : state) {
    Simulate(f.scenario, f.plant, f.controller, {}, r);
    benchmark::DoNotOptimize(r.trace.state.back());
  }
  state.SetLabel(f.name + ", trace buffers reused");
  state.counters["realtime_factor"] = benchmark::Counter(10.0, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TenSecondsAt1kHzReusedTrace)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void BM_MonteCarlo1000WithReport(benchmark::State& state) {
  const nlohmann::json gains_json = testing::MakeTestGains(F450());
  const codegen::GainsFile gains = codegen::ParseGains("bench-gains.json", gains_json.dump());
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("hoverlab-bench-" + std::to_string(::getpid()));
  double success = 0, settled_rate = 0, simulate_s = 0, report_s = 0, cpu_s = 0;
  const auto process_cpu_s = [] {  // both worker threads and the gnuplot children
    rusage self{}, children{};
    getrusage(RUSAGE_SELF, &self);
    getrusage(RUSAGE_CHILDREN, &children);
    const auto seconds = [](const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); };
    return seconds(self.ru_utime) + seconds(self.ru_stime) + seconds(children.ru_utime) + seconds(children.ru_stime);
  };
  for (auto _ : state) {
    const double cpu_start = process_cpu_s();
    const auto start = std::chrono::steady_clock::now();
    ValidationOptions options;
    options.scenarios = {"recovery-45deg"};
    options.monte_carlo_runs = static_cast<int>(state.range(0));
    options.seed = 1;
    options.threads = 2;
    const Validation v = RunValidation(F450(), gains, options);
    ReportInputs inputs;
    inputs.airframe = &F450();
    inputs.gains = gains_json;
    inputs.open_loop_poles = OpenLoopPoles(F450(), inputs.open_loop_note);
    const auto simulated = std::chrono::steady_clock::now();
    WriteReport(inputs, v, (dir / "report").string());
    const auto reported = std::chrono::steady_clock::now();
    simulate_s = std::chrono::duration<double>(simulated - start).count();
    report_s = std::chrono::duration<double>(reported - simulated).count();
    cpu_s = process_cpu_s() - cpu_start;
    const MonteCarloResult& mc = v.monte_carlo.front();
    success = static_cast<double>(mc.per_controller[2].successes) / mc.runs;
    settled_rate = static_cast<double>(mc.per_controller[2].settled) / mc.runs;
  }
  std::filesystem::remove_all(dir);
  state.counters["lqr_success_rate"] = success;  // recovered (10 % band)
  state.counters["lqr_settled_rate"] = settled_rate;  // inside 2 %
  state.counters["simulate_wall_s"] = simulate_s;
  state.counters["report_wall_s"] = report_s;
  state.counters["process_cpu_s"] = cpu_s;
  state.SetLabel("recovery-45deg x {pd, pid, lqr}, 2 threads, report included");
}
BENCHMARK(BM_MonteCarlo1000WithReport)->Arg(1000)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
