// Nonlinear 6-DOF multirotor dynamics (Newton-Euler), written once and
// templated on the scalar type (double for simulation, model::AutoDiff for
// exact Jacobians in linearize/).
//
// Conventions (docs/architecture.md): world ENU (z up), body FLU (x forward, y
// left, z up), SI units. Attitude: quaternion q = [w x y z] rotating body
// vectors into the world (v_world = R(q) v_body), or ZYX Euler angles
// (R = Rz(yaw) Ry(pitch) Rx(roll)). With FLU, positive pitch is nose down and
// positive roll is right side down, so at hover a_x = +g pitch, a_y = -g roll.
// Rotor spin is seen from above: +1 CCW, -1 CW. A CCW rotor's reaction torque
// on the body is clockwise: tau_z,i = -spin_i k_Q,i w_i^2 ("My Quadcopter", eq. 19-21).
//
// The model ("Investigations in the Control of a Four-Rotor Aerial Robot",
// eq. 3.1-3.8, and "Altitude Controller Design for Quadcopter UAV", eq. 14,
// rewritten z-up, with
// the rotor arms measured from the centre of mass so an off-centre CoM and
// unequal rotors are exact). Rotor i: arm d_i = r_i - r_cm (body), thrust
// T_i = k_T,i w_i^2 along +z_body, rotor angular momentum
// h_r = sum_i J_r,i spin_i w_i e_z (body).
//
//   p_dot     = v                                                   (world)
//   m v_dot   = R (sum_i T_i e_z - D R^T v) + F_ext - m g e_z          (world)
//   q_dot     = 1/2 q (x) [0, omega]                (quaternion form), or
//   eul_dot   = W(roll, pitch) omega                (Euler form: roll_dot = p +
//               sin(roll) tan(pitch) q + cos(roll) tan(pitch) r, pitch_dot =
//               cos(roll) q - sin(roll) r, yaw_dot = (sin(roll) q + cos(roll) r)
//               / cos(pitch))
//   I omega_dot = sum_i d_i x (T_i e_z) - sum_i spin_i k_Q,i w_i^2 e_z
//               - omega x (I omega) - omega x h_r                  (gyroscopic)
//               - sum_i J_r,i spin_i w_dot_i e_z     (reaction to rotor accel.)
//               + tau_ext                                                (body)
//   w_dot_i   = (w_cmd,i - w_i) / tau_i                (first-order motor lag)
//
// D = diag(linear_drag) is a body-frame linear drag (N/(m/s)). Rotor speed
// commands are clamped to [0, speed_max_i] (a motor cannot go faster). A
// rotor with tau_i = 0 responds instantaneously: its forces use the clamped
// command, its state derivative is 0, the impulse of its reaction torque is
// left out, and ProjectSimulationState copies the command into its state.
//
// The force/torque code of the templated forms exists once (dynamics.cpp,
// RigidBodyRates); the quaternion form and the Euler form differ only in the
// attitude kinematics. The simulator's double-only hot path
// (SimulationConstants) regroups the same products with the per-run
// constants folded; a test holds it to the template within 1e-13.
// Both are explicitly instantiated for double and model::AutoDiff; include
// <unsupported/Eigen/AutoDiff> where you use the latter.
//
// Ground contact (simulation form only, when ground.enabled): the ground is
// the plane z = ground.height_m (world). The vehicle is "resting" when
// z <= height, v_z <= 0 and the free vertical acceleration is <= 0 (thrust
// below weight): the ground then holds it still (p_dot = v_dot = q_dot =
// omega_dot = 0; friction and the legs take horizontal forces and torques),
// and only the rotors keep evolving. While touching, z_dot = max(v_z, 0), so
// no integrator stage moves the vehicle down. An integrator must call
// ProjectSimulationState after every step: it renormalises the quaternion,
// clamps z to the ground, zeroes the velocity and body rate of a vehicle that
// reached the ground (an inelastic touchdown) and reports the impact speed.
// Lift-off happens by itself once the free vertical acceleration is positive.
#pragma once

#include <Eigen/Dense>

#include "model/airframe.h"

namespace Eigen {
template <typename DerivativeType>
class AutoDiffScalar;
}  // namespace Eigen

