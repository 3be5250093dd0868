#include "validate/simulation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "common/errors.h"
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

namespace {

// The loop's timing: the controller period T split into RK4 steps h, the
// run's length in ticks and the command delay in ticks (simulation.h).
struct StepPlan {
  double period = 0, h = 0;
  int substeps = 0, delay_ticks = 0;
  long ticks = 0;
};

StepPlan PlanSteps(const Scenario& scenario, const SilController& controller, const SimulationOptions& options) {
  StepPlan plan;
  plan.period = 1.0 / controller.loop_rate_hz();
  plan.substeps = options.substeps > 0
                      ? options.substeps
                      : std::max(1, static_cast<int>(std::ceil(plan.period / scenario.max_step_s - 1e-9)));
  plan.h = plan.period / plan.substeps;
  plan.ticks = std::lround(scenario.duration_s / plan.period);
  const Effects& fx = scenario.effects;
  const double delay_s = (fx.output_delay.enabled ? fx.output_delay.delay_s : 0) + options.extra_delay_s;
  plan.delay_ticks = 1 + static_cast<int>(std::lround(delay_s / plan.period));
  return plan;
}

// Empties `result` for a new run, keeping the capacity of its trace buffers,
// and sizes the trace for the run.
void StartResult(const PlantSetup& plant, const SilController& controller, const StepPlan& plan,
                 RunResult& result) {
  Trace kept = std::move(result.trace);
  kept.t.clear();
  kept.state.clear();
  kept.setpoint.clear();
  kept.motor.clear();
  result = RunResult{};
  result.trace = std::move(kept);
  result.controller = controller.name();
  result.loop_period_s = plan.period;
  result.substeps = plan.substeps;
  result.delay_ticks = plan.delay_ticks;
  const int n = plant.vehicle.rotor_count();
  Trace& trace = result.trace;
  trace.rotor_count = n;
  trace.trim_command = plant.trim_command;
  trace.t.reserve(static_cast<std::size_t>(plan.ticks + 1));
  trace.state.reserve(static_cast<std::size_t>(plan.ticks + 1));
  trace.setpoint.reserve(static_cast<std::size_t>(plan.ticks + 1));
  trace.motor.reserve(static_cast<std::size_t>((plan.ticks + 1) * n));
}

// How the commands reaching the ESCs become rotor speed commands: command i
// drives rotor order[i]; a failed rotor gets speed 0; the rest go through
// the throttle map (effect enabled, scaled per rotor) or the ideal ESC, the
// exact inverse of the firmware's thrust curve with the design k_T.
class EscModel {
 public:
  EscModel(const PlantSetup& plant, const Effects& fx) : plant_(plant), throttle_map_(fx.throttle_map.enabled) {
    n_ = plant.vehicle.rotor_count();
    for (int i = 0; i < n_; ++i) {
      order_[i] = static_cast<int>(plant.command_to_rotor.size()) == n_ ? plant.command_to_rotor[i] : i;
      failed_[i] = static_cast<int>(plant.failed.size()) == n_ && plant.failed[i];
    }
    speed_scale_.assign(static_cast<std::size_t>(n_), 1.0);
    if (throttle_map_) {
      for (int i = 0; i < n_ && i < static_cast<int>(fx.throttle_map.speed_scale.size()); ++i) {
        speed_scale_[i] = fx.throttle_map.speed_scale[i];
      }
    }
    for (int i = 0; i < n_; ++i) inverse_design_thrust_coefficient_[i] = 1.0 / plant.design_thrust_coefficient[i];
  }

  void SpeedCommands(const std::vector<double>& applied, model::RotorVector& speed_command) const {
    for (int i = 0; i < n_; ++i) {
      const int rotor = order_[i];
      double w;
      if (throttle_map_) {
        w = plant_.throttle_map.SpeedAt(applied[i]) * speed_scale_[rotor];
      } else {
        const double thrust =
            model::Interpolate(plant_.curve_command[rotor], plant_.curve_thrust_n[rotor], applied[i]);
        w = std::sqrt(std::max(thrust, 0.0) * inverse_design_thrust_coefficient_[rotor]);
      }
      speed_command(rotor) = failed_[rotor] ? 0.0 : w;
    }
  }

