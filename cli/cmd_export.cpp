// hoverlab export px4 GAINS.json -o FILE [--controller pd|pid]
// A flight stack's parameter file from gains.json (codegen/px4_export.h; the conversion and its
// approximations: docs/flight-stacks.md). FILE is written whole or not at all, and replaces only
// a file an earlier export wrote. Exit 2, naming the key or parameter, when the vehicle or the
// controller cannot be expressed in the stack.
#include <iostream>

#include "cli/commands.h"
#include "codegen/gains_file.h"
#include "codegen/px4_export.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/output_paths.h"

namespace hoverlab::cli {
namespace {

// The header line every exported file carries: what CheckReplaceableTextFile looks for.
constexpr const char* kPx4Marker = "# Written by hoverlab export px4";

}  // namespace

void RegisterExportCommand(CLI::App& app, int& status) {
  auto* command = app.add_subcommand("export", "gains.json -> a flight stack's parameter file (px4)");
  command->require_subcommand(1);
  auto* px4 = command->add_subcommand(
      "px4", "QGroundControl parameter file: control allocation geometry, thrust model, attitude and rate gains");
  struct Args {
    std::string gains;
    std::string out;
    std::string controller = "pd";
  };
  auto args = std::make_shared<Args>();
  px4->add_option("gains", args->gains, "gains.json written by hoverlab design")->required();
  px4->add_option("-o,--output", args->out, "parameter file to write (e.g. vehicle.params)")->required();
  px4->add_option("--controller", args->controller,
                  "pd (exact in PX4's cascade) or pid (its integral approximated: docs/flight-stacks.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({"pd", "pid"}));
  px4->callback([args, &status] {
    if (args->out.empty()) throw InputError("", 0, "-o", "is empty: give the parameter file to write");
    CheckReplaceableTextFile(args->out, "-o", kPx4Marker, "vehicle.params");
    const codegen::GainsFile gains = codegen::LoadGains(args->gains);
    const codegen::Px4Export exported = codegen::ExportPx4(gains, args->controller);
    WriteFileAtomic(args->out, codegen::Px4ParameterFile(gains, args->controller, exported));
    std::cout << "wrote " << args->out << ": " << exported.parameters.size() << " PX4 parameters for "
              << gains.airframe_name << " (controller " << args->controller << ")\n";
    status = 0;
  });
}

}  // namespace hoverlab::cli
