// Newton-Euler multirotor dynamics; equations and conventions in dynamics.h.
// The forces and torques live in RigidBodyRates only; the two state forms
// add their attitude kinematics around it.
#include "model/dynamics.h"

#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/AutoDiff>

#include "common/errors.h"

namespace hoverlab::model {
namespace {

template <typename Scalar>
using Matrix3 = Eigen::Matrix<Scalar, 3, 3>;

template <typename Scalar>
Matrix3<Scalar> RotationFromUnitQuaternion(const Scalar& w, const Scalar& x, const Scalar& y,
                                           const Scalar& z) {
  Matrix3<Scalar> r;
  r(0, 0) = 1.0 - 2.0 * (y * y + z * z);
  r(0, 1) = 2.0 * (x * y - w * z);
  r(0, 2) = 2.0 * (x * z + w * y);
  r(1, 0) = 2.0 * (x * y + w * z);
  r(1, 1) = 1.0 - 2.0 * (x * x + z * z);
  r(1, 2) = 2.0 * (y * z - w * x);
  r(2, 0) = 2.0 * (x * z - w * y);
  r(2, 1) = 2.0 * (y * z + w * x);
  r(2, 2) = 1.0 - 2.0 * (x * x + y * y);
  return r;
}

// R = Rz(yaw) Ry(pitch) Rx(roll).
template <typename Scalar>
Matrix3<Scalar> RotationFromEulerAngles(const Scalar& roll, const Scalar& pitch, const Scalar& yaw) {
  using std::cos;
  using std::sin;
  const Scalar cr = cos(roll), sr = sin(roll), cp = cos(pitch), sp = sin(pitch), cy = cos(yaw),
               sy = sin(yaw);
  Matrix3<Scalar> r;
  r(0, 0) = cy * cp;
  r(0, 1) = cy * sp * sr - sy * cr;
  r(0, 2) = cy * sp * cr + sy * sr;
  r(1, 0) = sy * cp;
  r(1, 1) = sy * sp * sr + cy * cr;
  r(1, 2) = sy * sp * cr - cy * sr;
  r(2, 0) = -sp;
  r(2, 1) = cp * sr;
  r(2, 2) = cp * cr;
  return r;
}

template <typename Scalar>
Scalar ClampedCommand(const VehicleParameters& parameters, int i, const Scalar& command) {
  if (command < 0.0) return Scalar(0.0);
  if (command > parameters.speed_max_rad_s(i)) return Scalar(parameters.speed_max_rad_s(i));
  return command;
}

template <typename Scalar>
struct BodyRates {
  Vector3<Scalar> velocity_dot_world;
  Vector3<Scalar> body_rate_dot;
};

// Translational and rotational accelerations (dynamics.h) for attitude R
// (body->world), world velocity, body rate, the rotor speeds that produce
// the forces, and the rotor accelerations whose reaction acts on the body.
template <typename Scalar, typename Rotors>
BodyRates<Scalar> RigidBodyRates(const VehicleParameters& p, const Matrix3<Scalar>& rotation,
                                 const Vector3<Scalar>& velocity_world,
                                 const Vector3<Scalar>& body_rate, const Rotors& rotor_speed,
                                 const Rotors& rotor_acceleration,
                                 const Vector3<Scalar>& force_world, const Vector3<Scalar>& torque_body) {
  const int n = p.rotor_count();
  Scalar thrust_total(0.0);
  Vector3<Scalar> torque = torque_body;
  Scalar rotor_momentum_z(0.0);  // h_r = rotor_momentum_z e_z
  // Every term is materialised as a Scalar before it is accumulated: an
  // AutoDiff expression whose derivative vector is empty (a constant, e.g. a
  // clamped command) cannot be resized to match, a plain Scalar can.
  for (int i = 0; i < n; ++i) {
    const Scalar w_squared = rotor_speed(i) * rotor_speed(i);
    const Scalar thrust = p.thrust_coefficient(i) * w_squared;
    thrust_total += thrust;
    // d_i x (T_i e_z) = (d_y T_i, -d_x T_i, 0).
    const Scalar roll_torque = p.rotor_arm_m(1, i) * thrust;
    const Scalar pitch_torque = -p.rotor_arm_m(0, i) * thrust;
    const Scalar drag_torque = -p.spin(i) * p.drag_coefficient(i) * w_squared;
    const Scalar reaction_torque = -p.spin(i) * p.rotor_inertia_kg_m2(i) * rotor_acceleration(i);
    const Scalar momentum = p.spin(i) * p.rotor_inertia_kg_m2(i) * rotor_speed(i);
    torque(0) += roll_torque;
    torque(1) += pitch_torque;
    torque(2) += drag_torque;
    torque(2) += reaction_torque;
    rotor_momentum_z += momentum;
  }

  const Vector3<Scalar> velocity_body = rotation.transpose() * velocity_world;
  Vector3<Scalar> force_body;
  for (int k = 0; k < 3; ++k) force_body(k) = -p.linear_drag_n_s_m(k) * velocity_body(k);
  force_body(2) += thrust_total;

  BodyRates<Scalar> rates;
  rates.velocity_dot_world = (rotation * force_body + force_world) * (1.0 / p.mass_kg);
  rates.velocity_dot_world(2) -= p.gravity_m_s2;

  const Matrix3<Scalar> inertia = p.inertia_kg_m2.template cast<Scalar>();
  const Vector3<Scalar> momentum = inertia * body_rate;
  // omega x h_r with h_r = (0, 0, h): (omega_y h, -omega_x h, 0).
  Vector3<Scalar> gyroscopic;
  gyroscopic << body_rate(1) * rotor_momentum_z, -body_rate(0) * rotor_momentum_z, Scalar(0.0);
  torque -= body_rate.cross(momentum) + gyroscopic;
  rates.body_rate_dot = p.inertia_inverse.template cast<Scalar>() * torque;
  return rates;
}

}  // namespace

VehicleParameters ParametersFrom(const Airframe& airframe) {
  const int n = airframe.rotor_count();
  VehicleParameters p;
  p.mass_kg = airframe.mass.mass_kg;
  SetInertia(p, airframe.mass.inertia_kg_m2);
  p.gravity_m_s2 = airframe.gravity_m_s2;
  p.linear_drag_n_s_m = airframe.linear_drag_n_s_m;
  p.rotor_arm_m.resize(3, n);
  p.spin.resize(n);
  p.thrust_coefficient.resize(n);
  p.drag_coefficient.resize(n);
  p.rotor_inertia_kg_m2.resize(n);
  p.time_constant_s.resize(n);
  p.speed_min_rad_s.resize(n);
  p.speed_max_rad_s.resize(n);
  for (int i = 0; i < n; ++i) {
    const Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    p.rotor_arm_m.col(i) = rotor.position_m - airframe.mass.center_of_mass_m;
    p.spin(i) = rotor.spin;
    p.thrust_coefficient(i) = rotor.thrust_coefficient;
    p.drag_coefficient(i) = rotor.drag_coefficient;
    p.rotor_inertia_kg_m2(i) = rotor.inertia_kg_m2;
    p.time_constant_s(i) = rotor.time_constant_s;
    p.speed_min_rad_s(i) = rotor.speed_min_rad_s;
    p.speed_max_rad_s(i) = rotor.speed_max_rad_s;
  }
  return p;
}

void SetInertia(VehicleParameters& parameters, const Eigen::Matrix3d& inertia_kg_m2) {
  HOVERLAB_CHECK((inertia_kg_m2 - inertia_kg_m2.transpose()).cwiseAbs().maxCoeff() <=
                     1e-12 * inertia_kg_m2.cwiseAbs().maxCoeff(),
                 "the inertia tensor is symmetric");
  parameters.inertia_kg_m2 = inertia_kg_m2;
  parameters.inertia_inverse = inertia_kg_m2.inverse();
}

namespace {

// The simulation-form derivative for any state vector type: VectorX<Scalar>
// (double and AutoDiff, any N) or the stack-allocated SimulationState. The
// rotor temporaries take the state's compile-time capacity, so the bounded
// form never touches the heap.
template <typename Scalar, typename State, typename Command>
State SimulationDerivativeOf(const VehicleParameters& p, const State& state, const Command& rotor_speed_command,
                             const Vector3<Scalar>& external_force_world,
                             const Vector3<Scalar>& external_torque_body) {
  using I = SimulationIndex;
  using std::sqrt;
  // Rotor temporaries with the state's compile-time size or capacity.
  constexpr int kRows = State::RowsAtCompileTime, kMaxRows = State::MaxRowsAtCompileTime;
  constexpr auto RotorsOf = [](int rows) { return rows == Eigen::Dynamic ? rows : rows - I::kSizeWithoutRotors; };
  using Rotors = Eigen::Matrix<Scalar, RotorsOf(kRows), 1, 0, RotorsOf(kMaxRows), 1>;
  const int n = p.rotor_count();
  HOVERLAB_CHECK(state.size() == I::kSizeWithoutRotors + n, "the simulation state holds 13 + N entries");
  HOVERLAB_CHECK(rotor_speed_command.size() == n, "one rotor speed command per rotor");

  Rotors speed(n), acceleration(n);
  State derivative(state.size());
  for (int i = 0; i < n; ++i) {
    const Scalar command = ClampedCommand(p, i, rotor_speed_command(i));
    if (p.time_constant_s(i) > 0) {
      speed(i) = state(I::kRotorSpeed + i);
      acceleration(i) = (command - speed(i)) / p.time_constant_s(i);
    } else {
      speed(i) = command;
      acceleration(i) = Scalar(0.0);
    }
    derivative(I::kRotorSpeed + i) = acceleration(i);
  }

  const Scalar qw = state(I::kQuaternion), qx = state(I::kQuaternion + 1),
               qy = state(I::kQuaternion + 2), qz = state(I::kQuaternion + 3);
  const Scalar inverse_norm = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz);
  const Matrix3<Scalar> rotation = RotationFromUnitQuaternion<Scalar>(
      qw * inverse_norm, qx * inverse_norm, qy * inverse_norm, qz * inverse_norm);
  const Vector3<Scalar> velocity = state.template segment<3>(I::kVelocity);
  const Vector3<Scalar> rate = state.template segment<3>(I::kBodyRate);
  const BodyRates<Scalar> rates = RigidBodyRates<Scalar>(p, rotation, velocity, rate, speed,
                                                         acceleration, external_force_world,
                                                         external_torque_body);

