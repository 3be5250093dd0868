// The whole `hoverlab design` computation: from an airframe and a design spec
// to the per-axis PD and PID, the discrete LQR with integral action (LQI) and
// the continuous LQR for comparison, each analysed on the loop the firmware
// really closes.
//
// Flight-loop model (what every controller is analysed on). The hover
// linearisation (linearize/linear_model.h, virtual inputs) restricted to the
// states the controller uses (attitude + altitude: z vz roll pitch yaw p q r;
// full hover: all 12 — the dropped x y vx vy do not feed back into the kept
// states at hover, which is checked), extended with one first-order thrust
// lag per rotor, T_i' = (T_cmd,i - T_i) / tau_i with T_cmd = allocation v
// and v = effectiveness T, discretised by zero-order hold at the loop rate,
// and delayed by computation_delay_samples (default 1: the command computed
// from the samples of step k reaches the motors at step k+1). Measurements
// are the kept states, exactly.
//
// Controllers (signs of docs/gains-format.md):
//   pd, pid  per axis, SynthesizeAxis (design/pid_synthesis.h) on the
//            decoupled axis plant J = 1 / (B_axis) from the linearisation,
//            tau = the slowest rotor's time constant.
//   lqr      DLQR on the ZOH model of the kept states augmented with the
//            integrators xi[k+1] = xi[k] + dt (y - y_ref):
//              A_aug = [[Ad, 0], [dt C_y, I]], B_aug = [Bd; 0],
//            Q, R by Bryson's rule (design/bryson.h); K_aug = [K, Ki],
//            v = u_trim - K e - Ki xi. The design model leaves out the lag
//            and the delay (the firmware state has no motor speeds); the
//            analysis puts them back.
//   lqr (continuous) the same weights on the continuous model with
//            xi' = y - y_ref, analysed in continuous time with the lag.
//
// Default rules (each recorded in the result and in gains.json):
//   loop rate 500 Hz; delay 1 sample; attitude omega_n = min(0.3 / tau,
//   2 pi f / 40) rad/s (tau the slowest motor time constant; the
//   dominant pair of a PD on 1/(J s^2) with a lag tau stays dominant up to
//   omega_n tau ~ 0.4 at zeta = 0.7), yaw and z omega_n half of it, zeta 0.7,
//   PID extra pole 0.4 omega_n, derivative filter min(10 omega_n, pi f / 4).
//   A default target whose design is unstable or not dominant is lowered by
//   factors of 0.85 (at most 12 times); a stated target is never changed.
//   LQR maximum deviations: roll, pitch 0.2 rad; yaw 0.3 rad; p, q, r 2 rad/s;
//   z 0.2 m; vz 0.5 m/s; x, y 1 m; vx, vy 1 m/s; integral maxima 0.2 m*s (z),
//   0.3 rad*s (yaw), 0.5 m*s (x, y); inputs: input_fraction (0.5) of the
//   hover headroom of each virtual input. Because the DLQR's model leaves out
//   the lag and the delay, a default LQR is made gentler (R doubled, at most
//   12 times) until it is stable on the flight loop with a symmetric disk
//   margin of at least 0.5 (+-4.4 dB, +-28 deg) at every virtual input.
#pragma once

#include <Eigen/Dense>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "design/analysis.h"
#include "design/design_spec.h"
#include "design/pid_synthesis.h"
#include "design/place.h"
#include "design/riccati.h"
#include "design/state_space.h"
#include "linearize/linear_model.h"
#include "model/airframe.h"
#include "model/mixer.h"

