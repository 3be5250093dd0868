#include "validate/metrics.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/errors.h"

namespace hoverlab::validate {
namespace {

// First time in [begin, end) at which (y - level) * direction >= 0, by
// linear interpolation between samples; nullopt when never.
std::optional<double> FirstCrossing(const std::vector<double>& t, const std::vector<double>& y,
                                    std::size_t begin, std::size_t end, double level, double direction) {
  if ((y[begin] - level) * direction >= 0) return t[begin];
  for (std::size_t k = begin + 1; k < end; ++k) {
    if ((y[k] - level) * direction >= 0) {
      const double a = y[k - 1] - level, b = y[k] - level;
      const double s = a / (a - b);
      return t[k - 1] + s * (t[k] - t[k - 1]);
    }
  }
  return std::nullopt;
}

// Trapezoid integral of g(e) over the samples [begin, end).
template <typename G>
double Integral(const std::vector<double>& t, const std::vector<double>& e, std::size_t begin,
                std::size_t end, G g) {
  double sum = 0;
  for (std::size_t k = begin + 1; k < end; ++k) sum += 0.5 * (g(e[k - 1]) + g(e[k])) * (t[k] - t[k - 1]);
  return sum;
}

}  // namespace

double UnwrapTowards(double angle, double target) {
  const double two_pi = 2 * std::numbers::pi;
  return angle + two_pi * std::round((target - angle) / two_pi);
}

StepMetrics SegmentMetrics(const std::vector<double>& t, const std::vector<double>& y,
                           std::size_t begin, std::size_t end, double r,
                           const StepMetricOptions& options) {
  HOVERLAB_CHECK(begin < end && end <= t.size() && t.size() == y.size(),
                 "a non-empty segment of equally long time and output series");
  StepMetrics out;
  std::vector<double> e(y.size());
  for (std::size_t k = begin; k < end; ++k) e[k] = r - y[k];
  out.iae = Integral(t, e, begin, end, [](double v) { return std::abs(v); });
  out.ise = Integral(t, e, begin, end, [](double v) { return v * v; });

  const double t0 = t[begin], t1 = t[end - 1];
  const double window_start = t1 - options.final_window_fraction * (t1 - t0);
  std::size_t w = begin;
  while (w + 1 < end && t[w] < window_start) ++w;
  if (w + 1 < end) {
    out.steady_state_error = std::abs(Integral(t, e, w, end, [](double v) { return v; }) / (t1 - t[w]));
  } else {
    out.steady_state_error = std::abs(e[end - 1]);
  }

  const double y0 = y[begin];
  const double step = r - y0;
  if (std::abs(step) < options.min_step) return out;
  const double direction = step > 0 ? 1.0 : -1.0;
  const auto low = FirstCrossing(t, y, begin, end, y0 + options.rise_low * step, direction);
  const auto high = FirstCrossing(t, y, begin, end, y0 + options.rise_high * step, direction);
  if (low && high) out.rise_time_s = *high - *low;

  double peak = 0;
  for (std::size_t k = begin; k < end; ++k) peak = std::max(peak, -e[k] * direction);
  out.overshoot_pct = 100.0 * peak / std::abs(step);

  const double band = options.band_fraction * std::abs(step);
  if (std::abs(e[end - 1]) > band) return out;  // never settled
  std::size_t k = end - 1;
  while (k > begin && std::abs(e[k - 1]) <= band) --k;
  if (k == begin) {
    out.settling_time_s = 0;
  } else {
    // e leaves the band between samples k-1 (outside) and k (inside).
    const double a = std::abs(e[k - 1]) - band, b = std::abs(e[k]) - band;
    const double s = a / (a - b);
    out.settling_time_s = t[k - 1] + s * (t[k] - t[k - 1]) - t0;
  }
  return out;
}

StepMetrics ComputeStepMetrics(const std::vector<double>& t, const std::vector<double>& y,
                               const std::vector<ReferenceChange>& reference,
                               const StepMetricOptions& options) {
  HOVERLAB_CHECK(!reference.empty() && t.size() == y.size() && t.size() >= 2,
                 "a reference and two or more samples of equally long series");
  StepMetrics out;
  bool any_step = false, rise_defined = true, settle_defined = true;
  double rise = 0, settle = 0, overshoot = 0;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const double start = reference[i].time_s;
    const double stop = i + 1 < reference.size() ? reference[i + 1].time_s : INFINITY;
    std::size_t begin = std::lower_bound(t.begin(), t.end(), start) - t.begin();
    std::size_t end = std::lower_bound(t.begin(), t.end(), stop) - t.begin();
    if (i + 1 < reference.size() && end < t.size()) ++end;  // close the segment on the next start
    if (begin >= t.size() || end <= begin + 1) continue;
    const StepMetrics s = SegmentMetrics(t, y, begin, end, reference[i].value, options);
    // Segments share their boundary sample; integrals tile the run.
    out.iae += s.iae;
    out.ise += s.ise;
    out.steady_state_error = std::max(out.steady_state_error, s.steady_state_error);
    if (!s.overshoot_pct) continue;  // no step in this segment
    any_step = true;
    overshoot = std::max(overshoot, *s.overshoot_pct);
    if (s.rise_time_s) rise = std::max(rise, *s.rise_time_s); else rise_defined = false;
    if (s.settling_time_s) settle = std::max(settle, *s.settling_time_s); else settle_defined = false;
  }
  if (any_step) {
    out.overshoot_pct = overshoot;
    if (rise_defined) out.rise_time_s = rise;
    if (settle_defined) out.settling_time_s = settle;
  }
  return out;
}