  derivative.template segment<3>(I::kPosition) = velocity;
  derivative.template segment<3>(I::kVelocity) = rates.velocity_dot_world;
  // q_dot = 1/2 q (x) [0, omega].
  derivative(I::kQuaternion) = -0.5 * (qx * rate(0) + qy * rate(1) + qz * rate(2));
  derivative(I::kQuaternion + 1) = 0.5 * (qw * rate(0) + qy * rate(2) - qz * rate(1));
  derivative(I::kQuaternion + 2) = 0.5 * (qw * rate(1) + qz * rate(0) - qx * rate(2));
  derivative(I::kQuaternion + 3) = 0.5 * (qw * rate(2) + qx * rate(1) - qy * rate(0));
  derivative.template segment<3>(I::kBodyRate) = rates.body_rate_dot;

  if (p.ground.enabled && state(I::kPosition + 2) <= p.ground.height_m) {
    const bool resting = velocity(2) <= 0.0 && rates.velocity_dot_world(2) <= 0.0;
    if (resting) {
      // The ground reaction cancels the net force and torque.
      derivative.template segment<I::kRotorSpeed>(0).setZero();
    } else if (velocity(2) < 0.0) {
      derivative(I::kPosition + 2) = Scalar(0.0);
    }
  }
  return derivative;
}

template <typename State, typename Command>
GroundContactStatus ProjectSimulationStateOf(const VehicleParameters& p, const Command& rotor_speed_command,
                                             State& state) {
  using I = SimulationIndex;
  const int n = p.rotor_count();
  HOVERLAB_CHECK(state.size() == I::kSizeWithoutRotors + n, "the simulation state holds 13 + N entries");
  HOVERLAB_CHECK(rotor_speed_command.size() == n, "one rotor speed command per rotor");
  state.template segment<4>(I::kQuaternion).normalize();
  for (int i = 0; i < n; ++i) {
    if (!(p.time_constant_s(i) > 0)) {
      state(I::kRotorSpeed + i) = ClampedCommand(p, i, rotor_speed_command(i));
    }
  }
  GroundContactStatus status;
  if (p.ground.enabled && state(I::kPosition + 2) <= p.ground.height_m) {
    status.on_ground = true;
    state(I::kPosition + 2) = p.ground.height_m;
    if (state(I::kVelocity + 2) < 0) {
      status.touchdown = true;
      status.impact_speed_m_s = state.template segment<3>(I::kVelocity).norm();
      status.impact_vertical_speed_m_s = -state(I::kVelocity + 2);
      state.template segment<3>(I::kVelocity).setZero();
      state.template segment<3>(I::kBodyRate).setZero();
    }
  }
  return status;
}

}  // namespace

