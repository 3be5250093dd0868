// Synthetic gyro logs of a pendulum swing from a known undamped period, for
// the pendulum tests: rate = A exp(-sigma t) sin(omega_d t + phase) + bias,
// sigma = zeta omega_0, omega_d = omega_0 sqrt(1 - zeta^2), plus Gaussian
// noise, white or AR(1) (`correlation` between neighbouring samples).
#pragma once

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>

namespace hoverlab::testing {

struct TrueSwing {
  double period_s = 1.40;  // undamped ("Altitude Controller Design" Table 2, x axis)
  double damping_ratio = 0.02;
  double amplitude_rad_s = 0.8;
  double phase_rad = 0.3;
  double bias_rad_s = 0.01;
  double noise_rad_s = 0.02;
  double correlation = 0.0;
  double rate_hz = 100.0;
  double duration_s = 15.0;
};

inline std::string GyroCsv(const TrueSwing& s, unsigned seed, int axis = 0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double w0 = 2 * std::numbers::pi / s.period_s, sigma = s.damping_ratio * w0;
  const double wd = w0 * std::sqrt(1 - s.damping_ratio * s.damping_ratio);
  std::string csv = "Time (s),Gyro X (deg/s),Gyro Y (deg/s),Gyro Z (deg/s)\n";
  double noise = 0.0;
  const double innovation = s.noise_rad_s * std::sqrt(1 - s.correlation * s.correlation);
  for (int k = 0; k < static_cast<int>(s.duration_s * s.rate_hz); ++k) {
    const double t = k / s.rate_hz;
    noise = s.correlation * noise + innovation * n01(rng);
    const double swing = s.amplitude_rad_s * std::exp(-sigma * t) * std::sin(wd * t + s.phase_rad) + s.bias_rad_s + noise;
    double rates[3] = {0.003 * n01(rng), 0.003 * n01(rng), 0.003 * n01(rng)};
    rates[axis] = swing;
    char row[160];
    std::snprintf(row, sizeof row, "%.4f,%.6g,%.6g,%.6g\n", t, rates[0] * 180 / std::numbers::pi,
                  rates[1] * 180 / std::numbers::pi, rates[2] * 180 / std::numbers::pi);
    csv += row;
  }
  return csv;
}

}  // namespace hoverlab::testing
