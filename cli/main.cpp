// hoverlab: one subcommand per pipeline stage (docs/architecture.md, "The command line").
#include <exception>
#include <iostream>

#include "cli/commands.h"
#include "model/errors.h"
#include "model/file_io.h"
#include "model/output_paths.h"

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
  hoverlab::cli::RegisterValidateCommands(app, status);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;  // a usage error is bad input
  } catch (const hoverlab::InputError& e) {
    std::cerr << "hoverlab: error: " << e.what() << "\n";
    return 2;
  } catch (const hoverlab::NumericalError& e) {
    std::cerr << "hoverlab: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hoverlab: internal error: " << e.what() << "\n";
    return 1;
  }
  return status;
}
