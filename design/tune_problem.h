// The structured-gain tuning problem: per-axis PD/PID gains of the firmware's
// pid_axes controller, scored by the LQ cost of the closed loop over a set of
// plant samples, with exact first derivatives. The optimiser (tune.h) drives
// it; this header is the model and its derivatives, without Ipopt.
//
// Closed loop of one axis and one plant sample (discrete, period dt):
//   plant       x[k+1] = Ad x[k] + Bd u[k],  x = [y, w, (a), (u_prev)]
//               y = x(0) the measured state, w = x(1) its rate; a the motor
//               lag state, u_prev the one-sample computation delay (both
//               folded into (Ad, Bd) by the builder, tune_model.h)
//   controller  (firmware/float_core.cpp, PidVirtualInputs; docs/gains-format.md)
//               e[k]      = r - y[k]
//               d[k]      = (1 - alpha) d_prev[k] + alpha w[k],  alpha = 1 - exp(-w_f dt)
//               u[k]      = kp e[k] + ki xi[k] - kd d[k]
//               xi[k+1]   = xi[k] + dt e[k]          (firmware: I = ki xi)
//               d_prev[k+1] = d[k]
//               (no filter: alpha = 1 and no d_prev state; PD: no xi state)
//   loop state  z = [x, (xi), (d_prev)],  u = F(theta) z + kp r,
//               z[k+1] = A_cl z[k] + ..., A_cl = A0(alpha) + B0 F(theta).
//   The filter starts at the measurement (firmware: d = rate on the first
//   step), so d_prev[0] = w[0]; xi[0] = 0.
//
// Cost (per axis and sample) with the Bryson weights of the LQR design:
//   J = sum_k z'Qz z + u'R u = trace(P Sigma0),  P = A_cl' P A_cl + Qz + F'RF,
//   Qz = diag(1/y_max^2, 1/w_max^2, 1/xi_max^2) on (y, w, xi), R = 1/u_max^2,
//   Sigma0 = E diag(y0^2, w0^2) E' (E copies w0 into d_prev).
// Lower bound: J_LQR = trace(X Sigma0_s) with X the DARE solution on the
// plant augmented by the integrator only, s = [x, (xi)], same Q and R: the
// unstructured state feedback minimises the same cost over every causal
// controller, so J / J_LQR >= 1 and says what the PID structure costs.
//
// Gradient (adjoint Lyapunov): with L = A_cl L A_cl' + Sigma0,
//   dJ/dtheta_i = <2 P A_cl L, dA0/dtheta_i> + <B0'(2 P A_cl L) + 2 R F L, dF/dtheta_i>
// (<X, Y> = sum X_ij Y_ij); two Lyapunov solves per axis and sample.
//
// Constraints (each switchable in the spec, tune_spec.h):
//   decay        rho(A_cl) <= radius for every sample and axis, by a smooth
//                surrogate: X_r = (A_cl/r)' X_r (A_cl/r) + I has a finite solution
//                iff rho(A_cl) < r, and trace(X_r) >= 1/(1 - (rho/r)^2), so
//                g = ln trace(X_r) - ln(trace_bound) <= 0 implies
//                rho <= r sqrt(1 - 1/trace_bound) < r (default bound 1e10: in effect a
//                barrier at rho = r; a tighter bound is scale dependent, trace(X_r)
//                carrying the units of the states). It is smooth wherever it is
//                defined (the largest |eigenvalue| is not: it kinks where modes swap
//                dominance or a complex pair splits, and Ipopt stalled on it at
//                optima with several modes on the circle). It is conservative by the
//                eigenvector conditioning of A_cl; the report gives rho itself.
//                Gradient: the adjoint formula with Sigma0 = I.
//   peak command for each manoeuvre (step of one axis' reference) and sample, the
//                linear closed loop is simulated over the horizon from rest; the
//                rotor commands c_i[k] = curve(T_i[k]), T = allocation (v_trim + u e_axis),
//                are aggregated by Kreisselmeier-Steinhauser,
//                KS(c) = max c + ln(sum exp(rho (c - max c))) / rho  >= max c,
//                so KS <= command_max guarantees the true peak; likewise -KS(-c) >= command_min.
//                Forward sensitivities dz[k+1] = A_cl dz[k] + dA_cl z[k] + B0 dkp r.
//   disk margin  for every sample and axis, the loop broken at the plant input
//                (the axis' virtual input), L(z) = K(z) P(z), u = -K(z) [y; w]:
//                  K_y(z) = kp + ki dt / (z - 1),  K_w(z) = kd alpha z / (z - 1 + alpha),
//                  P(z) = [y; w] rows of (zI - Ad)^-1 Bd,   z = exp(j w dt),
//                the firmware's PID exactly (the loop of AnalyzeClosedLoop, analysis.h,
//                on this axis plant). The balanced disk margin is
//                alpha = 2 / sup_w |S - T|, S - T = (1 - L)/(1 + L) (the closed loop
//                stable; the cost already demands it). On a grid w_k (log-spaced,
//                omega_min .. pi/dt) with f_k = ln|1 - L_k| - ln|1 + L_k|,
//                  g = 2 exp(-KS(f)) >= alpha_floor,  KS(f) = max f + ln(sum exp(rho (f - max f))) / rho,
//                KS >= max f, so g <= 2 / max_k |S - T| (w_k): the floor holds on the grid; between
//                grid points the exact margin (ComputeLoopMargins) is checked afterwards.
//                Gradient exact: df_k = -Re(dL_k 2 / (1 - L_k^2)), dL/dkp = P_y,
//                dL/dki = dt/(z-1) P_y, dL/dkd = alpha z/(z-1+alpha) P_w,
//                dL/dw_f = kd z (z-1)/(z-1+alpha)^2 dt exp(-w_f dt) P_w.
#pragma once

