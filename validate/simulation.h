// Closed-loop nonlinear simulation: the plant of model/dynamics.h (6-DOF
// rigid body, quaternion attitude, first-order motor lag, gyroscopic and
// rotor-inertia torques, ground contact) flown by the firmware core through
// its host library (SilController).
//
// Timing. The controller runs at the gains file's loop rate, period T. At
// tick k (t_k = k T) it samples the state (plus noise and bias), and its
// motor commands reach the ESCs at tick k + 1 + d: one sample of
// computation delay always, d extra samples of output delay when the
// scenario asks (d = round(delay_s / T)). Between ticks the commands are
// held (zero-order hold). The plant is integrated by fixed-step RK4
// (validate/rk4.h) with step h = T / n, n = ceil(T / max_step_s) (1 ms at
// most by default: n = 2 at 500 Hz, 1 at 1 kHz); commands and disturbances
// change only on step boundaries, so RK4 never integrates across a jump.
// tests/validate/simulation_test.cpp shows that halving h changes the
// recovery-45deg attitude by less than 1e-6 rad.
//
// Command -> rotor speed: commands (quantised when the scenario says) go
// through the wiring (swap or motor order, failed motor, reversed spin), then either through an
// ideal ESC (the exact inverse of the firmware's thrust curve, with the
// design model's k_T) or the airframe's throttle map with its dead band and
// a per-motor speed scale; the motor lag then follows the commanded speed.
//
// Stiff motors. RK4 on the motor lag w' = (w_cmd - w) / tau is stable only
// for h / tau < 2.79 and inaccurate well before; a motor whose time constant
// is below instantaneous_motor_ratio * h (default h / 2) is flown as
// instantaneous (rotor speed = commanded speed, model/dynamics.h tau = 0):
// it reaches 86 % of a step within one such step anyway. RunResult counts
// those rotors, and the validation notes and the report say so.
//
// Crash and divergence end a run: tilt (angle between body z and world z)
// above crash.max_tilt_rad, a touchdown faster than
// crash.max_impact_speed_m_s, a non-finite state, or speed above 100 m/s.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "model/airframe.h"
#include "model/dynamics.h"
#include "validate/scenario.h"
#include "validate/sil_controller.h"

namespace hoverlab::validate {

// What the simulated vehicle is, beyond the design model: the airframe's
// parameters with the scenario's parameter error and wiring faults applied,
// or a Monte Carlo draw.
struct PlantSetup {
  model::VehicleParameters vehicle;      // the true vehicle
  model::ThrottleMap throttle_map;       // its real command -> speed map
  std::vector<double> design_thrust_coefficient;  // what the firmware's thrust curve assumes
  std::vector<std::vector<double>> curve_thrust_n, curve_command;  // the firmware's thrust curve
  std::vector<double> hover_thrust_share;  // allocation[i][0]: rotor i's share of the collective
  // Per command slot: the firmware's trim (hover) command, its thrust curve at
  // hover_thrust_share[i] times the design hover thrust. The nominal vehicle
  // with the ideal ESC hovers at it; another vehicle needs another level.
  std::vector<double> trim_command;
  std::vector<int> command_to_rotor;       // wiring: the rotor command i drives; empty = identity
  std::vector<bool> failed;                // per rotor: gives no thrust (failed_motor); empty = none
};

// Builds the plant for `scenario` from the airframe and the gains file,
// applying effects.parameter_error and effects.motor_wiring. Throws
// InputError when the wiring does not fit the rotor count
// (CheckScenarioForRotorCount).
PlantSetup MakePlant(const model::Airframe& airframe, const codegen::GainsFile& gains,
                     const Scenario& scenario);

struct SimulationOptions {
  int substeps = 0;                 // RK4 steps per loop period; 0 = from scenario.max_step_s
  double extra_delay_s = 0;         // added to the scenario's output delay (Monte Carlo)
  uint64_t noise_stream = 0;        // mixed into the noise seed (Monte Carlo run index)
  // A motor with tau < this times the RK4 step is flown as instantaneous.
  double instantaneous_motor_ratio = 0.5;
};

// Time histories at the loop rate (one sample per tick, t = k T).
struct Trace {
  std::vector<double> t;
  std::vector<std::array<double, 12>> state;      // true state, docs/architecture.md order
  std::vector<std::array<double, 6>> setpoint;    // x y z roll pitch yaw
  std::vector<double> motor;        // commands reaching the ESCs, rotor_count per tick
  std::vector<double> trim_command; // PlantSetup::trim_command (rotor_count, or empty)
  int rotor_count = 0;
};

struct RunResult {
  std::string controller;
  Trace trace;
  bool diverged = false;
  std::string divergence_reason;    // "tilt 93.1 deg > 90.0 deg at 0.412 s", ...
  double divergence_time_s = 0;
  double max_tilt_rad = 0;
  double loop_period_s = 0;
  int substeps = 0;
  int delay_ticks = 0;              // total: 1 computation + output delay
  uint32_t flags_seen = 0;          // OR of the firmware's HL_FLAG_* over the run
  long failsafe_ticks = 0;          // ticks the firmware answered with its failsafe value
  long mixer_limit_ticks = 0;       // ticks with a mixer limit flag (desaturation active)
  int instantaneous_rotors = 0;     // motors flown without lag (tau below the stiff limit)
  double shortest_time_constant_s = 0;  // of those rotors (0 when none)
};

// Flies `scenario` with `controller` (Reset first). The controller is
// stateful: each run needs its own (copies are cheap).
RunResult Simulate(const Scenario& scenario, const PlantSetup& plant, SilController& controller,
                   const SimulationOptions& options = {});

// The same run written into `result`, reusing the capacity of its trace
// buffers (a Monte Carlo worker keeps one RunResult per controller, so a
// run allocates nothing once the buffers have grown).
void Simulate(const Scenario& scenario, const PlantSetup& plant, SilController& controller,
              const SimulationOptions& options, RunResult& result);

}  // namespace hoverlab::validate
