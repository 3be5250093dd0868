#include "validate/evaluate.h"

#include "common/errors.h"

namespace hoverlab::validate {
namespace {

struct OutputColumns {
  int state;     // index in the 12-state
  int setpoint;  // index in the 6 setpoints
  bool angle;
};

OutputColumns ColumnsOf(const std::string& output) {
  if (output == "roll") return {6, 3, true};
  if (output == "pitch") return {7, 4, true};
  if (output == "yaw") return {8, 5, true};
  HOVERLAB_CHECK(output == "z", "the output is roll, pitch, yaw or z");
  return {2, 2, false};
}

}  // namespace

StepMetricOptions StepOptionsFor(const std::string& output) {
  StepMetricOptions options;
  options.min_step = output == "z" ? 1e-2 : 1e-3;
  return options;
}

std::map<std::string, OutputMetrics> EvaluateRun(const Scenario& scenario, const RunResult& run) {
  std::map<std::string, OutputMetrics> out;
  const Trace& trace = run.trace;
  // A hand-made RunResult may lack the period: the trace's spacing then (with
  // fewer than two samples the high-pass never runs and any period will do).
  const double period = run.loop_period_s > 0 ? run.loop_period_s
                        : trace.t.size() >= 2  ? trace.t[1] - trace.t[0]
                                               : 1.0;
  const MotorMetrics motor = ComputeMotorMetrics(trace.motor, trace.rotor_count, trace.trim_command, period);
  for (const std::string& name : scenario.outputs) {
    OutputMetrics& m = out[name];
    m.motor = motor;
    m.max_tilt_rad = run.max_tilt_rad;
    m.diverged = run.diverged;
    if (trace.t.size() < 2) continue;
    const OutputColumns c = ColumnsOf(name);
    std::vector<ReferenceChange> reference;
    std::vector<double> y(trace.t.size());
    for (std::size_t k = 0; k < trace.t.size(); ++k) {
      const double r = trace.setpoint[k][static_cast<std::size_t>(c.setpoint)];
      if (reference.empty() || reference.back().value != r) reference.push_back({trace.t[k], r});
      const double v = trace.state[k][static_cast<std::size_t>(c.state)];
      y[k] = c.angle ? UnwrapTowards(v, r) : v;
    }
    reference.front().time_s = trace.t.front();
    m.step = ComputeStepMetrics(trace.t, y, reference, StepOptionsFor(name));
    StepMetricOptions wide = StepOptionsFor(name);
    wide.band_fraction = scenario.monte_carlo.success_band_fraction;
    m.recovery_time_s = ComputeStepMetrics(trace.t, y, reference, wide).settling_time_s;
  }
  return out;
}

const std::vector<std::string>& MetricNames() {
  static const std::vector<std::string> kNames = {
      "rise_time_s", "settling_time_s", "overshoot_pct", "steady_state_error", "iae", "ise",
      "peak_motor_command", "rms_motor_command", "rms_motor_deviation", "rms_motor_deviation_hf",
      "saturation_fraction", "max_tilt_rad", "diverged"};
  return kNames;
}

std::optional<double> MetricValue(const OutputMetrics& m, const std::string& metric) {
  if (metric == "rise_time_s") return m.step.rise_time_s;
  if (metric == "settling_time_s") return m.step.settling_time_s;
  if (metric == "overshoot_pct") return m.step.overshoot_pct;
  if (metric == "steady_state_error") return m.step.steady_state_error;
  if (metric == "iae") return m.step.iae;
  if (metric == "ise") return m.step.ise;
  if (metric == "peak_motor_command") return m.motor.peak_motor_command;
  if (metric == "rms_motor_command") return m.motor.rms_motor_command;
  if (metric == "rms_motor_deviation") return m.motor.rms_motor_deviation;
  if (metric == "rms_motor_deviation_hf") return m.motor.rms_motor_deviation_hf;
  if (metric == "saturation_fraction") return m.motor.saturation_fraction;
  if (metric == "max_tilt_rad") return m.max_tilt_rad;
  if (metric == "diverged") return m.diverged ? 1.0 : 0.0;
  return std::nullopt;
}

bool SmallerIsBetter(const std::string& metric) {
  (void)metric;
  return true;  // every metric of MetricNames() is a cost
}

}  // namespace hoverlab::validate
