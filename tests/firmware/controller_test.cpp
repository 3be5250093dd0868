// Host unit tests of the float flight-control core (firmware/), built from
// the same sources as the Cortex-M images.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "firmware/hl_controller.h"
#include "firmware/mixer_core.h"
#include "tests/firmware/test_vehicle.h"

namespace {

using hl_test::Hover;

struct Vehicle {
  double E[4][4];
};

class ControllerTest : public ::testing::Test {
 protected:
  Vehicle vehicle_{};
  hl_state state_{};
  hl_output out_{};
  void Start(const hl_config& c) { ASSERT_EQ(hl_test::InitAndArm(&state_, c), HL_OK); }
  // E T: the virtual inputs the rotor thrusts realise.
  void Realised(const hl_config& c, const float* thrust, double* v) {
    for (int j = 0; j < 4; ++j) {
      v[j] = 0;
      for (int i = 0; i < c.mixer.rotor_count; ++i) v[j] += vehicle_.E[j][i] * thrust[i];
    }
  }
};

TEST_F(ControllerTest, PidIntegratorHoldsWhileMixerSaturatesThrustUpAndUnwindsAfter) {
  hl_config c = hl_test::PidConfig(vehicle_.E);
  c.pid.axes[3].output_limit = 40.0f;  // the mixer, not the loop's own limit, saturates
  Start(c);
  hl_input in = Hover(0);
  in.setpoint[HL_SP_Z] = 3.0f;  // 2 m above: collective saturates high
  for (int k = 0; k < 200; ++k) {
    in.now_us = in.estimate_time_us = static_cast<uint32_t>(k) * 2000u;
    hl_step(&state_, &c, &in, &out_);
    ASSERT_TRUE(out_.flags & HL_FLAG_LIMIT_THRUST_HIGH) << k;
    ASSERT_FALSE(out_.flags & HL_FLAG_OUTPUT_LIMIT) << k;
  }
  EXPECT_EQ(state_.integrator[3], 0.0f) << "integrated in the saturated direction";
  // Reverse the error: integration in the unsaturating direction is allowed.
  in.setpoint[HL_SP_Z] = 0.9f;
  hl_step(&state_, &c, &in, &out_);
  EXPECT_LT(state_.integrator[3], 0.0f);

  // The same run with rotors that never saturate winds up: the test can fail.
  hl_config wide = c;
  for (int i = 0; i < 4; ++i) {
    wide.mixer.thrust_max_n[i] = 1e4f;
    for (int k = 0; k < 5; ++k) wide.mixer.curve_thrust_n[i][k] = 0.3f + (1e4f - 0.3f) * 0.0625f * k * k;
  }
  wide.pid.axes[3].output_limit = 1e4f;
  ASSERT_EQ(hl_config_derive(&wide), HL_OK);
  Start(wide);
  in.setpoint[HL_SP_Z] = 50.0f;
  for (int k = 0; k < 10; ++k) hl_step(&state_, &wide, &in, &out_);
  EXPECT_GT(state_.integrator[3], 0.0f);
}

TEST_F(ControllerTest, PidIntegratorHoldsAtOutputLimitAndRespectsIntegratorLimit) {
  hl_config c = hl_test::PidConfig(vehicle_.E);
  c.pid.axes[2].output_limit = 0.05f;  // yaw loop clips before the mixer does
  Start(c);
  hl_input in = Hover(0);
  in.setpoint[HL_SP_YAW] = 1.0f;
  for (int k = 0; k < 50; ++k) hl_step(&state_, &c, &in, &out_);
  EXPECT_TRUE(out_.flags & HL_FLAG_OUTPUT_LIMIT);
  EXPECT_EQ(state_.integrator[2], 0.0f);
  c.pid.axes[2].output_limit = 0.3f;
  c.pid.axes[2].ki = 100.0f;
  Start(c);
  in.setpoint[HL_SP_YAW] = 0.01f;  // small error: not saturated, integrator clamps at its limit
  for (int k = 0; k < 2000; ++k) hl_step(&state_, &c, &in, &out_);
  EXPECT_FLOAT_EQ(state_.integrator[2], c.pid.axes[2].integrator_limit);
}

TEST_F(ControllerTest, NoDerivativeKickOnSetpointStep) {
  hl_config c = hl_test::PidConfig(vehicle_.E);
  for (auto& a : c.pid.axes) a.ki = 0.0f;
  Start(c);
  hl_input in = Hover(0);
  in.state[HL_P] = 0.2f;  // a steady measured rate: the D term is constant
  for (int k = 0; k < 20; ++k) hl_step(&state_, &c, &in, &out_);
  const float before = out_.virtual_input[HL_V_TAU_X];
  in.setpoint[HL_SP_ROLL] = 0.1f;
  hl_step(&state_, &c, &in, &out_);
  ASSERT_EQ(out_.flags & HL_FLAG_MIXER_LIMITS, 0u);
  // Only kp acts on a setpoint step; a derivative on the error would add kd * 0.1 / dt = 11.5 N m.
  EXPECT_NEAR(out_.virtual_input[HL_V_TAU_X] - before, c.pid.axes[0].kp * 0.1f, 1e-5f);
}

TEST_F(ControllerTest, DerivativeIsFirstOrderFilteredMeasuredRate) {
  hl_config c = hl_test::PidConfig(vehicle_.E);
  for (auto& a : c.pid.axes) a.ki = 0.0f;
  Start(c);
  hl_input in = Hover(0);
  hl_step(&state_, &c, &in, &out_);
  in.state[HL_P] = 1.0f;
  const float alpha = c.pid.axes[0].derivative_alpha;
  float d = 0.0f;
  for (int k = 0; k < 5; ++k) {
    hl_step(&state_, &c, &in, &out_);
    d = d + alpha * (1.0f - d);
    EXPECT_NEAR(out_.virtual_input[HL_V_TAU_X], -c.pid.axes[0].kd * d, 1e-6f) << k;
  }
}

TEST_F(ControllerTest, LqrComputesUtrimMinusKeMinusKixiWithWrappedYaw) {
  hl_config c = hl_test::LqrConfig(vehicle_.E);
  Start(c);
  hl_input in = Hover(0);
  in.state[HL_YAW] = 3.1f;
  in.setpoint[HL_SP_YAW] = -3.1f;  // e = 6.2 - 2 pi = -0.0832, not 6.2
  in.state[HL_Z] = 1.05f;
  in.state[HL_VX] = 0.1f;
  hl_step(&state_, &c, &in, &out_);
  const double e_yaw = 6.2 - 2 * M_PI;
  ASSERT_EQ(out_.flags & HL_FLAG_MIXER_LIMITS, 0u);
  EXPECT_NEAR(out_.virtual_input[HL_V_TAU_Z], -0.365 * e_yaw, 1e-5);
  EXPECT_NEAR(out_.virtual_input[HL_V_THRUST], 9.67 - 12.27 * 0.05, 1e-4);
  EXPECT_NEAR(out_.virtual_input[HL_V_TAU_Y], -0.21 * 0.1, 1e-6);
  // xi[1] = dt * e: the integral states advance after the step.
  EXPECT_NEAR(state_.integrator[0], 0.002 * 0.05, 1e-7);
  EXPECT_NEAR(state_.integrator[1], 0.002 * e_yaw, 1e-7);
  hl_step(&state_, &c, &in, &out_);
  EXPECT_NEAR(out_.virtual_input[HL_V_THRUST], 9.67 - 12.27 * 0.05 - 6.29 * 0.002 * 0.05, 1e-4);
}

// The rotor-thrust predictor (hl_lqr_config.predictor) against a double reference of the law
// in docs/gains-format.md, over steps whose commands change: dT_i[k+1] = a_i dT_i +
// (1 - a_i) (allocation dv[k])_i, dv[k+1] = v[k] - u_trim, v -= K_thrust dT + K_previous dv.
// The rotors' lags differ, so a predictor that mixed them up would fail.
TEST_F(ControllerTest, LqrPredictorFollowsTheFirstOrderLagOfItsOwnDelayedCommands) {
  hl_config c = hl_test::LqrConfig(vehicle_.E);
  hl_lqr_config& l = c.lqr;
  l.predictor = 1;
  l.previous_command = 1;
  const float decay[4] = {0.96f, 0.95f, 0.94f, 0.93f};
  for (int i = 0; i < 4; ++i) {
    l.lag_decay[i] = decay[i];
    for (int j = 0; j < 4; ++j) l.K_thrust[j][i] = 0.05f * static_cast<float>((j + 1) * (i % 2 ? -1 : 1)) + 0.01f * i;
  }
  for (int j = 0; j < 4; ++j)
    for (int m = 0; m < 4; ++m) l.K_previous[j][m] = j == m ? 0.3f : 0.02f * static_cast<float>(m - j);
  Start(c);
  double dT[4] = {0, 0, 0, 0}, dv[4] = {0, 0, 0, 0};
  for (int k = 0; k < 40; ++k) {
    hl_input in = Hover(static_cast<uint32_t>(k) * 2000u);
    in.state[HL_ROLL] = 0.05f * std::sin(0.3f * static_cast<float>(k));
    in.state[HL_Z] = 1.0f + 0.02f * std::cos(0.2f * static_cast<float>(k));
    in.state[HL_R] = 0.1f;
    // The law without the predictor, then the predictor's terms in double.
    hl_config plain = c;
    plain.lqr.predictor = 0;
    hl_state plain_state = state_;
    hl_output plain_out{};
    hl_step(&plain_state, &plain, &in, &plain_out);
    hl_step(&state_, &c, &in, &out_);
    ASSERT_EQ(out_.flags & HL_FLAG_MIXER_LIMITS, 0u) << k;
    for (int j = 0; j < 4; ++j) {
      double extra = 0;
      for (int i = 0; i < 4; ++i) extra += l.K_thrust[j][i] * dT[i];
      for (int m = 0; m < 4; ++m) extra += l.K_previous[j][m] * dv[m];
      EXPECT_NEAR(out_.virtual_input[j], plain_out.virtual_input[j] - extra, 2e-5) << k << " " << j;
    }
    double next[4];
    for (int i = 0; i < 4; ++i) {
      double t = 0;
      for (int j = 0; j < 4; ++j) t += c.mixer.allocation[i][j] * dv[j];
      next[i] = decay[i] * dT[i] + (1 - decay[i]) * t;
    }
    for (int i = 0; i < 4; ++i) {
      dT[i] = next[i];
      EXPECT_NEAR(state_.predicted_thrust[i], dT[i], 1e-5) << k << " " << i;
    }
    for (int j = 0; j < 4; ++j) {
      dv[j] = out_.virtual_input[j] - l.u_trim[j];
      EXPECT_EQ(state_.previous_command[j], static_cast<float>(out_.virtual_input[j]) - l.u_trim[j]);
    }
  }
  // The predictor moved: a test that ignored it would have passed trivially otherwise.
  EXPECT_GT(std::abs(state_.predicted_thrust[0]) + std::abs(state_.predicted_thrust[1]), 1e-4);
  // A lag decay of 1 (no lag model) is refused.
  hl_config bad = c;
  bad.lqr.lag_decay[2] = 1.0f;
  hl_state s{};
  EXPECT_EQ(hl_init(&s, &bad), HL_ERR_CONFIG);
}

// One time constant for every rotor (shared_lag): the step runs w[k+1] = a w + (1 - a) c and
// K_lagged = K_thrust allocation on it. Against the same double reference of the per-rotor law as
// above (dT_i per rotor), and against the per-rotor path of the same gains (shared_lag = 0): the
// same closed loop within float rounding, and allocation w equals the per-rotor dT.
TEST_F(ControllerTest, SharedLagPredictorEqualsThePerRotorLawWhenEveryRotorHasOneTimeConstant) {
  hl_config c = hl_test::LqrConfig(vehicle_.E);
  hl_lqr_config& l = c.lqr;
  l.predictor = 1;
  l.previous_command = 1;
  const float decay = 0.9607894f;
  for (int i = 0; i < 4; ++i) {
    l.lag_decay[i] = decay;
    for (int j = 0; j < 4; ++j) l.K_thrust[j][i] = 0.05f * static_cast<float>((j + 1) * (i % 2 ? -1 : 1)) + 0.01f * i;
  }
  for (int j = 0; j < 4; ++j)
    for (int m = 0; m < 4; ++m) l.K_previous[j][m] = j == m ? 0.3f : 0.02f * static_cast<float>(m - j);
  hl_config per_rotor = c;
  l.shared_lag = 1;
  for (int j = 0; j < 4; ++j)
    for (int m = 0; m < 4; ++m) {
      double product = 0;
      for (int i = 0; i < 4; ++i) product += double(l.K_thrust[j][i]) * c.mixer.allocation[i][m];
      l.K_lagged[j][m] = static_cast<float>(product);
    }
  Start(c);
  hl_state twin{};
  ASSERT_EQ(hl_test::InitAndArm(&twin, per_rotor), HL_OK);
  double dT[4] = {0, 0, 0, 0}, dv[4] = {0, 0, 0, 0};
  double moved = 0;
  for (int k = 0; k < 40; ++k) {
    hl_input in = Hover(static_cast<uint32_t>(k) * 2000u);
    in.state[HL_ROLL] = 0.05f * std::sin(0.3f * static_cast<float>(k));
    in.state[HL_Z] = 1.0f + 0.02f * std::cos(0.2f * static_cast<float>(k));
    in.state[HL_R] = 0.1f;
    hl_config plain = c;
    plain.lqr.predictor = 0;
    plain.lqr.shared_lag = 0;
    hl_state plain_state = state_;
    hl_output plain_out{}, twin_out{};
    hl_step(&plain_state, &plain, &in, &plain_out);
    hl_step(&state_, &c, &in, &out_);
    hl_step(&twin, &per_rotor, &in, &twin_out);
    ASSERT_EQ(out_.flags & HL_FLAG_MIXER_LIMITS, 0u) << k;
    for (int j = 0; j < 4; ++j) {
      double extra = 0;
      for (int i = 0; i < 4; ++i) extra += l.K_thrust[j][i] * dT[i];
      for (int m = 0; m < 4; ++m) extra += l.K_previous[j][m] * dv[m];
      EXPECT_NEAR(out_.virtual_input[j], plain_out.virtual_input[j] - extra, 2e-5) << k << " " << j;
      EXPECT_NEAR(out_.virtual_input[j], twin_out.virtual_input[j], 2e-5) << k << " " << j;
    }
    for (int i = 0; i < 4; ++i) {
      double t = 0;
      for (int j = 0; j < 4; ++j) t += c.mixer.allocation[i][j] * dv[j];
      dT[i] = decay * dT[i] + (1 - decay) * t;
      double from_w = 0;
      for (int m = 0; m < 4; ++m) from_w += c.mixer.allocation[i][m] * state_.lagged_command[m];
      EXPECT_NEAR(from_w, dT[i], 1e-5) << k << " " << i;
      EXPECT_NEAR(twin.predicted_thrust[i], dT[i], 1e-5) << k << " " << i;
      EXPECT_EQ(state_.predicted_thrust[i], 0.0f);  // the shared path keeps w, not dT
      moved = std::max(moved, std::abs(dT[i]));
    }
    for (int j = 0; j < 4; ++j) dv[j] = out_.virtual_input[j] - l.u_trim[j];
  }
  EXPECT_GT(moved, 1e-3);  // the predictor moved
  // A shared lag needs one decay for every rotor.
  hl_config bad = c;
  bad.lqr.lag_decay[3] = 0.95f;
  hl_state s{};
  EXPECT_EQ(hl_init(&s, &bad), HL_ERR_CONFIG);
  bad = c;
  bad.lqr.K_lagged[1][2] = __builtin_nanf("");
  EXPECT_EQ(hl_init(&s, &bad), HL_ERR_CONFIG);
  // The per-rotor law does not read K_lagged: a nonzero one is refused, not silently ignored.
  bad = per_rotor;
  bad.lqr.K_lagged[0][0] = 0.5f;
  EXPECT_EQ(hl_init(&s, &bad), HL_ERR_CONFIG);
  bad.lqr.K_lagged[0][0] = 0.0f;
  EXPECT_EQ(hl_init(&s, &bad), HL_OK);
}

TEST_F(ControllerTest, MixerKeepsRollPitchAndScalesYawFirst) {
  hl_config c = hl_test::BaseConfig(vehicle_.E);
  const float v[4] = {12.0f, 0.5f, -0.4f, 0.6f};  // yaw demand beyond what the rotors can add
  float motor[8], realised[4];
  int8_t sat[4] = {0, 0, 0, 0};
  const uint32_t flags = hl::core::MixAndCurve(c.mixer, v, motor, realised, sat);
  EXPECT_EQ(flags & HL_FLAG_LIMIT_ROLL_PITCH, 0u);
  EXPECT_TRUE(flags & HL_FLAG_LIMIT_YAW);
  EXPECT_FLOAT_EQ(realised[1], 0.5f);
  EXPECT_FLOAT_EQ(realised[2], -0.4f);
  EXPECT_GT(realised[3], 0.0f);
  EXPECT_LT(realised[3], 0.6f);
  EXPECT_EQ(sat[3], 1);
  EXPECT_EQ(sat[1], 0);
}

TEST_F(ControllerTest, MixerScalesRollPitchTogetherWhenTheyDoNotFitAndDropsYaw) {
  hl_config c = hl_test::BaseConfig(vehicle_.E);
  const float v[4] = {12.0f, 4.0f, 2.0f, 0.2f};
  float motor[8], realised[4];
  int8_t sat[4] = {0, 0, 0, 0};
  const uint32_t flags = hl::core::MixAndCurve(c.mixer, v, motor, realised, sat);
  EXPECT_TRUE(flags & HL_FLAG_LIMIT_ROLL_PITCH);
  EXPECT_TRUE(flags & HL_FLAG_LIMIT_YAW);
  EXPECT_NEAR(realised[1] / realised[2], 2.0f, 1e-5f) << "direction of the attitude demand kept";
  EXPECT_LT(realised[1], 4.0f);
  EXPECT_NEAR(realised[3], 0.0f, 1e-6f);
  EXPECT_EQ(sat[1], 1);
  EXPECT_EQ(sat[2], 1);
}

TEST_F(ControllerTest, MixerClipsCollectiveLastAndRealisesTheReportedVirtualInputs) {
  hl_config c = hl_test::BaseConfig(vehicle_.E);
  for (float thrust : {40.0f, 0.0f}) {
    const float v[4] = {thrust, 0.3f, -0.2f, 0.05f};
    float motor[8], realised[4];
    int8_t sat[4] = {0, 0, 0, 0};
    const uint32_t flags = hl::core::MixAndCurve(c.mixer, v, motor, realised, sat);
    EXPECT_TRUE(flags & (thrust > 1 ? HL_FLAG_LIMIT_THRUST_HIGH : HL_FLAG_LIMIT_THRUST_LOW));
    EXPECT_EQ(flags & (HL_FLAG_LIMIT_ROLL_PITCH | HL_FLAG_LIMIT_YAW), 0u);
    EXPECT_FLOAT_EQ(realised[1], 0.3f);
    EXPECT_FLOAT_EQ(realised[2], -0.2f);
    EXPECT_FLOAT_EQ(realised[3], 0.05f);
    // Invert the thrust curve per rotor and check E T = realised.
    float thrusts[4];
    for (int i = 0; i < 4; ++i) {
      const float cmd = motor[i];
      int k = std::min(3, static_cast<int>(cmd / 0.25f));
      thrusts[i] = c.mixer.curve_thrust_n[i][k] + (cmd - c.mixer.curve_command[i][k]) / c.mixer.curve_slope[i][k];
      EXPECT_GE(thrusts[i], c.mixer.thrust_min_n[i] - 1e-4f);
      EXPECT_LE(thrusts[i], c.mixer.thrust_max_n[i] + 1e-4f);
    }
    double vr[4];
    Realised(c, thrusts, vr);
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(vr[j], realised[j], 2e-4) << j;
  }
}

TEST_F(ControllerTest, NanInputGivesFailsafeAndLeavesStateUntouched) {
  hl_config c = hl_test::PidConfig(vehicle_.E);
  c.failsafe_command = 0.1f;
  Start(c);
  hl_input in = Hover(0);
  in.setpoint[HL_SP_ROLL] = 0.2f;
  for (int k = 0; k < 10; ++k) hl_step(&state_, &c, &in, &out_);
  state_.failsafe = HL_FAILSAFE_RECOVERY_STEPS;  // compare everything but the failsafe count
  const hl_state before = state_;
  for (float bad : {NAN, INFINITY, -INFINITY}) {
    hl_input broken = in;
    broken.state[HL_Q] = bad;
    hl_step(&state_, &c, &broken, &out_);
    EXPECT_TRUE(out_.flags & HL_FLAG_FAILSAFE);
    EXPECT_TRUE(out_.flags & HL_FLAG_INPUT_INVALID);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(out_.motor[i], 0.1f);
    EXPECT_EQ(std::memcmp(&before, &state_, sizeof state_), 0);
  }
  hl_input broken = in;
  broken.setpoint[HL_SP_YAW] = NAN;
  hl_step(&state_, &c, &broken, &out_);
  EXPECT_TRUE(out_.flags & HL_FLAG_FAILSAFE);
  // Finite inputs that overflow the arithmetic are caught too, without a commit.
  broken = in;
  broken.setpoint[HL_SP_Z] = 3e38f;
  broken.state[HL_Z] = -3e38f;
  hl_step(&state_, &c, &broken, &out_);
  EXPECT_TRUE(out_.flags & HL_FLAG_FAILSAFE);
  EXPECT_EQ(std::memcmp(&before, &state_, sizeof state_), 0);
  for (int k = 1; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) hl_step(&state_, &c, &in, &out_);
  EXPECT_EQ(out_.flags, HL_FLAG_FAILSAFE) << "still counting good steps";
  hl_step(&state_, &c, &in, &out_);
  EXPECT_EQ(out_.flags & HL_FLAG_FAILSAFE, 0u);
}

TEST_F(ControllerTest, StaleEstimateGivesFailsafeUntilAFreshOneArrives) {
  hl_config c = hl_test::LqrConfig(vehicle_.E);
  Start(c);
  hl_input in = Hover(1000000);
  hl_step(&state_, &c, &in, &out_);
  ASSERT_EQ(out_.flags & HL_FLAG_FAILSAFE, 0u);
  const hl_state before = state_;
  in.now_us += 20001;  // estimate_time_us unchanged: one microsecond past the timeout
  hl_step(&state_, &c, &in, &out_);
  EXPECT_TRUE(out_.flags & HL_FLAG_INPUT_STALE);
  EXPECT_TRUE(out_.flags & HL_FLAG_FAILSAFE);
  hl_state compare = state_;
  compare.failsafe = before.failsafe;
  EXPECT_EQ(std::memcmp(&before, &compare, sizeof compare), 0);
  in.now_us = in.estimate_time_us + 20000;  // exactly the timeout: still fresh
  hl_step(&state_, &c, &in, &out_);
  EXPECT_EQ(out_.flags, HL_FLAG_FAILSAFE) << "fresh, but the first good step of the recovery count";
  EXPECT_EQ(state_.failsafe, HL_FAILSAFE_RECOVERY_STEPS - 1);
  for (int k = 1; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) hl_step(&state_, &c, &in, &out_);
  EXPECT_EQ(out_.flags & HL_FLAG_FAILSAFE, 0u);
}

TEST_F(ControllerTest, DisarmedOutputsDisarmedCommandAndArmingResetsIntegrators) {
  hl_config c = hl_test::LqrConfig(vehicle_.E);
  c.disarmed_command = 0.05f;
  Start(c);
  hl_input in = Hover(0);
  in.state[HL_Z] = 0.5f;
  for (int k = 0; k < 10; ++k) hl_step(&state_, &c, &in, &out_);
  EXPECT_NE(state_.integrator[0], 0.0f);
  hl_disarm(&state_);
  hl_step(&state_, &c, &in, &out_);
  EXPECT_TRUE(out_.flags & HL_FLAG_DISARMED);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(out_.motor[i], 0.05f);
  ASSERT_EQ(hl_arm(&state_), HL_OK);
  EXPECT_EQ(state_.integrator[0], 0.0f);
  hl_state fresh{};
  EXPECT_EQ(hl_arm(&fresh), HL_ERR_NOT_READY) << "arming before init";
}

TEST_F(ControllerTest, InitRejectsBadConfigs) {
  hl_config c = hl_test::LqrConfig(vehicle_.E);
  hl_config bad = c;
  bad.mixer.rotor_count = 9;
  EXPECT_EQ(hl_init(&state_, &bad), HL_ERR_CONFIG);
  bad = c;
  bad.lqr.K[2][3] = NAN;
  EXPECT_EQ(hl_init(&state_, &bad), HL_ERR_CONFIG);
  bad = c;
  bad.mixer.curve_thrust_n[1][2] = bad.mixer.curve_thrust_n[1][1];
  EXPECT_EQ(hl_config_derive(&bad), HL_ERR_CONFIG);
  bad = c;
  bad.mixer.allocation[0][0] = -0.1f;
  EXPECT_EQ(hl_config_derive(&bad), HL_ERR_CONFIG);
  EXPECT_EQ(hl_init(&state_, &c), HL_OK);
}

// 10^5 random inputs, a quarter of the entries drawn from NaN, +-Inf,
// denormals, huge values and stale stamps: commands stay finite in [0, 1].
TEST_F(ControllerTest, RandomInputsIncludingNanInfDenormalsGiveFiniteCommandsInUnitInterval) {
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<float> uniform(-3.0f, 3.0f);
  std::uniform_int_distribution<int> pick(0, 15);
  const float specials[] = {NAN, INFINITY, -INFINITY, 1e-40f, -1e-42f, 3e38f, -3e38f, 0.0f, -0.0f, 1e6f, 99.0f};
  for (hl_config c : {hl_test::PidConfig(vehicle_.E), hl_test::LqrConfig(vehicle_.E)}) {
    c.pid.tilt_compensation = 1;
    Start(c);
    int failsafes = 0, normal = 0;
    for (int n = 0; n < 100000; ++n) {
      hl_input in;
      for (float& s : in.state) s = pick(rng) < 12 ? uniform(rng) : specials[pick(rng) % 11];
      for (float& s : in.setpoint) s = pick(rng) < 14 ? uniform(rng) : specials[pick(rng) % 11];
      in.now_us = static_cast<uint32_t>(n) * 2000u;
      in.estimate_time_us = pick(rng) == 0 ? in.now_us - 100000u : in.now_us;
      // Most steps have a bad entry: with the recovery count running, almost none would reach
      // the controller. Every step starts from a cleared failsafe (the count has its own tests).
      state_.failsafe = 0;
      hl_step(&state_, &c, &in, &out_);
      (out_.flags & HL_FLAG_FAILSAFE) ? ++failsafes : ++normal;
      for (int i = 0; i < 4; ++i) {
        ASSERT_TRUE(std::isfinite(out_.motor[i])) << n;
        ASSERT_GE(out_.motor[i], 0.0f) << n;
        ASSERT_LE(out_.motor[i], 1.0f) << n;
      }
      for (float x : state_.integrator) ASSERT_TRUE(std::isfinite(x));
      for (float x : state_.rate_filter) ASSERT_TRUE(std::isfinite(x));
    }
    EXPECT_GT(failsafes, 1000);
    EXPECT_GT(normal, 1000);
  }
}

}  // namespace

