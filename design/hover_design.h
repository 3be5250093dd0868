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
//   lqr      DLQR with integral action (LQI) on the flight loop itself:
//            the design state is [x_k; T; v_prev; xi] (kept states, rotor
//            thrust deviations, the previous command when the delay is one
//            sample, integrators xi[k+1] = xi[k] + dt (y[k] - y_ref)):
//              A_aug = [[F.A, 0], [dt Sel, I]], B_aug = [F.B; 0]
//            (F the discrete flight loop above), Q = Bryson on x_k and xi,
//            0 on T and v_prev (they are stable and reach the cost through
//            x_k), R by Bryson on the inputs. K_aug = [K, K_T, K_v, Ki]:
//              v[k] = u_trim - K e - K_T (T^[k] - T_hover)
//                     - K_v (v[k-1] - u_trim) - Ki xi[k].
//            The firmware does not measure T: it predicts it from its own
//            commands with the same ZOH of the lag,
//              T^_i[k+1] = a_i T^_i[k] + (1 - a_i) T_cmd,i[k-1],
//            a_i = exp(-dt / tau_i), T_cmd = allocation v. The analysis
//            breaks the loop at the plant input with that predictor inside
//            the controller (FlightLoopLqiController), which is what the
//            margins of a motor gain or phase error mean.
//   lqr (continuous) the same weights on the continuous kept states with
//            xi' = y - y_ref (no lag, no delay), analysed in continuous time
//            with the lag. Comparison only.
//
// Default rules (each recorded in the result and in gains.json):
//   loop rate 500 Hz; delay 1 sample; attitude omega_n = min(0.3 / tau,
//   2 pi f / 40) rad/s (tau the slowest motor time constant; the
//   dominant pair of a PD on 1/(J s^2) with a lag tau stays dominant up to
//   omega_n tau ~ 0.4 at zeta = 0.7), yaw and z omega_n half of it, zeta 0.7,
//   PID extra pole 0.4 omega_n, derivative filter min(10 omega_n, pi f / 4).
//   A default target whose design is unstable or not dominant is lowered by
//   factors of 0.85 (at most 12 times); a stated target is never changed.
//   LQR: integral outputs roll, pitch, yaw, z; the maxima of
//   docs/design-spec.md; inputs: input_fraction (0.5) of the hover headroom
//   of each virtual input. A default LQR whose margins on the flight loop
//   miss the floors (MarginFloors) gets R multiplied by sqrt(2) (at most 24
//   times) until they hold.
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

// Margin floors of the default LQR, loop at a time at every virtual input on the flight loop.
struct MarginFloors {
  double phase_margin_deg = 45;
  double gain_margin_db = 6;          // both sides where there is a lower one
  double disk_margin = 0.6;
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
  std::vector<std::string> design_state_names;  // kept states, predictor states, then "xi_<output>"
  // Predictor (discrete design only; empty for the continuous comparison):
  std::vector<std::string> predictor_state_names;  // "T_<rotor>"..., then "v_prev_<input>"...
  Eigen::MatrixXd K_rotor_thrust;     // 4 x N, on T^ - T_hover (virtual input per N)
  Eigen::MatrixXd K_previous_command; // 4 x 4 (4 x 0 without delay), on v[k-1] - u_trim
  Eigen::VectorXd rotor_thrust_trim;  // T_hover, N
  Eigen::VectorXd rotor_lag_decay;    // a_i = exp(-dt / tau_i)
  Eigen::MatrixXd Q, R;               // on the design states / inputs
  std::map<std::string, double> max_deviation, max_input, max_integral;
  double r_scale = 1;                 // default-rule factor applied to R
  RiccatiResult riccati;
  Eigen::VectorXcd design_eigenvalues;     // of A_aug - B_aug K_aug (the discrete design: flight loop)
  ClosedLoopAnalysis analysis;        // on the flight loop
};

