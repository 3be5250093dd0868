// Bryson's rule: LQR weights from the largest acceptable deviations.
//
//   Q = diag(1 / x_max,i^2),  R = diag(1 / u_max,j^2)
// (A. E. Bryson and Y.-C. Ho, "Applied Optimal Control", 1975, sec. 5.4), so
// each state or input contributes 1 to the cost when it reaches its stated
// maximum. The user states physical limits (rad, rad/s, m, m/s, N, N*m)
// instead of inventing weights.
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

namespace hoverlab::design {

struct BrysonWeights {
  Eigen::MatrixXd weight;             // diagonal, 1 / max^2
  std::vector<double> max_deviation;  // as given
};

// Throws InputError (key `names[i]`, file `source`) when a maximum is not a
// positive finite number. `names` labels the entries for that message and
// must have the same length as `max_deviation` (InternalError).
BrysonWeights BrysonRule(const std::vector<double>& max_deviation,
                         const std::vector<std::string>& names, const std::string& source = "");

}  // namespace hoverlab::design