template <typename Scalar>
VectorX<Scalar> SimulationDerivative(const VehicleParameters& p, const VectorX<Scalar>& state,
                                     const VectorX<Scalar>& rotor_speed_command,
                                     const Vector3<Scalar>& external_force_world,
                                     const Vector3<Scalar>& external_torque_body) {
  return SimulationDerivativeOf<Scalar>(p, state, rotor_speed_command, external_force_world,
                                        external_torque_body);
}

SimulationState SimulationDerivative(const VehicleParameters& p, const SimulationState& state,
                                     const RotorVector& rotor_speed_command,
                                     const Eigen::Vector3d& external_force_world,
                                     const Eigen::Vector3d& external_torque_body) {
  HOVERLAB_CHECK(p.rotor_count() <= kMaxSimulationRotors,
                 "SimulationState holds at most kMaxSimulationRotors rotors");
  return SimulationDerivativeOf<double>(p, state, rotor_speed_command, external_force_world,
                                        external_torque_body);
}

SimulationConstants SimulationConstantsFrom(const VehicleParameters& p) {
  const int n = p.rotor_count();
  HOVERLAB_CHECK(n <= kMaxSimulationRotors, "SimulationState holds at most kMaxSimulationRotors rotors");
  SimulationConstants c;
  c.rotor_count = n;
  c.inverse_mass = 1.0 / p.mass_kg;
  c.gravity_m_s2 = p.gravity_m_s2;
  c.inertia = p.inertia_kg_m2;
  c.inertia_inverse = p.inertia_inverse;
  c.linear_drag = p.linear_drag_n_s_m;
  c.ground = p.ground;
  for (int i = 0; i < n; ++i) {
    c.thrust_coefficient[i] = p.thrust_coefficient(i);
    c.roll_torque_coefficient[i] = p.rotor_arm_m(1, i) * p.thrust_coefficient(i);
    c.pitch_torque_coefficient[i] = -p.rotor_arm_m(0, i) * p.thrust_coefficient(i);
    c.yaw_torque_coefficient[i] = -p.spin(i) * p.drag_coefficient(i);
    c.rotor_momentum_coefficient[i] = p.spin(i) * p.rotor_inertia_kg_m2(i);
    c.lagged[i] = p.time_constant_s(i) > 0;
    c.inverse_time_constant[i] = c.lagged[i] ? 1.0 / p.time_constant_s(i) : 0.0;
    c.speed_max_rad_s[i] = p.speed_max_rad_s(i);
  }
  return c;
}