namespace hoverlab::model {

// The scalar linearize/ differentiates with (unsupported/Eigen/AutoDiff).
using AutoDiff = Eigen::AutoDiffScalar<Eigen::VectorXd>;

template <typename Scalar>
using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using VectorX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

struct GroundContact {
  bool enabled = true;
  double height_m = 0;            // world z of the ground plane
};

// Everything the dynamics read, derived once from an Airframe. Plain data: a
// Monte Carlo may perturb any field (after changing inertia_kg_m2, call
// SetInertia so the inverse follows). Rotor quantities are length N.
struct VehicleParameters {
  double mass_kg = 0;
  Eigen::Matrix3d inertia_kg_m2 = Eigen::Matrix3d::Identity();     // about the CoM, body
  Eigen::Matrix3d inertia_inverse = Eigen::Matrix3d::Identity();   // its inverse
  double gravity_m_s2 = 9.80665;
  Eigen::Vector3d linear_drag_n_s_m = Eigen::Vector3d::Zero();     // body axes
  Eigen::Matrix3Xd rotor_arm_m;           // 3 x N, rotor position minus CoM, body
  Eigen::VectorXd spin;                   // +1 CCW, -1 CW
  Eigen::VectorXd thrust_coefficient;     // k_T, N/(rad/s)^2
  Eigen::VectorXd drag_coefficient;       // k_Q, N*m/(rad/s)^2
  Eigen::VectorXd rotor_inertia_kg_m2;    // J_r about the spin axis
  Eigen::VectorXd time_constant_s;        // motor lag; 0 = instantaneous
  Eigen::VectorXd speed_min_rad_s;        // armed minimum (informative; not enforced)
  Eigen::VectorXd speed_max_rad_s;        // commands are clamped to [0, this]
  GroundContact ground;

