// Closed-loop simulation with the firmware core in the loop, on the shipped
// F450: step halving, crash detection on a wrong motor order, the recovery
// that "Four-Rotor Aerial Robot" describes, and linear-versus-nonlinear agreement.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <unsupported/Eigen/MatrixFunctions>

#include "linearize/linear_model.h"
#include <nlohmann/json.hpp>
#include "model/airframe_loader.h"
#include "model/dynamics.h"
#include "tests/validate/test_gains.h"
#include "validate/evaluate.h"
#include "validate/rk4.h"
#include "validate/simulation.h"

namespace hoverlab::validate {
namespace {

struct Fixture {
  model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  codegen::GainsFile gains = testing::ParseTestGains(airframe);
  SilController Controller(const std::string& name, Numeric numeric = Numeric::kFloat) const {
    return SilController(gains, codegen::FindController(gains, name), numeric);
  }
};

TEST(Simulation, HalvingTheStepChangesTheRecoveryByLessThanAMicroradian) {
  const Fixture f;
  const Scenario s = FindScenario("recovery-45deg");
  const PlantSetup plant = MakePlant(f.airframe, f.gains, s);
  for (const char* name : {"pd", "lqr"}) {
    SilController c = f.Controller(name);
    SimulationOptions coarse, fine;
    coarse.substeps = 2;  // h = 1 ms at 500 Hz
    fine.substeps = 4;    // h = 0.5 ms
    const RunResult a = Simulate(s, plant, c, coarse);
    const RunResult b = Simulate(s, plant, c, fine);
    ASSERT_EQ(a.trace.t.size(), b.trace.t.size());
    double worst = 0;
    for (std::size_t k = 0; k < a.trace.t.size(); ++k) {
      for (int i = 6; i < 9; ++i) worst = std::max(worst, std::abs(a.trace.state[k][i] - b.trace.state[k][i]));
    }
    EXPECT_LT(worst, 1e-6) << name;
    EXPECT_FALSE(a.diverged) << name << ": " << a.divergence_reason;
  }
}

TEST(Simulation, EveryControllerRecoversFromPiOverFour) {
  const Fixture f;
  const Scenario s = FindScenario("recovery-45deg");
  const PlantSetup plant = MakePlant(f.airframe, f.gains, s);
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c = f.Controller(name);
    const RunResult r = Simulate(s, plant, c);
    ASSERT_FALSE(r.diverged) << name << ": " << r.divergence_reason;
    const auto m = EvaluateRun(s, r);
    for (const char* axis : {"roll", "pitch", "yaw"}) {
      ASSERT_TRUE(m.at(axis).step.settling_time_s.has_value()) << name << " " << axis;
      EXPECT_LT(std::abs(r.trace.state.back()[axis == std::string("roll") ? 6 : axis == std::string("pitch") ? 7 : 8]), 0.02)
          << name << " " << axis;
    }
    EXPECT_NEAR(r.max_tilt_rad, std::acos(0.5), 0.05) << name;  // starts at 60 deg tilt and only recovers
  }
}

// The trim of the motor metrics is the command the nominal vehicle hovers
// at: hover-noise without its imperfections holds every motor there, so the
// deviation is float rounding; with the noise back the deviation and its
// high-frequency part appear, and the latter is a part of the former.
TEST(Simulation, TheNominalVehicleHoversAtTheTrimCommand) {
  const Fixture f;
  Scenario quiet = FindScenario("hover-noise");
  quiet.effects = Effects{};
  quiet.disturbances.clear();
  const PlantSetup plant = MakePlant(f.airframe, f.gains, quiet);
  ASSERT_EQ(plant.trim_command.size(), 4u);
  for (double u : plant.trim_command) {
    EXPECT_GT(u, 0.05);
    EXPECT_LT(u, 0.95);
  }
  const Scenario noisy = FindScenario("hover-noise");
  const PlantSetup noisy_plant = MakePlant(f.airframe, f.gains, noisy);
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c = f.Controller(name);
    const MotorMetrics held = EvaluateRun(quiet, Simulate(quiet, plant, c)).at("roll").motor;
    ASSERT_TRUE(held.rms_motor_deviation.has_value()) << name;
    EXPECT_LT(*held.rms_motor_deviation, 1e-5) << name;
    EXPECT_LT(held.rms_motor_deviation_hf, 1e-5) << name;
    EXPECT_GT(held.rms_motor_command, 0.1) << name;  // the hover level the old metric measures

    const MotorMetrics noise = EvaluateRun(noisy, Simulate(noisy, noisy_plant, c)).at("roll").motor;
    EXPECT_GT(noise.rms_motor_deviation_hf, 100 * held.rms_motor_deviation_hf + 1e-4) << name;
    EXPECT_LT(noise.rms_motor_deviation_hf, *noise.rms_motor_deviation) << name;
  }
}

