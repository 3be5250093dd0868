// Hover trim by Newton's method on the rotor speeds (see trim.h).
//
// At hover the vehicle is level (roll = pitch = yaw = 0) and at rest, so the
// rotor-inertia terms (gyroscopic torque, w_dot reaction) and linear drag all
// vanish, and the balance reduces to, for rotor i with arm d_i = r_i - r_cm:
//
//   f_0(w) = sum_i k_T,i w_i^2 - m g                      (N, world/body z)
//   f_1(w) = sum_i  d_y,i k_T,i w_i^2                     (N*m, tau_x)
//   f_2(w) = sum_i -d_x,i k_T,i w_i^2                     (N*m, tau_y)
//   f_3(w) = sum_i -spin_i k_Q,i w_i^2                    (N*m, tau_z)
//
// i.e. f(w) = E T(w) - [m g, 0, 0, 0] with E the effectiveness matrix of
// model/mixer.h and T_i = k_T,i w_i^2. The Jacobian is J = E diag(2 k_T,i w_i).
// Newton step: J dw = -f, solved in the least-norm sense by a complete
// orthogonal decomposition (exact solve for N = 4, minimum ||dw|| for N > 4).
// Start: equal thrust m g / N on every rotor.
#include "linearize/trim.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "common/errors.h"
#include "model/rotor_authority.h"

