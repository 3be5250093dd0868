#include "validate/validation.h"

#include "codegen/airframe_match.h"
#include "common/errors.h"

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace hoverlab::validate {

std::vector<SilController> BuildControllers(const codegen::GainsFile& gains, Numeric numeric) {
  // pd, pid, lqr first (the comparison the report is about), then any other in file order.
  std::vector<const codegen::ControllerGains*> order;
  for (const char* name : {"pd", "pid", "lqr"}) {
    for (const codegen::ControllerGains& c : gains.controllers) {
      if (c.name == name) order.push_back(&c);
    }
  }
  for (const codegen::ControllerGains& c : gains.controllers) {
    if (std::find(order.begin(), order.end(), &c) == order.end()) order.push_back(&c);
  }
  std::vector<SilController> out;
  for (const codegen::ControllerGains* c : order) out.emplace_back(gains, *c, numeric);
  return out;
}

std::vector<SilController> BuildControllers(const codegen::GainsFile& gains, Numeric numeric,
                                            const std::vector<std::string>& stacks,
                                            const std::string& stack_controller, std::vector<std::string>& notes) {
  std::vector<SilController> out = BuildControllers(gains, numeric);
  for (std::size_t i = 0; i < stacks.size(); ++i) {
    const Stack stack = ParseStack(stacks[i]);
    for (std::size_t k = 0; k < i; ++k) {
      if (stacks[k] == stacks[i]) throw InputError("", 0, "--stack", "names " + stacks[i] + " twice");
    }
    for (const SilController& c : out) {
      if (c.name() == StackName(stack)) {
        throw InputError(gains.path, 0, std::string("controllers.") + StackName(stack),
                         "a controller of the gains file has the name of the stack --stack flies");
      }
    }
    out.emplace_back(BuildStackController(gains, stack, stack_controller), gains.loop_rate_hz);
    notes.push_back(std::string(StackName(stack)) + ": " + StackDescription(stack) +
                    ", flown with the parameters of `hoverlab export " + StackName(stack) + " --controller " +
                    stack_controller + "` as parsed back from its text (docs/flight-stacks.md, \"In the loop\").");
  }
  return out;
}

namespace {

// One note for the scenarios whose runs flew stiff motors as instantaneous
// (simulation.h): the lag is not simulated, and no controller is blamed for
// an integrator that could not follow it.
std::string StiffMotorNote(const std::vector<std::string>& scenarios, const RunResult& run) {
  std::string names;
  for (std::size_t i = 0; i < scenarios.size(); ++i) names += (i ? ", " : "") + scenarios[i];
  char text[400];
  std::snprintf(text, sizeof text,
                "%d motor(s) have a time constant (shortest %.3g s) below half the integration step (%.3g s): "
                "they were simulated as instantaneous (rotor speed = commanded speed), so the motor lag is not "
                "part of the results of ",
                run.instantaneous_rotors, run.shortest_time_constant_s, run.loop_period_s / run.substeps);
  return text + names + ".";
}

}  // namespace

void AddMonteCarlo(Validation& v, MonteCarloResult mc) {
  const int stiff_runs = mc.stiff_runs;
  if (stiff_runs > 0) {
    v.notes.push_back("Monte Carlo " + mc.scenario + ": in " + std::to_string(stiff_runs) + " of " +
                      std::to_string(mc.runs) +
                      " drawn vehicles a motor time constant fell below half the integration step; those "
                      "motors were simulated as instantaneous (rotor speed = commanded speed).");
  }
  v.monte_carlo.push_back(std::move(mc));
}

bool MonteCarloFlies(const ValidationOptions& options, const Scenario& scenario) {
  if (options.monte_carlo_scenarios.empty()) return !scenario.expect_crash;
  return std::find(options.monte_carlo_scenarios.begin(), options.monte_carlo_scenarios.end(), scenario.name) !=
         options.monte_carlo_scenarios.end();
}

namespace {

// Every controller on one plant, with the summary line for the progress.
// With a processor-in-the-loop link, controller c's steps are counted under record
// pil_record_base + c.
ScenarioOutcome FlyScenario(const Scenario& scenario, const PlantSetup& plant,
                            std::vector<SilController>& controllers, const SimulationOptions& simulation,
                            const std::function<void(const std::string&)>& say, PilLink* pil = nullptr,
                            std::size_t pil_record_base = 0) {
  const auto start = std::chrono::steady_clock::now();
  ScenarioOutcome outcome;
  outcome.scenario = scenario;
  std::string summary;
  for (std::size_t c = 0; c < controllers.size(); ++c) {
    SilController& controller = controllers[c];
    if (pil) {
      pil->SetContext("scenario " + scenario.name + ", controller " + controller.name());
      controller.set_pil_record(static_cast<int>(pil_record_base + c));
    }
    ControllerRun run;
    run.controller = controller.name();
    run.run = Simulate(scenario, plant, controller, simulation);
    run.metrics = EvaluateRun(scenario, run.run);
    summary += "  " + run.controller + (run.run.diverged ? ": CRASHED" : ": ok");
    outcome.runs.push_back(std::move(run));
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  char line[64];
  std::snprintf(line, sizeof line, " (%.0f ms)", ms);
  say("simulated " + scenario.name + ":" + summary + line);
  return outcome;
}

// What the report says about the vehicle of a rerun case.
std::string CaseNote(const MonteCarloCase& c, const std::vector<ScenarioOutcome>& scenarios) {
  std::string text = "Monte Carlo case " + std::to_string(c.index) + " (seed " + std::to_string(c.seed) +
                     "): every scenario here was flown on that perturbed vehicle, not on the design model (";
  for (std::size_t s = 0; s < scenarios.size(); ++s) {
    const MonteCarloDraw& d = c.draws[s];
    char line[200];
    std::snprintf(line, sizeof line, "%s%s: mass x%.4g, inertia x%.4g/%.4g/%.4g, extra delay %.3g ms",
                  s ? "; " : "", scenarios[s].scenario.name.c_str(), d.mass_scale, d.inertia_scale(0),
                  d.inertia_scale(1), d.inertia_scale(2), 1e3 * d.extra_delay_s);
    text += line;
  }
  return text + "; per-rotor scales in metrics.json).";
}

// The Monte Carlo of every scenario it flies, appended to v.
void RunMonteCarlos(const model::Airframe& airframe, const codegen::GainsFile& gains,
                    const std::vector<Scenario>& scenarios, const std::vector<SilController>& controllers,
                    const ValidationOptions& options, Validation& v) {
  for (const Scenario& scenario : scenarios) {
    if (!MonteCarloFlies(options, scenario)) continue;
    const PlantSetup plant = MakePlant(airframe, gains, scenario);
    MonteCarloProgress progress;
    if (options.monte_carlo_progress) {
      progress = [&options, &scenario](int done, int total) { options.monte_carlo_progress(scenario.name, done, total); };
    }
    const RunBlock block = ShardRuns(options.monte_carlo_runs, options.shard);
    // One image serves one caller at a time: a processor-in-the-loop Monte Carlo runs on one thread.
    const int threads = options.pil ? 1 : options.threads;
    if (options.pil) options.pil->SetContext("Monte Carlo of scenario " + scenario.name);
    MonteCarloObserver observe;
    if (options.monte_carlo_observer) {
      observe = [&options, &scenario](uint64_t index, const MonteCarloRun& run) {
        options.monte_carlo_observer(scenario.name, index, run);
      };
    }
    MonteCarloResult mc = RunMonteCarlo(scenario, plant, controllers, block.count, options.seed, threads,
                                        progress, block.first, observe);
    char line[200];
    std::snprintf(line, sizeof line, "Monte Carlo %s: %d runs x %zu controllers on %d threads in %.2f s",
                  scenario.name.c_str(), block.count, controllers.size(), threads, mc.wall_time_s);
    if (options.progress) options.progress(line);
    AddMonteCarlo(v, std::move(mc));
  }
}

// The selected scenarios, their Monte Carlo spreads resolved against the
// airframe's [uncertainty]; with a rerun case only those its Monte Carlo flies.
std::vector<Scenario> SelectScenarios(const ValidationOptions& options, const model::Airframe& airframe) {
  std::vector<Scenario> scenarios;
  const std::vector<std::string> names = options.scenarios.empty() ? BuiltinScenarioNames() : options.scenarios;
  const std::string airframe_file = airframe.source_path.empty() ? airframe.name : airframe.source_path;
  for (const std::string& name : names) {
    Scenario scenario = FindScenario(name);
    CheckScenarioForRotorCount(scenario, airframe.rotor_count());
    scenario.monte_carlo = SpreadForAirframe(scenario.monte_carlo, airframe, airframe_file);
    if (!options.monte_carlo_case || MonteCarloFlies(options, scenario)) scenarios.push_back(std::move(scenario));
  }
  if (options.monte_carlo_case && scenarios.empty()) {
    throw InputError("", 0, "--monte-carlo-case",
                     "none of the selected scenarios has a Monte Carlo (fault demonstrations have none)");
  }
  return scenarios;
}

}  // namespace

Validation RunValidation(const model::Airframe& airframe, const codegen::GainsFile& gains,
                         const ValidationOptions& options) {
  const auto say = [&options](const std::string& line) {
    if (options.progress) options.progress(line);
  };
  Validation v;
  v.airframe_name = airframe.name;
  v.airframe_sha256 = airframe.sha256;
  v.gains_path = gains.path;
  v.gains_sha256 = gains.sha256;
  v.numeric = options.numeric;
  v.loop_rate_hz = gains.loop_rate_hz;
  // A rotor-count mismatch throws (nothing can fly it); another airframe file
  // of the same rotor count is flown (the CLI asked the user first) and noted.
  const std::string airframe_note =
      codegen::CheckGainsMatchAirframe(gains, airframe, true, "--allow-airframe-mismatch");
  if (!airframe_note.empty()) v.notes.push_back(airframe_note + " The difference acts as parameter error.");
  for (const std::string& skipped : gains.skipped_controllers) {
    v.notes.push_back("controller \"" + skipped + "\" has a type the firmware does not run; not simulated.");
  }

  const std::vector<Scenario> scenarios = SelectScenarios(options, airframe);
  std::vector<SilController> controllers =
      BuildControllers(gains, options.numeric, options.stacks, options.stack_controller, v.notes);
  for (const SilController& c : controllers) v.controllers.push_back(c.name());
  if (options.pil) {
    if (options.pil->rotor_count() != gains.rotor_count) {
      throw InputError(gains.path, 0, "--pil", "the processor-in-the-loop image was built for " +
                                                   std::to_string(options.pil->rotor_count()) + " rotors, the gains have " +
                                                   std::to_string(gains.rotor_count));
    }
    for (SilController& c : controllers) c.AttachPil(options.pil);
  }
  if (options.monte_carlo_case) v.monte_carlo_case = MonteCarloCase{*options.monte_carlo_case, options.seed, {}};

  std::vector<std::string> stiff_scenarios;
  RunResult stiff_example;
  for (const Scenario& scenario : scenarios) {
    PlantSetup plant = MakePlant(airframe, gains, scenario);
    SimulationOptions simulation;
    if (v.monte_carlo_case) {
      // The same draw and options as run `index` of RunMonteCarlo.
      const MonteCarloDraw draw =
          DrawRun(scenario.monte_carlo, plant.vehicle.rotor_count(), options.seed, v.monte_carlo_case->index);
      plant = ApplyDraw(plant, draw);
      simulation = RunSimulationOptions(draw, v.monte_carlo_case->index);
      v.monte_carlo_case->draws.push_back(draw);
    }
    ScenarioOutcome outcome =
        FlyScenario(scenario, plant, controllers, simulation, say, options.pil, v.scenarios.size() * controllers.size());
    if (!outcome.runs.empty() && outcome.runs.front().run.instantaneous_rotors > 0) {
      if (stiff_scenarios.empty()) stiff_example = outcome.runs.front().run;
      stiff_scenarios.push_back(scenario.name);
    }
    v.scenarios.push_back(std::move(outcome));
  }
  if (!stiff_scenarios.empty()) v.notes.push_back(StiffMotorNote(stiff_scenarios, stiff_example));
  if (v.monte_carlo_case) {
    v.notes.push_back(CaseNote(*v.monte_carlo_case, v.scenarios));
  } else if (options.monte_carlo_runs > 0) {
    for (SilController& c : controllers) c.set_pil_record(-1);
    RunMonteCarlos(airframe, gains, scenarios, controllers, options, v);
  }
  if (options.pil) {
    const PilImage& image = options.pil->image();
    PilSummary summary;
    summary.target = PilTargetName(image.target);
    summary.numeric = NumericName(image.numeric);
    summary.machine = image.machine;
    summary.elf = image.elf;
    summary.clock_hz = PilClockHz(image.target);
    summary.loop_rate_hz = gains.loop_rate_hz;
    summary.period_cycles = summary.clock_hz / gains.loop_rate_hz;
    summary.flash_bytes = image.flash_bytes;
    summary.ram_bytes = image.ram_bytes;
    const std::vector<std::vector<uint32_t>> counts =
        options.pil->Finish(static_cast<int>(v.scenarios.size() * controllers.size()));
    for (std::size_t s = 0; s < v.scenarios.size(); ++s) {
      for (std::size_t c = 0; c < controllers.size(); ++c) {
        if (!controllers[c].on_pil()) continue;
        summary.runs.push_back(SummariseCounts(v.scenarios[s].scenario.name, controllers[c].name(),
                                               counts[s * controllers.size() + c], gains.loop_rate_hz));
      }
    }
    v.pil = std::move(summary);
  }
  return v;
}

}  // namespace hoverlab::validate
