#include "validate/simulation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "model/errors.h"
#include "validate/random.h"
#include "validate/rk4.h"

namespace hoverlab::validate {
namespace {

// format takes up to three doubles; unused trailing ones are ignored by printf.
std::string Describe(const char* format, double a, double b, double t) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, format, a, b, t);
  return buffer;
}

// The setpoint schedule, evaluated tick by tick.
class SetpointSchedule {
 public:
  explicit SetpointSchedule(const Scenario& scenario) : changes_(scenario.setpoints) {
    current_ = {scenario.initial.position_m.x(), scenario.initial.position_m.y(),
                scenario.initial.position_m.z(), 0, 0, 0};
  }
  const std::array<double, 6>& At(double t) {
    while (next_ < changes_.size() && changes_[next_].time_s <= t + 1e-12) {
      const SetpointChange& c = changes_[next_++];
      const std::optional<double>* fields[6] = {&c.x_m, &c.y_m, &c.z_m, &c.roll_rad, &c.pitch_rad, &c.yaw_rad};
      for (int i = 0; i < 6; ++i) {
        if (fields[i]->has_value()) current_[static_cast<std::size_t>(i)] = **fields[i];
      }
    }
    return current_;
  }

 private:
  const std::vector<SetpointChange>& changes_;
  std::size_t next_ = 0;
  std::array<double, 6> current_{};
};

}  // namespace

PlantSetup MakePlant(const model::Airframe& airframe, const codegen::GainsFile& gains,
                     const Scenario& scenario) {
  PlantSetup plant;
  plant.vehicle = model::ParametersFrom(airframe);
  plant.throttle_map = airframe.throttle_map;
  const int n = airframe.rotor_count();
  for (int i = 0; i < n; ++i) plant.design_thrust_coefficient.push_back(airframe.rotors[i].thrust_coefficient);
  plant.curve_thrust_n = gains.curve_thrust_n;
  plant.curve_command = gains.curve_command;
  for (int i = 0; i < n && i < static_cast<int>(gains.allocation.size()); ++i) {
    plant.hover_thrust_share.push_back(gains.allocation[i][0]);
    if (i < static_cast<int>(gains.curve_thrust_n.size())) {
      plant.trim_command.push_back(model::Interpolate(gains.curve_thrust_n[static_cast<std::size_t>(i)],
                                                      gains.curve_command[static_cast<std::size_t>(i)],
                                                      gains.allocation[static_cast<std::size_t>(i)][0] *
                                                          gains.hover_thrust_n));
    }
  }
  if (static_cast<int>(plant.trim_command.size()) != n) plant.trim_command.clear();
  model::VehicleParameters& v = plant.vehicle;
  const ParameterError& e = scenario.effects.parameter_error;
  if (e.enabled) {
    v.mass_kg *= e.mass_scale;
    model::SetInertia(v, v.inertia_kg_m2 * e.inertia_scale);
    v.thrust_coefficient *= e.thrust_coefficient_scale;
    v.drag_coefficient *= e.drag_coefficient_scale;
    v.time_constant_s *= e.motor_time_constant_scale;
  }
  const MotorWiring& w = scenario.effects.motor_wiring;
  CheckScenarioForRotorCount(scenario, n);
  plant.command_to_rotor = CommandToRotor(w, n);
  plant.failed.assign(static_cast<std::size_t>(n), false);
  if (w.enabled) {
    for (int r : w.reversed_spin) {
      v.spin(r) = -v.spin(r);
      v.thrust_coefficient(r) *= -w.reversed_thrust_fraction;
    }
    if (w.failed_motor) plant.failed[static_cast<std::size_t>(*w.failed_motor)] = true;
  }
  return plant;
}

RunResult Simulate(const Scenario& scenario, const PlantSetup& plant, SilController& controller,
                   const SimulationOptions& options) {
  RunResult result;
  Simulate(scenario, plant, controller, options, result);
  return result;
}

