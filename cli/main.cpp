// hoverlab: one subcommand per pipeline stage (docs/architecture.md, "The command line").
#include <exception>
#include <iostream>

#include "cli/commands.h"
#include "cli/exit_status.h"
#include "common/file_io.h"
#include "common/output_paths.h"

int main(int argc, char** argv) {
  hoverlab::InstallInterruptCleanup();  // Ctrl-C leaves the previous outputs and no staging files
  CLI::App app{"hoverlab: control design for multirotors, from airframe file to flight code"};
  app.set_version_flag("--version", hoverlab::Version());
  app.require_subcommand(1);
  int status = 0;
  hoverlab::cli::RegisterAirframeCommand(app, status);
  hoverlab::cli::RegisterLinearizeCommand(app, status);
  hoverlab::cli::RegisterMatrixCommands(app, status);
  hoverlab::cli::RegisterDesignCommands(app, status);
  hoverlab::cli::RegisterCodegenCommand(app, status);
  hoverlab::cli::RegisterExportCommand(app, status);
  hoverlab::cli::RegisterValidateCommands(app, status);
  hoverlab::cli::RegisterIdentifyCommands(app, status);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;  // a usage error is bad input
  } catch (...) {
    return hoverlab::cli::ReportFailure(std::current_exception(), std::cerr);  // 2 bad input, 1 internal
  }
  return status;
}
