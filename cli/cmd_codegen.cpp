// hoverlab codegen gains.json --numeric float|q15|q31 -o DIR
// Writes DIR/hoverlab_gains.h, DIR/sparsity.json (and DIR/quantization.json for fixed point);
// see codegen/header_writer.h. Exit 2 with the entry's name when a value
// cannot be represented, or with the option's name and accepted range when an
// option is out of range (codegen::CheckCodegenOptions); nothing is written then.
#include <iostream>

#include "cli/commands.h"
#include "codegen/header_writer.h"
#include "model/errors.h"

namespace hoverlab::cli {

void RegisterCodegenCommand(CLI::App& app, int& status) {
  auto* command = app.add_subcommand("codegen", "gains.json -> C headers for the firmware (float, q15, q31)");
  struct Args {
    std::string gains;
    std::string numeric = "float";
    std::string out;
    codegen::CodegenOptions options;
  };
  auto args = std::make_shared<Args>();
  command->add_option("gains", args->gains, "gains.json written by hoverlab design")->required();
  command->add_option("--numeric", args->numeric, "float, q15 or q31")->capture_default_str();
  command->add_option("-o,--output", args->out, "output directory")->required();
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
    codegen::WriteCodegen(args->gains, numeric, args->out, args->options);
    status = 0;
  });
}

}  // namespace hoverlab::cli
