// Instruction-count benchmark image: for each generated controller, arm it,
// run warm-up steps on a hover input (no limit hit), then run ONE step between
// the markers hl_bench_begin / hl_bench_end, then one step of a large attitude error
// that saturates roll/pitch and yaw (the mixer's longest path). bench/firmware_bench.sh runs the
// image in QEMU with one instruction per translation block and counts the
// instructions executed between the two markers (minus an empty bracket).
#include <stdint.h>

#include "hoverlab_gains.h"
#include "firmware/targets/semihost.h"

extern "C" {
__attribute__((noinline, used)) void hl_bench_begin(const char* name) { __asm volatile("" ::"r"(name) : "memory"); }
__attribute__((noinline, used)) void hl_bench_end(void) { __asm volatile("" ::: "memory"); }
}

namespace {

void Hover(hl_input* in, uint32_t k) {
  for (int i = 0; i < HL_NUM_STATES; ++i) in->state[i] = 0.0f;
  for (int i = 0; i < HL_NUM_SETPOINTS; ++i) in->setpoint[i] = 0.0f;
  in->state[HL_Z] = 1.02f;
  in->state[HL_X] = 0.03f;
  in->state[HL_ROLL] = 0.01f;
  in->state[HL_P] = -0.05f;
  in->state[HL_YAW] = 0.02f;
  in->setpoint[HL_SP_Z] = 1.0f;
  in->now_us = k * 2000u;
  in->estimate_time_us = in->now_us;
}

// The second bracket: a large attitude error in a fast tumble.
// Float: rolled 2 rad, pitched -1.5 rad, yawed 3 rad off, 60 rad/s: the LQR asks for more roll/pitch
// and yaw torque than the rotors give (the mixer's longest path: roll/pitch scaled, yaw scaled,
// collective clipped). Fixed point takes only inputs inside its declared ranges (angles 1.5 rad,
// rates 16 rad/s; beyond them hl_qinput_from_si marks the input invalid), so there the upset is
// the largest error inside them. The image prints the flags each upset step raised.
void Upset(hl_input* in, uint32_t k, bool within_fixed_ranges) {
  Hover(in, k);
  const float scale = within_fixed_ranges ? 0.7f : 1.0f;
  in->state[HL_ROLL] = 2.0f * scale;
  in->state[HL_PITCH] = -1.5f * (within_fixed_ranges ? 0.93f : 1.0f);
  in->state[HL_YAW] = within_fixed_ranges ? 1.4f : 3.0f;
  in->state[HL_P] = within_fixed_ranges ? 15.0f : 60.0f;
  in->state[HL_Q] = within_fixed_ranges ? -15.0f : -50.0f;
  in->state[HL_R] = within_fixed_ranges ? -15.0f : -40.0f;
}

void ReportFlags(const char* name, uint32_t flags) {
  char text[64] = "bench: ";
  int n = 7;
  for (const char* c = name; *c != 0 && n < 40; ++c) text[n++] = *c;
  const char* what = " upset flags 0x";
  for (const char* c = what; *c != 0; ++c) text[n++] = *c;
  for (int shift = 12; shift >= 0; shift -= 4) text[n++] = "0123456789abcdef"[(flags >> shift) & 0xfu];
  text[n++] = '\n';
  text[n] = 0;
  hl_semihost_write(text);
}

#if defined(HLG_NUMERIC_FLOAT)
using Config = hl_config;
using State = hl_state;
using Output = hl_output;
constexpr bool kFixedPoint = false;
hl_status Init(State* state, const Config* config) { return hl_init(state, config); }
hl_status Arm(State* state) { return hl_arm(state); }
// The controller's input, converted from SI before the bracket (for fixed point by the
// caller's hl_qinput_from_si, which is not part of the step).
struct Input {
  hl_input value;
  void Set(const hl_input& si) { value = si; }
};
inline void Step(State* state, const Config* config, const Input& in, Output* out) {
  hl_step(state, config, &in.value, out);
}
#else
using Config = hl_qconfig;
using State = hl_qstate;
using Output = hl_qoutput;
constexpr bool kFixedPoint = true;
hl_status Init(State* state, const Config* config) {
#if HLG_WORD_BITS == 15
  return hl_q15_init(state, config);
#else
  return hl_q31_init(state, config);
#endif
}
hl_status Arm(State* state) { return hl_qarm(state); }
struct Input {
  hl_qinput value;
  void Set(const hl_input& si) { hl_qinput_from_si(&si, &value); }
};
inline void Step(State* state, const Config* config, const Input& in, Output* out) {
#if HLG_WORD_BITS == 15
  hl_q15_step(state, config, &in.value, out);
#else
  hl_q31_step(state, config, &in.value, out);
#endif
}
#endif

// One step between the markers, then an empty bracket (what the script subtracts).
void Measure(const char* name, State* state, const Config* config, const Input& in, Output* out) {
  hl_bench_begin(name);
  Step(state, config, in, out);
  hl_bench_end();
  hl_bench_begin("empty");
  hl_bench_end();
}

void Bench(const char* name, const Config* config) {
  State state;
  hl_input si;
  Input in;
  Output out;
  // Armed only after HL_FAILSAFE_RECOVERY_STEPS good steps (hl_arm refuses before): a bench
  // of a refused arm would time the disarmed step, so it stops instead.
  hl_status status = Init(&state, config);
  for (uint32_t k = 0; status == HL_OK && k < HL_FAILSAFE_RECOVERY_STEPS; ++k) {
    Hover(&si, k);
    in.Set(si);
    Step(&state, config, in, &out);
  }
  if (status == HL_OK) status = Arm(&state);
  if (status != HL_OK) {
    hl_semihost_write("bench: init or arm refused\n");
    hl_semihost_exit(1);
  }
  for (uint32_t k = 0; k < 5; ++k) {
    Hover(&si, k);
    in.Set(si);
    Step(&state, config, in, &out);
  }
  Hover(&si, 5);
  in.Set(si);
  Measure(name, &state, config, in, &out);
  Upset(&si, 6, kFixedPoint);
  in.Set(si);
  Measure(name, &state, config, in, &out);
  ReportFlags(name, out.flags);
}
#define HL_BENCH(name) Bench(#name, &hlg_##name##_config);

}  // namespace

int main() {
  HLG_CONTROLLER_LIST(HL_BENCH)
  hl_semihost_write("bench done\n");
  return 0;
}