MotorMetrics ComputeMotorMetrics(const std::vector<double>& commands, int per_tick,
                                 const std::vector<double>& trim, double sample_period_s,
                                 const MotorMetricOptions& options) {
  HOVERLAB_CHECK(sample_period_s > 0, "a positive sample period");
  MotorMetrics out;
  if (per_tick <= 0) return out;
  const std::size_t motors = static_cast<std::size_t>(per_tick);
  const bool has_trim = trim.size() == motors;
  const double a = std::exp(-2 * std::numbers::pi * options.high_pass_corner_hz * sample_period_s);
  std::vector<double> previous_deviation(motors, 0.0), high_pass(motors, 0.0);
  double sum_squares = 0, sum_deviation = 0, sum_high_pass = 0;
  std::size_t count = 0, saturated_ticks = 0;
  const std::size_t ticks = commands.size() / motors;
  if (ticks == 0) return out;
  for (std::size_t k = 0; k < ticks; ++k) {
    bool saturated = false;
    for (std::size_t i = 0; i < motors; ++i) {
      const double u = commands[k * motors + i];
      out.peak_motor_command = std::max(out.peak_motor_command, u);
      sum_squares += u * u;
      ++count;
      if (u <= options.saturation_tolerance || u >= 1 - options.saturation_tolerance) saturated = true;
      // The high-pass sees u - trim_i; a constant trim cancels in the
      // difference, so without a trim it runs on u itself.
      const double d = has_trim ? u - trim[i] : u;
      sum_deviation += d * d;
      if (k > 0) high_pass[i] = a * (high_pass[i] + d - previous_deviation[i]);
      previous_deviation[i] = d;
      sum_high_pass += high_pass[i] * high_pass[i];
    }
    if (saturated) ++saturated_ticks;
  }
  const double n = static_cast<double>(count);
  out.rms_motor_command = std::sqrt(sum_squares / n);
  if (has_trim) out.rms_motor_deviation = std::sqrt(sum_deviation / n);
  out.rms_motor_deviation_hf = std::sqrt(sum_high_pass / n);
  out.saturation_fraction = static_cast<double>(saturated_ticks) / static_cast<double>(ticks);
  return out;
}

}  // namespace hoverlab::validate
