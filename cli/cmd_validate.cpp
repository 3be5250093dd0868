// hoverlab validate AIRFRAME --gains gains.json [--scenario NAME]...
//                   [--stack px4|ardupilot]... [--stack-controller pd|pid|pid_tuned]
//                   [--monte-carlo N --seed S] [--monte-carlo-case I]
//                   [--numeric float|q15|q31] [--allow-airframe-mismatch] --report DIR
// hoverlab validate ... --pil m4f|m0 [--pil-timeout S] --report DIR   (processor in the loop)
// hoverlab validate ... --monte-carlo N --shard k/n --report DIR
// hoverlab merge DIR... --report OUT
// hoverlab run AIRFRAME --report DIR
//
// validate flies every selected scenario (validate/scenarios/) with every
// controller of the gains file, the firmware core in the loop, and writes
// DIR/report.html, DIR/report.md (+ plots/), DIR/metrics.json and
// DIR/traces/*.csv, whole or not at all. With --monte-carlo-case I the
// scenarios the Monte Carlo would fly are flown on its perturbed vehicle I
// (seed S) instead, traces and all, so that one run of the Monte Carlo can
// be looked at (ValidationOptions::monte_carlo_case). With --shard k/n only
// block k of n of the Monte Carlo runs is flown and DIR holds
// monte_carlo_partial.json; merge combines the partials of every shard into
// the report one process would have written (validate/monte_carlo_partial.h,
// docs/monte-carlo.md). Under `mpirun -np R` (a build with MPI,
// cli/mpi_world.h) rank r flies shard r+1 of R and rank 0 merges them into
// that same report. run is the pipeline with defaults:
// linearize -> design (PD, PID, LQR) -> gains.json -> codegen -> validate on
// every scenario plus a small Monte Carlo of recovery-45deg, and writes
// the report, DIR/gains.json and DIR/codegen-{float,q15,q31}/ as one set.
// DIR is replaced whole only when hoverlab made it (common/output_paths.h),
// checked before any work starts. The gains must belong to the airframe
// (codegen/airframe_match.h). Progress goes to stderr, the summary to stdout.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/exit_status.h"
#include "cli/mpi_world.h"
#include "cli/option_range.h"
#include "cli/progress.h"
#include "codegen/airframe_match.h"
#include "codegen/gains_file.h"
#include "codegen/header_writer.h"
#include "design/design_spec.h"
#include "design/gains_file.h"
#include "design/hover_design.h"
#include "firmware/hl_controller.h"
#include "model/airframe_loader.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/output_paths.h"
#include "validate/monte_carlo_partial.h"
#include "validate/report.h"
#include "validate/verdict.h"
#include "validate/validation.h"

