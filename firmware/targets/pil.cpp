// Processor-in-the-loop program (docs/firmware.md, "Processor in the loop"):
// the controllers of hoverlab_gains.h behind a record protocol on two host
// named pipes opened by semihosting (SYS_OPEN of "pil.in" and "pil.out" in
// QEMU's working directory), so that `hoverlab validate --pil` can close the
// simulated vehicle around this image, one control period per exchange
// (lockstep: the image waits for each request, the host for each answer).
// Records are little-endian 32-bit words, numbers as the exact bits of their
// word, so nothing is rounded on the way (validate/pil_link.h has the layout).
//
//   image -> host, once:  kHello, numeric (0 float, 15, 31), rotor count, controller count,
//                         then 4 words (16 characters, NUL-padded) per controller name
//   host -> image:        22 words: command, then its arguments (unused ones 0)
//     kInit K             hl_init of controller K (header order)  -> kInit, status
//     kArm                hl_arm of it                             -> kArm, status
//     kStep W0..W20       the core's input: float, 12 state and 6 setpoint floats, now_us,
//                         estimate_time_us (W20 unused); fixed point, the hl_qinput words
//                         (state, setpoint, the times, valid), as the caller of the core converts
//                         them (hl_qinput_from_si)             -> kStep, flags, motor words
//     kQuit               the image exits
//   anything else         -> kError, the command; the image exits.
// Every answer is 2 + rotor count words. The step is the only code between the
// calls of hl_pil_step_begin and hl_pil_step_end: the host counts the
// instructions QEMU runs between them.
#include <stdint.h>

#include "firmware/targets/semihost.h"
#include "hoverlab_gains.h"

extern "C" {
// Marks, never inlined, so their addresses bracket each step in QEMU's execution log.
__attribute__((noinline, used)) void hl_pil_step_begin(void) { __asm volatile("" ::: "memory"); }
__attribute__((noinline, used)) void hl_pil_step_end(void) { __asm volatile("" ::: "memory"); }
}

