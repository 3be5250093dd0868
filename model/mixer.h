// The mixer from rotor geometry ("My Quadcopter", eq. 25-29, generalised to N
// rotors).
//
// Virtual inputs v = [thrust, tau_x, tau_y, tau_z] (N, N*m) and rotor thrusts
// T = [T1..TN] (N) are related by v = E T with, for rotor i at r_i - r_cm:
//   E(0,i) = 1,  E(1,i) = (y_i - y_cm),  E(2,i) = -(x_i - x_cm),
//   E(3,i) = -spin_i * k_Q,i / k_T,i
// (FLU body frame, thrust along +z). The allocation is A = E^+ (the inverse
// for N = 4, the Moore-Penrose pseudo-inverse otherwise). The normalised form
// divides each column of A by its largest magnitude so entries are +-1 for
// a symmetric layout (eq. 29).
#pragma once

#include <Eigen/Dense>

#include "model/airframe.h"

namespace hoverlab::model {

struct Mixer {
  Eigen::MatrixXd effectiveness;  // 4 x N
  Eigen::MatrixXd allocation;     // N x 4, columns thrust, roll, pitch, yaw
  Eigen::MatrixXd normalized;     // N x 4, each column scaled to max |entry| = 1
  double condition_number = 0;    // of the effectiveness matrix (2-norm)
};

// Throws InputError (key "rotors") when E has rank < 4: the rotors cannot
// produce independent thrust, roll, pitch and yaw.
Mixer MixerFromGeometry(const Airframe& airframe);

}  // namespace hoverlab::model
