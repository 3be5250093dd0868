// Motor time constants from step tests on the stand (docs/identify.md).
//
// A step is a change of the command by at least `min_step` (normalised)
// between two spinning speeds, held for at least `min_hold_samples` rows on
// each side. Each is fitted, by Levenberg-Marquardt (Eigen's
// unsupported/NonLinearOptimization, MINPACK's lmder: More, "The
// Levenberg-Marquardt algorithm: implementation and theory", 1978), with the
// first-order response with dead time d after the command changes at t_c:
//   w(t) = w0                                          for t <= t_c + d
//   w(t) = w1 + (w0 - w1) exp(-(t - t_c - d) / tau)     after,
// t_c the time of the first row at the new command. A fit that puts d below
// zero is repeated with d = 0. The interval of each step's tau is the t
// interval on s^2 (J'J)^-1 at the optimum (n - p degrees of freedom).
//
// Steps up and steps down are combined separately: the inverse-variance
// weighted mean, its standard error inflated by the Birge ratio
// sqrt(chi^2 / (k - 1)) when the steps disagree more than their own errors
// allow (a lag that depends on the speed), with k - 1 degrees of freedom then.
// The dead time is combined over all steps the same way and reported as
// present when its interval excludes 0.
//
// Refusals (InputError naming the file, the line and the command column): a
// log with no usable step at all ("no step"), every step fit failing.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "identify/stand_log.h"
#include "identify/statistics.h"

namespace hoverlab::identify {

struct StepOptions {
  double min_step = 0.02;          // normalised command (20 us on a 1000-2000 us ESC)
  int min_hold_samples = 8;        // rows before and after the change
  double window_s = 2.0;           // longest stretch fitted on each side of the change
  double stopped_fraction = 0.03;  // as in the sweep: below it the motor counts as stopped
};

struct StepResponse {
  std::string file;
  int line = 0;  // first row at the new command
  bool up = true;
  double from_rad_s = 0.0, to_rad_s = 0.0;
  Estimate time_constant;  // s
  Estimate dead_time;      // s; dof 0 and value 0 when the fit was repeated with d = 0
  double rms_residual_rad_s = 0.0;
  int samples = 0;
};

struct StepFit {
  std::vector<StepResponse> steps;
  std::optional<Estimate> time_constant_up, time_constant_down;  // absent without a step that way
  std::optional<Estimate> dead_time;
  bool dead_time_present = false;  // its interval lies above 0
  std::vector<std::string> notes;  // steps skipped and why
};

StepFit FitSteps(const std::vector<StandLog>& logs, const StepOptions& options = {});

}  // namespace hoverlab::identify
