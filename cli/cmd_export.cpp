// hoverlab export px4|ardupilot|betaflight GAINS.json -o FILE [--controller pd|pid|pid_tuned]
// A flight stack's parameter file from gains.json (codegen/px4_export.h, ardupilot_export.h,
// betaflight_export.h; the conversions and their approximations: docs/flight-stacks.md). FILE is
// written whole or not at all, and replaces only a file an earlier export of the same stack wrote.
// Exit 2, naming the key or parameter, when the vehicle or the controller cannot be expressed in
// the stack.
#include <functional>
#include <iostream>

#include "cli/commands.h"
#include "codegen/ardupilot_export.h"
#include "codegen/betaflight_export.h"
#include "codegen/gains_file.h"
#include "codegen/px4_export.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/output_paths.h"

namespace hoverlab::cli {
namespace {

struct ExportArgs {
  std::string gains;
  std::string out;
  std::string controller = "pd";
};

// What one stack's subcommand writes: the file text and the count of what it holds.
struct Exported {
  std::string text;
  size_t count = 0;
};
using Exporter = std::function<Exported(const codegen::GainsFile&, const std::string&)>;

struct StackCommand {
  const char* name;         // subcommand and ExportMarker's stack
  const char* title;        // "PX4"
  const char* description;  // --help
  const char* example;      // a file name for messages
  const char* what;         // "parameters", "CLI settings"
  Exporter run;
};

void AddStack(CLI::App& command, const StackCommand& stack, int& status) {
  auto* sub = command.add_subcommand(stack.name, stack.description);
  auto args = std::make_shared<ExportArgs>();
  sub->add_option("gains", args->gains, "gains.json written by hoverlab design")->required();
  sub->add_option("-o,--output", args->out, std::string("file to write (e.g. ") + stack.example + ")")->required();
  sub->add_option("--controller", args->controller,
                  "pd (exact in the stack's attitude P -> rate PID cascade), pid or pid_tuned (hoverlab tune's; "
                  "their integral approximated: docs/flight-stacks.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({"pd", "pid", "pid_tuned"}));
  sub->callback([args, stack, &status] {
    if (args->out.empty()) throw InputError("", 0, "-o", "is empty: give the file to write");
    CheckReplaceableTextFile(args->out, "-o", codegen::ExportMarker(stack.name), stack.example);
    const codegen::GainsFile gains = codegen::LoadGains(args->gains);
    const Exported exported = stack.run(gains, args->controller);
    WriteFileAtomic(args->out, exported.text);
    std::cout << "wrote " << args->out << ": " << exported.count << " " << stack.title << " " << stack.what
              << " for " << gains.airframe_name << " (controller " << args->controller << ")\n";
    status = 0;
  });
}

}  // namespace

void RegisterExportCommand(CLI::App& app, int& status) {
  auto* command =
      app.add_subcommand("export", "gains.json -> a flight stack's parameter file (px4, ardupilot, betaflight)");
  command->require_subcommand(1);
  AddStack(*command,
           {"px4", "PX4", "QGroundControl parameter file: control allocation geometry, thrust model, attitude and "
                          "rate gains",
            "vehicle.params", "parameters",
            [](const codegen::GainsFile& g, const std::string& c) {
              const codegen::Px4Export e = codegen::ExportPx4(g, c);
              return Exported{codegen::Px4ParameterFile(g, c, e), e.parameters.size()};
            }},
           status);
  AddStack(*command,
           {"ardupilot", "ArduPilot", "ArduCopter .param file (NAME,VALUE): frame, motor outputs, thrust "
                                      "linearisation, attitude and rate gains",
            "vehicle.param", "parameters",
            [](const codegen::GainsFile& g, const std::string& c) {
              const codegen::ArduPilotExport e = codegen::ExportArduPilot(g, c);
              return Exported{codegen::ArduPilotParameterFile(g, c, e), e.parameters.size()};
            }},
           status);
  AddStack(*command,
           {"betaflight", "Betaflight", "Betaflight CLI commands: custom motor mix, idle, rate PID and angle gain "
                                        "(set lines)",
            "vehicle-betaflight.txt", "settings",
            [](const codegen::GainsFile& g, const std::string& c) {
              const codegen::BetaflightExport e = codegen::ExportBetaflight(g, c);
              return Exported{codegen::BetaflightCliFile(g, c, e), e.settings.size()};
            }},
           status);
}

}  // namespace hoverlab::cli