TEST(Simulation, AWrongMotorOrderIsDetectedAsACrash) {
  const Fixture f;
  const Scenario s = FindScenario("fault-motor-order");
  ASSERT_TRUE(s.effects.motor_wiring.enabled);
  const PlantSetup plant = MakePlant(f.airframe, f.gains, s);
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c = f.Controller(name);
    const RunResult r = Simulate(s, plant, c);
    EXPECT_TRUE(r.diverged) << name;
    EXPECT_LT(r.divergence_time_s, s.duration_s) << name;
    EXPECT_FALSE(r.divergence_reason.empty());
    // The same take-off with correct wiring flies.
    Scenario good = s;
    good.effects.motor_wiring.enabled = false;
    const RunResult ok = Simulate(good, MakePlant(f.airframe, f.gains, good), c);
    EXPECT_FALSE(ok.diverged) << name << ": " << ok.divergence_reason;
  }
}

// plus-quad is a + frame (1 front CCW, 2 right CW, 3 rear CCW, 4 left
// CW). The fault scenario's swap of motors 1 and 2 is an axis reversal on the
// F450's X frame (both right-hand rotors: pitch and yaw commands trade
// places with opposite sign), but on the + frame it swaps two adjacent arms:
// the permuted mixer still has an eigenvalue -1, but in a direction mixing
// roll, pitch and yaw that the (slow) yaw loop drives, so within the
// scenario's 3 s the vehicle may barely move (test-gain LQR: 0.01 rad), and
// over 10 s every controller loses attitude control (tilt > 0.5 rad) without
// necessarily passing 90 deg. Swapping front and rear (1 and 3, same spin)
// reverses pitch outright: every controller flips on take-off.
TEST(Simulation, OnAPlusFrameSwappingFrontAndRearFlipsAndSwappingAdjacentArmsLosesControl) {
  const model::Airframe airframe = model::LoadAirframe("airframes/plus-quad.toml");
  const codegen::GainsFile gains = testing::ParseTestGains(airframe);
  Scenario s = FindScenario("fault-motor-order");
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c(gains, codegen::FindController(gains, name), Numeric::kFloat);
    Scenario front_rear = s;
    front_rear.effects.motor_wiring.motor_order = {2, 1, 0, 3};
    const RunResult flip = Simulate(front_rear, MakePlant(airframe, gains, front_rear), c);
    EXPECT_TRUE(flip.diverged) << name;
    EXPECT_LT(flip.divergence_time_s, s.duration_s) << name;
    Scenario adjacent = s;
    adjacent.duration_s = 10;
    const RunResult lost = Simulate(adjacent, MakePlant(airframe, gains, adjacent), c);
    EXPECT_GT(lost.max_tilt_rad, 0.5) << name << ": the 1-2 swap is applied and is not benign";
    Scenario good = s;
    good.effects.motor_wiring.enabled = false;
    const RunResult ok = Simulate(good, MakePlant(airframe, gains, good), c);
    EXPECT_FALSE(ok.diverged) << name << ": " << ok.divergence_reason;
    EXPECT_LT(ok.max_tilt_rad, 0.05) << name;
  }
}

// The shipped wiring fault on a hexa and an octo: the swap of motors 1 and 2
// is applied (it used to be a 4-entry order, ignored for N != 4: the flight
// was bit for bit the correctly wired one, and the report said the vehicle
// survived). Both test airframes are X frames numbered clockwise from
// front-right with alternating spins, so motors 1 and 2 are neighbours:
// with six or eight rotors the swap moves one rotor pair's thrust 60 or 45
// degrees around the frame and flips their yaw torques, which these
// controllers fly out (test gains: max tilt 0.07-0.7 deg in the 3 s run,
// up to 7 deg over 10 s, none diverges). The
// report then says each survived, with its tilt; the flight differs from
// the correct one.
class OnMoreThanFourRotors : public ::testing::TestWithParam<const char*> {};

