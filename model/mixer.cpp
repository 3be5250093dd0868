// MixerFromGeometry (model/mixer.h).
//
// E is built entry by entry from the rotor arms about the centre of mass.
// Allocation A = E^+ = E^T (E E^T)^-1 (E has full row rank 4 once the rank
// check passes; for N = 4 this is E^-1).
//
// Exactness: when the rows of E are mutually orthogonal (every symmetric
// layout: +, x, H, symmetric hexa), E E^T is diagonal and
//   A(i, k) = E(k, i) / ||E_k||^2,
// which is computed entrywise with one rounding each; entries of equal
// magnitude in E then stay exactly equal in A, and the normalised form is
// exactly +-1 ("My Quadcopter", eq. 29). Otherwise A comes from a complete
// orthogonal decomposition (pseudo-inverse), which is backward stable.
// Cost: O(N) for E, one 4 x N SVD for the rank and condition number.
#include "model/mixer.h"

#include <string>

#include "common/errors.h"

namespace hoverlab::model {
namespace {

// Singular values below this fraction of the largest count as zero.
constexpr double kRankTolerance = 1e-10;

}  // namespace

Mixer MixerFromGeometry(const Airframe& airframe) {
  const int n = airframe.rotor_count();
  Mixer mixer;
  mixer.effectiveness.resize(4, n);
  const Eigen::Vector3d& com = airframe.mass.center_of_mass_m;
  for (int i = 0; i < n; ++i) {
    const Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    const Eigen::Vector3d arm = rotor.position_m - com;
    mixer.effectiveness(0, i) = 1.0;
    mixer.effectiveness(1, i) = arm.y();
    mixer.effectiveness(2, i) = -arm.x();
    mixer.effectiveness(3, i) = -rotor.spin * rotor.drag_coefficient / rotor.thrust_coefficient;
  }
  if (n < 4 || !mixer.effectiveness.allFinite()) {
    throw InputError("", 0, "rotors",
                     "the rotors cannot produce independent thrust, roll, pitch and yaw: " +
                         std::to_string(n) + " rotor(s), at least 4 needed");
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(mixer.effectiveness);
  const Eigen::VectorXd sigma = svd.singularValues();
  if (!(sigma(3) > kRankTolerance * sigma(0))) {
    throw InputError("", 0, "rotors",
                     "the mixer is singular: the rotors' positions and spins cannot produce "
                     "independent thrust, roll, pitch and yaw (smallest/largest singular value of "
                     "the effectiveness matrix " + std::to_string(sigma(3) / sigma(0)) + ")");
  }
  mixer.condition_number = sigma(0) / sigma(3);

  const Eigen::Matrix4d gram = mixer.effectiveness * mixer.effectiveness.transpose();
  const bool rows_orthogonal = (gram - Eigen::Matrix4d(gram.diagonal().asDiagonal())).isZero(0.0);
  mixer.allocation.resize(n, 4);
  if (rows_orthogonal) {
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < 4; ++k) mixer.allocation(i, k) = mixer.effectiveness(k, i) / gram(k, k);
    }
  } else {
    mixer.allocation =
        Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(mixer.effectiveness).pseudoInverse();
  }

  mixer.normalized = mixer.allocation;
  for (int k = 0; k < 4; ++k) {
    const double largest = mixer.allocation.col(k).cwiseAbs().maxCoeff();
    mixer.normalized.col(k) /= largest;  // largest > 0: A has full column rank
  }
  return mixer;
}

}  // namespace hoverlab::model