namespace {

// Every float thrust from the first knot to the last that the step can see: the knots, their
// float neighbours, the cell boundaries' neighbourhoods, and a dense sweep.
std::vector<float> ThrustProbes(const hl_mixer_config& m, int i) {
  std::vector<float> t;
  const float x0 = m.curve_thrust_n[i][0], xl = m.curve_thrust_n[i][m.curve_points - 1];
  for (int k = 0; k < m.curve_points; ++k)
    for (float x = m.curve_thrust_n[i][k], n = 0; n < 3; ++n) {
      t.push_back(x);
      t.push_back(std::nextafter(x, -1e9f));
      t.push_back(std::nextafter(x, 1e9f));
      x = std::nextafter(x, 1e9f);
    }
  for (int c = 0; c <= HL_CURVE_CELLS; ++c) {
    const float b = x0 + (xl - x0) * static_cast<float>(c) / HL_CURVE_CELLS;
    t.push_back(b);
    t.push_back(std::nextafter(b, -1e9f));
    t.push_back(std::nextafter(b, 1e9f));
  }
  for (int s = 0; s <= 100000; ++s) t.push_back(x0 + (xl - x0) * static_cast<float>(s) * 1e-5f);
  std::vector<float> in_range;
  for (float x : t)
    if (x >= x0 && x <= xl) in_range.push_back(x);
  return in_range;
}

}  // namespace

