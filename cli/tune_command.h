// `hoverlab tune`: the pipeline around the tuner (design/tune.h,
// design/tune_lqr.h): load the airframe and the tune spec, design the
// pole-placement controllers of the gains document and the warm start, tune,
// add the tuned controller to gains.json (an existing file of the same
// airframe and loop rate is added to) and write it atomically. Everything is
// checked before anything is written: InputError or NumericalError leave the
// output as it was.
#pragma once

#include <ostream>
#include <string>

#include "design/tune.h"
#include "design/tune_lqr.h"

namespace hoverlab::cli {

// `hoverlab tune` (PID): tunes from the design's "pid" (or "pd" for a PD
// spec), adds controllers.pid_tuned with the pole-placement PID's cost ratio
// and its margins on the nominal flight loop, analysed as gains.json's pid,
// and prints a summary to `summary`. With margin floors the flight-loop
// margins must meet them too (within verify_tolerance), else NumericalError
// "tune_infeasible", subject "margins.flight_loop".
design::TuneResult TuneGainsFile(const std::string& airframe_path, const std::string& spec_path,
                                 const std::string& output_path, std::ostream& summary,
                                 const design::TuneProgress& progress = {});

// `hoverlab tune --controller lqr`: tunes the LQR's weights against the
// spec's margin floors (InputError when they are off) and adds
// controllers.lqr_tuned; prints a summary.
design::LqrTuneResult TuneLqrGainsFile(const std::string& airframe_path, const std::string& spec_path,
                                       const std::string& output_path, std::ostream& summary,
                                       const design::TuneProgress& progress = {});

}  // namespace hoverlab::cli
