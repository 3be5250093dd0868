// Time-response metrics of one output of a closed-loop run.
//
// A run's reference r(t) for an output is piecewise constant; each interval
// between two changes is a segment [t0, t1) with initial value y0 = y(t0)
// and step D = r - y0. Per segment, with e = r - y:
//   rise_time_s      time from the first crossing of y0 + 0.1 D to the first
//                    crossing of y0 + 0.9 D (linear interpolation)
//   settling_time_s  t - t0 at the last exit from the band |e| <= 0.02 |D|
//                    (0 when never outside; undefined when outside at t1)
//   overshoot_pct    100 max(0, max over the segment of -e sign(D)) / |D|
//   steady_state_error  |mean of e over the last 10 % of the segment|
//   iae, ise         integral of |e| and of e^2 over the segment (trapezoid)
// A segment whose |D| is below the output's min_step has no step: rise,
// settling and overshoot do not apply to it. Over the segments of a run the
// output reports the largest rise, settling, overshoot and steady-state
// error and the summed iae and ise; a step metric is undefined (null) when
// no segment has a step or when a step never reached 90 % or never settled.
// First-order check (tests/validate/metrics_test.cpp): y = D (1 - exp(-t/T))
// gives rise T ln 9, settling T ln 50, overshoot 0, iae D T (1 - exp(-t1/T)).
//
// Motor metrics over all rotors and control ticks u_ik (rotor i, tick k,
// normalised command in [0, 1], sample period T):
//   peak_motor_command      max u_ik
//   rms_motor_command       sqrt(mean u_ik^2): dominated by the hover level
//   saturation_fraction     fraction of ticks with any motor at 0 or 1
//   rms_motor_deviation     sqrt(mean d_ik^2), d_ik = u_ik - trim_i, trim_i
//                           the rotor's trim (hover) command; undefined
//                           without one trim per rotor
//   rms_motor_deviation_hf  sqrt(mean y_ik^2), y the deviation through the
//                           first-order high-pass y_k = a (y_(k-1) + d_k -
//                           d_(k-1)), y_0 = 0, a = exp(-2 pi f_c T): gain
//                           a |1 - e^(-jwT)| / |1 - a e^(-jwT)|, 0 at DC,
//                           about 0.7 at f_c, 2a / (1 + a) at Nyquist.
// The high-pass part is what the vehicle cannot follow (above the closed
// loop's few hertz and the motor lag's corner): sensor noise passed through
// the gains. The trim drops out of it, so a vehicle that needs another
// hover level than the design's adds no high-frequency part.
// Checks (tests/validate/metrics_test.cpp): a constant at trim gives 0 and 0;
// A sin(wt) gives A / sqrt(2) and, above f_c, A |H| / sqrt(2); a ramp of
// slope s tends to y = a s T / (1 - a), about s / (2 pi f_c).
#pragma once

#include <optional>
#include <vector>

namespace hoverlab::validate {

struct ReferenceChange {
  double time_s = 0;
  double value = 0;
};

struct StepMetricOptions {
  double band_fraction = 0.02;      // settling band, fraction of |D|
  double rise_low = 0.1, rise_high = 0.9;
  double final_window_fraction = 0.1;  // steady-state error window
  double min_step = 1e-3;           // |D| below this: no step in the segment
};

struct StepMetrics {
  std::optional<double> rise_time_s, settling_time_s, overshoot_pct;
  double steady_state_error = 0;
  double iae = 0;
  double ise = 0;
};

// Samples t (strictly increasing) and y; `reference` sorted by time, the
// first change at or before t.front(). y is expected in the reference's
// branch for angles (use UnwrapTowards for yaw).
StepMetrics ComputeStepMetrics(const std::vector<double>& t, const std::vector<double>& y,
                               const std::vector<ReferenceChange>& reference,
                               const StepMetricOptions& options = {});

// One segment: reference r held over the samples [begin, end).
StepMetrics SegmentMetrics(const std::vector<double>& t, const std::vector<double>& y,
                           std::size_t begin, std::size_t end, double r,
                           const StepMetricOptions& options);

struct MotorMetricOptions {
  double saturation_tolerance = 1e-6;  // a command this close to 0 or 1 is saturated
  // Corner of the high-pass of rms_motor_deviation_hf. 20 Hz: above the loop
  // crossovers (0.6-4.3 Hz for the default dji-f450 designs) and the motor
  // corners of the shipped airframes (3.2-5.3 Hz), below the Nyquist
  // frequency of the loop rates hoverlab designs for.
  double high_pass_corner_hz = 20;
};

struct MotorMetrics {
  double peak_motor_command = 0;
  double rms_motor_command = 0;
  double saturation_fraction = 0;
  std::optional<double> rms_motor_deviation;  // null without a trim per rotor
  double rms_motor_deviation_hf = 0;
};

// commands holds every motor's command tick after tick, per_tick of them,
// sampled every sample_period_s (> 0); trim holds the trim command of each
// of the per_tick motors (empty: no trim, rms_motor_deviation undefined).
MotorMetrics ComputeMotorMetrics(const std::vector<double>& commands, int per_tick,
                                 const std::vector<double>& trim, double sample_period_s,
                                 const MotorMetricOptions& options = {});

// angle + 2 pi n closest to `target` (so an error r - y is in (-pi, pi]).
double UnwrapTowards(double angle, double target);

}  // namespace hoverlab::validate