TEST_F(ControllerTest, CurveCellTableGivesTheSearchedSegmentForEveryThrust) {
  hl_config c = hl_test::PidConfig(vehicle_.E);
  ASSERT_EQ(c.mixer.curve_cells_usable, 1);
  // Rotor 3: 16 knots evenly spaced in rotor speed like `hoverlab design` writes (dji-f450:
  // 0.72 .. 43.2 N), the narrowest segment 1.2 cells wide.
  c.mixer.curve_points = 16;
  for (int i = 0; i < 4; ++i) {
    c.mixer.thrust_max_n[i] = 43.2f;
    for (int k = 0; k < 16; ++k) {
      const float s = 0.12f + 0.88f * static_cast<float>(k) / 15.0f;
      c.mixer.curve_thrust_n[i][k] = (i == 3 ? 43.2f : 30.0f + 2.0f * static_cast<float>(i)) * s * s;
      c.mixer.curve_command[i][k] = s;
    }
  }
  ASSERT_EQ(hl_config_derive(&c), HL_OK);
  ASSERT_EQ(c.mixer.curve_cells_usable, 1);
  for (int i = 0; i < c.mixer.rotor_count; ++i) {
    for (float t : ThrustProbes(c.mixer, i)) {
      const int searched = hl::core::CurveSegment<0>(c.mixer.curve_thrust_n[i], c.mixer.curve_points, t);
      int k = c.mixer.curve_cell_segment[i][hl::core::CurveCell(c.mixer, i, t)];
      k += t > c.mixer.curve_thrust_n[i][k + 1];
      ASSERT_EQ(k, searched) << "rotor " << i << " t " << t;
    }
  }
}

