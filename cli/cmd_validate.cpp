// hoverlab validate AIRFRAME --gains gains.json [--scenario NAME]...
//                   [--monte-carlo N --seed S] [--numeric float|q15|q31] --report DIR
// hoverlab run AIRFRAME --report DIR
//
// validate flies every selected scenario (validate/scenarios/) with every
// controller of the gains file, the firmware core in the loop, and writes
// DIR/report.html, DIR/report.md (+ plots/), DIR/metrics.json and
// DIR/traces/*.csv, whole or not at all. run is the pipeline with defaults:
// linearize -> design (PD, PID, LQR) -> gains.json -> codegen -> validate on
// every scenario plus a small Monte Carlo of seed001-recovery. Progress goes
// to stderr, the summary to stdout.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "cli/option_range.h"
#include "codegen/gains_file.h"
#include "codegen/header_writer.h"
#include "design/design_spec.h"
#include "design/gains_file.h"
#include "design/hover_design.h"
#include "model/airframe_loader.h"
#include "model/errors.h"
#include "model/file_io.h"
#include "validate/report.h"
#include "validate/validation.h"

namespace hoverlab::cli {
namespace {

namespace fs = std::filesystem;

constexpr long long kMaxMonteCarloRuns = 1000000;
constexpr long long kMaxSeed = 9223372036854775807;  // 2^63 - 1: a plain decimal, never a wrapped "-1"

struct Clock {
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  std::string Elapsed() const {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "[%6.2f s] ",
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    return buffer;
  }
};

void PrintSummary(const validate::Validation& v, const std::string& dir) {
  std::cout << "report: " << (fs::path(dir) / "report.html").string() << "\n";
  for (const auto& [name, text] : validate::Verdicts(v)) std::cout << "  " << name << ": " << text << "\n";
  const std::string claim = validate::Seed001Claim(v);
  if (!claim.empty()) std::cout << "  " << claim << "\n";
  for (const std::string& w : validate::WinnersByMetric(v)) std::cout << "  best " << w << "\n";
}

void ValidateAndReport(const model::Airframe& airframe, const std::string& gains_path, const std::string& gains_text,
                       validate::ValidationOptions options, const std::string& report_dir, const Clock& clock) {
  const codegen::GainsFile gains = codegen::ParseGains(gains_path, gains_text);
  options.progress = [&clock](const std::string& line) { std::cerr << clock.Elapsed() << line << "\n"; };
  const validate::Validation v = validate::RunValidation(airframe, gains, options);
  validate::ReportInputs inputs;
  inputs.airframe = &airframe;
  inputs.gains = nlohmann::json::parse(gains_text);
  inputs.open_loop_poles = validate::OpenLoopPoles(airframe, inputs.open_loop_note);
  std::cerr << clock.Elapsed() << "writing the report (gnuplot)\n";
  validate::WriteReport(inputs, v, report_dir);
  std::cerr << clock.Elapsed() << "done\n";
  PrintSummary(v, report_dir);
}

}  // namespace

void RegisterValidateCommands(CLI::App& app, int& status) {
  {
    auto* command = app.add_subcommand(
        "validate", "closed-loop nonlinear validation with the firmware in the loop; report.html, metrics.json");
    struct Args {
      std::string airframe, gains, report, numeric = "float";
      std::vector<std::string> scenarios;
      int monte_carlo = 0;
      uint64_t seed = 1;
      int threads = 2;
    };
    auto args = std::make_shared<Args>();
    command->add_option("airframe", args->airframe, "airframe TOML file")->required();
    command->add_option("--gains", args->gains, "gains.json written by hoverlab design")->required();
    command->add_option("--scenario", args->scenarios,
                        "scenario name (validate/scenarios/) or .toml path; repeatable; default all");
    command->add_option("--monte-carlo", args->monte_carlo, "Monte Carlo runs per scenario (0: none)")
        ->check(IntegerIn(0, kMaxMonteCarloRuns));
    command->add_option("--seed", args->seed, "Monte Carlo seed")->capture_default_str()->check(IntegerIn(0, kMaxSeed));
    command->add_option("--threads", args->threads, "Monte Carlo worker threads")
        ->capture_default_str()->check(IntegerIn(1, 64));
    command->add_option("--numeric", args->numeric, "firmware core: float, q15 or q31")->capture_default_str();
    command->add_option("--report", args->report, "report directory (replaced whole)")->required();
    command->callback([args, &status] {
      const Clock clock;
      validate::ValidationOptions options;
      options.numeric = validate::ParseNumeric(args->numeric);
      options.scenarios = args->scenarios;
      options.monte_carlo_runs = args->monte_carlo;
      options.seed = args->seed;
      options.threads = args->threads;
      for (const std::string& s : options.scenarios) validate::FindScenario(s);  // bad names: exit 2 early
      const model::Airframe airframe = model::LoadAirframe(args->airframe);
      std::cerr << clock.Elapsed() << "airframe " << airframe.name << ", gains " << args->gains << "\n";
      ValidateAndReport(airframe, args->gains, ReadFile(args->gains), options, args->report, clock);
      status = 0;
    });
  }
  {
    auto* command = app.add_subcommand(
        "run", "the whole pipeline with defaults: linearize, design, codegen, validate, report");
    struct Args {
      std::string airframe, report;
      int monte_carlo = 100;
      uint64_t seed = 1;
    };
    auto args = std::make_shared<Args>();
    command->add_option("airframe", args->airframe, "airframe TOML file")->required();
    command->add_option("--report", args->report, "report directory (replaced whole)")->required();
    command->add_option("--monte-carlo", args->monte_carlo, "Monte Carlo runs of seed001-recovery")
        ->capture_default_str()->check(IntegerIn(0, kMaxMonteCarloRuns));
    command->add_option("--seed", args->seed, "Monte Carlo seed")->capture_default_str()->check(IntegerIn(0, kMaxSeed));
    command->callback([args, &status] {
      const Clock clock;
      const model::Airframe airframe = model::LoadAirframe(args->airframe);
      std::cerr << clock.Elapsed() << "1/5 airframe " << airframe.name << ": " << airframe.mass.mass_kg << " kg, "
                << airframe.rotor_count() << " rotors, " << airframe.warnings.size() << " warning(s)\n";
      for (const model::Warning& w : airframe.warnings) std::cerr << "           warning " << w.key << ": " << w.message << "\n";
      std::string note;
      const auto poles = validate::OpenLoopPoles(airframe, note);
      std::cerr << clock.Elapsed() << "2/5 linearized about hover: " << poles.size() << " poles (" << note << ")\n";
      const design::HoverDesign hover = design::DesignHoverControllers(airframe, design::DesignSpec{});
      const std::string gains_text = design::GainsJson(hover, airframe).dump(2) + "\n";
      std::cerr << clock.Elapsed() << "3/5 designed PD, PID, LQR at " << hover.loop_rate_hz << " Hz\n";
      for (const std::string& w : hover.warnings) std::cerr << "           design: " << w << "\n";
      // gains.json and the generated headers go beside the report, so the
      // report's provenance can be checked against them.
      const fs::path root = fs::absolute(args->report).parent_path();
      const fs::path artefacts = root / (fs::path(args->report).filename().string() + "-build");
      fs::create_directories(artefacts);
      const std::string gains_path = (artefacts / "gains.json").string();
      WriteFileAtomic(gains_path, gains_text);
      const codegen::GainsFile gains = codegen::ParseGains(gains_path, gains_text);
      for (const char* numeric : {"float", "q15", "q31"}) {
        const auto files = codegen::RenderCodegen(gains, codegen::ParseNumeric(numeric));
        fs::create_directories(artefacts / (std::string("codegen-") + numeric));
        for (const auto& [name, text] : files) {
          WriteFileAtomic((artefacts / (std::string("codegen-") + numeric) / name).string(), text);
        }
      }
      std::cerr << clock.Elapsed() << "4/5 generated firmware headers (float, q15, q31) in " << artefacts.string() << "\n";
      validate::ValidationOptions options;
      options.monte_carlo_runs = args->monte_carlo;
      options.seed = args->seed;
      options.monte_carlo_scenarios = {"seed001-recovery"};
      std::cerr << clock.Elapsed() << "5/5 validating on every scenario\n";
      ValidateAndReport(airframe, gains_path, gains_text, options, args->report, clock);
      status = 0;
    });
  }
}

}  // namespace hoverlab::cli