SimulationState SimulationDerivative(const SimulationConstants& c, const SimulationState& state,
                                     const RotorVector& rotor_speed_command,
                                     const Eigen::Vector3d& external_force_world,
                                     const Eigen::Vector3d& external_torque_body) {
  using I = SimulationIndex;
  const int n = c.rotor_count;
  HOVERLAB_CHECK(state.size() == I::kSizeWithoutRotors + n, "the simulation state holds 13 + N entries");
  HOVERLAB_CHECK(rotor_speed_command.size() == n, "one rotor speed command per rotor");
  SimulationState derivative(state.size());

  // Rotors: lag, then thrust, torques and angular momentum (RigidBodyRates).
  double thrust_total = 0, rotor_momentum_z = 0;
  Eigen::Vector3d torque = external_torque_body;
  for (int i = 0; i < n; ++i) {
    double command = rotor_speed_command(i);
    if (command < 0.0) command = 0.0;
    else if (command > c.speed_max_rad_s[i]) command = c.speed_max_rad_s[i];
    const double speed = c.lagged[i] ? state(I::kRotorSpeed + i) : command;
    const double acceleration = c.lagged[i] ? (command - speed) * c.inverse_time_constant[i] : 0.0;
    derivative(I::kRotorSpeed + i) = acceleration;
    const double w_squared = speed * speed;
    thrust_total += c.thrust_coefficient[i] * w_squared;
    torque(0) += c.roll_torque_coefficient[i] * w_squared;
    torque(1) += c.pitch_torque_coefficient[i] * w_squared;
    torque(2) += c.yaw_torque_coefficient[i] * w_squared - c.rotor_momentum_coefficient[i] * acceleration;
    rotor_momentum_z += c.rotor_momentum_coefficient[i] * speed;
  }

  // R(q / |q|) without the square root: every entry of R is quadratic in
  // q, so with s = 2 / |q|^2, R = I + s (the quadratic terms of q).
  const double qw = state(I::kQuaternion), qx = state(I::kQuaternion + 1), qy = state(I::kQuaternion + 2),
               qz = state(I::kQuaternion + 3);
  const double s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz);
  Eigen::Matrix3d rotation;
  rotation << 1.0 - s * (qy * qy + qz * qz), s * (qx * qy - qw * qz), s * (qx * qz + qw * qy),
      s * (qx * qy + qw * qz), 1.0 - s * (qx * qx + qz * qz), s * (qy * qz - qw * qx),
      s * (qx * qz - qw * qy), s * (qy * qz + qw * qx), 1.0 - s * (qx * qx + qy * qy);
  const Eigen::Vector3d velocity = state.segment<3>(I::kVelocity);
  const Eigen::Vector3d rate = state.segment<3>(I::kBodyRate);

  Eigen::Vector3d force_body = -c.linear_drag.cwiseProduct(rotation.transpose() * velocity);
  force_body(2) += thrust_total;
  Eigen::Vector3d velocity_dot = (rotation * force_body + external_force_world) * c.inverse_mass;
  velocity_dot(2) -= c.gravity_m_s2;

  const Eigen::Vector3d momentum = c.inertia * rate;
  torque -= rate.cross(momentum);
  torque(0) -= rate(1) * rotor_momentum_z;  // omega x h_r, h_r = (0, 0, h)
  torque(1) += rate(0) * rotor_momentum_z;

  derivative.segment<3>(I::kPosition) = velocity;
  derivative.segment<3>(I::kVelocity) = velocity_dot;
  derivative(I::kQuaternion) = -0.5 * (qx * rate(0) + qy * rate(1) + qz * rate(2));
  derivative(I::kQuaternion + 1) = 0.5 * (qw * rate(0) + qy * rate(2) - qz * rate(1));
  derivative(I::kQuaternion + 2) = 0.5 * (qw * rate(1) + qz * rate(0) - qx * rate(2));
  derivative(I::kQuaternion + 3) = 0.5 * (qw * rate(2) + qx * rate(1) - qy * rate(0));
  derivative.segment<3>(I::kBodyRate) = c.inertia_inverse * torque;

  if (c.ground.enabled && state(I::kPosition + 2) <= c.ground.height_m) {
    if (velocity(2) <= 0.0 && velocity_dot(2) <= 0.0) {
      derivative.segment<I::kRotorSpeed>(0).setZero();  // resting: the ground holds it
    } else if (velocity(2) < 0.0) {
      derivative(I::kPosition + 2) = 0.0;
    }
  }
  return derivative;
}

