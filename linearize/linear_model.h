// Linear models about hover: continuous (A, B) from the nonlinear dynamics
// by automatic differentiation, and their zero-order-hold discretisation.
//
// State order (docs/architecture.md): x y z vx vy vz roll pitch yaw p q r, then
// w1..wN with motor dynamics. Inputs: virtual (thrust tau_x tau_y tau_z),
// rotor (T1..TN) or command (normalised motor commands; needs motors).
//
// The nonlinear model is model::EulerDerivative (model/dynamics.h) at the
// hover trim of linearize/trim.h: position 0, level, yaw 0, at rest. The
// rotor speed command w_cmd is a function of the chosen input u:
//   virtual:  T = T_trim + A_mix (u - v_trim),  w_cmd,i = sqrt(T_i / k_T,i)
//             (A_mix = model::MixerFromGeometry(airframe).allocation)
//   rotor:    w_cmd,i = sqrt(u_i / k_T,i)
//   command:  w_cmd,i = ThrottleMap::SpeedAt(u_i), differentiated as the
//             slope of the table segment holding the trim command (the
//             segment to the right at a knot, the last one at the top end)
// and A = df/dx, B = df/du at (x_trim, u_trim), computed exactly by
// forward-mode AutoDiff (Eigen AutoDiffScalar over the whole chain).
// Without motors the rotors are instantaneous (w = w_cmd); with motors the
// rotor speeds are states with w_dot = (w_cmd - w) / tau.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "linearize/trim.h"
#include "model/airframe.h"

namespace hoverlab::linearize {

enum class InputKind { kVirtual, kRotor, kCommand };

struct LinearizeOptions {
  bool motors = false;            // add rotor speeds to the state
  InputKind input = InputKind::kVirtual;
};

struct DiscreteModel {
  double dt = 0;
  Eigen::MatrixXd A, B;
};

struct LinearModel {
  std::vector<std::string> state_names, input_names;
  Eigen::MatrixXd A, B;           // continuous time, about the trim
  Eigen::VectorXd x_trim, u_trim; // in the chosen state and input coordinates
  HoverTrim trim;
};

// "virtual", "rotor", "command" -> InputKind; throws InputError (key
// "--input") for anything else.
InputKind ParseInputKind(const std::string& name);

// Throws InputError for an invalid combination: command input without motors
// (key "--input"), command input without a throttle map (key
// "throttle_map"), motors with a rotor whose time constant is not positive
// (key "rotors[i].time_constant_s"). Throws NumericalError from
// SolveHoverTrim when hover is infeasible, and InputError from the mixer
// when the rotors are singular.
LinearModel Linearize(const model::Airframe& airframe, const LinearizeOptions& options = {});

// The same model, differentiated by central differences with step
// h_j = relative_step * max(1, |z_j|) per variable z = (x, u). For tests:
// an independent check on the AutoDiff Jacobians (truncation error O(h^2)).
LinearModel LinearizeByCentralDifferences(const model::Airframe& airframe,
                                          const LinearizeOptions& options = {},
                                          double relative_step = 1e-6);

// Zero-order hold at sample time dt via the matrix exponential of the block
// matrix [[A, B], [0, 0]] * dt (Van Loan, "Computing integrals involving the
// matrix exponential", IEEE TAC 1978):
//   expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]],
//   Ad = e^{A dt},  Bd = int_0^dt e^{A s} ds B.
// Eigen's MatrixExponential (scaling and squaring, Pade), O((n+m)^3).
// Requires A square and B with as many rows (InternalError); throws NumericalError
// ("dt_not_positive", "dt") for dt <= 0 or not finite, and ("not_finite",
// "A" or "B") for NaN/Inf entries.
DiscreteModel DiscretizeZoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double dt);

// A discrete model whose input reaches the plant d >= 1 samples after it is
// computed (computation and output delay), made delay-free by extending the
// state with the d inputs still in flight:
//   xi_k = [x_k; u_{k-d}; u_{k-d+1}; ...; u_{k-1}]       (n + d m states)
//   x_{k+1}       = Ad x_k + Bd u_{k-d}
//   u_{k-j+1}     = u_{k-j+1}      (shift register, j = d .. 2)
//   newest entry  = u_k            (the controller's output this sample)
// i.e. A_aug = [[Ad, Bd, 0 .. 0], [0, 0, I, .. 0], .., [0, .. , 0, I],
// [0 .. 0]], B_aug = [0; ..; 0; I]. For d = 1: [[Ad, Bd], [0, 0]], [0; I].
// The extra states are named "<input>[k-j]" (j = d .. 1). A controller
// designed on (A_aug, B_aug) feeds back its own past outputs, which the
// firmware holds anyway. Throws NumericalError ("delay_not_positive",
// "delay_samples") for d < 1; InternalError unless the name lists match the
// sizes.
struct DelayedDiscreteModel {
  double dt = 0;
  int delay_samples = 0;
  Eigen::MatrixXd A, B;
  std::vector<std::string> state_names, input_names;
};
DelayedDiscreteModel AugmentInputDelay(const DiscreteModel& plant, int delay_samples,
                                       const std::vector<std::string>& state_names,
                                       const std::vector<std::string>& input_names);

}  // namespace hoverlab::linearize
