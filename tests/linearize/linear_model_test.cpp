// Linearize: the hover Jacobian against its closed form (diagonal and
// non-diagonal inertia, drag, motors), AutoDiff against central
// differences on an asymmetric vehicle, names, and the rejected options.
#include "linearize/linear_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "model/dynamics.h"
#include "common/errors.h"
#include "model/mixer.h"
#include "tests/linearize/test_airframes.h"

namespace hoverlab::linearize {
namespace {

// Largest |actual - expected| / max(1, |expected|).
double MaxRelativeError(const Eigen::MatrixXd& actual, const Eigen::MatrixXd& expected) {
  EXPECT_EQ(actual.rows(), expected.rows());
  EXPECT_EQ(actual.cols(), expected.cols());
  if (actual.rows() != expected.rows() || actual.cols() != expected.cols()) return INFINITY;
  return ((actual - expected).array() / expected.array().abs().max(1.0)).abs().maxCoeff();
}

// Index names of the 12-state model.
enum : int { kX, kY, kZ, kVx, kVy, kVz, kRoll, kPitch, kYaw, kP, kQ, kR };

// The textbook hover model: kinematics, a_x = g pitch, a_y = -g roll,
// vz' = dT / m, omega' = I^-1 tau, minus linear drag D / m.
Eigen::MatrixXd ClosedFormA(const model::Airframe& airframe, int states) {
  const double g = airframe.gravity_m_s2, m = airframe.mass.mass_kg;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(states, states);
  a(kX, kVx) = a(kY, kVy) = a(kZ, kVz) = 1;
  a(kVx, kPitch) = g;
  a(kVy, kRoll) = -g;
  a(kRoll, kP) = a(kPitch, kQ) = a(kYaw, kR) = 1;
  for (int k = 0; k < 3; ++k) a(kVx + k, kVx + k) = -airframe.linear_drag_n_s_m(k) / m;
  // Gyroscopic: I omega' = -omega x h e_z, h = sum_i spin_i J_r,i w_i at trim,
  // d(omega x h e_z)/d omega = [[0, h, 0], [-h, 0, 0], [0, 0, 0]].
  const Eigen::VectorXd speed = SolveHoverTrim(airframe).rotor_speed_rad_s;
  double h = 0;
  for (int i = 0; i < airframe.rotor_count(); ++i) {
    const model::Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    h += rotor.spin * rotor.inertia_kg_m2 * speed(i);
  }
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  cross(0, 1) = h;
  cross(1, 0) = -h;
  a.block<3, 3>(kP, kP) = -airframe.mass.inertia_kg_m2.inverse() * cross;
  return a;
}

Eigen::MatrixXd ClosedFormVirtualB(const model::Airframe& airframe) {
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(12, 4);
  b(kVz, 0) = 1 / airframe.mass.mass_kg;
  b.block<3, 3>(kP, 1) = airframe.mass.inertia_kg_m2.inverse();
  return b;
}

TEST(Linearize, HoverJacobianMatchesClosedFormDiagonalInertia) {
  const model::Airframe airframe = testing::PlusQuad();
  const LinearModel model = Linearize(airframe);
  EXPECT_LE(MaxRelativeError(model.A, ClosedFormA(airframe, 12)), 1e-10) << model.A;
  EXPECT_LE(MaxRelativeError(model.B, ClosedFormVirtualB(airframe)), 1e-10) << model.B;
  EXPECT_NEAR(model.A(kVx, kPitch), 9.81, 1e-12);   // positive pitch = nose down = +x
  EXPECT_NEAR(model.A(kVy, kRoll), -9.81, 1e-12);
  EXPECT_NEAR(model.B(kP, 1), 1 / 0.0398, 1e-10);
  EXPECT_NEAR(model.B(kR, 3), 1 / 0.0421, 1e-10);
  EXPECT_NEAR(model.u_trim(0), 0.8 * 9.81, 1e-12);
  EXPECT_EQ(model.x_trim, Eigen::VectorXd::Zero(12));
}

TEST(Linearize, HoverJacobianMatchesClosedFormNonDiagonalInertiaWithDrag) {
  model::Airframe airframe = testing::NonDiagonalInertiaQuad();
  airframe.linear_drag_n_s_m = Eigen::Vector3d(0.11, 0.17, 0.29);
  const LinearModel model = Linearize(airframe);
  EXPECT_LE(MaxRelativeError(model.A, ClosedFormA(airframe, 12)), 1e-10) << model.A;
  EXPECT_LE(MaxRelativeError(model.B, ClosedFormVirtualB(airframe)), 1e-10) << model.B;
  EXPECT_NE(model.B(kP, 2), 0.0);  // the cross-coupling of the off-diagonal inertia is there
}

TEST(Linearize, MotorModelClosedForm) {
  // 16 states, rotor-thrust input: w_i' = (sqrt(T_i / k_T) - w_i) / tau,
  // so dw'/dw = -1/tau, dw'/dT = 1 / (2 k_T w tau); vz' = sum 2 k_T w dw / m;
  // roll/pitch torques via the arms; yaw via -spin k_Q 2 w dw - J_r spin w'.
  const model::Airframe airframe = testing::PlusQuad();
  LinearizeOptions options;
  options.motors = true;
  options.input = InputKind::kRotor;
  const LinearModel model = Linearize(airframe, options);
  ASSERT_EQ(model.A.rows(), 16);
  ASSERT_EQ(model.B.cols(), 4);
  const double w = model.trim.rotor_speed_rad_s(0), kt = 1.5e-5, kq = 4.02e-6, tau = 0.03,
               jr = 3e-5, m = 0.8;
  Eigen::MatrixXd a = ClosedFormA(airframe, 16);
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(16, 4);
  for (int i = 0; i < 4; ++i) {
    const model::Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    const double dthrust = 2 * kt * w;  // dT/dw
    a(12 + i, 12 + i) = -1 / tau;
    b(12 + i, i) = 1 / (2 * kt * w * tau);
    a(kVz, 12 + i) = dthrust / m;
    a(kP, 12 + i) = rotor.position_m.y() * dthrust / 0.0398;
    a(kQ, 12 + i) = -rotor.position_m.x() * dthrust / 0.0398;
    // yaw: drag torque and the reaction to w' = (w_cmd - w) / tau.
    a(kR, 12 + i) = (-rotor.spin * kq * 2 * w + rotor.spin * jr / tau) / 0.0421;
    b(kR, i) = -rotor.spin * jr * b(12 + i, i) / 0.0421;
  }
  EXPECT_LE(MaxRelativeError(model.A, a), 1e-10) << model.A - a;
  EXPECT_LE(MaxRelativeError(model.B, b), 1e-10) << model.B - b;
  EXPECT_EQ(model.x_trim.tail(4), model.trim.rotor_speed_rad_s);
}

TEST(Linearize, CommandInputIsRotorInputTimesThrottleSlope) {
  const model::Airframe airframe = testing::AsymmetricQuad();
  LinearizeOptions options;
  options.motors = true;
  options.input = InputKind::kCommand;
  const LinearModel command = Linearize(airframe, options);
  options.input = InputKind::kRotor;
  const LinearModel rotor = Linearize(airframe, options);
  EXPECT_LE(MaxRelativeError(command.A, rotor.A), 1e-14);
  // The hover speeds (~430 rad/s) sit on the 0.05..0.4 segment of the
  // table: slope (500 - 80) / 0.35.
  const double slope = 420.0 / 0.35;
  for (int i = 0; i < 4; ++i) {
    const double w = command.trim.rotor_speed_rad_s(i);
    ASSERT_GT(w, 80.0);
    ASSERT_LT(w, 500.0);
    const double tau = airframe.rotors[static_cast<size_t>(i)].time_constant_s;
    EXPECT_NEAR(command.B(12 + i, i), slope / tau, 1e-9 * slope / tau);
    // dT/dcmd = dT/dw * dw/dcmd, and rotor B = d/dT: B_cmd = B_rot * dT/dcmd.
    const double dthrust_dcommand = 2 * airframe.rotors[static_cast<size_t>(i)].thrust_coefficient * w * slope;
    EXPECT_LE(MaxRelativeError(command.B.col(i), rotor.B.col(i) * dthrust_dcommand), 1e-10);
  }
  EXPECT_EQ(command.u_trim, command.trim.throttle);
}

TEST(Linearize, VirtualInputIsRotorInputThroughTheMixerAllocation) {
  const model::Airframe airframe = testing::AsymmetricQuad();
  const LinearModel virtual_model = Linearize(airframe);
  LinearizeOptions options;
  options.input = InputKind::kRotor;
  const LinearModel rotor_model = Linearize(airframe, options);
  const Eigen::MatrixXd allocation = model::MixerFromGeometry(airframe).allocation;
  EXPECT_LE(MaxRelativeError(virtual_model.B, rotor_model.B * allocation), 1e-10);
  // and with N = 4 the virtual B is the closed form despite the asymmetry:
  // the allocation undoes the geometry exactly.
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(12, 4);
  b(kVz, 0) = 1 / airframe.mass.mass_kg;
  b.block<3, 3>(kP, 1) = airframe.mass.inertia_kg_m2.inverse();
  EXPECT_LE(MaxRelativeError(virtual_model.B, b), 1e-10) << virtual_model.B;
}

// AutoDiff against central differences: through linearize's own model
// function, and independently on model::EulerDerivative with w = sqrt(T/k_T).
void ExpectAutoDiffMatchesCentralDifferences(const model::Airframe& airframe,
                                             const LinearizeOptions& options) {
  const LinearModel exact = Linearize(airframe, options);
  const LinearModel numeric = LinearizeByCentralDifferences(airframe, options);
  EXPECT_LE(MaxRelativeError(exact.A, numeric.A), 1e-6) << exact.A - numeric.A;
  EXPECT_LE(MaxRelativeError(exact.B, numeric.B), 1e-6) << exact.B - numeric.B;
}

TEST(Linearize, AutoDiffMatchesCentralDifferencesAsymmetric16StateAllInputs) {
  const model::Airframe airframe = testing::AsymmetricQuad();
  for (InputKind input : {InputKind::kVirtual, InputKind::kRotor, InputKind::kCommand}) {
    LinearizeOptions options;
    options.motors = true;
    options.input = input;
    SCOPED_TRACE(static_cast<int>(input));
    ExpectAutoDiffMatchesCentralDifferences(airframe, options);
  }
  ExpectAutoDiffMatchesCentralDifferences(airframe, {});
}

TEST(Linearize, AutoDiffMatchesIndependentCentralDifferencesOfTheDynamics) {
  const model::Airframe airframe = testing::AsymmetricQuad();
  LinearizeOptions options;
  options.motors = true;
  options.input = InputKind::kRotor;
  const LinearModel exact = Linearize(airframe, options);
  model::VehicleParameters p = model::ParametersFrom(airframe);
  const auto f = [&](const Eigen::VectorXd& x, const Eigen::VectorXd& thrust) {
    const Eigen::VectorXd command = (thrust.array() / p.thrust_coefficient.array()).sqrt();
    return model::EulerDerivative<double>(p, x, command, Eigen::Vector3d::Zero(),
                                          Eigen::Vector3d::Zero());
  };
  const Eigen::VectorXd x0 = exact.x_trim, u0 = exact.trim.rotor_thrust_n;
  Eigen::MatrixXd a(16, 16), b(16, 4);
  for (int j = 0; j < 16; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x0(j)));
    Eigen::VectorXd up = x0, down = x0;
    up(j) += h;
    down(j) -= h;
    a.col(j) = (f(up, u0) - f(down, u0)) / (2 * h);
  }
  for (int j = 0; j < 4; ++j) {
    const double h = 1e-7;
    Eigen::VectorXd up = u0, down = u0;
    up(j) += h;
    down(j) -= h;
    b.col(j) = (f(x0, up) - f(x0, down)) / (2 * h);
  }
  EXPECT_LE(MaxRelativeError(exact.A, a), 1e-6) << exact.A - a;
  EXPECT_LE(MaxRelativeError(exact.B, b), 1e-6) << exact.B - b;
  // The asymmetric vehicle has net rotor momentum, so gyroscopic coupling
  // p -> q' and q -> p' is present in A; a model without it would fail above.
  EXPECT_GT(std::abs(exact.A(kQ, kP)), 1e-4);
}

