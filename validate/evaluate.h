// Metrics of one run, per controlled output (roll, pitch, yaw, z): the step
// metrics of validate/metrics.h against the run's own setpoint history, the
// motor metrics, the largest tilt and whether the run diverged.
#pragma once

#include <map>
#include <string>

#include "validate/metrics.h"
#include "validate/scenario.h"
#include "validate/simulation.h"

namespace hoverlab::validate {

struct OutputMetrics {
  StepMetrics step;
  MotorMetrics motor;
  double max_tilt_rad = 0;
  bool diverged = false;
  // Settling time into the wider band scenario.monte_carlo.success_band_fraction
  // (null when the output has no step or ends outside that band): the
  // Monte Carlo "recovered" criterion. Not one of MetricNames().
  std::optional<double> recovery_time_s;
};

// Outputs in scenario.outputs order (std::map sorts; use scenario.outputs to iterate).
std::map<std::string, OutputMetrics> EvaluateRun(const Scenario& scenario, const RunResult& run);

// The metric names of metrics.json, in table order.
const std::vector<std::string>& MetricNames();

// A metric's value by name (nullopt when undefined, diverged as 0/1).
std::optional<double> MetricValue(const OutputMetrics& m, const std::string& metric);

// true when smaller is better for the metric (all but none today; kept explicit).
bool SmallerIsBetter(const std::string& metric);

// Step options per output: min_step 1e-3 rad for angles, 1e-2 m for z.
StepMetricOptions StepOptionsFor(const std::string& output);

}  // namespace hoverlab::validate
