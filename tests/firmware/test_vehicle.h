// Hand-built configs for the firmware unit tests (no codegen involved): a
// quad X whose rotors are NOT interchangeable (different thrust limits and
// arm lengths), so a mixer that ignores the per-rotor data cannot pass.
#pragma once

#include <cmath>
#include <cstring>

#include "firmware/hl_controller.h"

namespace hl_test {

// effectiveness E (4 x 4): v = E T; allocation = E^-1 (Gauss-Jordan).
inline void QuadAllocation(float allocation[HL_MAX_ROTORS][HL_NUM_VIRTUAL], double E[4][4]) {
  const double arm[4] = {0.16, 0.15, 0.17, 0.16};
  const double angle[4] = {-M_PI / 4, 3 * M_PI / 4, M_PI / 4, -3 * M_PI / 4};
  const double spin[4] = {1, 1, -1, -1};  // +1 CCW: negative yaw reaction
  for (int i = 0; i < 4; ++i) {
    const double x = arm[i] * std::cos(angle[i]), y = arm[i] * std::sin(angle[i]);
    E[0][i] = 1;
    E[1][i] = y;
    E[2][i] = -x;
    E[3][i] = -spin[i] * 0.016;
  }
  double M[4][8];
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 8; ++c) M[r][c] = c < 4 ? E[r][c] : (c - 4 == r ? 1 : 0);
  for (int c = 0; c < 4; ++c) {
    int p = c;
    for (int r = c; r < 4; ++r)
      if (std::fabs(M[r][c]) > std::fabs(M[p][c])) p = r;
    for (int k = 0; k < 8; ++k) std::swap(M[c][k], M[p][k]);
    const double pv = M[c][c];
    for (int k = 0; k < 8; ++k) M[c][k] /= pv;
    for (int r = 0; r < 4; ++r) {
      if (r == c) continue;
      const double f = M[r][c];
      for (int k = 0; k < 8; ++k) M[r][k] -= f * M[c][k];
    }
  }
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) allocation[i][j] = static_cast<float>(M[i][4 + j]);
}

inline void FillMixer(hl_config* c, double E[4][4]) {
  hl_mixer_config& m = c->mixer;
  m.rotor_count = 4;
  m.curve_points = 5;
  QuadAllocation(m.allocation, E);
  const float tmax[4] = {7.0f, 6.5f, 7.0f, 7.5f};
  for (int i = 0; i < 4; ++i) {
    m.thrust_min_n[i] = 0.3f;
    m.thrust_max_n[i] = tmax[i];
    for (int k = 0; k < 5; ++k) {  // command = sqrt-ish: T = Tmin + (Tmax - Tmin) c^2
      const float cmd = 0.25f * static_cast<float>(k);
      m.curve_command[i][k] = cmd;
      m.curve_thrust_n[i][k] = 0.3f + (tmax[i] - 0.3f) * cmd * cmd;
    }
  }
}

inline hl_config BaseConfig(double E[4][4]) {
  hl_config c;
  std::memset(&c, 0, sizeof c);
  c.loop_rate_hz = 500.0f;
  c.dt_s = 0.002f;
  c.hover_thrust_n = 9.67f;
  c.stale_timeout_us = 20000;
  c.max_abs_angle_rad = 100.0f;
  c.failsafe_command = 0.0f;
  c.disarmed_command = 0.0f;
  FillMixer(&c, E);
  hl_config_derive(&c);
  return c;
}

inline hl_axis_config Axis(uint8_t measured, uint8_t rate, uint8_t setpoint, uint8_t output, float kp, float ki,
                           float kd, float integrator_limit, float output_limit) {
  hl_axis_config a;
  a.kp = kp;
  a.ki = ki;
  a.kd = kd;
  a.derivative_alpha = static_cast<float>(1.0 - std::exp(-100.0 * 0.002));
  a.integrator_limit = integrator_limit;
  a.output_limit = output_limit;
  a.measured_index = measured;
  a.rate_index = rate;
  a.setpoint_index = setpoint;
  a.output_index = output;
  return a;
}

inline hl_config PidConfig(double E[4][4]) {
  hl_config c = BaseConfig(E);
  c.kind = HL_CONTROLLER_PID_AXES;
  c.pid.axis_count = 4;
  c.pid.tilt_compensation = 0;
  c.pid.tilt_cos_min = 0.5f;
  c.pid.axes[0] = Axis(HL_ROLL, HL_P, HL_SP_ROLL, HL_V_TAU_X, 3.28f, 1.5f, 0.23f, 0.3f, 1.5f);
  c.pid.axes[1] = Axis(HL_PITCH, HL_Q, HL_SP_PITCH, HL_V_TAU_Y, 3.28f, 1.5f, 0.23f, 0.3f, 1.5f);
  c.pid.axes[2] = Axis(HL_YAW, HL_R, HL_SP_YAW, HL_V_TAU_Z, 0.94f, 0.5f, 0.165f, 0.1f, 0.3f);
  c.pid.axes[3] = Axis(HL_Z, HL_VZ, HL_SP_Z, HL_V_THRUST, 15.8f, 8.0f, 6.3f, 3.0f, 12.0f);
  return c;
}

inline hl_config LqrConfig(double E[4][4]) {
  hl_config c = BaseConfig(E);
  c.kind = HL_CONTROLLER_STATE_FEEDBACK;
  hl_lqr_config& l = c.lqr;
  l.u_trim[0] = 9.67f;
  l.K[0][HL_Z] = 12.27f;
  l.K[0][HL_VZ] = 5.66f;
  l.K[1][HL_Y] = -0.22f;
  l.K[1][HL_VY] = -0.21f;
  l.K[1][HL_ROLL] = 0.744f;
  l.K[1][HL_P] = 0.121f;
  l.K[2][HL_X] = 0.22f;
  l.K[2][HL_VX] = 0.21f;
  l.K[2][HL_PITCH] = 0.744f;
  l.K[2][HL_Q] = 0.121f;
  l.K[3][HL_YAW] = 0.365f;
  l.K[3][HL_R] = 0.125f;
  l.integral_count = 2;
  l.integral_state_index[0] = HL_Z;
  l.integral_state_index[1] = HL_YAW;
  l.Ki[0][0] = 6.29f;
  l.Ki[3][1] = 0.14f;
  l.integrator_limit[0] = 2.0f;
  l.integrator_limit[1] = 1.0f;
  return c;
}

inline hl_input Hover(uint32_t now_us) {
  hl_input in;
  std::memset(&in, 0, sizeof in);
  in.state[HL_Z] = 1.0f;
  in.setpoint[HL_SP_Z] = 1.0f;
  in.now_us = now_us;
  in.estimate_time_us = now_us;
  return in;
}

// hl_init, then HL_FAILSAFE_RECOVERY_STEPS disarmed steps on a good hover estimate (hl_arm refuses
// before: failsafe is active from init), then hl_arm. Returns the first status that is not HL_OK.
inline hl_status InitAndArm(hl_state* state, const hl_config& c) {
  const hl_status init = hl_init(state, &c);
  if (init != HL_OK) return init;
  for (int k = 0; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) {
    const hl_input in = Hover(0);
    hl_output out;
    hl_step(state, &c, &in, &out);
  }
  return hl_arm(state);
}

}  // namespace hl_test
