// Linear time-invariant systems in state-space form, continuous or discrete.
//
//   continuous (dt == 0):  x' = A x + B u,        y = C x + D u
//   discrete   (dt >  0):  x[k+1] = A x[k] + B u[k],  y = C x + D u
//
// Dimensions: A n x n, B n x m, C p x n, D p x m. The frequency response is
// G(w) = C (s I - A)^-1 B + D with s = j w (continuous) or s = exp(j w dt)
// (discrete); it is evaluated by one complex LU solve per frequency, which for
// the n <= 40 systems of this project costs a few microseconds.
#pragma once

#include <Eigen/Dense>
#include <complex>

namespace hoverlab::design {

struct StateSpace {
  Eigen::MatrixXd A, B, C, D;
  double dt = 0;  // sample time in s; 0 = continuous time

  bool is_discrete() const { return dt > 0; }
  int states() const { return static_cast<int>(A.rows()); }
  int inputs() const { return static_cast<int>(B.cols()); }
  int outputs() const { return static_cast<int>(C.rows()); }
};

// G(w), the p x m complex frequency response at angular frequency w (rad/s).
// Throws InternalError unless the dimensions are consistent (programmer error).
Eigen::MatrixXcd FrequencyResponse(const StateSpace& system, double omega_rad_s);

// The closed loop of a plant P (inputs u, outputs y, D_P = 0) and a controller
// C (inputs y, outputs u) in positive feedback u = C(y), i.e. the controller
// carries its own signs (u = -K x is C.D = -K). The state is [x_P; x_C]:
//   A_cl = [[A_P + B_P D_C C_P, B_P C_C], [B_C C_P, A_C]].
// Both systems must share dt. Throws InternalError unless dt, the
// dimensions and D_P == 0 hold.
Eigen::MatrixXd ClosedLoopMatrix(const StateSpace& plant, const StateSpace& controller);

}  // namespace hoverlab::design