TEST_F(ControllerTest, CurveWithTwoKnotsInOneCellFallsBackToTheSearch) {
  hl_config c = hl_test::PidConfig(vehicle_.E);
  for (int i = 0; i < 4; ++i) {  // knots 1 and 2 within 2 mN of knot 0: one cell spans three segments
    c.mixer.curve_thrust_n[i][1] = c.mixer.curve_thrust_n[i][0] + 1e-3f;
    c.mixer.curve_thrust_n[i][2] = c.mixer.curve_thrust_n[i][0] + 2e-3f;
  }
  ASSERT_EQ(hl_config_derive(&c), HL_OK);
  EXPECT_EQ(c.mixer.curve_cells_usable, 0);
  Start(c);
  hl_input in = Hover(0);
  hl_step(&state_, &c, &in, &out_);
  for (int i = 0; i < 4; ++i) {
    EXPECT_GT(out_.motor[i], 0.0f);
    EXPECT_LT(out_.motor[i], 1.0f);
  }
  // A table entry that would index past the curve is refused.
  hl_config bad = hl_test::PidConfig(vehicle_.E);
  bad.mixer.curve_cell_segment[2][5] = static_cast<uint8_t>(bad.mixer.curve_points - 1);
  EXPECT_EQ(hl_init(&state_, &bad), HL_ERR_CONFIG);
}

