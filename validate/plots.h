// The report's figures, drawn by gnuplot (pngcairo): per scenario the roll,
// pitch, yaw, altitude and motor commands of every controller overlaid with
// the setpoint (read from the trace CSVs); per Monte Carlo the box plots of
// the main metrics (from CSVs written beside the script).
//
// Scripts, their data and the images go to ROOT/plots/; every path inside a
// script is relative to ROOT, so a figure can be redrawn there with
// `cd ROOT && gnuplot plots/NAME.gp`.
//
// Internal to the report (validate/report.h is the public interface).
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <string>

#include "validate/validation.h"

namespace hoverlab::validate::report {

// The figures that were drawn, as paths relative to the report root.
struct ReportFigures {
  std::map<std::string, std::string> scenario;     // scenario name -> plots/NAME_time.png
  std::map<std::string, std::string> monte_carlo;  // scenario name -> plots/mc_NAME.png; absent: no panel to draw
};

// The trace CSV of one run, in ROOT/traces/, that the scenario plots read.
std::string TraceFileName(const std::string& scenario, const std::string& controller);

// Time plots draw every k-th sample, k = ceil(samples / 3000), samples the
// longest trace of the scenario; 1 for shorter traces.
std::size_t PlotStride(const ScenarioOutcome& outcome);

// Writes the scripts of every figure (and the Monte Carlo data) into
// root/plots/ and runs `gnuplot` on them, reporting the fraction done to
// `progress` (may be empty). The traces must already be in root/traces/.
// std::runtime_error when gnuplot fails or draws no Monte Carlo image, or on
// an I/O failure.
ReportFigures DrawFigures(const Validation& validation, const std::filesystem::path& root,
                          const std::string& gnuplot, const std::function<void(double)>& progress);

}  // namespace hoverlab::validate::report