template <typename Scalar>
VectorX<Scalar> EulerDerivative(const VehicleParameters& p, const VectorX<Scalar>& state,
                                const VectorX<Scalar>& rotor_speed_command,
                                const Vector3<Scalar>& external_force_world,
                                const Vector3<Scalar>& external_torque_body) {
  using I = EulerIndex;
  using std::cos;
  using std::sin;
  const int n = p.rotor_count();
  const bool motors = state.size() == I::kSizeWithoutRotors + n;
  HOVERLAB_CHECK(motors || state.size() == I::kSizeWithoutRotors,
                 "the Euler state holds 12 entries, or 12 + N with rotor speeds");
  HOVERLAB_CHECK(rotor_speed_command.size() == n, "one rotor speed command per rotor");

  VectorX<Scalar> speed(n), acceleration(n), derivative(state.size());
  for (int i = 0; i < n; ++i) {
    const Scalar command = ClampedCommand(p, i, rotor_speed_command(i));
    if (motors) {
      HOVERLAB_CHECK(p.time_constant_s(i) > 0,
                     "a state with rotor speeds has a positive time constant for every rotor");
      speed(i) = state(I::kRotorSpeed + i);
      acceleration(i) = (command - speed(i)) / p.time_constant_s(i);
      derivative(I::kRotorSpeed + i) = acceleration(i);
    } else {
      speed(i) = command;
      acceleration(i) = Scalar(0.0);
    }
  }

  const Scalar roll = state(I::kAttitude), pitch = state(I::kAttitude + 1),
               yaw = state(I::kAttitude + 2);
  const Matrix3<Scalar> rotation = RotationFromEulerAngles<Scalar>(roll, pitch, yaw);
  const Vector3<Scalar> velocity = state.template segment<3>(I::kVelocity);
  const Vector3<Scalar> rate = state.template segment<3>(I::kBodyRate);
  const BodyRates<Scalar> rates = RigidBodyRates<Scalar>(p, rotation, velocity, rate, speed,
                                                         acceleration, external_force_world,
                                                         external_torque_body);

  derivative.template segment<3>(I::kPosition) = velocity;
  derivative.template segment<3>(I::kVelocity) = rates.velocity_dot_world;
  const Scalar sr = sin(roll), cr = cos(roll), sp = sin(pitch), cp = cos(pitch);
  derivative(I::kAttitude) = rate(0) + (sr * rate(1) + cr * rate(2)) * sp / cp;
  derivative(I::kAttitude + 1) = cr * rate(1) - sr * rate(2);
  derivative(I::kAttitude + 2) = (sr * rate(1) + cr * rate(2)) / cp;
  derivative.template segment<3>(I::kBodyRate) = rates.body_rate_dot;
  return derivative;
}