namespace hoverlab::linearize {
namespace {

std::string FormatNumber(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

// E with rows thrust, tau_x, tau_y, tau_z per unit rotor thrust (mixer.h).
Eigen::MatrixXd Effectiveness(const model::Airframe& airframe) {
  const int n = airframe.rotor_count();
  Eigen::MatrixXd effectiveness(4, n);
  const Eigen::Vector3d& com = airframe.mass.center_of_mass_m;
  for (int i = 0; i < n; ++i) {
    const model::Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    const Eigen::Vector3d arm = rotor.position_m - com;
    effectiveness(0, i) = 1.0;
    effectiveness(1, i) = arm.y();
    effectiveness(2, i) = -arm.x();
    effectiveness(3, i) = -rotor.spin * rotor.drag_coefficient / rotor.thrust_coefficient;
  }
  return effectiveness;
}

[[noreturn]] void ThrowInfeasible(const model::Rotor& rotor, int index, const std::string& detail) {
  const std::string subject = "rotors[" + std::to_string(index) + "] (" + rotor.name + ")";
  throw NumericalError("hover_infeasible", subject, detail);
}

}  // namespace

HoverTrim SolveHoverTrim(const model::Airframe& airframe, const TrimOptions& options) {
  const int n = airframe.rotor_count();
  if (n < 4) {
    throw NumericalError("hover_infeasible", "rotors",
                         "need at least 4 rotors for independent thrust, roll, pitch and yaw, have " +
                             std::to_string(n));
  }
  const double weight = airframe.mass.mass_kg * airframe.gravity_m_s2;
  if (!(weight > 0) || !std::isfinite(weight)) {
    throw NumericalError("hover_infeasible", "mass", "weight m g must be positive and finite, is " +
                                                         FormatNumber(weight) + " N");
  }
  for (int i = 0; i < n; ++i) {
    const model::Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    if (!(rotor.thrust_coefficient > 0) || !std::isfinite(rotor.thrust_coefficient)) {
      ThrowInfeasible(rotor, i, "thrust coefficient must be positive, is " +
                                    FormatNumber(rotor.thrust_coefficient));
    }
  }

  const Eigen::MatrixXd effectiveness = Effectiveness(airframe);
  Eigen::Vector4d target(weight, 0, 0, 0);
  Eigen::VectorXd k_thrust(n);
  for (int i = 0; i < n; ++i) k_thrust(i) = airframe.rotors[static_cast<size_t>(i)].thrust_coefficient;

  // With exactly four rotors the thrusts are unique (T = E^-1 [m g 0 0 0]);
  // a negative one cannot be produced by any speed, so say which rotor.
  if (n == 4) {
    Eigen::FullPivLU<Eigen::MatrixXd> lu(effectiveness);
    if (lu.rank() < 4) {
      throw NumericalError("hover_infeasible", "rotors",
                           "the rotors cannot produce independent thrust, roll, pitch and yaw "
                           "(effectiveness matrix has rank " + std::to_string(lu.rank()) + ")");
    }
    const Eigen::VectorXd thrust = lu.solve(target);
    for (int i = 0; i < 4; ++i) {
      if (!(thrust(i) > 0)) {
        const model::Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
        ThrowInfeasible(rotor, i,
                        "hover needs a thrust of " + FormatNumber(thrust(i)) +
                            " N from this rotor, which no speed can give (centre of mass "
                            "outside the rotors' support?)");
      }
    }
  }

  HoverTrim trim;
  Eigen::VectorXd speed(n);
  for (int i = 0; i < n; ++i) speed(i) = std::sqrt(weight / (n * k_thrust(i)));

  auto residual = [&](const Eigen::VectorXd& w) -> Eigen::Vector4d {
    const Eigen::VectorXd thrust = k_thrust.cwiseProduct(w.cwiseAbs2());
    return effectiveness * thrust - target;
  };

  Eigen::Vector4d f = residual(speed);
  int iterations = 0;
  while (f.norm() > options.tolerance_n && iterations < options.max_iterations) {
    const Eigen::MatrixXd jacobian =
        effectiveness * (2.0 * k_thrust.cwiseProduct(speed)).asDiagonal();
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> decomposition(jacobian);
    speed -= decomposition.solve(f);
    f = residual(speed);
    ++iterations;
    if (!f.allFinite()) break;
  }
  if (!(f.norm() <= options.tolerance_n)) {
    throw NumericalError("trim_not_converged", "hover trim",
                         "Newton on the rotor speeds left a residual of " + FormatNumber(f.norm()) +
                             " (tolerance " + FormatNumber(options.tolerance_n) + ") after " +
                             std::to_string(iterations) + " iterations");
  }
  // T = k_T w^2 is even in w: report the physical (non-negative) speed.
  speed = speed.cwiseAbs();

  for (int i = 0; i < n; ++i) {
    const model::Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    const double available = model::FullCommandSpeed(airframe, rotor);
    if (speed(i) > available) {
      ThrowInfeasible(rotor, i,
                      "hover needs " + FormatNumber(speed(i)) + " rad/s, available " +
                          FormatNumber(available) + " rad/s (speed limit or top of the throttle map)");
    }
    const std::vector<double>& map_speeds = airframe.throttle_map.speed_rad_s;
    if (!map_speeds.empty() && speed(i) < map_speeds.front()) {
      ThrowInfeasible(rotor, i,
                      "hover needs " + FormatNumber(speed(i)) +
                          " rad/s, below the lowest speed of the throttle map " +
                          FormatNumber(map_speeds.front()) + " rad/s");
    }
    if (speed(i) < rotor.speed_min_rad_s) {
      ThrowInfeasible(rotor, i,
                      "hover needs " + FormatNumber(speed(i)) + " rad/s, below the armed minimum " +
                          FormatNumber(rotor.speed_min_rad_s) + " rad/s");
    }
  }

  trim.rotor_speed_rad_s = speed;
  trim.rotor_thrust_n = k_thrust.cwiseProduct(speed.cwiseAbs2());
  trim.virtual_input = effectiveness * trim.rotor_thrust_n;
  // An airframe built without a throttle map (unit tests) has no throttle.
  if (airframe.throttle_map.command.empty()) {
    trim.throttle.resize(0);
  } else {
    trim.throttle.resize(n);
    for (int i = 0; i < n; ++i) trim.throttle(i) = airframe.throttle_map.CommandFor(speed(i));
  }
  trim.thrust_to_weight = model::ThrustToWeight(airframe);
  trim.residual_n = f.norm();
  trim.iterations = iterations;
  return trim;
}

}  // namespace hoverlab::linearize
