#include "design/state_space.h"

#include "common/errors.h"

namespace hoverlab::design {

Eigen::MatrixXcd FrequencyResponse(const StateSpace& system, double omega_rad_s) {
  const int n = system.states();
  HOVERLAB_CHECK(system.A.cols() == n && system.B.rows() == n && system.C.cols() == n,
                 "A is n x n, B has n rows, C has n columns");
  HOVERLAB_CHECK(system.D.rows() == system.C.rows() && system.D.cols() == system.B.cols(),
                 "D is outputs x inputs");
  const std::complex<double> s =
      system.is_discrete() ? std::exp(std::complex<double>(0, omega_rad_s * system.dt))
                           : std::complex<double>(0, omega_rad_s);
  Eigen::MatrixXcd G = system.D.cast<std::complex<double>>();
  if (n == 0) return G;
  Eigen::MatrixXcd pencil = -system.A.cast<std::complex<double>>();
  pencil.diagonal().array() += s;
  const Eigen::MatrixXcd X = pencil.partialPivLu().solve(system.B.cast<std::complex<double>>());
  G += system.C.cast<std::complex<double>>() * X;
  return G;
}

Eigen::MatrixXd ClosedLoopMatrix(const StateSpace& plant, const StateSpace& controller) {
  HOVERLAB_CHECK(plant.D.isZero(0), "the plant is strictly proper (D = 0)");
  HOVERLAB_CHECK(controller.inputs() == plant.outputs() && controller.outputs() == plant.inputs(),
                 "the controller reads the plant outputs and drives its inputs");
  HOVERLAB_CHECK(plant.dt == controller.dt, "plant and controller share one sample time");
  const int np = plant.states();
  const int nc = controller.states();
  Eigen::MatrixXd A(np + nc, np + nc);
  A.topLeftCorner(np, np) = plant.A + plant.B * controller.D * plant.C;
  A.topRightCorner(np, nc) = plant.B * controller.C;
  A.bottomLeftCorner(nc, np) = controller.B * plant.C;
  A.bottomRightCorner(nc, nc) = controller.A;
  return A;
}

}  // namespace hoverlab::design