GroundContactStatus ProjectSimulationState(const VehicleParameters& p,
                                           const Eigen::VectorXd& rotor_speed_command,
                                           Eigen::VectorXd& state) {
  return ProjectSimulationStateOf(p, rotor_speed_command, state);
}

GroundContactStatus ProjectSimulationState(const SimulationConstants& c, const RotorVector& rotor_speed_command,
                                           SimulationState& state) {
  using I = SimulationIndex;
  const int n = c.rotor_count;
  HOVERLAB_CHECK(state.size() == I::kSizeWithoutRotors + n, "the simulation state holds 13 + N entries");
  HOVERLAB_CHECK(rotor_speed_command.size() == n, "one rotor speed command per rotor");
  state.segment<4>(I::kQuaternion).normalize();
  for (int i = 0; i < n; ++i) {
    if (!c.lagged[i]) state(I::kRotorSpeed + i) = std::clamp(rotor_speed_command(i), 0.0, c.speed_max_rad_s[i]);
  }
  GroundContactStatus status;
  if (c.ground.enabled && state(I::kPosition + 2) <= c.ground.height_m) {
    status.on_ground = true;
    state(I::kPosition + 2) = c.ground.height_m;
    if (state(I::kVelocity + 2) < 0) {
      status.touchdown = true;
      status.impact_speed_m_s = state.segment<3>(I::kVelocity).norm();
      status.impact_vertical_speed_m_s = -state(I::kVelocity + 2);
      state.segment<3>(I::kVelocity).setZero();
      state.segment<3>(I::kBodyRate).setZero();
    }
  }
  return status;
}

Eigen::Vector4d QuaternionFromEuler(const Eigen::Vector3d& roll_pitch_yaw) {
  const double cr = std::cos(0.5 * roll_pitch_yaw(0)), sr = std::sin(0.5 * roll_pitch_yaw(0));
  const double cp = std::cos(0.5 * roll_pitch_yaw(1)), sp = std::sin(0.5 * roll_pitch_yaw(1));
  const double cy = std::cos(0.5 * roll_pitch_yaw(2)), sy = std::sin(0.5 * roll_pitch_yaw(2));
  // q = q_z(yaw) (x) q_y(pitch) (x) q_x(roll).
  return Eigen::Vector4d(cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                         cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy);
}

namespace {

Eigen::Vector3d EulerFromUnitQuaternion(double w, double x, double y, double z) {
  const double sin_pitch = std::clamp(2.0 * (w * y - z * x), -1.0, 1.0);
  return Eigen::Vector3d(std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
                         std::asin(sin_pitch),
                         std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)));
}

}  // namespace

Eigen::Vector3d EulerFromQuaternion(const Eigen::Vector4d& quaternion_wxyz) {
  const Eigen::Vector4d q = quaternion_wxyz.normalized();
  return EulerFromUnitQuaternion(q(0), q(1), q(2), q(3));
}