 private:
  const PlantSetup& plant_;
  bool throttle_map_;
  int n_ = 0;
  int order_[model::kMaxSimulationRotors];
  bool failed_[model::kMaxSimulationRotors];
  std::vector<double> speed_scale_;
  double inverse_design_thrust_coefficient_[model::kMaxSimulationRotors];
};

// The command of tick k - delay_ticks reaches the ESCs at tick k: a ring of
// delay_ticks commands, first filled with the initial command.
class CommandDelay {
 public:
  CommandDelay(int delay_ticks, const std::vector<double>& initial)
      : n_(static_cast<int>(initial.size())), delay_ticks_(delay_ticks),
        queue_(static_cast<std::size_t>(delay_ticks * n_)) {
    for (int d = 0; d < delay_ticks_; ++d) {
      for (int i = 0; i < n_; ++i) queue_[d * n_ + i] = initial[i];
    }
  }

  // Stores the command of tick k and hands out the one that reaches the ESCs now.
  void Exchange(long k, const std::vector<double>& command, std::vector<double>& applied) {
    double* slot = &queue_[static_cast<std::size_t>((k % delay_ticks_) * n_)];
    for (int i = 0; i < n_; ++i) {
      applied[i] = slot[i];
      slot[i] = command[i];
    }
  }

 private:
  int n_, delay_ticks_;
  std::vector<double> queue_;
};

// Initial state: Euler 12-state plus rotor speeds (hover or stopped), and
// the command the firmware would give for its own hover thrust share.
struct StartingPoint {
  model::SimulationState x;
  std::vector<double> command;
};

StartingPoint StartingPointOf(const Scenario& scenario, const PlantSetup& plant) {
  const model::VehicleParameters& vehicle = plant.vehicle;
  const int n = vehicle.rotor_count();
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
      const double design_weight = share * weight;
      initial_command[i] = model::Interpolate(plant.curve_thrust_n[i], plant.curve_command[i], design_weight);
    }
  }
  return {model::SimulationStateFromEuler(euler12, rotor_speed), std::move(initial_command)};
}

// The dynamics' constants for RK4 step h, stiff motors flown as
// instantaneous (simulation.h); `result` counts them.
model::SimulationConstants ConstantsForStep(const model::VehicleParameters& vehicle, double h,
                                            const SimulationOptions& options, RunResult& result) {
  model::SimulationConstants constants = model::SimulationConstantsFrom(vehicle);
  for (int i = 0; i < vehicle.rotor_count(); ++i) {
    const double tau = vehicle.time_constant_s(i);
    if (constants.lagged[i] && tau < options.instantaneous_motor_ratio * h) {
      constants.lagged[i] = false;
      constants.inverse_time_constant[i] = 0;
      result.shortest_time_constant_s =
          result.instantaneous_rotors == 0 ? tau : std::min(result.shortest_time_constant_s, tau);
      ++result.instantaneous_rotors;
    }
  }
  return constants;
}

// Sample: the true state, and what the controller measures (plus noise and
// bias when the scenario asks, yaw wrapped to [-pi, pi]).
void Sample(const model::SimulationState& x, const SensorNoise& s, RandomStream& noise, double (&truth)[12],
            double (&measured)[12]) {
  model::EulerStateFromSimulation(x, truth);
  for (int i = 0; i < 12; ++i) measured[i] = truth[i];
  if (s.enabled) {
    for (int i = 0; i < 3; ++i) {
      measured[HL_X + i] += s.position_std_m * noise.Normal();
      measured[HL_VX + i] += s.velocity_std_m_s * noise.Normal();
      measured[HL_ROLL + i] += s.angle_bias_rad(i) + s.angle_std_rad * noise.Normal();
      measured[HL_P + i] += s.rate_bias_rad_s(i) + s.rate_std_rad_s * noise.Normal();
    }
    measured[HL_YAW] = std::remainder(measured[HL_YAW], 2 * std::numbers::pi);
  }
}

