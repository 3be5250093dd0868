// Synthetic thrust-stand logs from known coefficients, for the identify tests
// and the shipped example (docs/examples/identify/, regenerated and checked
// byte for byte by tests/identify/example_log_test.cpp).
//
// The rotor: speed follows the throttle map (speed = slope * c + intercept
// above the dead band, 0 below) through a first-order lag with a dead time,
// tau_up when speeding up and tau_down when slowing (computed exactly, segment
// by segment, not integrated); thrust = k_T w^2, torque = k_Q w^2 of the
// true speed. The sensors: thrust with 1 % Gaussian noise plus an absolute
// floor and a constant offset (an untared load cell), torque with 2 % plus
// floor and offset, speed with 15 rpm Gaussian noise while spinning (0 when
// stopped: an optical sensor sees no blade).
#pragma once

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace hoverlab::testing {

struct TrueRotor {
  double k_t = 1.2e-5;     // N/(rad/s)^2
  double k_q = 1.9e-7;     // N*m/(rad/s)^2
  double slope = 900.0;    // rad/s per unit command
  double intercept = 60.0; // rad/s
  double dead_band = 0.05;
  double tau_up = 0.045, tau_down = 0.070, dead_time = 0.008;  // s
};

struct SensorNoise {
  double thrust_relative = 0.01, thrust_floor_n = 0.002, thrust_offset_n = 0.05;
  double torque_relative = 0.02, torque_floor_n_m = 2e-4, torque_offset_n_m = -0.003;
  double speed_rpm = 15.0;
};

// (time at which the ESC gets the command, command in us)
struct Hold {
  double duration_s;
  double pwm_us;
};

inline double TargetSpeed(const TrueRotor& r, double pwm_us) {
  const double c = (pwm_us - 1000.0) / 1000.0;
  if (c < r.dead_band) return 0.0;
  return std::max(0.0, r.slope * c + r.intercept);
}

// Rows of (t, pwm, true speed) sampled at `rate_hz` over the holds.
struct TrueSample {
  double t, pwm_us, speed_rad_s;
};
inline std::vector<TrueSample> Simulate(const TrueRotor& r, const std::vector<Hold>& holds, double rate_hz) {
  std::vector<TrueSample> out;
  double start = 0.0, speed_at_change = TargetSpeed(r, holds.front().pwm_us);
  double previous_target = speed_at_change;
  for (size_t h = 0; h < holds.size(); ++h) {
    const double target = TargetSpeed(r, holds[h].pwm_us);
    const double tau = target > speed_at_change ? r.tau_up : r.tau_down;
    const double end = start + holds[h].duration_s;
    const int first = static_cast<int>(std::ceil(start * rate_hz - 1e-9));
    const int last = static_cast<int>(std::ceil(end * rate_hz - 1e-9));
    for (int k = first; k < last; ++k) {
      const double t = k / rate_hz, s = t - start - r.dead_time;
      double w;
      if (s <= 0) {  // still answering the previous command (settled by then: holds are long)
        w = previous_target;
      } else {
        w = target + (speed_at_change - target) * std::exp(-s / tau);
      }
      out.push_back({t, holds[h].pwm_us, w});
    }
    previous_target = target;
    const double s_end = end - start - r.dead_time;
    speed_at_change = target + (speed_at_change - target) * std::exp(-std::max(s_end, 0.0) / tau);
    start = end;
  }
  return out;
}

inline std::string Cell(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

// An RCbenchmark-style CSV (BOM, units in the names, extra columns), thrust
// in kgf, torque in N*m, speed in RPM; `comment` ('#' lines) goes before the header.
inline std::string RcbenchmarkCsv(const TrueRotor& r, const SensorNoise& noise, const std::vector<Hold>& holds,
                                  double rate_hz, unsigned seed, const std::string& comment = "") {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  constexpr double kRpm = 60.0 / (2.0 * std::numbers::pi);
  std::string csv = "\xEF\xBB\xBF" + comment + "Time (s),ESC signal (\xC2\xB5s),Servo 1 (\xC2\xB5s),Accelerometer X (g),"
                    "Torque (N\xC2\xB7m),Thrust (kgf),Voltage (V),Current (A),Motor Electrical Speed (RPM),"
                    "Motor Optical Speed (RPM),Electrical Power (W),Vibration (g)\n";
  for (const TrueSample& s : Simulate(r, holds, rate_hz)) {
    const double thrust = r.k_t * s.speed_rad_s * s.speed_rad_s;
    const double torque = r.k_q * s.speed_rad_s * s.speed_rad_s;
    const double t_meas = thrust * (1 + noise.thrust_relative * n01(rng)) + noise.thrust_floor_n * n01(rng) +
                          noise.thrust_offset_n;
    const double q_meas = torque * (1 + noise.torque_relative * n01(rng)) + noise.torque_floor_n_m * n01(rng) +
                          noise.torque_offset_n_m;
    const double rpm = s.speed_rad_s > 0 ? s.speed_rad_s * kRpm + noise.speed_rpm * n01(rng) : 0.0;
    const double current = 0.2 + 40.0 * torque * s.speed_rad_s / 16.0;
    csv += Cell(s.t) + "," + Cell(s.pwm_us) + ",1500,0.01," + Cell(q_meas) + "," + Cell(t_meas / 9.80665) + "," +
           Cell(16.4 - 0.02 * current) + "," + Cell(current) + "," + Cell(std::round(rpm / 10) * 10) + "," +
           Cell(rpm) + "," + Cell(16.4 * current) + ",0.05\n";
  }
  return csv;
}

// The sweep of a stand's step sequence: stopped, then up in 50 us steps of
// 2 s from 1100 us to 1900 us, then stopped again.
inline std::vector<Hold> SweepHolds() {
  std::vector<Hold> holds{{2.0, 1000.0}};
  for (double pwm = 1100.0; pwm <= 1900.0 + 1e-9; pwm += 50.0) holds.push_back({2.0, pwm});
  holds.push_back({2.0, 1000.0});
  return holds;
}

// Steps between spinning speeds, three up and three down, 1 s each.
inline std::vector<Hold> StepHolds() {
  return {{1.0, 1300.0}, {1.0, 1600.0}, {1.0, 1300.0}, {1.0, 1500.0},
          {1.0, 1750.0}, {1.0, 1400.0}, {1.0, 1700.0}, {1.0, 1350.0}};
}

}  // namespace hoverlab::testing