TEST(Linearize, NamesFollowTheArchitecture) {
  LinearizeOptions options;
  options.motors = true;
  options.input = InputKind::kRotor;
  const LinearModel model = Linearize(testing::OffCentreHexa(), options);
  const std::vector<std::string> states = {"x", "y", "z", "vx", "vy", "vz", "roll", "pitch",
                                           "yaw", "p", "q", "r", "w1", "w2", "w3", "w4", "w5", "w6"};
  EXPECT_EQ(model.state_names, states);
  EXPECT_EQ(model.input_names, (std::vector<std::string>{"T1", "T2", "T3", "T4", "T5", "T6"}));
  EXPECT_EQ(Linearize(testing::PlusQuad()).input_names,
            (std::vector<std::string>{"thrust", "tau_x", "tau_y", "tau_z"}));
  options.input = InputKind::kCommand;
  EXPECT_EQ(Linearize(testing::PlusQuad(), options).input_names,
            (std::vector<std::string>{"cmd1", "cmd2", "cmd3", "cmd4"}));
}

TEST(Linearize, HexaVirtualInputHasTheClosedFormB) {
  const model::Airframe airframe = testing::OffCentreHexa();
  const LinearModel model = Linearize(airframe);
  EXPECT_LE(MaxRelativeError(model.A, ClosedFormA(airframe, 12)), 1e-10);
  EXPECT_LE(MaxRelativeError(model.B, ClosedFormVirtualB(airframe)), 1e-10) << model.B;
}