#include <Eigen/Dense>
#include <complex>
#include <optional>
#include <string>
#include <vector>

#include "design/lyapunov.h"
#include "design/tune_spec.h"

namespace hoverlab::design {

struct PidAxisGains {
  double kp = 0, ki = 0, kd = 0;
  double derivative_filter_rad_s = 0;  // 0 = no filter (alpha = 1)
};

// Rotor thrust (N) -> normalised motor command, the firmware's thrust curve:
// command = throttle^-1(sqrt(T / k_T)), with the throttle table piecewise
// linear in speed. Unlike the firmware it is not clamped: beyond the table it
// continues with the end slopes (and below a 5 %-speed knee with the tangent
// of the square root), so a demand beyond [0, 1] is seen and has a gradient.
struct RotorCommandMap {
  double thrust_coefficient = 0;       // nominal k_T (the firmware's curve)
  std::vector<double> speed_rad_s, command;
  double Eval(double thrust_n, double* derivative) const;
};

struct TuneAxisSample {
  Eigen::MatrixXd Ad, Bd;              // plant with hold, lag and delay, input u
};

struct TuneAxis {
  std::string name;                    // roll, pitch, yaw, z
  int output_index = 0;                // virtual input: 0 thrust, 1 tau_x, 2 tau_y, 3 tau_z
  GainBounds bounds;
  double q_measured = 0, q_rate = 0, q_integral = 0, r_output = 0;  // Bryson weights
  double initial_measured = 0, initial_rate = 0;
  double max_output = 0;               // authority used for R and output_limit
  double inertia = 0;                  // nominal J (kg*m^2 or kg), for the warm start rule
  PidAxisGains warm_start;
  std::vector<TuneAxisSample> samples; // one per plant sample
};

struct TuneManeuver {
  std::string name;
  int axis = 0;                        // index into TuneProblemData::axes
  double step = 0;
  int horizon_steps = 0;
};

struct TuneSampleInfo {
  std::string label;                   // "nominal", "m+ I- kT+ tau-", ...
  double mass_kg = 0, inertia_scale = 1, thrust_gain = 1, motor_time_constant_s = 0;
  Eigen::VectorXd trim_thrust_n;       // desired per-rotor thrust at hover (firmware view)
};

struct TuneProblemData {
  double dt = 0;
  bool integral = true;
  bool filter = true;                  // derivative filter state present
  bool tune_filter = false;
  std::vector<TuneAxis> axes;
  std::vector<TuneSampleInfo> samples;
  bool worst_case = false;             // aggregate = worst
  // constraints
  bool decay_enabled = false;
  double decay_radius = 1;
  double decay_trace_bound = 1e10;     // surrogate: trace(X_r) <= this
  bool peak_enabled = false;
  double command_min = 0, command_max = 1, ks_sharpness = 1000;
  std::vector<TuneManeuver> maneuvers;
  bool margins_enabled = false;
  double margin_min_disk = 0, margin_min_gain_db = 0, margin_min_phase_deg = 0;  // the spec's floors
  double margin_floor = 0;             // balanced disk margin required (DiskMarginForFloors)
  std::string margin_floor_key;        // the spec floor that sets it, for messages
  std::vector<double> margin_grid_rad_s;
  double margin_ks_sharpness = 1000;
  Eigen::MatrixXd allocation;          // N x 4
  std::vector<RotorCommandMap> command_maps;  // N
  LyapunovMethod lyapunov_method = LyapunovMethod::kAuto;
};

struct TuneConstraintInfo {
  std::string name;                    // "decay_radius[roll, nominal]", ...
  double lower = 0, upper = 0;         // -/+ infinity where one-sided
};

struct TuneEvaluation {
  bool stable = false;                 // every closed loop Schur stable (cost finite)
  std::string unstable_loop;           // first one that is not
  Eigen::VectorXd sample_cost;         // J_s, summed over axes
  Eigen::MatrixXd sample_cost_gradient;  // S x n_theta
  Eigen::VectorXd constraints;         // in constraint_info() order
  Eigen::MatrixXd constraint_jacobian; // n_g x n_theta
  // Per constraint row: decay -> rho(A_cl); peak -> the true max / min command;
  // disk margin -> 2 / max_k |S - T|(w_k) (the quantity the smooth constraint bounds).
  Eigen::VectorXd unaggregated;
  double max_lyapunov_residual = 0;
};

class TuneProblem {
 public:
  explicit TuneProblem(TuneProblemData data);