// Rotor i's shares of a demand as the mixer forms them (hl_rotor_plan).
struct Shares {
  float rp[8], full[8];
};
Shares SharesOf(const hl_config& c, const float* v) {
  Shares s{};
  for (int i = 0; i < c.mixer.rotor_count; ++i) {
    const hl_rotor_plan& r = c.mixer.rotor[i];
    s.rp[i] = r.share[0] * v[1] + r.share[1] * v[2];
    s.full[i] = s.rp[i] + r.share[2] * v[3];
  }
  return s;
}

// With unequal rotor limits, yaw can make room for roll/pitch. A demand that fits as a whole
// is realised as it is, although roll/pitch alone would not fit: no authority is given up.
TEST_F(ControllerTest, MixerKeepsAWholeDemandThatFitsEvenWhenRollPitchAloneWouldNot) {
  hl_config c = hl_test::BaseConfig(vehicle_.E);
  // Rotor 0's floor and rotor 2's ceiling make (2, 0) the tightest pair for roll; yaw lowers
  // rotor 2 against rotor 0 (test_vehicle.h: spins +, +, -, -).
  const float tmin[4] = {1.5f, 0.3f, 0.3f, 0.3f}, tmax[4] = {7.0f, 7.0f, 5.0f, 7.0f};
  for (int i = 0; i < 4; ++i) {
    c.mixer.thrust_min_n[i] = tmin[i];
    c.mixer.thrust_max_n[i] = tmax[i];
  }
  ASSERT_EQ(hl_config_derive(&c), HL_OK);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> torque(-2.0f, 2.0f), thrust(2.0f, 26.0f);
  int found = 0;
  for (int n = 0; n < 200000 && found < 50; ++n) {
    const float v[4] = {thrust(rng), torque(rng), torque(rng), 0.6f * torque(rng)};
    const Shares s = SharesOf(c, v);
    if (!(hl::core::MaxFeasibleScale(c.mixer, nullptr, s.rp) < 1.0f)) continue;
    if (hl::core::MaxFeasibleScale(c.mixer, nullptr, s.full) < 1.0f) continue;
    ++found;
    float motor[8], realised[4];
    int8_t sat[4] = {0, 0, 0, 0};
    const uint32_t flags = hl::core::MixAndCurve(c.mixer, v, motor, realised, sat);
    EXPECT_EQ(flags & (HL_FLAG_LIMIT_ROLL_PITCH | HL_FLAG_LIMIT_YAW), 0u) << n;
    for (int j = 1; j < 4; ++j) EXPECT_EQ(realised[j], v[j]) << n << " " << j;
    EXPECT_EQ(sat[1] | sat[2] | sat[3], 0);
  }
  EXPECT_GE(found, 50) << "no demand of this kind found: the test would not test anything";
}

