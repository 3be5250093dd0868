// The hoverlab subcommands, one registration function per stage.
//
// Each function adds its subcommand(s) to `app`. The callback does the work
// and leaves the exit status in `status`: 0 success, 2 bad input, 1 internal
// failure. Exceptions thrown from a callback are caught by main() and mapped
// by ReportFailure (cli/exit_status.h): InputError and NumericalError exit 2,
// InternalError (a broken HOVERLAB_CHECK) and anything else exit 1.
#pragma once

#include <CLI/CLI.hpp>

namespace hoverlab::cli {

void RegisterAirframeCommand(CLI::App& app, int& status);   // airframe
void RegisterLinearizeCommand(CLI::App& app, int& status);  // linearize
void RegisterMatrixCommands(CLI::App& app, int& status);    // care, dare, lqr, dlqr, place
void RegisterDesignCommands(CLI::App& app, int& status);    // design, tune
void RegisterCodegenCommand(CLI::App& app, int& status);    // codegen
void RegisterExportCommand(CLI::App& app, int& status);     // export px4|ardupilot|betaflight
void RegisterValidateCommands(CLI::App& app, int& status);  // validate, run
void RegisterIdentifyCommands(CLI::App& app, int& status);  // identify rotor, identify pendulum
// identify pendulum, added to the `identify` subcommand by RegisterIdentifyCommands.
void RegisterIdentifyPendulumCommand(CLI::App& identify, int& status);

}  // namespace hoverlab::cli
