#include "validate/monte_carlo.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <iterator>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "common/errors.h"
#include "validate/random.h"

namespace hoverlab::validate {

MonteCarloSpread SpreadForAirframe(const MonteCarloSpread& scenario_spread, const model::Airframe& airframe,
                                   const std::string& airframe_file) {
  MonteCarloSpread spread = scenario_spread;
  if (!spread.use_airframe_uncertainty) return spread;
  const int first_rotor = static_cast<int>(model::UncertainParameter::kThrustCoefficient);
  for (int p = 0; p < model::kUncertainParameterCount; ++p) {
    const std::optional<model::StatedUncertainty>& stated = airframe.uncertainty[static_cast<std::size_t>(p)];
    if (!stated) continue;
    const std::string source =
        "airframe " + airframe_file + (stated->source.empty() ? std::string() : ": " + stated->source);
    if (p >= first_rotor) {
      // A bench measures the rotors' common value; how much one rotor differs from the next stays
      // the scenario's per-rotor spread.
      spread.rotor_common_rel_std[static_cast<std::size_t>(p - first_rotor)] = stated->rel_std;
      spread.rotor_common_source[static_cast<std::size_t>(p - first_rotor)] = source;
    } else {
      RelativeStd(spread, static_cast<model::UncertainParameter>(p)) = stated->rel_std;
      spread.source[static_cast<std::size_t>(p)] = source;
    }
  }
  return spread;
}

MonteCarloDraw DrawRun(const MonteCarloSpread& spread, int rotor_count, uint64_t seed, uint64_t index) {
  RandomStream rng(seed, index);
  const auto scale = [&rng](double rel_std) { return std::max(0.05, 1 + rel_std * rng.ClippedNormal(3)); };
  MonteCarloDraw d;
  d.mass_scale = scale(spread.mass_rel_std);
  for (int i = 0; i < 3; ++i) d.inertia_scale(i) = scale(spread.inertia_rel_std[static_cast<std::size_t>(i)]);
  for (int i = 0; i < rotor_count; ++i) d.thrust_coefficient_scale.push_back(scale(spread.thrust_coefficient_rel_std));
  for (int i = 0; i < rotor_count; ++i) d.drag_coefficient_scale.push_back(scale(spread.drag_coefficient_rel_std));
  for (int i = 0; i < rotor_count; ++i) d.time_constant_scale.push_back(scale(spread.motor_time_constant_rel_std));
  d.extra_delay_s = spread.delay_max_s * rng.Uniform();
  // The rotors' common value, one deviate each drawn after every other draw, so that the
  // draws above are those of an airframe without a measured uncertainty (a factor of
  // exactly 1 then).
  const double common_kt = scale(spread.rotor_common_rel_std[0]);
  const double common_kq = scale(spread.rotor_common_rel_std[1]);
  const double common_tau = scale(spread.rotor_common_rel_std[2]);
  for (double& s : d.thrust_coefficient_scale) s *= common_kt;
  for (double& s : d.drag_coefficient_scale) s *= common_kq;
  for (double& s : d.time_constant_scale) s *= common_tau;
  return d;
}

PlantSetup ApplyDraw(const PlantSetup& nominal, const MonteCarloDraw& draw) {
  PlantSetup plant = nominal;
  model::VehicleParameters& v = plant.vehicle;
  v.mass_kg *= draw.mass_scale;
  const Eigen::Matrix3d s = draw.inertia_scale.cwiseSqrt().asDiagonal();
  model::SetInertia(v, s * v.inertia_kg_m2 * s);  // scales the diagonal by the draw, keeps symmetry
  for (int i = 0; i < v.rotor_count(); ++i) {
    v.thrust_coefficient(i) *= draw.thrust_coefficient_scale[i];
    v.drag_coefficient(i) *= draw.drag_coefficient_scale[i];
    v.time_constant_s(i) *= draw.time_constant_scale[i];
  }
  return plant;
}

SimulationOptions RunSimulationOptions(const MonteCarloDraw& draw, uint64_t index) {
  SimulationOptions options;
  options.extra_delay_s = draw.extra_delay_s;
  options.noise_stream = index + 1;
  return options;
}

bool RunSucceeded(const Scenario& scenario, const std::map<std::string, OutputMetrics>& metrics) {
  for (const std::string& output : scenario.outputs) {
    const auto it = metrics.find(output);
    if (it == metrics.end()) continue;
    if (it->second.diverged) return false;
    // overshoot_pct is defined exactly when the output has a step.
    if (it->second.step.overshoot_pct && !it->second.recovery_time_s) return false;
  }
  return true;
}

bool RunSettled(const Scenario& scenario, const std::map<std::string, OutputMetrics>& metrics) {
  for (const std::string& output : scenario.outputs) {
    const auto it = metrics.find(output);
    if (it == metrics.end()) continue;
    if (it->second.diverged) return false;
    if (it->second.step.overshoot_pct && !it->second.step.settling_time_s) return false;
  }
  return true;
}

namespace {

// Inserts `index` into the ascending list, which keeps its lowest kMaxListedRuns entries.
void ListRun(std::vector<uint64_t>& list, uint64_t index) {
  if (list.size() == kMaxListedRuns && index > list.back()) return;
  list.insert(std::upper_bound(list.begin(), list.end(), index), index);
  if (list.size() > kMaxListedRuns) list.pop_back();
}

}  // namespace

void AddRun(MonteCarloResult& mc, uint64_t index, const MonteCarloRun& run) {
  mc.per_controller.resize(mc.controllers.size());
  ++mc.runs;
  if (run.instantaneous_rotors > 0) ++mc.stiff_runs;
  for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
    ControllerSummary& s = mc.per_controller[c];
    const bool success = c < run.success.size() && run.success[c];
    const bool diverged = c < run.diverged.size() && run.diverged[c];
    if (success) ++s.successes;
    if (c < run.settled.size() && run.settled[c]) ++s.settled;
    if (diverged) {
      ++s.crashes;
      ListRun(s.crash_runs, index);
    }
    if (!success) ListRun(s.unrecovered_runs, index);
    if (c >= run.metrics.size()) continue;
    for (const auto& [output, m] : run.metrics[c]) {
      for (const std::string& metric : MetricNames()) {
        const std::optional<double> value = MetricValue(m, metric);
        if (value && std::isfinite(*value)) s.metrics[output][metric].Add(*value, index);
      }
    }
  }
}

