// hoverlab codegen gains.json --numeric float|q15|q31 [--airframe FILE [--allow-airframe-mismatch]] -o DIR
// Writes DIR/hoverlab_gains.h, DIR/sparsity.json (and DIR/quantization.json for fixed point);
// see codegen/header_writer.h. Exit 2 with the entry's name when a value
// cannot be represented, or with the option's name and accepted range when an
// option is out of range (codegen::CheckCodegenOptions); nothing is written then.
// DIR is replaced whole, and only when it is absent, empty or an earlier codegen
// output. With --airframe the gains are checked against that airframe file first
// (codegen/airframe_match.h).
#include <iostream>

#include "cli/commands.h"
#include "codegen/airframe_match.h"
#include "codegen/header_writer.h"
#include "model/airframe_loader.h"
#include "common/errors.h"

namespace hoverlab::cli {

void RegisterCodegenCommand(CLI::App& app, int& status) {
  auto* command = app.add_subcommand("codegen", "gains.json -> C headers for the firmware (float, q15, q31)");
  struct Args {
    std::string gains;
    std::string numeric = "float";
    std::string out;
    std::string airframe;
    bool allow_airframe_mismatch = false;
    codegen::CodegenOptions options;
  };
  auto args = std::make_shared<Args>();
  command->add_option("gains", args->gains, "gains.json written by hoverlab design")->required();
  command->add_option("--numeric", args->numeric, "float, q15 or q31")->capture_default_str();
  command->add_option("-o,--output", args->out,
                      "output directory: created, or replaced whole if an earlier codegen made it")
      ->required();
  command->add_option("--airframe", args->airframe,
                      "check the gains against this airframe file (sha256, rotor count, geometry) first");
  command->add_flag("--allow-airframe-mismatch", args->allow_airframe_mismatch,
                    "with --airframe: accept gains designed for another airframe file of the same rotor count");
  auto& o = args->options;
  command->add_option("--stale-timeout", o.stale_timeout_s, "s without a fresh estimate before failsafe")
      ->capture_default_str();
  command->add_option("--failsafe-command", o.failsafe_command, "motor command in failsafe, [0, 1]")
      ->capture_default_str();
  command->add_option("--position-error-range", o.position_error_range_m, "m, fixed point")->capture_default_str();
  command->add_option("--velocity-error-range", o.velocity_error_range_m_s, "m/s, fixed point")->capture_default_str();
  command->add_option("--angle-error-range", o.angle_error_range_rad, "rad, roll/pitch, fixed point")
      ->capture_default_str();
  command->add_option("--rate-range", o.rate_range_rad_s, "rad/s, fixed point")->capture_default_str();
  command->callback([args, &status] {
    const codegen::Numeric numeric = codegen::ParseNumeric(args->numeric);
    if (!args->airframe.empty()) {
      const model::Airframe airframe = model::LoadAirframe(args->airframe);
      const std::string note = codegen::CheckGainsMatchAirframe(codegen::LoadGains(args->gains), airframe,
                                                                args->allow_airframe_mismatch,
                                                                "--allow-airframe-mismatch");
      if (!note.empty()) std::cerr << "hoverlab: warning: " << note << "\n";
    }
    codegen::WriteCodegen(args->gains, numeric, args->out, args->options);
    status = 0;
  });
}

}  // namespace hoverlab::cli