// The state-feedback PD of "Investigations in the Control of a Four-Rotor Aerial Robot"
// (its eq. 3.20-3.22): u = -K x on the
// continuous 6-state attitude subsystem x = (roll, pitch, yaw, p, q, r),
// u = (tau_x, tau_y, tau_z), K by robust pole placement (Kautsky-Nichols-
// Van Dooren, design/place.h) at the PD's per-axis targets
// s = omega_n (-zeta +- j sqrt(1 - zeta^2)). Like the paper it ignores the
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
  StateSpace flight_loop;             // discrete plant: v command -> kept_states (LQR); states
                                      // [kept, T (flight_loop_lag_states), v_prev (4 x delay)]
  int flight_loop_lag_states = 0;
  StateSpace flight_loop_continuous;  // the same with lag, no delay, continuous
  StateSpace axes_flight_loop;        // discrete plant: v command -> axes_kept_states (PD/PID)
  PidAxesController pd, pid;
  AttitudePlacement pd_attitude_placement;  // that paper's PD, for comparison
  StateFeedbackController lqr;        // discrete, for the firmware
  StateFeedbackController lqr_continuous;  // comparison only
  MarginFloors lqr_margin_floors;     // what the default rule enforces
  std::string lqr_default_r_scale_reason;  // empty unless the default rule scaled R
  std::vector<std::string> warnings;
};

// Runs every design and analysis. Throws InputError for an inconsistent spec
// (e.g. an integral output not among the kept states, key named), and
// NumericalError when a controller cannot be made stable on the flight loop
// ("unstable_design", naming the controller and its spectral radius) or a
// solver fails.
HoverDesign DesignHoverControllers(const model::Airframe& airframe, const DesignSpec& spec);

// The firmware's LQR as a discrete system from the kept states to the virtual inputs:
// predictor states [T^, v_prev] driven by its own output, then the integrators,
//   p[k+1] = Ap p + Bp v,  xi[k+1] = xi + dt Sel x_k,  v = -K x_k - [K_T K_v] p - Ki xi
// (Ap, Bp: the flight loop's predictor blocks), in deviations from the trim.
StateSpace FlightLoopLqiController(const HoverDesign& design, const StateFeedbackController& lqr);

// The per-axis controller of `design` (its pid, or pd when every ki is 0) with the
// given gains (axes in the order of design.pid.axes: roll, pitch, yaw, z),
// analysed on the PD/PID flight loop exactly as gains.json's pid (the loop broken
// at each virtual input, the others closed). For tuned gains.
PidAxesController PidAxesWithGains(const HoverDesign& design, const std::vector<AxisGains>& gains);

// The DLQR/LQI on design's flight loop with the Bryson maxima of `spec`'s
// [lqr] tables (every kept state, integral output and input must be given
// there, or the defaults apply), R unscaled, analysed on the flight loop; the
// same computation as design.lqr with other weights. `airframe` is the one
// `design` was made from.
// analyse = false skips the (costly) margin analysis: `analysis` is then empty.
StateFeedbackController DesignFlightLoopLqr(const HoverDesign& design, const model::Airframe& airframe,
                                            const DesignSpec& spec, bool analyse = true);

// The flight loop of `nominal` (same kept states, loop rate and delay) for a
// perturbed vehicle: `perturbed` linearised at its own hover, its rotors' own
// lags, and every virtual input applied with the gain input_gain (a thrust
// coefficient error: the firmware keeps the nominal thrust curve), B scaled.
// A plant sample for the LQR tuning (design/tune_lqr.h).
StateSpace PerturbedFlightLoop(const HoverDesign& nominal, const model::Airframe& perturbed, double input_gain);

// Empty when `analysis` is stable and every channel meets the floors; otherwise a sentence
// naming the first channel and margin that does not.
std::string MarginShortfall(const ClosedLoopAnalysis& analysis, const MarginFloors& floors);

}  // namespace hoverlab::design