// The nominal path (every rotor inside its range: no interval, no clamp) gives the bits the
// desaturation gives for the same demand, and leaves only demands outside a range to it.
TEST_F(ControllerTest, MixerNominalPathEqualsTheDesaturationWhereNothingSaturates) {
  const hl_config c = hl_test::BaseConfig(vehicle_.E);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> torque(-0.6f, 0.6f), thrust(1.0f, 28.0f);
  int nominal = 0, saturated = 0;
  for (int n = 0; n < 50000; ++n) {
    const float v[4] = {thrust(rng), torque(rng), torque(rng), 0.3f * torque(rng)};
    float motor[8], realised[4], motor_d[8], realised_d[4];
    int8_t sat[4] = {0, 0, 0, 0}, sat_d[4] = {0, 0, 0, 0};
    const uint32_t flags = hl::core::FloatMixer<0, 0>::Run(c.mixer, v, true, motor, realised, sat);
    const uint32_t flags_d = hl::core::FloatMixer<0, 0>::Desaturate(
        c.mixer, hl::core::FloatMixer<0, 0>::Virtual{{v[0], v[1], v[2], v[3]}}, motor_d, realised_d, sat_d);
    EXPECT_EQ(flags, flags_d) << n;
    if (flags != 0) {
      ++saturated;
      continue;
    }
    ++nominal;
    EXPECT_EQ(0, std::memcmp(motor, motor_d, sizeof motor)) << n;
    EXPECT_EQ(0, std::memcmp(realised, realised_d, sizeof realised)) << n;
  }
  EXPECT_GT(nominal, 1000);
  EXPECT_GT(saturated, 1000);
}