void Record(Trace& trace, double t, const double (&euler)[12], const std::array<double, 6>& sp) {
  std::array<double, 12> row;
  for (int i = 0; i < 12; ++i) row[i] = euler[i];
  trace.t.push_back(t);
  trace.state.push_back(row);
  trace.setpoint.push_back(sp);
}

// The disturbances acting at ts (torque in the body frame, force in the world frame).
void DisturbanceAt(const Scenario& scenario, double ts, Eigen::Vector3d& force, Eigen::Vector3d& torque) {
  force.setZero();
  torque.setZero();
  for (const Disturbance& d : scenario.disturbances) {
    if (ts + 1e-12 >= d.start_s && ts + 1e-12 < d.start_s + d.duration_s) {
      if (d.kind == Disturbance::Kind::kTorqueImpulse) torque += d.torque_body_n_m;
      else force += d.force_world_n;
    }
  }
}

// Tilt is acos(R33); compare R33 with cos(limit) each step and take the
// acos once at the end (acos is decreasing, so max tilt = acos(min R33)).
struct TiltWatch {
  double min_r33_allowed = 1, min_r33 = 1;
};

// Whether the state reached at te ends the run (simulation.h: crash and
// divergence); if so, says why and when in `result`.
bool Crashed(const Scenario& scenario, const model::SimulationState& x, const model::GroundContactStatus& contact,
             double te, TiltWatch& tilt_watch, RunResult& result) {
  const auto q = x.segment<4>(model::SimulationIndex::kQuaternion);
  const double r33 = std::clamp(1 - 2 * (q(1) * q(1) + q(2) * q(2)), -1.0, 1.0);
  tilt_watch.min_r33 = std::min(tilt_watch.min_r33, r33);  // NaN-safe: std::min keeps min_r33 on NaN
  if (!x.allFinite()) {
    result.diverged = true;
    result.divergence_reason = Describe("state not finite at %.3f s", te, 0, 0);
  } else if (r33 < tilt_watch.min_r33_allowed + 1e-9 && std::acos(r33) > scenario.crash.max_tilt_rad) {
    const double tilt = std::acos(r33);
    result.diverged = true;
    result.divergence_reason = Describe("tilt %.1f deg > %.1f deg at %.3f s", tilt * 180 / std::numbers::pi,
                                        scenario.crash.max_tilt_rad * 180 / std::numbers::pi, te);
  } else if (contact.touchdown && contact.impact_vertical_speed_m_s > scenario.crash.max_impact_speed_m_s) {
    result.diverged = true;
    result.divergence_reason = Describe("ground impact at %.2f m/s > %.2f m/s at %.3f s",
                                        contact.impact_vertical_speed_m_s, scenario.crash.max_impact_speed_m_s, te);
  } else if (x.segment<3>(model::SimulationIndex::kVelocity).squaredNorm() > 100.0 * 100.0) {
    result.diverged = true;
    result.divergence_reason = Describe("speed %.0f m/s > %.0f m/s at %.3f s",
                                        x.segment<3>(model::SimulationIndex::kVelocity).norm(), 100, te);
  }
  if (result.diverged) result.divergence_time_s = te;
  return result.diverged;
}