TEST(Linearize, CommandInputWithoutMotorsIsAnInputError) {
  LinearizeOptions options;
  options.input = InputKind::kCommand;
  try {
    Linearize(testing::PlusQuad(), options);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), "--input");
  }
}

TEST(Linearize, MotorsWithoutTimeConstantIsAnInputErrorNamingTheRotor) {
  model::Airframe airframe = testing::PlusQuad();
  airframe.rotors[1].time_constant_s = 0;
  LinearizeOptions options;
  options.motors = true;
  try {
    Linearize(airframe, options);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_EQ(error.key(), "rotors[1].time_constant_s");
  }
  EXPECT_NO_THROW(Linearize(airframe));  // without motors the lag is not used
}

TEST(Linearize, InfeasibleHoverPropagatesTheTrimError) {
  model::Airframe airframe = testing::PlusQuad();
  airframe.rotors[0].speed_max_rad_s = 100;
  EXPECT_THROW(Linearize(airframe), NumericalError);
}

TEST(Linearize, ParseInputKind) {
  EXPECT_EQ(ParseInputKind("virtual"), InputKind::kVirtual);
  EXPECT_EQ(ParseInputKind("rotor"), InputKind::kRotor);
  EXPECT_EQ(ParseInputKind("command"), InputKind::kCommand);
  EXPECT_THROW(ParseInputKind("rotors"), InputError);
}

}  // namespace
}  // namespace hoverlab::linearize