namespace hoverlab::cli {
namespace {

namespace fs = std::filesystem;

constexpr long long kMaxMonteCarloRuns = 1000000;
constexpr long long kMaxSeed = 9223372036854775807;  // 2^63 - 1: a plain decimal, never a wrapped "-1"

// The "[  0.50 s] ..." progress lines on stderr; none with --quiet.
struct Clock {
  explicit Clock(bool quiet_ = false) : quiet(quiet_) {}
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  bool quiet = false;
  std::string Elapsed() const {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "[%6.2f s] ",
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    return buffer;
  }
  // stderr with the elapsed time, or a sink with --quiet.
  std::ostream& Log() const {
    static std::ostream sink(nullptr);
    return quiet ? sink : std::cerr << Elapsed();
  }
};

void PrintSummary(const validate::Validation& v, const std::string& gains_text, const fs::path& dir) {
  std::cout << "report: " << (dir / "report.html").string() << "\n";
  const validate::Ranking ranking =
      validate::RankControllers(validate::GatherEvidence(v, nlohmann::json::parse(gains_text)));
  std::cout << "  verdict: " << ranking.sentence << "\n";
  for (const auto& [name, text] : validate::Verdicts(v)) std::cout << "  " << name << ": " << text << "\n";
  const std::string claim = validate::RecoveryClaim(v);
  if (!claim.empty()) std::cout << "  " << claim << "\n";
  for (const std::string& w : validate::WinnersByMetric(v)) std::cout << "  best " << w << "\n";
}

// Flies the validation with progress on stderr. `gains` must already be
// checked against the airframe.
validate::Validation Fly(const model::Airframe& airframe, const codegen::GainsFile& gains,
                         validate::ValidationOptions options, const Clock& clock) {
  // One updating line on a terminal while the Monte Carlo and the plots run.
  std::unique_ptr<ProgressLine> live;
  options.progress = [&clock, &live](const std::string& line) {
    if (live) live->Clear();
    clock.Log() << line << "\n";
  };
  std::mutex live_mutex;  // the Monte Carlo workers report from their threads
  std::string live_label;
  options.monte_carlo_progress = [&](const std::string& scenario, int done, int total) {
    const std::lock_guard lock(live_mutex);
    if (!live || live_label != scenario) {
      live = std::make_unique<ProgressLine>("Monte Carlo " + scenario, clock.quiet);
      live_label = scenario;
    }
    live->Update(done, total, "runs");
  };
  const validate::Validation v = validate::RunValidation(airframe, gains, options);
  live.reset();
  return v;
}

// Writes the report of `v` into `out`'s staging directory; the caller commits.
void WriteReportOf(const model::Airframe& airframe, const std::string& gains_text, const validate::Validation& v,
                   const OutputDirectory& out, const Clock& clock) {
  validate::ReportInputs inputs;
  inputs.airframe = &airframe;
  inputs.gains = nlohmann::json::parse(gains_text);
  inputs.open_loop_poles = validate::OpenLoopPoles(airframe, inputs.open_loop_note);
  clock.Log() << "writing the report (gnuplot)\n";
  ProgressLine plotting("plotting", clock.quiet);
  if (plotting.enabled()) inputs.progress = [&plotting](double fraction) { plotting.Update(fraction, 1, "%"); };
  validate::WriteReportInto(inputs, v, out.staging().string());
  plotting.Clear();
}

struct ValidateArgs {
  std::string airframe, gains, report, numeric = "float", shard, pil;
  std::vector<std::string> scenarios;
  std::vector<std::string> stacks;
  std::string stack_controller = "pid";
  int monte_carlo = 0;
  long long monte_carlo_case = -1;  // -1: none
  uint64_t seed = 1;
  int threads = 2;
  double pil_timeout_s = 20;
  bool allow_airframe_mismatch = false;
  bool quiet = false;
};

// The library's options from the command line; InputError (exit 2, nothing
// written) for a case outside the runs or a shard without a Monte Carlo to split.
validate::ValidationOptions OptionsFrom(const ValidateArgs& args) {
  validate::ValidationOptions options;
  options.numeric = validate::ParseNumeric(args.numeric);
  for (const std::string& s : args.scenarios) {
    if (const std::string w = validate::ScenarioAliasWarning(s); !w.empty()) std::cerr << "warning: " << w << "\n";
    options.scenarios.push_back(validate::CurrentScenarioName(s));
  }
  options.monte_carlo_runs = args.monte_carlo;
  options.seed = args.seed;
  options.threads = args.threads;
  for (const std::string& s : args.stacks) validate::ParseStack(s);  // a name that does not exist: exit 2 now
  options.stacks = args.stacks;
  options.stack_controller = args.stack_controller;
  if (args.monte_carlo_case >= 0) {
    if (args.monte_carlo > 0 && args.monte_carlo_case >= args.monte_carlo) {
      throw InputError("", 0, "--monte-carlo-case",
                       "case " + std::to_string(args.monte_carlo_case) + " is not one of the " +
                           std::to_string(args.monte_carlo) + " runs of --monte-carlo (0 to " +
                           std::to_string(args.monte_carlo - 1) + ")");
    }
    options.monte_carlo_case = static_cast<uint64_t>(args.monte_carlo_case);
  }
  if (!args.pil.empty()) {
    validate::ParsePilTarget(args.pil);
    if (!args.shard.empty()) throw InputError("", 0, "--pil", "a processor-in-the-loop run is one process; drop --shard");
  }
  if (!args.shard.empty()) {
    options.shard = validate::ParseShard(args.shard, "--shard");
    if (args.monte_carlo_case >= 0) throw InputError("", 0, "--shard", "a rerun case has no shards; drop --shard");
    if (args.monte_carlo < options.shard.count) {
      throw InputError("", 0, "--shard",
                       "needs --monte-carlo N with at least as many runs as shards (" +
                           std::to_string(options.shard.count) + "), is " + std::to_string(args.monte_carlo));
    }
  }
  return options;
}

// What a shard (or an MPI rank, which flies one) was asked to do, as its partial records it.
validate::PartialInputs PartialInputsOf(const ValidateArgs& args, const model::Airframe& airframe,
                                        const std::string& gains_text, const validate::Shard& shard) {
  validate::PartialInputs inputs;
  inputs.airframe_path = args.airframe;
  inputs.airframe_text = ReadFile(args.airframe);
  if (Sha256Hex(inputs.airframe_text) != airframe.sha256) {  // the partial must carry the bytes that flew
    throw InputError(args.airframe, 0, "", "changed while the shard ran; run the shard again");
  }
  inputs.gains_path = args.gains;
  inputs.gains_text = gains_text;
  for (const std::string& s : args.scenarios) inputs.scenarios.push_back(validate::CurrentScenarioName(s));
  inputs.numeric = args.numeric;
  inputs.seed = args.seed;
  inputs.runs = args.monte_carlo;
  inputs.shard = shard;
  inputs.allow_airframe_mismatch = args.allow_airframe_mismatch;
  inputs.stacks = args.stacks;
  inputs.stack_controller = args.stack_controller;
  return inputs;
}

// A shard's output: DIR/monte_carlo_partial.json (validate/monte_carlo_partial.h), committed here.
void WriteShard(const ValidateArgs& args, const model::Airframe& airframe, const std::string& gains_text,
                const validate::Validation& v, const validate::Shard& shard, OutputDirectory& out) {
  const validate::PartialInputs inputs = PartialInputsOf(args, airframe, gains_text, shard);
  WriteFileAtomic((out.staging() / validate::kPartialFileName).string(),
                  validate::PartialJson(inputs, v).dump() + "\n");
  out.Commit();
  const validate::RunBlock block = validate::ShardRuns(args.monte_carlo, shard);
  std::cout << "partial: " << (out.target() / validate::kPartialFileName).string() << " (shard " << shard.index
            << "/" << shard.count << ": runs " << block.first << " to " << block.first + block.count - 1 << " of "
            << args.monte_carlo << "; combine with hoverlab merge)\n";
}

// The outcome index of a scenario the validation flew.
std::size_t ScenarioIndex(const validate::Validation& v, const std::string& name) {
  for (std::size_t s = 0; s < v.scenarios.size(); ++s) {
    if (v.scenarios[s].scenario.name == name) return s;
  }
  throw InternalError("ScenarioIndex", __FILE__, __LINE__, "a scenario the validation flew");
}

// The Monte Carlo blocks of `v` replaced by the merged runs of every shard (their scenarios,
// controllers and spreads checked against what v flew); `file` names the source in a message.
void ReplaceMonteCarlo(validate::Validation& v, const validate::ValidationOptions& options,
                       std::vector<validate::MonteCarloResult> merged, const std::string& file) {
  std::vector<std::string> expected;
  for (const validate::ScenarioOutcome& s : v.scenarios) {
    if (validate::MonteCarloFlies(options, s.scenario)) expected.push_back(s.scenario.name);
  }
  v.monte_carlo.clear();
  for (std::size_t i = 0; i < merged.size() || i < expected.size(); ++i) {
    if (i >= merged.size() || i >= expected.size() || merged[i].scenario != expected[i] ||
        merged[i].controllers != v.controllers) {
      throw InputError(file, 0, "monte_carlo", "holds other Monte Carlos than its scenarios and gains fly");
    }
    // A scenario given as a path is read again here: it must still give the spreads the shards drew from.
    const validate::MonteCarloSpread& now = v.scenarios[ScenarioIndex(v, expected[i])].scenario.monte_carlo;
    if (validate::SpreadsJson(now) != validate::SpreadsJson(merged[i].spread)) {
      throw InputError(file, 0, "monte_carlo." + expected[i] + ".spreads",
                       "differ from the spreads the scenario and airframe give now (was a scenario file edited "
                       "after the shards ran?)");
    }
    validate::AddMonteCarlo(v, std::move(merged[i]));
  }
}

// Under mpirun (cli/mpi_world.h): rank r flies shard r+1 of R, rank 0 merges the partials of every
// rank and writes the report as one process would. Every rank runs the same checks; an error on any
// rank stops all of them at the one collective (no rank waits forever), and only rank 0 speaks.
void ValidateOverRanks(const ValidateArgs& args, const Clock& clock) {
  const MpiWorld& world = MpiWorld::Get();
  validate::ValidationOptions options;
  std::optional<OutputDirectory> out;
  std::optional<model::Airframe> airframe;
  std::string gains_text, partial;
  std::exception_ptr failure;
  try {
    if (!args.shard.empty()) throw InputError("", 0, "--shard", "under mpirun the ranks are the shards; drop --shard");
    if (!args.pil.empty()) throw InputError("", 0, "--pil", "a processor-in-the-loop run is one process; drop mpirun");
    if (args.monte_carlo_case >= 0) {
      throw InputError("", 0, "--monte-carlo-case", "a rerun of one case runs in one process; drop mpirun");
    }
    if (args.monte_carlo < world.size()) {
      throw InputError("", 0, "--monte-carlo",
                       "under mpirun needs at least as many runs as ranks (" + std::to_string(world.size()) +
                           "), is " + std::to_string(args.monte_carlo));
    }
    options = OptionsFrom(args);
    options.shard = {world.rank() + 1, world.size()};
    for (const std::string& s : options.scenarios) validate::FindScenario(s);
    if (world.rank() == 0) out.emplace(args.report, "--report", "report", std::vector<std::string>{args.airframe, args.gains});
    airframe = model::LoadAirframe(args.airframe);
    gains_text = ReadFile(args.gains);
    codegen::CheckGainsMatchAirframe(codegen::ParseGains(args.gains, gains_text), *airframe,
                                     args.allow_airframe_mismatch, "--allow-airframe-mismatch");
  } catch (...) {
    failure = std::current_exception();
  }
  const auto stop_unless_all_ok = [&world, &failure] {
    if (world.AllOk(failure == nullptr)) return;
    if (failure) std::rethrow_exception(failure);
    throw InputError("", 0, "mpirun", "another rank failed (its message is in its own output)");
  };
  stop_unless_all_ok();  // the checks, before anyone flies
  const codegen::GainsFile gains = codegen::ParseGains(args.gains, gains_text);
  try {
    clock.Log() << "airframe " << airframe->name << ", gains " << args.gains << ", rank " << world.rank() << " of "
                << world.size() << "\n";
    const validate::Validation v = Fly(*airframe, gains, options, clock);
    partial = validate::PartialJson(PartialInputsOf(args, *airframe, gains_text, options.shard), v).dump();
  } catch (...) {
    failure = std::current_exception();
  }
  stop_unless_all_ok();
  const std::vector<std::string> texts = world.GatherToRoot(partial);
  if (world.rank() != 0) return;
  std::vector<validate::Partial> partials;
  for (std::size_t r = 0; r < texts.size(); ++r) {
    partials.push_back(validate::ParsePartial("rank " + std::to_string(r), texts[r]));
  }
  validate::ValidationOptions nominal = options;
  nominal.shard = {};
  nominal.monte_carlo_runs = 0;
  validate::Validation v = Fly(*airframe, gains, nominal, clock);
  ReplaceMonteCarlo(v, options, validate::MergePartials(partials), "rank 0");
  WriteReportOf(*airframe, gains_text, v, *out, clock);
  out->Commit();
  PrintSummary(v, gains_text, out->target());
}

// hoverlab validate AIRFRAME --gains FILE --report DIR [options]
void RegisterValidate(CLI::App& app, int& status) {
  auto* command = app.add_subcommand(
      "validate", "closed-loop nonlinear validation with the firmware in the loop; report.html, metrics.json");
  auto args = std::make_shared<ValidateArgs>();
  command->add_option("airframe", args->airframe, "airframe TOML file")->required();
  command->add_option("--gains", args->gains, "gains.json written by hoverlab design")->required();
  command->add_option("--scenario", args->scenarios,
                      "scenario name (validate/scenarios/) or .toml path; repeatable; default all");
  command->add_option("--monte-carlo", args->monte_carlo, "Monte Carlo runs per scenario (0: none)")
      ->check(IntegerIn(0, kMaxMonteCarloRuns));
  command->add_option("--seed", args->seed, "Monte Carlo seed")->capture_default_str()->check(IntegerIn(0, kMaxSeed));
  command->add_option("--monte-carlo-case", args->monte_carlo_case,
                      "rerun Monte Carlo vehicle I (0-based, same --seed) with full traces instead of the "
                      "nominal runs and the Monte Carlo")
      ->check(IntegerIn(0, kMaxMonteCarloRuns - 1));
  command->add_option("--shard", args->shard,
                      "k/n: fly only block k of n of the Monte Carlo runs and write DIR/monte_carlo_partial.json "
                      "for hoverlab merge (docs/monte-carlo.md)");
  command->add_option("--stack", args->stacks,
                      "fly a flight stack's controller structure next to the gains' controllers, fed with the "
                      "parameters hoverlab export STACK writes (px4 or ardupilot; repeatable; docs/flight-stacks.md)");
  command->add_option("--stack-controller", args->stack_controller,
                      "the controller of the gains file --stack exports (pd, pid or pid_tuned)")
      ->capture_default_str()
      ->check(CLI::IsMember({"pd", "pid", "pid_tuned"}));
  command->add_option("--threads", args->threads, "Monte Carlo worker threads")
      ->capture_default_str()->check(IntegerIn(1, 64));
  command->add_option("--numeric", args->numeric, "firmware core: float, q15 or q31")->capture_default_str();
  command->add_option("--pil", args->pil,
                      "m4f or m0: processor in the loop, the controllers run on the Cortex-M image of these gains "
                      "under qemu-system-arm (docs/firmware.md)");
  command->add_option("--pil-timeout", args->pil_timeout_s,
                      "seconds the processor-in-the-loop image may take to answer one request")
      ->capture_default_str()->check(CLI::Range(0.1, 3600.0));
  command->add_flag("--quiet", args->quiet, "no progress on stderr (warnings and errors still)");
  command->add_flag("--allow-airframe-mismatch", args->allow_airframe_mismatch,
                    "fly gains designed for another airframe file (same rotor count) deliberately; "
                    "the report says so");
  command->add_option("--report", args->report,
                      "report directory (with --shard: the partial's directory): created, or replaced whole if an "
                      "earlier hoverlab run made it")
      ->required();
  command->callback([args, &status] {
    if (const std::string warning = MpiWorld::LauncherWithoutMpi(); !warning.empty()) {
      std::cerr << "warning: " << warning << "\n";
    }
    if (MpiWorld::Get().size() > 1) {
      const int rank = MpiWorld::Get().rank();
      const Clock clock(args->quiet || rank != 0);
      try {
        ValidateOverRanks(*args, clock);
        status = 0;
      } catch (...) {
        if (rank == 0) throw;
        std::ostringstream silent;  // rank 0 reports; the others only return its status
        status = ReportFailure(std::current_exception(), silent);
      }
      return;
    }
    const Clock clock(args->quiet);
    validate::ValidationOptions options = OptionsFrom(*args);
    // Everything the user can get wrong is checked before the first simulation.
    for (const std::string& s : options.scenarios) validate::FindScenario(s);
    OutputDirectory out(args->report, "--report", args->shard.empty() ? "report" : "monte-carlo-shard",
                        {args->airframe, args->gains});
    const model::Airframe airframe = model::LoadAirframe(args->airframe);
    const std::string gains_text = ReadFile(args->gains);
    const codegen::GainsFile gains = codegen::ParseGains(args->gains, gains_text);
    codegen::CheckGainsMatchAirframe(gains, airframe, args->allow_airframe_mismatch, "--allow-airframe-mismatch");
    clock.Log() << "airframe " << airframe.name << ", gains " << args->gains << "\n";
    std::unique_ptr<validate::PilLink> pil;
    if (!args->pil.empty()) {
      // The image goes into the report (DIR/pil/: pil.elf, its map, the gains header it was built from).
      const validate::PilTarget target = validate::ParsePilTarget(args->pil);
      clock.Log() << "building the " << args->pil << " " << args->numeric << " processor-in-the-loop image\n";
      pil = std::make_unique<validate::PilLink>(
          validate::BuildPilImage(gains, options.numeric, target, (out.staging() / "pil").string()),
          args->pil_timeout_s);
      options.pil = pil.get();
    }
    const validate::Validation v = Fly(airframe, gains, options, clock);
    if (!args->shard.empty()) {
      WriteShard(*args, airframe, gains_text, v, options.shard, out);
    } else {
      WriteReportOf(airframe, gains_text, v, out, clock);
      out.Commit();
      PrintSummary(v, gains_text, out.target());
    }
    clock.Log() << "done\n";
    status = 0;
  });
}

// The partial of one merge argument: DIR/monte_carlo_partial.json, or the file itself.
validate::Partial ReadPartialOf(const std::string& argument) {
  const fs::path given(argument);
  const std::string file =
      fs::is_directory(given) ? (given / validate::kPartialFileName).string() : given.string();
  return validate::ParsePartial(file, ReadFile(file));
}

// hoverlab merge DIR... --report OUT: the shards of `validate --shard` as one report.
void RegisterMerge(CLI::App& app, int& status) {
  auto* command = app.add_subcommand(
      "merge", "combine the partial results of validate --shard k/n into the report one process would write");
  struct Args {
    std::vector<std::string> partials;
    std::string report;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  command->add_option("partials", args->partials, "directories written by validate --shard (or their "
                      "monte_carlo_partial.json)")->required();
  command->add_option("--report", args->report,
                      "report directory: created, or replaced whole if an earlier hoverlab run made it")
      ->required();
  command->add_flag("--quiet", args->quiet, "no progress on stderr (warnings and errors still)");
  command->callback([args, &status] {
    const Clock clock(args->quiet);
    std::vector<validate::Partial> partials;
    std::vector<std::string> files;
    for (const std::string& a : args->partials) {
      partials.push_back(ReadPartialOf(a));
      files.push_back(partials.back().file);
    }
    std::vector<validate::MonteCarloResult> merged = validate::MergePartials(partials);
    const validate::PartialInputs& in = partials.front().inputs;
    OutputDirectory out(args->report, "--report", "report", files);
    model::Airframe airframe = model::ParseAirframe(in.airframe_text, in.airframe_path);
    airframe.source_path = in.airframe_path;
    const codegen::GainsFile gains = codegen::ParseGains(in.gains_path, in.gains_text);
    codegen::CheckGainsMatchAirframe(gains, airframe, in.allow_airframe_mismatch, "--allow-airframe-mismatch");
    validate::ValidationOptions options;
    options.scenarios = in.scenarios;
    options.numeric = validate::ParseNumeric(in.numeric);
    options.seed = in.seed;
    options.stacks = in.stacks;
    options.stack_controller = in.stack_controller;
    clock.Log() << "merging " << partials.size() << " shards of " << in.runs << " runs; flying the nominal "
                << "scenarios of " << airframe.name << " again\n";
    validate::Validation v = Fly(airframe, gains, options, clock);
    ReplaceMonteCarlo(v, options, std::move(merged), files.front());
    WriteReportOf(airframe, in.gains_text, v, out, clock);
    out.Commit();
    clock.Log() << "done\n";
    PrintSummary(v, in.gains_text, out.target());
    status = 0;
  });
}

// hoverlab run AIRFRAME --report DIR: every stage with defaults.
void RegisterRun(CLI::App& app, int& status) {
  auto* command = app.add_subcommand(
      "run", "the whole pipeline with defaults: linearize, design, codegen, validate, report");
  struct Args {
    std::string airframe, report;
    int monte_carlo = 100;
    uint64_t seed = 1;
    bool quiet = false;
  };
  auto args = std::make_shared<Args>();
  command->add_option("airframe", args->airframe, "airframe TOML file")->required();
  command->add_option("--report", args->report,
                      "output directory (report, gains.json, codegen-*/): created, or replaced whole if an "
                      "earlier hoverlab run made it")
      ->required();
  command->add_option("--monte-carlo", args->monte_carlo, "Monte Carlo runs of recovery-45deg")
      ->capture_default_str()->check(IntegerIn(0, kMaxMonteCarloRuns));
  command->add_option("--seed", args->seed, "Monte Carlo seed")->capture_default_str()->check(IntegerIn(0, kMaxSeed));
  command->add_flag("--quiet", args->quiet, "no progress on stderr (warnings and errors still)");
  command->callback([args, &status] {
    const Clock clock(args->quiet);
    // Refuses a user's path (or one holding the airframe) before any work.
    OutputDirectory out(args->report, "--report", "run", {args->airframe});
    const model::Airframe airframe = model::LoadAirframe(args->airframe);
    if (airframe.rotor_count() > HL_MAX_ROTORS) {  // before the design, not after it
      throw InputError(airframe.source_path, 0, "rotors",
                       std::to_string(airframe.rotor_count()) + " rotors: the firmware core drives at most " +
                           std::to_string(HL_MAX_ROTORS) +
                           ", and run flies the firmware; `hoverlab design` still analyses this airframe");
    }
    clock.Log() << "1/5 airframe " << airframe.name << ": " << airframe.mass.mass_kg << " kg, "
              << airframe.rotor_count() << " rotors, " << airframe.warnings.size() << " warning(s)\n";
    for (const model::Warning& w : airframe.warnings) std::cerr << "           warning " << w.key << ": " << w.message << "\n";
    std::string note;
    const auto poles = validate::OpenLoopPoles(airframe, note);
    clock.Log() << "2/5 linearized about hover: " << poles.size() << " poles (" << note << ")\n";
    const design::HoverDesign hover = design::DesignHoverControllers(airframe, design::DesignSpec{});
    const std::string gains_text = design::GainsJson(hover, airframe).dump(2) + "\n";
    clock.Log() << "3/5 designed PD, PID, LQR at " << hover.loop_rate_hz << " Hz\n";
    for (const std::string& w : hover.warnings) std::cerr << "           design: " << w << "\n";
    // gains.json and the headers live in the report's directory, so the set
    // is replaced together and the report's provenance points at its gains.
    WriteFileAtomic((out.staging() / "gains.json").string(), gains_text);
    const codegen::GainsFile gains = codegen::ParseGains((out.target() / "gains.json").string(), gains_text);
    for (const char* numeric : {"float", "q15", "q31"}) {
      const fs::path dir = out.staging() / (std::string("codegen-") + numeric);
      fs::create_directory(dir);
      codegen::WriteCodegenInto(codegen::RenderCodegen(gains, codegen::ParseNumeric(numeric)), dir.string());
    }
    clock.Log() << "4/5 generated firmware headers (float, q15, q31) for "
              << (out.target() / "codegen-*").string() << "\n";
    validate::ValidationOptions options;
    options.monte_carlo_runs = args->monte_carlo;
    options.seed = args->seed;
    options.monte_carlo_scenarios = {"recovery-45deg"};
    clock.Log() << "5/5 validating on every scenario\n";
    const validate::Validation v = Fly(airframe, gains, options, clock);
    WriteReportOf(airframe, gains_text, v, out, clock);
    out.Commit();
    clock.Log() << "done\n";
    PrintSummary(v, gains_text, out.target());
    status = 0;
  });
}

}  // namespace

void RegisterValidateCommands(CLI::App& app, int& status) {
  RegisterValidate(app, status);
  RegisterRun(app, status);
  RegisterMerge(app, status);
}

}  // namespace hoverlab::cli