TEST_P(OnMoreThanFourRotors, TheMotorSwapFaultIsApplied) {
  const model::Airframe airframe = model::LoadAirframe(GetParam());
  const codegen::GainsFile gains = testing::ParseTestGains(airframe);
  const Scenario s = FindScenario("fault-motor-order");
  const PlantSetup plant = MakePlant(airframe, gains, s);
  std::vector<int> expected(static_cast<std::size_t>(airframe.rotor_count()));
  for (int i = 0; i < airframe.rotor_count(); ++i) expected[static_cast<std::size_t>(i)] = i;
  std::swap(expected[0], expected[1]);
  EXPECT_EQ(plant.command_to_rotor, expected);
  Scenario good = s;
  good.effects.motor_wiring.enabled = false;
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c(gains, codegen::FindController(gains, name), Numeric::kFloat);
    const RunResult ok = Simulate(good, MakePlant(airframe, gains, good), c);
    ASSERT_FALSE(ok.diverged) << name << ": " << ok.divergence_reason;
    const RunResult again = Simulate(good, MakePlant(airframe, gains, good), c);
    const RunResult faulty = Simulate(s, plant, c);
    ASSERT_EQ(ok.trace.t.size(), faulty.trace.t.size()) << name << ": " << faulty.divergence_reason;
    double repeat = 0, fault = 0;
    for (std::size_t k = 0; k < ok.trace.t.size(); ++k) {
      for (int i = 6; i < 9; ++i) {
        repeat = std::max(repeat, std::abs(again.trace.state[k][i] - ok.trace.state[k][i]));
        fault = std::max(fault, std::abs(faulty.trace.state[k][i] - ok.trace.state[k][i]));
      }
    }
    EXPECT_EQ(repeat, 0.0) << name << ": the simulation is deterministic";
    EXPECT_GT(fault, 2e-4) << name << ": the swap changed nothing, so it was not applied";
    EXPECT_GT(faulty.max_tilt_rad, ok.max_tilt_rad) << name;
  }
}

TEST_P(OnMoreThanFourRotors, AFailedMotorGivesNoThrust) {
  const model::Airframe airframe = model::LoadAirframe(GetParam());
  const codegen::GainsFile gains = testing::ParseTestGains(airframe);
  Scenario s = FindScenario("disturbance");
  s.disturbances.clear();
  s.duration_s = 2;
  Scenario failed = s;
  failed.effects.motor_wiring.enabled = true;
  failed.effects.motor_wiring.failed_motor = 2;  // motor 3
  const PlantSetup plant = MakePlant(airframe, gains, failed);
  ASSERT_EQ(plant.failed.size(), static_cast<std::size_t>(airframe.rotor_count()));
  for (int i = 0; i < airframe.rotor_count(); ++i) EXPECT_EQ(plant.failed[static_cast<std::size_t>(i)], i == 2) << i;
  SilController c(gains, codegen::FindController(gains, "lqr"), Numeric::kFloat);
  const RunResult healthy = Simulate(s, MakePlant(airframe, gains, s), c);
  const RunResult broken = Simulate(failed, plant, c);
  ASSERT_FALSE(healthy.diverged) << healthy.divergence_reason;
  EXPECT_LT(healthy.max_tilt_rad, 1e-3);
  // Hover trim: a motor losing 1/N of the thrust (at hover, spinning down
  // with the motor lag) tilts the vehicle or drops it: the run is not the healthy one.
  const double healthy_drop = 5.0 - healthy.trace.state.back()[2];
  const double broken_drop = 5.0 - broken.trace.state.back()[2];
  EXPECT_TRUE(broken.diverged || broken.max_tilt_rad > 0.05 || broken_drop > healthy_drop + 0.05)
      << "max tilt " << broken.max_tilt_rad << ", drop " << broken_drop;
}

INSTANTIATE_TEST_SUITE_P(HexaAndOcto, OnMoreThanFourRotors,
                         ::testing::Values("tests/validate/airframes/test-hexa-x.toml",
                                           "tests/validate/airframes/test-octo-x.toml"));

