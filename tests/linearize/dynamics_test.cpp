// model/dynamics.h: attitude conversions, the quaternion and Euler forms
// against each other, the sign of each torque term, motor lag, and the
// ground contact with the integrator recipe of the header.
#include "model/dynamics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <unsupported/Eigen/AutoDiff>

#include "linearize/trim.h"
#include "tests/linearize/test_airframes.h"

namespace hoverlab::model {
namespace {

using I = SimulationIndex;

const Eigen::Vector3d kZero = Eigen::Vector3d::Zero();

// Two attitudes whose rotations do not commute, away from every singularity.
const Eigen::Vector3d kAttitude(0.3, -0.4, 1.2);

TEST(Attitude, EulerQuaternionRoundTripAndSameRotation) {
  const Eigen::Vector4d q = QuaternionFromEuler(kAttitude);
  EXPECT_NEAR(q.norm(), 1.0, 1e-15);
  EXPECT_LE((EulerFromQuaternion(q) - kAttitude).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LE((RotationFromQuaternion(q) - RotationFromEuler(kAttitude)).cwiseAbs().maxCoeff(), 1e-15);
  // ZYX: R = Rz(yaw) Ry(pitch) Rx(roll), built here from Eigen's AngleAxis.
  const Eigen::Matrix3d expected =
      (Eigen::AngleAxisd(kAttitude(2), Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(kAttitude(1), Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(kAttitude(0), Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  EXPECT_LE((RotationFromEuler(kAttitude) - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Attitude, PositivePitchIsNoseDownAndPositiveRollIsRightSideDown) {
  const Eigen::Vector3d nose = RotationFromEuler(Eigen::Vector3d(0, 0.2, 0)) * Eigen::Vector3d::UnitX();
  EXPECT_LT(nose.z(), 0);
  const Eigen::Vector3d left = RotationFromEuler(Eigen::Vector3d(0.2, 0, 0)) * Eigen::Vector3d::UnitY();
  EXPECT_GT(left.z(), 0);  // left side up = right side down
}

VehicleParameters AsymmetricParameters() {
  VehicleParameters p = ParametersFrom(testing::AsymmetricQuad());
  p.ground.enabled = false;
  return p;
}

Eigen::VectorXd OffHoverEulerState() {
  Eigen::VectorXd x(16);
  x << 0.4, -1.1, 2.5,        // position
      0.7, -0.3, 0.2,         // velocity (world)
      kAttitude,              // roll pitch yaw
      0.9, -0.6, 0.45,        // body rate
      410, 380, 455, 395;     // rotor speeds
  return x;
}

TEST(Dynamics, QuaternionAndEulerFormsAgree) {
  const VehicleParameters p = AsymmetricParameters();
  const Eigen::VectorXd euler = OffHoverEulerState();
  const Eigen::VectorXd sim = SimulationStateFromEuler(euler, Eigen::VectorXd());
  const Eigen::VectorXd command = Eigen::Vector4d(430, 370, 470, 400);
  const Eigen::Vector3d force(0.3, -0.2, 0.1), torque(0.01, -0.02, 0.005);
  const Eigen::VectorXd euler_dot = EulerDerivative<double>(p, euler, command, force, torque);
  const Eigen::VectorXd sim_dot = SimulationDerivative<double>(p, sim, command, force, torque);

  EXPECT_LE((euler_dot.segment<6>(0) - sim_dot.segment<6>(I::kPosition)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((euler_dot.segment<3>(9) - sim_dot.segment<3>(I::kBodyRate)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((euler_dot.tail(4) - sim_dot.tail(4)).cwiseAbs().maxCoeff(), 1e-12);
  // Euler rates = d/dt EulerFromQuaternion(q(t)), by central differences.
  const double h = 1e-6;
  const Eigen::Vector4d q = sim.segment<4>(I::kQuaternion);
  const Eigen::Vector4d q_dot = sim_dot.segment<4>(I::kQuaternion);
  const Eigen::Vector3d rates =
      (EulerFromQuaternion(q + h * q_dot) - EulerFromQuaternion(q - h * q_dot)) / (2 * h);
  EXPECT_LE((rates - euler_dot.segment<3>(6)).cwiseAbs().maxCoeff(), 1e-8)
      << rates.transpose() << " vs " << euler_dot.segment<3>(6).transpose();
  // The forms differ in attitude only: with the drag, gust and rotors on,
  // the accelerations are not trivially zero.
  EXPECT_GT(sim_dot.segment<3>(I::kBodyRate).norm(), 1.0);
}

TEST(Dynamics, StateConversionsRoundTrip) {
  const Eigen::VectorXd euler = OffHoverEulerState();
  const Eigen::VectorXd sim = SimulationStateFromEuler(euler, Eigen::VectorXd());
  ASSERT_EQ(sim.size(), 17);
  EXPECT_LE((EulerStateFromSimulation(sim, true) - euler).cwiseAbs().maxCoeff(), 1e-14);
  const Eigen::VectorXd twelve = EulerStateFromSimulation(sim, false);
  ASSERT_EQ(twelve.size(), 12);
  const Eigen::VectorXd again = SimulationStateFromEuler(twelve, euler.tail(4));
  EXPECT_LE((again - sim).cwiseAbs().maxCoeff(), 1e-14);
}

// A level, still vehicle with rotor speeds w and diagonal inertia.
VehicleParameters SymmetricParameters() {
  VehicleParameters p = ParametersFrom(testing::PlusQuad());
  p.ground.enabled = false;
  return p;
}

Eigen::VectorXd LevelState(const Eigen::Vector3d& body_rate, const Eigen::Vector4d& speed) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(16);
  x.segment<3>(9) = body_rate;
  x.tail(4) = speed;
  return x;
}

TEST(Dynamics, CcwRotorFasterGivesNegativeYawAcceleration) {
  const VehicleParameters p = SymmetricParameters();
  const Eigen::Vector4d speed(420, 400, 420, 400);  // m1, m3 are CCW
  const Eigen::VectorXd x_dot = EulerDerivative<double>(p, LevelState(kZero, speed), speed, kZero, kZero);
  const double expected = -2 * 4.02e-6 * (420.0 * 420 - 400.0 * 400) / 0.0421;
  EXPECT_NEAR(x_dot(11), expected, 1e-12);
  EXPECT_LT(x_dot(11), 0);
}

TEST(Dynamics, GyroscopicTorqueFromNetRotorMomentum) {
  // omega = (p, 0, 0), net rotor momentum h = J_r sum spin_i w_i (along z):
  // I omega_dot = -omega x h e_z = (0, p h, 0), so q_dot = p h / Iyy.
  const VehicleParameters p = SymmetricParameters();
  const Eigen::Vector4d speed(420, 400, 420, 400);
  const double roll_rate = 0.8;
  const double h = 3e-5 * (420 - 400 + 420 - 400);
  const Eigen::VectorXd x_dot = EulerDerivative<double>(
      p, LevelState(Eigen::Vector3d(roll_rate, 0, 0), speed), speed, kZero, kZero);
  EXPECT_NEAR(x_dot(10), roll_rate * h / 0.0398, 1e-13);
  EXPECT_NEAR(x_dot(9), 0, 1e-13);
}

TEST(Dynamics, SpinningUpACcwRotorPushesTheBodyClockwise) {
  // All four at the same speed (no drag imbalance); m1 (CCW) commanded up:
  // w_dot_1 = (w_cmd - w) / tau, tau_z = -J_r spin_1 w_dot_1.
  const VehicleParameters p = SymmetricParameters();
  const Eigen::Vector4d speed(400, 400, 400, 400);
  const Eigen::Vector4d command(460, 400, 400, 400);
  const Eigen::VectorXd x_dot = EulerDerivative<double>(p, LevelState(kZero, speed), command, kZero, kZero);
  const double w_dot = 60 / 0.03;
  EXPECT_NEAR(x_dot(12), w_dot, 1e-9);
  EXPECT_NEAR(x_dot(11), -3e-5 * w_dot / 0.0421, 1e-12);
}

TEST(Dynamics, CommandsAreClampedToTheSpeedLimit) {
  const VehicleParameters p = SymmetricParameters();
  const Eigen::VectorXd x = Eigen::VectorXd::Zero(12);
  const Eigen::VectorXd at_limit =
      EulerDerivative<double>(p, x, Eigen::Vector4d::Constant(1000), kZero, kZero);
  const Eigen::VectorXd beyond = EulerDerivative<double>(p, x, Eigen::Vector4d::Constant(5000), kZero, kZero);
  EXPECT_EQ(at_limit, beyond);
  const Eigen::VectorXd negative = EulerDerivative<double>(p, x, Eigen::Vector4d::Constant(-50), kZero, kZero);
  EXPECT_DOUBLE_EQ(negative(5), -9.81);  // free fall: no thrust from a negative command
}

TEST(Dynamics, AutoDiffThroughAClampedCommandKeepsTheOtherDerivatives) {
  // Rotor 1 is clamped (a constant with no derivatives) and comes first in
  // the sums: every other rotor's derivative must survive, rotor 1's is 0.
  const VehicleParameters p = SymmetricParameters();
  const Eigen::Vector4d command(1200, 400, 420, 380);
  VectorX<AutoDiff> command_ad(4);
  for (int j = 0; j < 4; ++j) command_ad(j) = AutoDiff(command(j), 4, j);
  VectorX<AutoDiff> state(12);
  for (int j = 0; j < 12; ++j) state(j) = AutoDiff(0.0);
  const VectorX<AutoDiff> x_dot = EulerDerivative<AutoDiff>(p, state, command_ad, Vector3<AutoDiff>::Zero(),
                                                            Vector3<AutoDiff>::Zero());
  for (int row : {5, 9, 10, 11}) {
    ASSERT_EQ(x_dot(row).derivatives().size(), 4) << row;
    for (int j = 0; j < 4; ++j) {
      Eigen::Vector4d up = command, down = command;
      up(j) += 1e-3;
      down(j) -= 1e-3;
      const double numeric = (EulerDerivative<double>(p, Eigen::VectorXd::Zero(12), up, kZero, kZero)(row) -
                              EulerDerivative<double>(p, Eigen::VectorXd::Zero(12), down, kZero, kZero)(row)) /
                             2e-3;
      EXPECT_NEAR(x_dot(row).derivatives()(j), numeric, 1e-7 * std::max(1.0, std::abs(numeric)))
          << "row " << row << " command " << j;
    }
    EXPECT_EQ(x_dot(row).derivatives()(0), 0.0);
  }
}

// Classic RK4 on the simulation state with the header's recipe: derivative
// (contact inside), then ProjectSimulationState after every step.
struct Flight {
  Eigen::VectorXd state;
  GroundContactStatus last;
  double max_impact_speed = 0;
};

Flight Fly(const VehicleParameters& p, Eigen::VectorXd state, const Eigen::VectorXd& command,
           double duration, double dt) {
  Flight flight;
  const auto f = [&](const Eigen::VectorXd& x) {
    return SimulationDerivative<double>(p, x, command, kZero, kZero);
  };
  for (double t = 0; t < duration - 1e-12; t += dt) {
    const Eigen::VectorXd k1 = f(state);
    const Eigen::VectorXd k2 = f(state + 0.5 * dt * k1);
    const Eigen::VectorXd k3 = f(state + 0.5 * dt * k2);
    const Eigen::VectorXd k4 = f(state + dt * k3);
    state += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    flight.last = ProjectSimulationState(p, command, state);
    if (flight.last.touchdown) flight.max_impact_speed = std::max(flight.max_impact_speed, flight.last.impact_speed_m_s);
    EXPECT_GE(state(I::kPosition + 2), p.ground.height_m);  // never below the ground
  }
  flight.state = state;
  return flight;
}

Eigen::VectorXd OnTheGround(const Eigen::VectorXd& speed) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(13 + speed.size());
  x(I::kQuaternion) = 1;
  x.tail(speed.size()) = speed;
  return x;
}

TEST(GroundContact, BelowHoverThrustTheVehicleRestsAtZero) {
  const VehicleParameters p = ParametersFrom(testing::PlusQuad());
  ASSERT_TRUE(p.ground.enabled);
  const double hover = linearize::SolveHoverTrim(testing::PlusQuad()).rotor_speed_rad_s(0);
  const Eigen::VectorXd command = Eigen::Vector4d::Constant(0.95 * hover);
  const Eigen::VectorXd x0 = OnTheGround(command);
  // Resting: no motion at all, in particular no downward acceleration.
  const Eigen::VectorXd x_dot = SimulationDerivative<double>(p, x0, command, kZero, kZero);
  EXPECT_EQ(x_dot.head(13), Eigen::VectorXd::Zero(13));
  const Flight flight = Fly(p, x0, command, 1.0, 0.002);
  EXPECT_EQ(flight.state(I::kPosition + 2), 0.0);
  EXPECT_EQ(flight.state.segment<3>(I::kVelocity), Eigen::Vector3d::Zero());
  EXPECT_TRUE(flight.last.on_ground);
}

TEST(GroundContact, AboveHoverThrustTheVehicleLiftsOff) {
  const VehicleParameters p = ParametersFrom(testing::PlusQuad());
  const double hover = linearize::SolveHoverTrim(testing::PlusQuad()).rotor_speed_rad_s(0);
  const Eigen::VectorXd command = Eigen::Vector4d::Constant(1.1 * hover);
  // Rotors already at the command: a_z = g (1.21 - 1), z(1 s) = a_z / 2.
  const Flight flight = Fly(p, OnTheGround(command), command, 1.0, 0.002);
  const double a_z = 9.81 * (1.1 * 1.1 - 1.0);
  EXPECT_NEAR(flight.state(I::kPosition + 2), 0.5 * a_z, 1e-6);
  EXPECT_FALSE(flight.last.on_ground);
}

TEST(GroundContact, FreeFallReportsTheImpactSpeed) {
  const VehicleParameters p = ParametersFrom(testing::PlusQuad());
  const Eigen::VectorXd command = Eigen::Vector4d::Zero();
  Eigen::VectorXd x0 = OnTheGround(command);
  x0(I::kPosition + 2) = 1.0;
  const Flight flight = Fly(p, x0, command, 1.0, 0.001);
  // sqrt(2 g h) = 4.429 m/s; the step overshoots by at most g dt.
  EXPECT_NEAR(flight.max_impact_speed, std::sqrt(2 * 9.81 * 1.0), 9.81 * 0.001 + 1e-9);
  EXPECT_EQ(flight.state(I::kPosition + 2), 0.0);
  EXPECT_TRUE(flight.last.on_ground);
}

TEST(Dynamics, InstantaneousRotorsTakeTheCommand) {
  VehicleParameters p = SymmetricParameters();
  p.time_constant_s.setZero();
  Eigen::VectorXd x = OnTheGround(Eigen::Vector4d::Constant(100));
  x(I::kPosition + 2) = 5;
  const Eigen::VectorXd command = Eigen::Vector4d(420, 1500, 400, 380);
  const Eigen::VectorXd x_dot = SimulationDerivative<double>(p, x, command, kZero, kZero);
  EXPECT_EQ(x_dot.tail(4), Eigen::VectorXd::Zero(4));
  const double thrust = 1.5e-5 * (420.0 * 420 + 1000.0 * 1000 + 400.0 * 400 + 380.0 * 380);
  EXPECT_NEAR(x_dot(I::kVelocity + 2), thrust / 0.8 - 9.81, 1e-12);
  ProjectSimulationState(p, command, x);
  EXPECT_EQ(x.tail(4), Eigen::Vector4d(420, 1000, 400, 380));  // clamped to speed_max
}

// The simulator's allocation-free paths against the reference template:
// the bounded-size overload bit for bit, the folded-constant form to
// rounding, on an asymmetric vehicle off hover (every torque term active),
// with one instantaneous rotor, a clamped command, and on the ground (resting
// and lifting off).
TEST(Dynamics, AllocationFreePathsAgreeWithTheTemplate) {
  VehicleParameters p = ParametersFrom(testing::AsymmetricQuad());
  p.time_constant_s(2) = 0;  // one instantaneous rotor
  Eigen::VectorXd command(4);
  command << 430, 360, 1e6, -5;  // one above speed_max, one below 0
  const Eigen::Vector3d force(0.3, -0.2, 0.5), torque(0.01, -0.02, 0.005);
  Eigen::VectorXd flying = SimulationStateFromEuler(OffHoverEulerState(), Eigen::VectorXd());
  flying(I::kQuaternion) *= 1.01;  // not exactly unit
  Eigen::VectorXd resting = OnTheGround(Eigen::Vector4d::Constant(100));
  Eigen::VectorXd lifting = OnTheGround(Eigen::Vector4d::Constant(900));
  lifting(I::kVelocity + 2) = -0.1;  // touching and moving down: z_dot = 0
  for (const Eigen::VectorXd& x : {flying, resting, lifting}) {
    for (bool ground : {false, true}) {
      p.ground.enabled = ground;
      const SimulationConstants c = SimulationConstantsFrom(p);
      const Eigen::VectorXd reference = SimulationDerivative<double>(p, x, command, force, torque);
      const SimulationState bounded = SimulationDerivative(p, SimulationState(x), RotorVector(command), force, torque);
      const SimulationState folded = SimulationDerivative(c, SimulationState(x), RotorVector(command), force, torque);
      EXPECT_EQ(Eigen::VectorXd(bounded), reference);
      const double scale = reference.cwiseAbs().maxCoeff();
      EXPECT_LE((Eigen::VectorXd(folded) - reference).cwiseAbs().maxCoeff(), 1e-13 * scale)
          << "ground " << ground << "\nfolded    " << folded.transpose() << "\nreference " << reference.transpose();
    }
  }
}

}  // namespace
}  // namespace hoverlab::model