namespace hoverlab::design {

struct AxisResult {
  std::string axis;                   // "roll", "pitch", "yaw", "z"
  std::string measured, rate, output; // state names, virtual input name
  AxisPlant plant;
  AxisTargets targets;                // as used
  bool targets_from_defaults = false;
  int default_backoff_steps = 0;      // times a default omega_n was lowered
  AxisDesign design;
  double output_limit = 0;            // |u| bound, N or N*m (hover headroom)
  double integrator_limit = 0;        // |ki xi| bound, units of the output
};

struct PidAxesController {
  std::vector<AxisResult> axes;
  bool tilt_compensation = true;
  ClosedLoopAnalysis analysis;        // on the flight loop
};

struct StateFeedbackController {
  std::string method;                 // "dlqr+lqi" or "lqr+lqi (continuous)"
  std::vector<std::string> state_names;    // the 12 states
  std::vector<std::string> input_names;    // the 4 virtual inputs
  Eigen::VectorXd u_trim;             // 4
  Eigen::MatrixXd K;                  // 4 x 12, zero columns for states left out
  std::vector<std::string> integral_outputs;
  Eigen::MatrixXd Ki;                 // 4 x integral_outputs.size()
  std::vector<double> integrator_limit;   // |xi_j| bound
  std::vector<std::string> design_state_names;  // kept states, then "xi_<output>"
  Eigen::MatrixXd Q, R;               // on the design states / inputs
  std::map<std::string, double> max_deviation, max_input, max_integral;
  double r_scale = 1;                 // default-rule backoff factor applied to R
  RiccatiResult riccati;
  Eigen::VectorXcd design_eigenvalues;     // of the design model (no lag, no delay)
  ClosedLoopAnalysis analysis;        // on the flight loop
};

// Seed 001's state-feedback PD (its eq. 3.20-3.22): u = -K x on the
// continuous 6-state attitude subsystem x = (roll, pitch, yaw, p, q, r),
// u = (tau_x, tau_y, tau_z), K by robust pole placement (Kautsky-Nichols-
// Van Dooren, design/place.h) at the PD's per-axis targets
// s = omega_n (-zeta +- j sqrt(1 - zeta^2)). Like the seed it ignores the
// motor lag and the computation delay; the analysis puts them back (with the
// PD's altitude axis closing z), which shows what that omission costs. On a
// decoupled vehicle K is block diagonal with kp = J omega_n^2, kd = 2 zeta
// omega_n J per axis; `coupling` measures how far it is from that.
struct AttitudePlacement {
  std::vector<std::string> state_names;   // roll pitch yaw p q r
  std::vector<std::string> input_names;   // tau_x tau_y tau_z
  Eigen::VectorXcd requested_poles;       // continuous, rad/s
  PlacementResult placement;              // K 3 x 6
  double coupling = 0;                    // max |off-axis K entry| / max |K entry|
  ClosedLoopAnalysis analysis;            // on the PD/PID flight loop (lag, delay)
};

struct HoverDesign {
  std::string airframe_name, airframe_file, airframe_sha256;
  double loop_rate_hz = 0, dt = 0;
  int computation_delay_samples = 1;
  std::string lqr_loops;              // "attitude_altitude" or "full_hover"
  std::vector<std::string> kept_states;       // of the LQR's loop
  std::vector<std::string> axes_kept_states;  // of the PD/PID loop (attitude + altitude)
  linearize::LinearModel linear;
  model::Mixer mixer;
  Eigen::VectorXd rotor_thrust_min_n, rotor_thrust_max_n, motor_time_constant_s;
  Eigen::Vector4d virtual_headroom;   // symmetric |v_j - v_trim,j| the rotors allow at hover
  StateSpace flight_loop;             // discrete plant: v command -> kept_states (LQR)
  StateSpace flight_loop_continuous;  // the same with lag, no delay, continuous
  StateSpace axes_flight_loop;        // discrete plant: v command -> axes_kept_states (PD/PID)
  PidAxesController pd, pid;
  AttitudePlacement pd_attitude_placement;  // seed 001's PD, for comparison
  StateFeedbackController lqr;        // discrete, for the firmware
  StateFeedbackController lqr_continuous;  // comparison only
  std::string lqr_default_r_scale_reason;  // empty unless the default backoff acted
  std::vector<std::string> warnings;
};

// Runs every design and analysis. Throws InputError for an inconsistent spec
// (e.g. an integral output not among the kept states, key named), and
// NumericalError when a controller cannot be made stable on the flight loop
// ("unstable_design", naming the controller and its spectral radius) or a
// solver fails.
HoverDesign DesignHoverControllers(const model::Airframe& airframe, const DesignSpec& spec);

}  // namespace hoverlab::design