Eigen::Matrix3d RotationFromEuler(const Eigen::Vector3d& roll_pitch_yaw) {
  return RotationFromEulerAngles<double>(roll_pitch_yaw(0), roll_pitch_yaw(1), roll_pitch_yaw(2));
}

Eigen::Matrix3d RotationFromQuaternion(const Eigen::Vector4d& quaternion_wxyz) {
  const Eigen::Vector4d q = quaternion_wxyz.normalized();
  return RotationFromUnitQuaternion<double>(q(0), q(1), q(2), q(3));
}

Eigen::VectorXd SimulationStateFromEuler(const Eigen::VectorXd& euler_state,
                                         const Eigen::VectorXd& rotor_speed_rad_s) {
  using E = EulerIndex;
  using S = SimulationIndex;
  const bool with_rotors = euler_state.size() > E::kSizeWithoutRotors;
  const Eigen::Index n = with_rotors ? euler_state.size() - E::kSizeWithoutRotors
                                     : rotor_speed_rad_s.size();
  Eigen::VectorXd state(S::kSizeWithoutRotors + n);
  state.segment<3>(S::kPosition) = euler_state.segment<3>(E::kPosition);
  state.segment<3>(S::kVelocity) = euler_state.segment<3>(E::kVelocity);
  state.segment<4>(S::kQuaternion) = QuaternionFromEuler(euler_state.segment<3>(E::kAttitude));
  state.segment<3>(S::kBodyRate) = euler_state.segment<3>(E::kBodyRate);
  state.tail(n) = with_rotors ? Eigen::VectorXd(euler_state.tail(n)) : rotor_speed_rad_s;
  return state;
}

Eigen::VectorXd EulerStateFromSimulation(const Eigen::VectorXd& simulation_state, bool with_rotors) {
  using E = EulerIndex;
  using S = SimulationIndex;
  const Eigen::Index n = simulation_state.size() - S::kSizeWithoutRotors;
  Eigen::VectorXd state(E::kSizeWithoutRotors + (with_rotors ? n : 0));
  state.segment<3>(E::kPosition) = simulation_state.segment<3>(S::kPosition);
  state.segment<3>(E::kVelocity) = simulation_state.segment<3>(S::kVelocity);
  state.segment<3>(E::kAttitude) = EulerFromQuaternion(simulation_state.segment<4>(S::kQuaternion));
  state.segment<3>(E::kBodyRate) = simulation_state.segment<3>(S::kBodyRate);
  if (with_rotors) state.tail(n) = simulation_state.tail(n);
  return state;
}

void EulerStateFromSimulation(const SimulationState& simulation_state, double (&out)[12]) {
  using E = EulerIndex;
  using S = SimulationIndex;
  const auto q = simulation_state.segment<4>(S::kQuaternion);  // unit: ProjectSimulationState
  const Eigen::Vector3d attitude = EulerFromUnitQuaternion(q(0), q(1), q(2), q(3));
  for (int k = 0; k < 3; ++k) {
    out[E::kPosition + k] = simulation_state(S::kPosition + k);
    out[E::kVelocity + k] = simulation_state(S::kVelocity + k);
    out[E::kAttitude + k] = attitude(k);
    out[E::kBodyRate + k] = simulation_state(S::kBodyRate + k);
  }
}

#define HOVERLAB_INSTANTIATE_DYNAMICS(Scalar)                                                  \
  template VectorX<Scalar> SimulationDerivative<Scalar>(                                       \
      const VehicleParameters&, const VectorX<Scalar>&, const VectorX<Scalar>&,                \
      const Vector3<Scalar>&, const Vector3<Scalar>&);                                         \
  template VectorX<Scalar> EulerDerivative<Scalar>(const VehicleParameters&,                   \
                                                   const VectorX<Scalar>&,                     \
                                                   const VectorX<Scalar>&,                     \
                                                   const Vector3<Scalar>&, const Vector3<Scalar>&);

HOVERLAB_INSTANTIATE_DYNAMICS(double)
HOVERLAB_INSTANTIATE_DYNAMICS(AutoDiff)
#undef HOVERLAB_INSTANTIATE_DYNAMICS

}  // namespace hoverlab::model