  int rotor_count() const { return static_cast<int>(spin.size()); }
};

// Arms are measured from airframe.mass.center_of_mass_m.
VehicleParameters ParametersFrom(const Airframe& airframe);

// Sets inertia_kg_m2 and inertia_inverse together. Throws InternalError unless the input is
// symmetric.
void SetInertia(VehicleParameters& parameters, const Eigen::Matrix3d& inertia_kg_m2);

// Layout of the simulation state, size 13 + N:
// [p (3, world), v (3, world), q (4: w x y z, body->world), omega (3, body),
//  w (N, rad/s)].
struct SimulationIndex {
  static constexpr int kPosition = 0, kVelocity = 3, kQuaternion = 6, kBodyRate = 10,
                       kRotorSpeed = 13, kSizeWithoutRotors = 13;
};
// Layout of the Euler state, size 12 (no motors) or 12 + N:
// [x y z, vx vy vz (world), roll pitch yaw, p q r (body), (w1..wN)].
struct EulerIndex {
  static constexpr int kPosition = 0, kVelocity = 3, kAttitude = 6, kBodyRate = 9,
                       kRotorSpeed = 12, kSizeWithoutRotors = 12;
};

// The simulator's allocation-free types: the simulation state and the rotor
// vector with their storage on the stack, for up to kMaxSimulationRotors
// rotors (octocopters). Same layout as above; N is still the run-time size.
inline constexpr int kMaxSimulationRotors = 8;
using SimulationState =
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, SimulationIndex::kSizeWithoutRotors + kMaxSimulationRotors, 1>;
using RotorVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxSimulationRotors, 1>;

// Call with the scalar spelled out when an argument is an Eigen expression,
// e.g. SimulationDerivative<double>(p, x, w_cmd, Eigen::Vector3d::Zero(), ...).
//
// d/dt of the simulation state (layout above) for rotor speed commands
// w_cmd (N, rad/s), an external force in the world frame (N; wind, gust,
// payload) and an external torque about the CoM in the body frame (N*m).
// Applies the ground contact when parameters.ground.enabled. The quaternion
// need not be exactly unit (R uses q/|q|). Throws InternalError unless the
// state has 13 + N entries and the command N.
template <typename Scalar>
VectorX<Scalar> SimulationDerivative(const VehicleParameters& parameters,
                                     const VectorX<Scalar>& state,
                                     const VectorX<Scalar>& rotor_speed_command,
                                     const Vector3<Scalar>& external_force_world,
                                     const Vector3<Scalar>& external_torque_body);

// d/dt of the Euler state: the same forces and torques, ZYX Euler
// kinematics (singular at pitch = +-90 deg). With 12 states the rotors are
// instantaneous (w = clamped w_cmd, no reaction to rotor acceleration); with
// 12 + N states the rotor speeds are states with the motor lag (every tau_i
// must then be > 0). No ground contact: this is the free-flight model that
// linearize/ differentiates about hover.
// The same derivative for double on the stack-allocated types (no heap
// allocation). Bit-identical to SimulationDerivative<double>. Throws InternalError
// unless N <= kMaxSimulationRotors and the state has 13 + N entries.
SimulationState SimulationDerivative(const VehicleParameters& parameters, const SimulationState& state,
                                     const RotorVector& rotor_speed_command,
                                     const Eigen::Vector3d& external_force_world,
                                     const Eigen::Vector3d& external_torque_body);

// The simulator's hot path: the constants of the equations above folded
// once per run (1/m, 1/tau_i, d_y,i k_T,i, -d_x,i k_T,i, -spin_i k_Q,i,
// spin_i J_r,i, the clamp limits), in fixed arrays. Build it after the last
// change to the VehicleParameters it comes from (a Monte Carlo draw).
struct SimulationConstants {
  int rotor_count = 0;
  double inverse_mass = 0, gravity_m_s2 = 0;
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Identity(), inertia_inverse = Eigen::Matrix3d::Identity();
  Eigen::Vector3d linear_drag = Eigen::Vector3d::Zero();
  double thrust_coefficient[kMaxSimulationRotors] = {};
  double roll_torque_coefficient[kMaxSimulationRotors] = {};   // d_y k_T
  double pitch_torque_coefficient[kMaxSimulationRotors] = {};  // -d_x k_T
  double yaw_torque_coefficient[kMaxSimulationRotors] = {};    // -spin k_Q
  double rotor_momentum_coefficient[kMaxSimulationRotors] = {};  // spin J_r (reaction: minus this times w_dot)
  double inverse_time_constant[kMaxSimulationRotors] = {};     // 0 for an instantaneous rotor
  bool lagged[kMaxSimulationRotors] = {};                      // tau_i > 0
  double speed_max_rad_s[kMaxSimulationRotors] = {};
  GroundContact ground;
};

// Throws InternalError unless N <= kMaxSimulationRotors.
SimulationConstants SimulationConstantsFrom(const VehicleParameters& parameters);

// d/dt of the simulation state from the folded constants: the equations of
// SimulationDerivative, the products regrouped, so it agrees with it to
// rounding (tests/linearize/dynamics_test.cpp checks 1e-13 relative), not
// bit for bit. No allocation, no AutoDiff.
SimulationState SimulationDerivative(const SimulationConstants& constants, const SimulationState& state,
                                     const RotorVector& rotor_speed_command,
                                     const Eigen::Vector3d& external_force_world,
                                     const Eigen::Vector3d& external_torque_body);


template <typename Scalar>
VectorX<Scalar> EulerDerivative(const VehicleParameters& parameters, const VectorX<Scalar>& state,
                                const VectorX<Scalar>& rotor_speed_command,
                                const Vector3<Scalar>& external_force_world,
                                const Vector3<Scalar>& external_torque_body);

// Result of the post-step projection.
struct GroundContactStatus {
  bool on_ground = false;          // z at the ground after the projection
  bool touchdown = false;          // this step arrived at the ground moving down
  double impact_speed_m_s = 0;     // |v| before zeroing, when touchdown (else 0)
  double impact_vertical_speed_m_s = 0;  // -v_z before zeroing, when touchdown
};

// Call after every integration step of the simulation state: renormalises q,
// writes the clamped command into the state of instantaneous rotors
// (tau_i = 0), and, with the ground enabled and z <= height, sets z = height;
// if v_z < 0 it records a touchdown and zeroes v and omega (inelastic).
// Compare impact_speed_m_s with a threshold to call a crash.
GroundContactStatus ProjectSimulationState(const VehicleParameters& parameters,
                                           const Eigen::VectorXd& rotor_speed_command,
                                           Eigen::VectorXd& state);
// The same projection from the folded constants (the simulator's path).
GroundContactStatus ProjectSimulationState(const SimulationConstants& constants,
                                           const RotorVector& rotor_speed_command, SimulationState& state);

// Attitude conversions (quaternion [w x y z], body->world; Euler [roll pitch
// yaw], ZYX). EulerFromQuaternion returns pitch in [-pi/2, pi/2], roll and
// yaw in (-pi, pi]; it normalises q first.
Eigen::Vector4d QuaternionFromEuler(const Eigen::Vector3d& roll_pitch_yaw);
Eigen::Vector3d EulerFromQuaternion(const Eigen::Vector4d& quaternion_wxyz);
Eigen::Matrix3d RotationFromEuler(const Eigen::Vector3d& roll_pitch_yaw);
Eigen::Matrix3d RotationFromQuaternion(const Eigen::Vector4d& quaternion_wxyz);

// State conversions. SimulationStateFromEuler takes a 12-state (then
// rotor_speed_rad_s, length N, fills the rotors) or a 12 + N state (then
// rotor_speed_rad_s is ignored and may be empty). EulerStateFromSimulation
// returns 12 + N states when with_rotors, else 12.
Eigen::VectorXd SimulationStateFromEuler(const Eigen::VectorXd& euler_state,
                                         const Eigen::VectorXd& rotor_speed_rad_s);
Eigen::VectorXd EulerStateFromSimulation(const Eigen::VectorXd& simulation_state, bool with_rotors);

// The 12-state (no rotors) of a simulation state, without allocating:
// out = [x y z, vx vy vz, roll pitch yaw, p q r]. Takes the quaternion as
// unit (as SimulationStateFromEuler and ProjectSimulationState leave it).
void EulerStateFromSimulation(const SimulationState& simulation_state, double (&out)[12]);

}  // namespace hoverlab::model