namespace {

enum : uint32_t { kHello = 0x50494c31u, kInit = 1, kArm = 2, kStep = 3, kQuit = 4, kError = 0xeu };
constexpr int kRequestWords = 22;
constexpr int kAnswerWords = 2 + HLG_ROTOR_COUNT;

int from_host = -1, to_host = -1;

bool ReadRecord(uint32_t* words, int count) {
  char* p = reinterpret_cast<char*>(words);
  int left = count * 4;
  while (left > 0) {
    const int got = hl_semihost_read(from_host, p, left);
    if (got <= 0) return false;  // the host has gone
    p += got;
    left -= got;
  }
  return true;
}

[[maybe_unused]] float FloatOf(uint32_t u) {
  float f;
  __builtin_memcpy(&f, &u, sizeof f);
  return f;
}
[[maybe_unused]] uint32_t BitsOf(float f) {
  uint32_t u;
  __builtin_memcpy(&u, &f, sizeof u);
  return u;
}

uint32_t answer[kAnswerWords];

#define HL_PIL_CONFIG(name) &hlg_##name##_config,
#define HL_PIL_NAME(name) #name,
#if defined(HLG_NUMERIC_FLOAT)
typedef hl_config Config;
typedef hl_state State;
constexpr uint32_t kNumeric = 0;
uint32_t Init(State* s, const Config* c) { return static_cast<uint32_t>(hl_init(s, c)); }
uint32_t Arm(State* s) { return static_cast<uint32_t>(hl_arm(s)); }
void Step(State* s, const Config* c, const uint32_t* words) {
  hl_input in;
  for (int i = 0; i < HL_NUM_STATES; ++i) in.state[i] = FloatOf(words[i]);
  for (int i = 0; i < HL_NUM_SETPOINTS; ++i) in.setpoint[i] = FloatOf(words[HL_NUM_STATES + i]);
  in.now_us = words[18];
  in.estimate_time_us = words[19];
  hl_output out;
  hl_pil_step_begin();
  hl_step(s, c, &in, &out);
  hl_pil_step_end();
  answer[1] = out.flags;
  for (int i = 0; i < HLG_ROTOR_COUNT; ++i) answer[2 + i] = BitsOf(out.motor[i]);
}
#else
typedef hl_qconfig Config;
typedef hl_qstate State;
constexpr uint32_t kNumeric = HLG_WORD_BITS;
uint32_t Init(State* s, const Config* c) {
#if HLG_WORD_BITS == 15
  return static_cast<uint32_t>(hl_q15_init(s, c));
#else
  return static_cast<uint32_t>(hl_q31_init(s, c));
#endif
}
uint32_t Arm(State* s) { return static_cast<uint32_t>(hl_qarm(s)); }
void Step(State* s, const Config* c, const uint32_t* words) {
  hl_qinput qin;
  for (int i = 0; i < HL_NUM_STATES; ++i) qin.state[i] = static_cast<int32_t>(words[i]);
  for (int i = 0; i < HL_NUM_SETPOINTS; ++i) qin.setpoint[i] = static_cast<int32_t>(words[HL_NUM_STATES + i]);
  qin.now_us = words[18];
  qin.estimate_time_us = words[19];
  qin.valid = static_cast<uint8_t>(words[20]);
  hl_qoutput out;
  hl_pil_step_begin();
#if HLG_WORD_BITS == 15
  hl_q15_step(s, c, &qin, &out);
#else
  hl_q31_step(s, c, &qin, &out);
#endif
  hl_pil_step_end();
  answer[1] = out.flags;
  for (int i = 0; i < HLG_ROTOR_COUNT; ++i) answer[2 + i] = static_cast<uint32_t>(out.motor[i]);
}
#endif
const Config* const kConfigs[] = {HLG_CONTROLLER_LIST(HL_PIL_CONFIG)};
const char* const kNames[] = {HLG_CONTROLLER_LIST(HL_PIL_NAME)};
constexpr int kControllers = static_cast<int>(sizeof kConfigs / sizeof kConfigs[0]);

State state;
const Config* selected = nullptr;

void Hello() {
  uint32_t hello[4 + 4 * kControllers];
  hello[0] = kHello;
  hello[1] = kNumeric;
  hello[2] = HLG_ROTOR_COUNT;
  hello[3] = kControllers;
  for (int k = 0; k < kControllers; ++k) {
    char name[16] = {0};
    for (int i = 0; i < 15 && kNames[k][i]; ++i) name[i] = kNames[k][i];
    __builtin_memcpy(&hello[4 + 4 * k], name, sizeof name);
  }
  hl_semihost_write_handle(to_host, hello, static_cast<int>(sizeof hello));
}

}  // namespace

int main() {
  from_host = hl_semihost_open("pil.in", 1);  // "rb"
  to_host = hl_semihost_open("pil.out", 5);   // "wb"
  if (from_host < 0 || to_host < 0) return 1;
  hl_pil_step_begin();  // the empty bracket the host subtracts from every step's count
  hl_pil_step_end();
  Hello();
  uint32_t request[kRequestWords];
  while (ReadRecord(request, kRequestWords)) {
    for (int i = 0; i < kAnswerWords; ++i) answer[i] = 0;
    answer[0] = request[0];
    if (request[0] == kQuit) return 0;
    if (request[0] == kInit && request[1] < static_cast<uint32_t>(kControllers)) {
      selected = kConfigs[request[1]];
      answer[1] = Init(&state, selected);
    } else if (request[0] == kArm && selected) {
      answer[1] = Arm(&state);
    } else if (request[0] == kStep && selected) {
      Step(&state, selected, request + 1);
    } else {
      answer[0] = kError;
      answer[1] = request[0];
      hl_semihost_write_handle(to_host, answer, static_cast<int>(sizeof answer));
      return 1;
    }
    hl_semihost_write_handle(to_host, answer, static_cast<int>(sizeof answer));
  }
  return 1;
}
