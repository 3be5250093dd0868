// The steady-state fit of a thrust-stand sweep (docs/identify.md): rotor
// thrust and drag coefficients and the throttle map, from the settled points
// of one or more logs.
//
// Settled points. A row is settled when the command has not changed for at
// least `settle_s` before it (the time since the last row at another command;
// at the start of a log, since its first row). Consecutive settled rows at one
// command are one point: the mean of their speed, thrust and torque. Points
// where the motor is stopped (speed at most `stopped_fraction` of the log's
// fastest, or 1 rad/s) give the load cells' zero (the tare, subtracted from that log) and
// the throttle map's dead band; the others are the fit's data.
//
// Coefficients. thrust = k_T w^2 and |torque| = k_Q w^2 (w in rad/s) by least
// squares through zero (no intercept: a rotor at rest makes no thrust) over
// the points, x = mean of w^2 and y = mean load of each. When every point
// averages two rows or more, the fit is weighted: the variance of each point
// is measured from its own rows, var(y - k x) / m (the speed's noise enters
// through x), the standard error is 1 / sqrt(sum x^2 / v), and it is inflated
// by the Birge ratio sqrt(chi^2 / (n - 1)) when the points scatter about the
// curve more than their own noise explains (a propeller that is not quite
// k w^2). Otherwise (a log with one row per step) it is ordinary least squares
// with the HC3 standard error (identify/statistics.h). Either way the
// uncertainty of the tare is added in quadrature and the 95 % interval is
// from the t distribution on n - 1 degrees of freedom. Throttle map: speed =
// slope * command + intercept by ordinary least squares over the spinning
// points (HC3, n - 2 degrees of freedom), and the points themselves as a table.
//
// Refusals (InputError naming the file, a line and the command column):
// fewer than `min_points` spinning points over all logs; speed that stops
// rising at the top of a sweep (saturation: the speed range and the map
// cannot be fitted from it); thrust or torque that does not grow with speed.
#pragma once

#include <string>
#include <vector>

#include "identify/stand_log.h"
#include "identify/statistics.h"

namespace hoverlab::identify {

struct SweepOptions {
  double settle_s = 0.5;           // a command held this long has settled (a motor lag is 10-100 ms)
  double stopped_fraction = 0.03;  // below this share of the fastest speed the motor counts as stopped
  int min_points = 3;              // spinning points needed (two degrees of freedom for the intervals)
};

struct SettledPoint {
  std::string file;
  int first_line = 0, last_line = 0;  // the rows averaged (lines of the file)
  int first_row = 0, last_row = 0;    // the same rows, as indices into the log
  int samples = 0;
  double command = 0.0;       // normalised
  double speed_rad_s = 0.0;
  double thrust_n = 0.0;      // tared, sign of the stand's mounting removed
  double torque_n_m = 0.0;    // tared, magnitude
  bool stopped = false;
};

struct ThrottleMapFit {
  Estimate slope;      // rad/s per unit command
  Estimate intercept;  // rad/s
  double dead_band = 0.0;           // midway between the last stopped and the first spinning command, or 0
  double rms_residual_rad_s = 0.0;  // of the linear map
  double max_residual_rad_s = 0.0;
  std::vector<double> table_command, table_speed_rad_s;  // the spinning points, by command
  bool table_increasing = true;     // false when noise made two table speeds out of order
};

struct SweepFit {
  std::vector<SettledPoint> points;  // every settled point, stopped ones included, in file order
  int spinning_points = 0;
  Estimate thrust_coefficient;  // N/(rad/s)^2
  Estimate drag_coefficient;    // N*m/(rad/s)^2
  double thrust_rms_residual_n = 0.0, thrust_max_residual_n = 0.0;
  double torque_rms_residual_n_m = 0.0, torque_max_residual_n_m = 0.0;
  double max_thrust_n = 0.0, max_torque_n_m = 0.0;
  ThrottleMapFit throttle_map;
  double speed_max_measured_rad_s = 0.0;  // fastest settled point
  bool weighted = false;  // the coefficients' fit: weighted by each point's own variance, or OLS with HC3
  std::vector<std::string> notes;         // what the fit assumed (no tare found, sign flipped, ...)
};

SweepFit FitSweep(const std::vector<StandLog>& logs, const SweepOptions& options = {});

// The settled points of one log, untared (FitSweep's first step; for tests).
std::vector<SettledPoint> SettledPoints(const StandLog& log, const SweepOptions& options);

}  // namespace hoverlab::identify