MonteCarloResult RunMonteCarlo(const Scenario& scenario, const PlantSetup& nominal,
                               const std::vector<SilController>& controllers, int runs, uint64_t seed,
                               int threads, const MonteCarloProgress& progress, uint64_t first_run,
                               const MonteCarloObserver& observe) {
  if (runs < 1) throw std::invalid_argument("Monte Carlo needs at least one run");
  if (threads < 1) throw std::invalid_argument("Monte Carlo needs at least one thread");
  const auto start = std::chrono::steady_clock::now();
  MonteCarloResult result;
  result.scenario = scenario.name;
  result.spread = scenario.monte_carlo;
  result.seed = seed;
  result.threads = threads;
  result.first_run = first_run;
  for (const SilController& c : controllers) result.controllers.push_back(c.name());
  result.per_controller.resize(controllers.size());

  std::atomic<int> next{0}, finished{0};
  std::mutex reduce_mutex;  // guards result's summaries and the observer
  const auto fly_draws = [&]() {
    std::vector<SilController> own = controllers;  // each worker its own controller state
    RunResult flown;                                // trace buffers reused run after run
    MonteCarloRun run;
    for (int i = next++; i < runs; i = next++) {
      const uint64_t index = first_run + static_cast<uint64_t>(i);
      run = MonteCarloRun{};
      run.draw = DrawRun(scenario.monte_carlo, nominal.vehicle.rotor_count(), seed, index);
      const PlantSetup plant = ApplyDraw(nominal, run.draw);
      const SimulationOptions options = RunSimulationOptions(run.draw, index);
      for (SilController& controller : own) {
        Simulate(scenario, plant, controller, options, flown);
        run.metrics.push_back(EvaluateRun(scenario, flown));
        run.success.push_back(RunSucceeded(scenario, run.metrics.back()));
        run.settled.push_back(RunSettled(scenario, run.metrics.back()));
        run.diverged.push_back(flown.diverged);
        run.instantaneous_rotors = std::max(run.instantaneous_rotors, flown.instantaneous_rotors);
      }
      {
        const std::lock_guard<std::mutex> lock(reduce_mutex);
        if (observe) observe(index, run);
        AddRun(result, index, run);
      }
      const int done = ++finished;
      if (progress) progress(done, runs);
    }
  };
  // An exception must not leave a worker thread (std::terminate): the first one
  // stops the others at their next draw and is rethrown here, so that a broken
  // precondition (InternalError) or bad input reaches the caller as it would
  // from one thread.
  std::exception_ptr failure;
  std::mutex failure_mutex;
  const auto worker = [&]() {
    try {
      fly_draws();
    } catch (...) {
      const std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      next = runs;
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  result.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace hoverlab::validate
