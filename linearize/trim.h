// Hover trim: the rotor speeds that hold the vehicle still, level, at yaw 0.
//
// Solves f(w) = 0 for the rotor speeds w (rad/s), where f stacks the net
// vertical force and the three body torques about the centre of mass
// (thrust k_T w^2, reaction torque -spin k_Q w^2, moment arms r_i - r_cm),
// by Newton's method with a least-norm step for N != 4 rotors. Works for an
// off-centre centre of mass and unequal rotors.
#pragma once

#include <Eigen/Dense>
#include <string>

#include "model/airframe.h"

namespace hoverlab::linearize {

struct TrimOptions {
  double tolerance_n = 1e-12;   // residual force/torque norm to stop at
  int max_iterations = 50;
};

struct HoverTrim {
  Eigen::VectorXd rotor_speed_rad_s;  // N
  Eigen::VectorXd rotor_thrust_n;     // N
  Eigen::VectorXd throttle;           // N, normalised motor command in [0, 1]
                                      // (ThrottleMap::CommandFor); empty when the
                                      // airframe has no throttle map
  Eigen::Vector4d virtual_input;      // [m g, 0, 0, 0] up to the residual
  double thrust_to_weight = 0;        // all rotors at full speed / weight; full speed is
                                      // min(speed_max, top of the throttle map)
                                      // (model/rotor_authority.h)
  double residual_n = 0;              // final ||f||
  int iterations = 0;
};

// Throws NumericalError("hover_infeasible", ...) naming the rotor and the
// required versus available speed when a rotor would have to exceed its
// speed range or the throttle map, and ("trim_not_converged") when Newton
// does not reach the tolerance within max_iterations.
HoverTrim SolveHoverTrim(const model::Airframe& airframe, const TrimOptions& options = {});

}  // namespace hoverlab::linearize
