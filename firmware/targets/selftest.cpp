// Self-test program: runs every generated controller (hoverlab_gains.h from
// the gains directory) on a fixed input sequence and prints each step's outputs
// and state as exact hex words. The sequence (Timeline below): arming refused
// right after init and while failsafe is active, accepted after
// HL_FAILSAFE_RECOVERY_STEPS good steps; hover with deterministic perturbations,
// a saturating setpoint step, a tumble and a setpoint far below (the mixer's
// slow paths), a denormal; NaNs, Infs, an overflowing error, a stale estimate
// while armed, the recovery count restarted by a bad step within it; disarming,
// a bad input while disarmed, arming refused and then accepted again.
// The same source builds for the host (stdout) and the Cortex-M images
// (semihosting); tests/firmware compares the two.
#include <stdint.h>

#include "hoverlab_gains.h"
#include "firmware/targets/semihost.h"

namespace {

char line[512];
int pos = 0;

void Put(const char* s) {
  while (*s && pos < static_cast<int>(sizeof line) - 2) line[pos++] = *s++;
}
void Hex(uint32_t x) {
  static const char digits[] = "0123456789abcdef";
  char b[10];
  b[0] = ' ';
  for (int i = 0; i < 8; ++i) b[1 + i] = digits[(x >> (28 - 4 * i)) & 0xFu];
  b[9] = 0;
  Put(b);
}
[[maybe_unused]] void Float(float f) {
  uint32_t u;
  __builtin_memcpy(&u, &f, sizeof u);
  Hex(u);
}
void EndLine() {
  line[pos++] = '\n';
  line[pos] = 0;
  hl_semihost_write(line);
  pos = 0;
}

uint32_t lcg = 12345u;
float Noise(float amplitude) {  // uniform in [-amplitude, amplitude], exact int -> float
  lcg = lcg * 1664525u + 1013904223u;
  const int32_t r = static_cast<int32_t>((lcg >> 8) % 2001u) - 1000;
  return amplitude * (static_cast<float>(r) * 0.001f);
}

// Step k of the sequence. Disarmed until the arm after step 15; armed 16..79 (bad input
// 52..58 and 64, failsafe held through 73, control again from 74); disarmed 80..93 (NaN at 83);
// armed again from 94.
constexpr int kSteps = 100;
constexpr int kDisarmBefore = 80;
// Steps after which hl_arm is tried: refused (stale at 5, one good step short at 14, NaN at 83),
// accepted (15, 93).
bool TryArmAfter(int k) { return k == 5 || k == 14 || k == 15 || k == 83 || k == 93; }

void MakeInput(int k, hl_input* in) {
  const float amp[HL_NUM_STATES] = {0.05f, 0.05f, 0.05f, 0.1f, 0.1f, 0.1f, 0.05f, 0.05f, 0.1f, 0.3f, 0.3f, 0.2f};
  for (int i = 0; i < HL_NUM_STATES; ++i) in->state[i] = Noise(amp[i]);
  in->state[HL_Z] += 1.0f;
  for (int i = 0; i < HL_NUM_SETPOINTS; ++i) in->setpoint[i] = 0.0f;
  in->setpoint[HL_SP_Z] = 1.0f;
  in->now_us = static_cast<uint32_t>(k) * 2000u + 100000u;
  in->estimate_time_us = in->now_us;
  if (k == 5 || k == 56 || k == 57 || k == 64) in->estimate_time_us = in->now_us - 50000u;  // stale
  if (k >= 30 && k < 45) {  // saturating step: climb 5 m, roll 0.8 rad, yaw 2.5 rad
    in->setpoint[HL_SP_Z] = 6.0f;
    in->setpoint[HL_SP_ROLL] = 0.8f;
    in->setpoint[HL_SP_YAW] = 2.5f;
  }
  // The mixer's slow paths: a tumble far from the setpoint (float: beyond the rotors' roll/pitch
  // and yaw authority, so both are scaled; fixed point: the largest error inside its declared
  // input ranges), then a setpoint far below (the collective clipped low).
  if (k >= 45 && k < 48) {
#if defined(HLG_NUMERIC_FLOAT)
    const float big = 1.0f;
#else
    const float big = 0.0f;
#endif
    in->state[HL_ROLL] = 1.4f + 0.6f * big;
    in->state[HL_PITCH] = -1.4f - 0.1f * big;
    in->state[HL_YAW] = 1.4f + 1.6f * big;
    in->state[HL_P] = 15.0f + 45.0f * big;
    in->state[HL_Q] = -15.0f - 35.0f * big;
    in->state[HL_R] = -15.0f - 25.0f * big;
  }
  if (k >= 48 && k < 51) in->setpoint[HL_SP_Z] = -19.0f;
  if (k == 51) in->state[HL_P] = 1e-40f;  // denormal: good input
  if (k == 52 || k == 83) in->state[HL_ROLL] = __builtin_nanf("");
  if (k == 53) in->state[HL_VZ] = __builtin_inff();
  // Non-finite values in columns an attitude-altitude K leaves out (the image skips those
  // products and probes the errors instead): NaN x, -Inf vx, and finite x, y whose error
  // overflows (3e38 - -3e38).
  if (k == 54) in->state[HL_X] = __builtin_nanf("");
  if (k == 55) {
    in->state[HL_Y] = 3e38f;
    in->setpoint[HL_SP_Y] = -3e38f;
  }
  if (k == 58) in->state[HL_VX] = -__builtin_inff();
}

// "c NAME arm K STATUS COUNT": hl_arm's (hl_qarm's) answer after step k and the failsafe count.
void PutArm(const char* name, int k, uint32_t status, uint32_t count) {
  Put("c ");
  Put(name);
  Put(" arm");
  Hex(static_cast<uint32_t>(k));
  Hex(status);
  Hex(count);
  EndLine();
}

#if defined(HLG_NUMERIC_FLOAT)
void Run(const char* name, const hl_config* config) {
  hl_state state;
  Put("init ");
  Put(name);
  Hex(static_cast<uint32_t>(hl_init(&state, config)));
  Hex(static_cast<uint32_t>(hl_arm(&state)));  // refused: no estimate seen yet
  EndLine();
  lcg = 12345u;
  for (int k = 0; k < kSteps; ++k) {
    if (k == kDisarmBefore) hl_disarm(&state);
    hl_input in;
    MakeInput(k, &in);
    hl_output out;
    hl_step(&state, config, &in, &out);
    Put("c ");
    Put(name);
    Hex(static_cast<uint32_t>(k));
    Put(" f");
    Hex(out.flags);
    Put(" r");
    Hex(state.failsafe);
    Hex(state.armed);
    Put(" m");
    for (int i = 0; i < HLG_ROTOR_COUNT; ++i) Float(out.motor[i]);
    Put(" v");
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) Float(out.virtual_input[j]);
    Put(" s");
    for (int j = 0; j < 4; ++j) Float(state.integrator[j]);
    Put(" p");  // the LQR predictor's state: dT (per rotor), w (shared lag), dv
    for (int i = 0; i < HLG_ROTOR_COUNT; ++i) Float(state.predicted_thrust[i]);
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) Float(state.lagged_command[j]);
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) Float(state.previous_command[j]);
    EndLine();
    if (TryArmAfter(k)) PutArm(name, k, static_cast<uint32_t>(hl_arm(&state)), state.failsafe);
  }
}
#define HL_RUN(name) Run(#name, &hlg_##name##_config);
#else
constexpr int kLagStates = HLG_ROTOR_COUNT > HL_NUM_VIRTUAL ? HLG_ROTOR_COUNT : HL_NUM_VIRTUAL;
void Run(const char* name, const hl_qconfig* config) {
  hl_qstate state;
  Put("init ");
  Put(name);
#if HLG_WORD_BITS == 15
  Hex(static_cast<uint32_t>(hl_q15_init(&state, config)));
#else
  Hex(static_cast<uint32_t>(hl_q31_init(&state, config)));
#endif
  Hex(static_cast<uint32_t>(hl_qarm(&state)));  // refused: no estimate seen yet
  EndLine();
  lcg = 12345u;
  for (int k = 0; k < kSteps; ++k) {
    if (k == kDisarmBefore) hl_qdisarm(&state);
    hl_input si;
    MakeInput(k, &si);
    hl_qinput in;
    hl_qinput_from_si(&si, &in);
    hl_qoutput out;
#if HLG_WORD_BITS == 15
    hl_q15_step(&state, config, &in, &out);
#else
    hl_q31_step(&state, config, &in, &out);
#endif
    Put("c ");
    Put(name);
    Hex(static_cast<uint32_t>(k));
    Put(" f");
    Hex(out.flags);
    Put(" r");
    Hex(state.failsafe);
    Hex(state.armed);
    Put(" m");
    for (int i = 0; i < HLG_ROTOR_COUNT; ++i) Hex(static_cast<uint32_t>(out.motor[i]));
    Put(" v");
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) Hex(static_cast<uint32_t>(out.virtual_input[j]));
    Put(" s");
    for (int j = 0; j < 4; ++j) Hex(static_cast<uint32_t>(state.integrator[j]));
    Put(" p");  // the LQR predictor's state: the lag states (dT per rotor or w), dv
    for (int i = 0; i < kLagStates; ++i) Hex(static_cast<uint32_t>(state.lag_state[i]));
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) Hex(static_cast<uint32_t>(state.previous_command[j]));
    EndLine();
    if (TryArmAfter(k)) PutArm(name, k, static_cast<uint32_t>(hl_qarm(&state)), state.failsafe);
  }
}
#define HL_RUN(name) Run(#name, &hlg_##name##_config);
#endif

}  // namespace

int main() {
  HLG_CONTROLLER_LIST(HL_RUN)
  hl_semihost_write("done\n");
  return 0;
}