// Commands need no clamp: the derived slopes keep every segment's far end, as the step computes
// it, in [0, 1], and hl_init refuses slopes that do not. Curves whose end commands are exactly
// 0 and 1 with knots at awkward floats need the rounding towards 0 now and then.
TEST_F(ControllerTest, DerivedSlopesKeepEveryCommandInTheUnitIntervalWithoutAClamp) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  int rounded = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    hl_config c = hl_test::LqrConfig(vehicle_.E);
    hl_mixer_config& m = c.mixer;
    // Commands from 0 to 1 (or 1 to 0, half the time) through arbitrary values in between.
    const float first = trial % 2 ? 1.0f : 0.0f;
    for (int i = 0; i < 4; ++i) {
      float x = 0.1f + 0.2f * unit(rng);
      for (int k = 0; k < m.curve_points; ++k) {
        m.curve_command[i][k] = k == 0 ? first : (k + 1 == m.curve_points ? 1.0f - first : unit(rng));
        m.curve_thrust_n[i][k] = x;
        x += 0.5f + 3.0f * unit(rng);
      }
      m.thrust_max_n[i] = m.curve_thrust_n[i][m.curve_points - 1];
      m.thrust_min_n[i] = m.curve_thrust_n[i][0];
    }
    ASSERT_EQ(hl_config_derive(&c), HL_OK);
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k + 1 < m.curve_points; ++k) {
        const float dx = m.curve_thrust_n[i][k + 1] - m.curve_thrust_n[i][k];
        const float plain = (m.curve_command[i][k + 1] - m.curve_command[i][k]) / dx;
        const float plain_end = m.curve_command[i][k] + dx * plain;
        if (!(plain_end >= 0.0f && plain_end <= 1.0f)) ++rounded;
        const float end = hl::core::CurveSegmentEnd(m, i, k);
        EXPECT_GE(end, 0.0f);
        EXPECT_LE(end, 1.0f);
      }
    // Thrusts across the whole range, ends included: commands in [0, 1] from the unclamped curve.
    for (int i = 0; i < 4; ++i)
      for (int n = 0; n <= 200; ++n) {
        const float t = n == 200 ? m.curve_hi[i] : m.curve_lo[i] + (m.curve_hi[i] - m.curve_lo[i]) * (n / 200.0f);
        const float cmd = hl::core::FloatMixer<0, 0>::Curve(m, i, t);
        EXPECT_GE(cmd, 0.0f);
        EXPECT_LE(cmd, 1.0f);
      }
    EXPECT_EQ(hl_init(&state_, &c), HL_OK);
  }
  EXPECT_GT(rounded, 0) << "no slope needed rounding: the test would not test the rounding";
  // A slope that overshoots 1 at its segment's end is refused.
  hl_config c = hl_test::LqrConfig(vehicle_.E);
  ASSERT_EQ(hl_init(&state_, &c), HL_OK);
  const int last = c.mixer.curve_points - 2;
  c.mixer.curve_slope[1][last] *= 1.001f;
  c.mixer.curve_knot[1][last].slope = c.mixer.curve_slope[1][last];
  EXPECT_EQ(hl_init(&state_, &c), HL_ERR_CONFIG);
}