  const TuneProblemData& data() const { return data_; }
  int variable_count() const { return static_cast<int>(names_.size()); }
  const std::vector<std::string>& variable_names() const { return names_; }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  const std::vector<TuneConstraintInfo>& constraint_info() const { return constraints_; }

  // theta <-> per-axis gains (fixed filter and ki = 0 for PD filled in).
  Eigen::VectorXd Pack(const std::vector<PidAxisGains>& gains) const;
  std::vector<PidAxisGains> Unpack(const Eigen::VectorXd& theta) const;

  // J_LQR per sample (summed over axes); computed once, by DiscreteRiccati.
  const Eigen::VectorXd& lqr_sample_cost() const { return lqr_cost_; }

  TuneEvaluation Evaluate(const Eigen::VectorXd& theta, bool gradients) const;

  // The closed-loop matrix of one axis and sample (for eigenvalue reports).
  Eigen::MatrixXd ClosedLoop(const Eigen::VectorXd& theta, int axis, int sample) const;

  // The loop L(e^{jw dt}) = K P of one axis and sample broken at its virtual
  // input (see the disk margin constraint above), for ComputeLoopMargins.
  std::complex<double> LoopAt(const Eigen::VectorXd& theta, int axis, int sample,
                              double omega_rad_s) const;

 private:
  struct AxisLayout {
    int first_var = 0, kp = -1, ki = -1, kd = -1, wf = -1;
  };
  struct Loop;  // closed-loop matrices and their derivatives
  Loop BuildLoop(const Eigen::VectorXd& theta, int axis, int sample) const;
  // [P_y; P_w] of one axis and sample at omega (2 x 1).
  Eigen::Vector2cd PlantResponse(int axis, int sample, double omega_rad_s) const;

  // The parts of Evaluate, over the loops of every sample and axis (sample
  // major): the cost and its adjoint gradient, then one constraint family
  // each, filling rows from `row` on and returning the next free row.
  const Loop& LoopOf(const std::vector<Loop>& loops, int axis, int sample) const;
  void AddCost(const std::vector<Loop>& loops, bool gradients, TuneEvaluation& ev) const;
  int AddDecayRows(const std::vector<Loop>& loops, bool gradients, int row, TuneEvaluation& ev) const;
  int AddPeakCommandRows(const std::vector<Loop>& loops, bool gradients, int row, TuneEvaluation& ev) const;
  int AddMarginRows(const Eigen::VectorXd& theta, bool gradients, int row, TuneEvaluation& ev) const;
  // Rotor commands of one maneuver on one loop, step by step over its
  // horizon (H N entries, rotor fastest), and their gradient (H N x the
  // loop's variables, empty without gradients).
  struct CommandTrajectory {
    Eigen::VectorXd command;
    Eigen::MatrixXd gradient;
  };
  CommandTrajectory SimulateCommands(const Loop& loop, const TuneManeuver& maneuver, int sample,
                                     bool gradients) const;

  TuneProblemData data_;
  std::vector<std::string> names_;
  std::vector<AxisLayout> layout_;
  Eigen::VectorXd lower_, upper_;
  std::vector<TuneConstraintInfo> constraints_;
  Eigen::VectorXd lqr_cost_;
  // Plant responses on the margin grid, [axis][sample]: 2 x grid points.
  std::vector<std::vector<Eigen::MatrixXcd>> margin_plant_;
};

}  // namespace hoverlab::design