// One loop period from t: RK4 steps of h under the held speed command and
// the disturbances of each step; stops at a crash. Returns whether it crashed.
bool FlyPeriod(const Scenario& scenario, const model::SimulationConstants& constants,
               const model::RotorVector& speed_command, const StepPlan& plan, double t, TiltWatch& tilt_watch,
               model::SimulationState& x, RunResult& result) {
  Eigen::Vector3d force, torque;
  for (int s = 0; s < plan.substeps; ++s) {
    const double ts = t + s * plan.h;
    DisturbanceAt(scenario, ts, force, torque);
    const auto f = [&](double, const model::SimulationState& state) {
      return model::SimulationDerivative(constants, state, speed_command, force, torque);
    };
    x = Rk4Step(f, ts, x, plan.h);
    const model::GroundContactStatus contact = model::ProjectSimulationState(constants, speed_command, x);
    if (Crashed(scenario, x, contact, ts + plan.h, tilt_watch, result)) return true;
  }
  return false;
}

}  // namespace

void Simulate(const Scenario& scenario, const PlantSetup& plant, SilController& controller,
              const SimulationOptions& options, RunResult& result) {
  const int n = plant.vehicle.rotor_count();
  HOVERLAB_CHECK(controller.rotor_count() == n, "the controller drives every rotor of the plant");
  HOVERLAB_CHECK(n <= model::kMaxSimulationRotors,
                 "SimulationState holds at most kMaxSimulationRotors rotors");
  const StepPlan plan = PlanSteps(scenario, controller, options);
  const Effects& fx = scenario.effects;
  StartResult(plant, controller, plan, result);
  Trace& trace = result.trace;
  const EscModel esc(plant, fx);
  StartingPoint initial = StartingPointOf(scenario, plant);
  model::SimulationState& x = initial.x;

  RandomStream noise(fx.sensor_noise.seed, options.noise_stream);
  SetpointSchedule schedule(scenario);
  controller.Reset();

  CommandDelay delay(plan.delay_ticks, initial.command);
  std::vector<double> command(static_cast<std::size_t>(n)), applied(static_cast<std::size_t>(n));
  model::RotorVector speed_command(n);
  const model::SimulationConstants constants = ConstantsForStep(plant.vehicle, plan.h, options, result);

  TiltWatch tilt_watch{std::cos(scenario.crash.max_tilt_rad), 1};
  double truth[12], measured[12];
  for (long k = 0; k < plan.ticks; ++k) {
    const double t = static_cast<double>(k) * plan.period;
    Sample(x, fx.sensor_noise, noise, truth, measured);
    std::array<double, 6> setpoint = schedule.At(t);
    if (!scenario.position_hold) {
      setpoint[0] = measured[0];
      setpoint[1] = measured[1];
    }
    Record(trace, t, truth, setpoint);
    const uint32_t flags =
        controller.Step(measured, setpoint.data(), static_cast<uint32_t>(std::llround(t * 1e6)), command.data());
    result.flags_seen |= flags;
    if (flags & HL_FLAG_FAILSAFE) ++result.failsafe_ticks;
    if (flags & HL_FLAG_MIXER_LIMITS) ++result.mixer_limit_ticks;

    delay.Exchange(k, command, applied);
    if (fx.quantization.enabled) {
      const double steps = fx.quantization.steps;
      for (double& c : applied) c = std::round(std::clamp(c, 0.0, 1.0) * steps) / steps;
    }
    for (int i = 0; i < n; ++i) trace.motor.push_back(applied[i]);
    esc.SpeedCommands(applied, speed_command);
    if (FlyPeriod(scenario, constants, speed_command, plan, t, tilt_watch, x, result)) break;
  }
  result.max_tilt_rad = std::acos(tilt_watch.min_r33);
  if (!result.diverged || x.allFinite()) {
    const double t_end = result.diverged ? result.divergence_time_s
                                         : static_cast<double>(plan.ticks) * plan.period;
    model::EulerStateFromSimulation(x, truth);
    Record(trace, t_end, truth, trace.setpoint.empty() ? schedule.At(t_end) : trace.setpoint.back());
    for (int i = 0; i < n; ++i) trace.motor.push_back(applied[i]);
  }
}

}  // namespace hoverlab::validate
