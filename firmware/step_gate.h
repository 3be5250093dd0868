// The arming and failsafe rules of one control step (hl_controller.h, "Failsafe"), shared by the
// float core (float_core.cpp) and the fixed-point core (fixed_core.cpp), so that the two cannot
// drift apart: the same count, the same flags, the same precedence of disarmed over failsafe.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "firmware/compiler_tricks.h"
#include "firmware/hl_controller.h"

namespace hl::core {

// Which output a step that does not run the controller holds.
enum class Held : uint8_t { kDisarmed, kFailsafe };

// A step that is disarmed, or has failsafe active, or bad input: restarts or counts down the
// failsafe count in `state` and writes the disarmed or the failsafe outputs through
// `fill(Held::...)` and `*flags_out`. True when the controller runs this step after all: armed,
// and this step's good input ended the count.
//
// State is hl_state or hl_qstate (their `armed` and `failsafe` bytes); fill writes the config's
// disarmed_command or failsafe_command to every motor, reading it only then (a byte store to the
// state may alias the config, so a command read before the count would be a load more). Inlined
// into each core's own wrapper, so each core keeps the code its budget was measured with
// (docs/firmware.md).
template <class State, class Fill>
inline HL_ALWAYS_INLINE bool GateStep(State* state, bool valid, bool stale, Fill fill, uint32_t* flags_out) {
  uint32_t flags = 0;
  if (!valid) flags |= HL_FLAG_INPUT_INVALID;
  if (stale) flags |= HL_FLAG_INPUT_STALE;
  const unsigned pending = state->failsafe;
  const bool bad = !valid || stale;
  if (bad) {
    state->failsafe = HL_FAILSAFE_RECOVERY_STEPS;
  } else if (pending != 0) {
    state->failsafe = static_cast<uint8_t>(pending - 1);
  }
  if (!state->armed) {
    fill(Held::kDisarmed);
    *flags_out = flags | HL_FLAG_DISARMED;
    return false;
  }
  if (bad || pending > 1) {
    fill(Held::kFailsafe);
    *flags_out = flags | HL_FLAG_FAILSAFE;
    return false;
  }
  return true;
}

// Armed with failsafe inactive (armed = 1, failsafe = 0), as one halfword compare: the two bytes
// are adjacent, armed first (little endian: the low byte). The fast path's test of every step.
template <class State>
inline bool ArmedWithoutFailsafe(const State* state) {
  static_assert(offsetof(State, failsafe) == offsetof(State, armed) + 1, "armed, failsafe adjacent");
  static_assert(HL_LITTLE_ENDIAN, "armed is the low byte");
  uint16_t bytes;
  HL_COPY_BYTES(&bytes, &state->armed, sizeof bytes);
  return bytes == 1u;
}

}  // namespace hl::core