// The per-rotor plan and the knot table are derived copies: a config whose copies disagree with
// the tables they come from is refused rather than flown.
TEST_F(ControllerTest, InitRefusesAPlanThatDoesNotMatchItsTables) {
  const hl_config c = hl_test::LqrConfig(vehicle_.E);
  ASSERT_EQ(hl_init(&state_, &c), HL_OK);
  hl_config bad = c;
  bad.mixer.rotor[1].share[0] = std::nextafter(bad.mixer.rotor[1].share[0], 1.0f);
  EXPECT_EQ(hl_init(&state_, &bad), HL_ERR_CONFIG);
  bad = c;
  bad.mixer.rotor[2].thrust_hi = bad.mixer.rotor[2].thrust_hi * 1.5f;
  EXPECT_EQ(hl_init(&state_, &bad), HL_ERR_CONFIG);
  bad = c;
  bad.mixer.curve_knot[3][2].command = 0.4f;
  EXPECT_EQ(hl_init(&state_, &bad), HL_ERR_CONFIG);
  bad = c;
  bad.mixer.rotor[0].thrust_gain = 2.0f * bad.mixer.rotor[0].thrust_gain;
  EXPECT_EQ(hl_init(&state_, &bad), HL_ERR_CONFIG);
}

// Finite inputs whose position error overflows float arithmetic are bad input even where the
// controller does not run (disarmed): the vehicle is not armed on them. The PID fixture has no
// y loop, so only the input check can see this error.
TEST_F(ControllerTest, ArmingIsRefusedOnFiniteInputsWhosePositionErrorOverflows) {
  for (hl_config c : {hl_test::PidConfig(vehicle_.E), hl_test::LqrConfig(vehicle_.E)}) {
    ASSERT_EQ(hl_init(&state_, &c), HL_OK);
    hl_input in = Hover(0);
    in.state[HL_Y] = 3e38f;
    in.setpoint[HL_SP_Y] = -3e38f;
    for (int k = 0; k < 2 * HL_FAILSAFE_RECOVERY_STEPS; ++k) {
      hl_step(&state_, &c, &in, &out_);
      EXPECT_EQ(out_.flags, HL_FLAG_DISARMED | HL_FLAG_INPUT_INVALID) << k;
    }
    EXPECT_EQ(hl_arm(&state_), HL_ERR_NOT_READY);
    in.setpoint[HL_SP_Y] = 3e38f;  // the same finite values, an error of 0: good input
    for (int k = 0; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) hl_step(&state_, &c, &in, &out_);
    EXPECT_EQ(out_.flags, HL_FLAG_DISARMED);
    EXPECT_EQ(hl_arm(&state_), HL_OK);
  }
}