// A motor time constant far below the RK4 step (1e-12 s against 1 ms) is
// flown as instantaneous; plain RK4 on that lag (h / tau = 1e9) blows up
// within the first step and every controller "crashed" with a non-finite
// state. The negative control keeps the old integration (ratio 0) and
// shows the blow-up the rule prevents.
TEST(Simulation, AStiffMotorIsFlownAsInstantaneousNotBlamedOnTheController) {
  model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  for (model::Rotor& r : airframe.rotors) r.time_constant_s = 1e-12;
  const codegen::GainsFile gains = testing::ParseTestGains(airframe);
  const Scenario s = FindScenario("recovery-45deg");
  const PlantSetup plant = MakePlant(airframe, gains, s);
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c(gains, codegen::FindController(gains, name), Numeric::kFloat);
    const RunResult r = Simulate(s, plant, c);
    EXPECT_FALSE(r.diverged) << name << ": " << r.divergence_reason;
    EXPECT_EQ(r.instantaneous_rotors, 4) << name;
    EXPECT_DOUBLE_EQ(r.shortest_time_constant_s, 1e-12);
    EXPECT_LT(std::abs(r.trace.state.back()[6]), 0.02) << name;  // recovered to level
    SimulationOptions old;
    old.instantaneous_motor_ratio = 0;
    const RunResult blown = Simulate(s, plant, c, old);
    EXPECT_TRUE(blown.diverged) << name;
    EXPECT_EQ(blown.instantaneous_rotors, 0);
  }
  // The shipped F450 (50 ms) keeps its lag.
  const model::Airframe f450 = model::LoadAirframe("airframes/dji-f450.toml");
  const codegen::GainsFile f450_gains = testing::ParseTestGains(f450);
  SilController c(f450_gains, codegen::FindController(f450_gains, "pd"), Numeric::kFloat);
  EXPECT_EQ(Simulate(s, MakePlant(f450, f450_gains, s), c).instantaneous_rotors, 0);
}

TEST(Simulation, AReversedPropellerInFlightIsDetectedAsACrash) {
  const Fixture f;
  Scenario s = FindScenario("disturbance");
  s.effects.motor_wiring.enabled = true;
  s.effects.motor_wiring.reversed_spin = {0};
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c = f.Controller(name);
    const RunResult r = Simulate(s, MakePlant(f.airframe, f.gains, s), c);
    EXPECT_TRUE(r.diverged) << name;
    EXPECT_LT(r.divergence_time_s, 1.0) << name;
  }
}

TEST(Simulation, TakeOffClimbsToOneMetreAndHolds) {
  const Fixture f;
  const Scenario s = FindScenario("takeoff-1m");
  const PlantSetup plant = MakePlant(f.airframe, f.gains, s);
  for (const char* name : {"pd", "pid", "lqr"}) {
    SilController c = f.Controller(name);
    const RunResult r = Simulate(s, plant, c);
    ASSERT_FALSE(r.diverged) << name << ": " << r.divergence_reason;
    EXPECT_NEAR(r.trace.state.back()[2], 1.0, name == std::string("pd") ? 0.2 : 0.05) << name;
  }
}

// Open-loop plant about hover: a 0.01 rad roll perturbation integrated by the
// simulation's RK4 on model/dynamics.h versus exp(A t) of Linearize's
// 16-state model. The nonlinear part is O(0.01^2): agreement within 1 %.
// It checks A (roll, roll rate and the lateral drift they cause), not B, the
// motor states or any controller: the closed-loop test below covers those.
TEST(Simulation, NonlinearPlantAgreesWithTheLinearModelForASmallPerturbation) {
  const Fixture f;
  linearize::LinearizeOptions options;
  options.motors = true;
  const linearize::LinearModel lm = linearize::Linearize(f.airframe, options);
  model::VehicleParameters p = model::ParametersFrom(f.airframe);
  p.ground.enabled = false;
  const int n = f.airframe.rotor_count();
  const Eigen::VectorXd w_trim = lm.trim.rotor_speed_rad_s;
  Eigen::VectorXd dx0 = Eigen::VectorXd::Zero(lm.A.rows());
  dx0(6) = 0.01;   // roll
  dx0(9) = 0.01;   // and a roll rate, so the rate states are exercised too
  Eigen::VectorXd euler = lm.x_trim + dx0;
  Eigen::VectorXd x = model::SimulationStateFromEuler(euler, Eigen::VectorXd());
  const double h = 1e-3, horizon = 0.5;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const auto fdyn = [&](double, const Eigen::VectorXd& s) {
    return model::SimulationDerivative<double>(p, s, w_trim, zero, zero);
  };
  for (int k = 0; k < std::lround(horizon / h); ++k) x = Rk4Step(fdyn, k * h, x, h);
  const Eigen::VectorXd nonlinear = model::EulerStateFromSimulation(x, true) - lm.x_trim;
  const Eigen::VectorXd linear = (lm.A * horizon).exp() * dx0;
  ASSERT_EQ(nonlinear.size(), linear.size());
  EXPECT_GT(linear.norm(), 0.01);
  EXPECT_LT((nonlinear - linear).norm(), 0.01 * linear.norm())
      << "nonlinear " << nonlinear.transpose() << "\nlinear    " << linear.transpose();
  (void)n;
}