void Simulate(const Scenario& scenario, const PlantSetup& plant, SilController& controller,
              const SimulationOptions& options, RunResult& result) {
  const int n = plant.vehicle.rotor_count();
  HOVERLAB_CHECK(controller.rotor_count() == n, "the controller drives every rotor of the plant");
  HOVERLAB_CHECK(n <= model::kMaxSimulationRotors,
                 "SimulationState holds at most kMaxSimulationRotors rotors");
  const double period = 1.0 / controller.loop_rate_hz();
  const int substeps = options.substeps > 0
                           ? options.substeps
                           : std::max(1, static_cast<int>(std::ceil(period / scenario.max_step_s - 1e-9)));
  const double h = period / substeps;
  const long ticks = std::lround(scenario.duration_s / period);
  const Effects& fx = scenario.effects;
  const double delay_s = (fx.output_delay.enabled ? fx.output_delay.delay_s : 0) + options.extra_delay_s;
  const int delay_ticks = 1 + static_cast<int>(std::lround(delay_s / period));

  // Reuse the trace buffers of a previous run (their capacity stays).
  Trace kept = std::move(result.trace);
  kept.t.clear();
  kept.state.clear();
  kept.setpoint.clear();
  kept.motor.clear();
  result = RunResult{};
  result.trace = std::move(kept);
  Trace& trace = result.trace;
  result.controller = controller.name();
  result.loop_period_s = period;
  result.substeps = substeps;
  result.delay_ticks = delay_ticks;

  // Wiring: command i drives rotor order[i]; failed rotors get speed 0.
  int order[model::kMaxSimulationRotors];
  bool failed[model::kMaxSimulationRotors];
  for (int i = 0; i < n; ++i) {
    order[i] = static_cast<int>(plant.command_to_rotor.size()) == n ? plant.command_to_rotor[i] : i;
    failed[i] = static_cast<int>(plant.failed.size()) == n && plant.failed[i];
  }
  std::vector<double> speed_scale(static_cast<std::size_t>(n), 1.0);
  if (fx.throttle_map.enabled) {
    for (int i = 0; i < n && i < static_cast<int>(fx.throttle_map.speed_scale.size()); ++i) {
      speed_scale[i] = fx.throttle_map.speed_scale[i];
    }
  }

  // Initial state: Euler 12-state plus rotor speeds (hover or stopped).
  const model::VehicleParameters& vehicle = plant.vehicle;
  const double weight = vehicle.mass_kg * vehicle.gravity_m_s2;
  Eigen::VectorXd euler12 = Eigen::VectorXd::Zero(12);
  euler12.segment<3>(0) = scenario.initial.position_m;
  euler12.segment<3>(3) = scenario.initial.velocity_m_s;
  euler12.segment<3>(6) = scenario.initial.euler_rad;
  euler12.segment<3>(9) = scenario.initial.body_rates_rad_s;
  Eigen::VectorXd rotor_speed = Eigen::VectorXd::Zero(n);
  std::vector<double> initial_command(static_cast<std::size_t>(n), 0.0);
  if (scenario.initial.motors_at_hover) {
    for (int i = 0; i < n; ++i) {
      const double share = plant.hover_thrust_share[i];
      rotor_speed(i) = std::sqrt(share * weight / std::abs(vehicle.thrust_coefficient(i)));
      // What the firmware would command for its own hover thrust share.
      const double design_weight = share * weight;
      initial_command[i] = model::Interpolate(plant.curve_thrust_n[i], plant.curve_command[i], design_weight);
    }
  }
  model::SimulationState x = model::SimulationStateFromEuler(euler12, rotor_speed);

  RandomStream noise(fx.sensor_noise.seed, options.noise_stream);
  SetpointSchedule schedule(scenario);
  controller.Reset();

  std::vector<double> queue(static_cast<std::size_t>(delay_ticks * n));
  for (int d = 0; d < delay_ticks; ++d) {
    for (int i = 0; i < n; ++i) queue[d * n + i] = initial_command[i];
  }
  std::vector<double> command(static_cast<std::size_t>(n)), applied(static_cast<std::size_t>(n));
  model::RotorVector speed_command(n);
  double inverse_design_thrust_coefficient[model::kMaxSimulationRotors];
  for (int i = 0; i < n; ++i) inverse_design_thrust_coefficient[i] = 1.0 / plant.design_thrust_coefficient[i];
  model::SimulationConstants constants = model::SimulationConstantsFrom(vehicle);
  // Stiff motors: flown as instantaneous (simulation.h).
  for (int i = 0; i < n; ++i) {
    const double tau = vehicle.time_constant_s(i);
    if (constants.lagged[i] && tau < options.instantaneous_motor_ratio * h) {
      constants.lagged[i] = false;
      constants.inverse_time_constant[i] = 0;
      result.shortest_time_constant_s =
          result.instantaneous_rotors == 0 ? tau : std::min(result.shortest_time_constant_s, tau);
      ++result.instantaneous_rotors;
    }
  }
  Eigen::Vector3d force = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();

  trace.rotor_count = n;
  trace.trim_command = plant.trim_command;
  trace.t.reserve(static_cast<std::size_t>(ticks + 1));
  trace.state.reserve(static_cast<std::size_t>(ticks + 1));
  trace.setpoint.reserve(static_cast<std::size_t>(ticks + 1));
  trace.motor.reserve(static_cast<std::size_t>((ticks + 1) * n));

  const auto record = [&](double t, const double (&euler)[12], const std::array<double, 6>& sp) {
    std::array<double, 12> row;
    for (int i = 0; i < 12; ++i) row[i] = euler[i];
    trace.t.push_back(t);
    trace.state.push_back(row);
    trace.setpoint.push_back(sp);
  };

  // Tilt is acos(R33); compare R33 with cos(limit) each step and take the
  // acos once (acos is decreasing, so max tilt = acos(min R33)).
  const double min_r33_allowed = std::cos(scenario.crash.max_tilt_rad);
  double min_r33 = 1;
  double truth[12], measured[12];
  for (long k = 0; k < ticks; ++k) {
    const double t = static_cast<double>(k) * period;
    // Sample: true state plus noise and bias.
    model::EulerStateFromSimulation(x, truth);
    for (int i = 0; i < 12; ++i) measured[i] = truth[i];
    if (fx.sensor_noise.enabled) {
      const SensorNoise& s = fx.sensor_noise;
      for (int i = 0; i < 3; ++i) {
        measured[i] += s.position_std_m * noise.Normal();
        measured[3 + i] += s.velocity_std_m_s * noise.Normal();
        measured[6 + i] += s.angle_bias_rad(i) + s.angle_std_rad * noise.Normal();
        measured[9 + i] += s.rate_bias_rad_s(i) + s.rate_std_rad_s * noise.Normal();
      }
      measured[HL_YAW] = std::remainder(measured[HL_YAW], 2 * std::numbers::pi);
    }
    std::array<double, 6> setpoint = schedule.At(t);
    if (!scenario.position_hold) {
      setpoint[0] = measured[0];
      setpoint[1] = measured[1];
    }
    record(t, truth, setpoint);
    const uint32_t flags =
        controller.Step(measured, setpoint.data(), static_cast<uint32_t>(std::llround(t * 1e6)), command.data());
    result.flags_seen |= flags;
    if (flags & HL_FLAG_FAILSAFE) ++result.failsafe_ticks;
    if (flags & HL_FLAG_MIXER_LIMITS) ++result.mixer_limit_ticks;

    // The command of tick k - delay reaches the ESCs now.
    double* slot = &queue[static_cast<std::size_t>((k % delay_ticks) * n)];
    for (int i = 0; i < n; ++i) {
      applied[i] = slot[i];
      slot[i] = command[i];
    }
    if (fx.quantization.enabled) {
      const double steps = fx.quantization.steps;
      for (double& c : applied) c = std::round(std::clamp(c, 0.0, 1.0) * steps) / steps;
    }
    for (int i = 0; i < n; ++i) trace.motor.push_back(applied[i]);
    for (int i = 0; i < n; ++i) {
      const int rotor = order[i];
      double w;
      if (fx.throttle_map.enabled) {
        w = plant.throttle_map.SpeedAt(applied[i]) * speed_scale[rotor];
      } else {
        const double thrust =
            model::Interpolate(plant.curve_command[rotor], plant.curve_thrust_n[rotor], applied[i]);
        w = std::sqrt(std::max(thrust, 0.0) * inverse_design_thrust_coefficient[rotor]);
      }
      speed_command(rotor) = failed[rotor] ? 0.0 : w;
    }

    for (int s = 0; s < substeps; ++s) {
      const double ts = t + s * h;
      force.setZero();
      torque.setZero();
      for (const Disturbance& d : scenario.disturbances) {
        if (ts + 1e-12 >= d.start_s && ts + 1e-12 < d.start_s + d.duration_s) {
          if (d.kind == Disturbance::Kind::kTorqueImpulse) torque += d.torque_body_n_m;
          else force += d.force_world_n;
        }
      }
      const auto f = [&](double, const model::SimulationState& state) {
        return model::SimulationDerivative(constants, state, speed_command, force, torque);
      };
      x = Rk4Step(f, ts, x, h);
      const model::GroundContactStatus contact = model::ProjectSimulationState(constants, speed_command, x);

      const double te = ts + h;
      const auto q = x.segment<4>(model::SimulationIndex::kQuaternion);
      const double r33 = std::clamp(1 - 2 * (q(1) * q(1) + q(2) * q(2)), -1.0, 1.0);
      min_r33 = std::min(min_r33, r33);  // NaN-safe: std::min keeps min_r33 on NaN
      if (!x.allFinite()) {
        result.diverged = true;
        result.divergence_reason = Describe("state not finite at %.3f s", te, 0, 0);
      } else if (r33 < min_r33_allowed + 1e-9 && std::acos(r33) > scenario.crash.max_tilt_rad) {
        const double tilt = std::acos(r33);
        result.diverged = true;
        result.divergence_reason = Describe("tilt %.1f deg > %.1f deg at %.3f s", tilt * 180 / std::numbers::pi,
                                            scenario.crash.max_tilt_rad * 180 / std::numbers::pi, te);
      } else if (contact.touchdown && contact.impact_vertical_speed_m_s > scenario.crash.max_impact_speed_m_s) {
        result.diverged = true;
        result.divergence_reason = Describe("ground impact at %.2f m/s > %.2f m/s at %.3f s",
                                            contact.impact_vertical_speed_m_s,
                                            scenario.crash.max_impact_speed_m_s, te);
      } else if (x.segment<3>(model::SimulationIndex::kVelocity).squaredNorm() > 100.0 * 100.0) {
        result.diverged = true;
        result.divergence_reason = Describe("speed %.0f m/s > %.0f m/s at %.3f s",
                                            x.segment<3>(model::SimulationIndex::kVelocity).norm(), 100, te);
      }
      if (result.diverged) {
        result.divergence_time_s = te;
        break;
      }
    }
    if (result.diverged) break;
  }
  result.max_tilt_rad = std::acos(min_r33);
  if (!result.diverged || x.allFinite()) {
    const double t_end = result.diverged ? result.divergence_time_s
                                         : static_cast<double>(ticks) * period;
    model::EulerStateFromSimulation(x, truth);
    record(t_end, truth, trace.setpoint.empty() ? schedule.At(t_end) : trace.setpoint.back());
    for (int i = 0; i < n; ++i) trace.motor.push_back(applied[i]);
  }
}

}  // namespace hoverlab::validate
