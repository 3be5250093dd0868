// The period of a pendulum swing from a gyro log (docs/identify.md,
// "Pendulum"), for the bifilar and compound-pendulum inertia formulas of
// model/mass_properties.h.
//
// The body rate about the swing axis is fitted, by Levenberg-Marquardt
// (Eigen's unsupported/NonLinearOptimization; More, "The Levenberg-Marquardt
// algorithm: implementation and theory", 1978), with a damped sine
//   g(t) = exp(-sigma tau) (a sin(omega tau) + b cos(omega tau)) + c,  tau = t - t_start,
// c absorbing the gyro's bias. Zero crossings (with hysteresis) only start
// the fit: omega from their spacing, then a, b, c by linear least squares.
// The pendulum formulas take the undamped period T = 2 pi / sqrt(omega^2 +
// sigma^2) (omega is the damped frequency). Its standard error is the delta
// method on s^2 (J'J)^-1, inflated by sqrt((1 + rho) / (1 - rho)) when the
// residuals' lag-1 autocorrelation rho is positive (gyro noise is rarely
// white at a high sample rate: fewer independent samples than rows); the
// 95 % interval is Student's t on n - 5 degrees of freedom.
//
// Refusals (InputError naming the file, a line and the gyro column): fewer
// than `min_cycles` swings in the window, or a sine at the crossings'
// frequency that is below the rest of the signal ("no swing"), an axis the log does
// not have, a window with fewer than 20 rows, a fit that does not converge.
#pragma once

#include <string>

#include "identify/gyro_log.h"
#include "identify/statistics.h"

namespace hoverlab::identify {

struct PendulumOptions {
  int axis = -1;           // 0, 1, 2 for x, y, z; -1: the gyro column with the largest swing
  double from_s = -1e300;  // fit window in the log's time
  double to_s = 1e300;
  double min_cycles = 3.0;
};

struct PendulumFit {
  int axis = 0;
  int first_line = 0, last_line = 0, samples = 0;
  Estimate period_s;              // undamped
  double damped_period_s = 0.0;
  double decay_rate_1_s = 0.0;    // sigma
  double damping_ratio = 0.0;     // sigma / sqrt(omega^2 + sigma^2)
  double amplitude_rad_s = 0.0;   // at the window's start
  double bias_rad_s = 0.0;        // c
  double rms_residual_rad_s = 0.0;
  double residual_lag1_correlation = 0.0;
  double standard_error_inflation = 1.0;
  double cycles = 0.0;            // swings in the window
};

PendulumFit FitPendulum(const GyroLog& log, const PendulumOptions& options = {});

}  // namespace hoverlab::identify