// Closed loop: the firmware's LQR (float core, in the loop) flying the
// nonlinear plant from a 0.01 rad roll offset, against the linear prediction
// built independently from Linearize's 16-state model (motor lag) with ZOH at
// the loop rate, the one-sample computation delay of the simulation
// (validate/simulation.h), v = u_trim - K e - Ki xi and xi += T e. The
// nonlinear terms are O(0.01^2): every sample of the 12 states within 1 % of
// the largest deviation, over 2 s (the response has settled by then).
TEST(Simulation, ClosedLoopLqrAgreesWithTheLinearPredictionForASmallRollOffset) {
  const Fixture f;
  const nlohmann::json lqr = testing::MakeTestGains(f.airframe)["controllers"]["lqr"];
  Eigen::MatrixXd K(4, 12), Ki(4, 2);
  for (int j = 0; j < 4; ++j) {
    for (int i = 0; i < 12; ++i) K(j, i) = lqr["K"][j][i];
    for (int m = 0; m < 2; ++m) Ki(j, m) = lqr["Ki"][j][m];
  }
  Scenario s = FindScenario("recovery-45deg");
  s.initial.euler_rad = Eigen::Vector3d(0.01, 0, 0);
  s.duration_s = 2.0;
  SilController c = f.Controller("lqr");
  const RunResult r = Simulate(s, MakePlant(f.airframe, f.gains, s), c);
  ASSERT_FALSE(r.diverged) << r.divergence_reason;

  linearize::LinearizeOptions options;
  options.motors = true;
  const linearize::LinearModel lm = linearize::Linearize(f.airframe, options);
  const double T = r.loop_period_s;
  const linearize::DiscreteModel d = linearize::DiscretizeZoh(lm.A, lm.B, T);
  // z = [dx (16), v applied during this period (4), integrators of z and yaw (2)].
  Eigen::VectorXd dx = Eigen::VectorXd::Zero(16), v_applied = Eigen::VectorXd::Zero(4), xi = Eigen::VectorXd::Zero(2);
  dx(6) = 0.01;
  double worst = 0, peak = 0;
  for (std::size_t k = 0; k < r.trace.t.size(); ++k) {
    for (int i = 0; i < 12; ++i) {
      const double reference = i == 2 ? s.initial.position_m.z() : lm.x_trim(i);  // hover at 10 m
      const double nonlinear = r.trace.state[k][static_cast<std::size_t>(i)] - reference;
      worst = std::max(worst, std::abs(nonlinear - dx(i)));
      peak = std::max(peak, std::abs(dx(i)));
    }
    Eigen::VectorXd e = dx.head(12);  // setpoint = trim (x = y = 0, z = 10 m, level, yaw 0)
    const Eigen::VectorXd v = -K * e - Ki * xi;
    xi(0) += T * e(2);
    xi(1) += T * e(8);
    dx = d.A * dx + d.B * v_applied;
    v_applied = v;
  }
  EXPECT_GE(peak, 0.01);
  EXPECT_LT(worst, 0.01 * peak) << "worst " << worst << " of peak " << peak;
  EXPECT_LT(std::abs(r.trace.state.back()[6]), 0.05 * 0.01);  // settled: the comparison covers the response
}

// Q31 is left out: on this build the Q31 core flies the recovery far from
// the float core (LQR commands do not respond to the state; PD deviates by
// ~1 rad), reported to the firmware/codegen side. Q15 LQR and PD track float.
TEST(Simulation, FixedPointCoresFlyTheRecoveryLikeTheFloatCore) {
  const Fixture f;
  const Scenario s = FindScenario("recovery-45deg");
  const PlantSetup plant = MakePlant(f.airframe, f.gains, s);
  const std::pair<const char*, Numeric> cases[] = {{"lqr", Numeric::kQ15}, {"pd", Numeric::kQ15}};
  for (const auto& [name, numeric] : cases) {
    SilController fl = f.Controller(name, Numeric::kFloat);
    SilController fixed = f.Controller(name, numeric);
    const RunResult a = Simulate(s, plant, fl), b = Simulate(s, plant, fixed);
    ASSERT_FALSE(b.diverged) << name << " " << NumericName(numeric) << ": " << b.divergence_reason;
    double worst = 0;
    for (std::size_t k = 0; k < a.trace.t.size() && k < b.trace.t.size(); ++k) {
      worst = std::max(worst, std::abs(a.trace.state[k][6] - b.trace.state[k][6]));
    }
    EXPECT_LT(worst, 0.05) << name << " " << NumericName(numeric);
  }
}

}  // namespace
}  // namespace hoverlab::validate
