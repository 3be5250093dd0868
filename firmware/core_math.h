// Small numeric helpers of the flight-control core: freestanding (no libm, no
// libstdc++), branch-light, identical on the host and on Cortex-M so the SIL
// build and the images compute the same bits.
#pragma once

#include <stdint.h>

#include "firmware/hl_controller.h"

namespace hl::core {

constexpr float kPi = 3.14159265358979f;
constexpr float kTwoPi = 6.28318530717959f;
constexpr float kInvTwoPi = 0.159154943091895f;
constexpr uint32_t kStateMagic = 0x484c4331u;  // "HLC1": set by init

// The libm functions the core needs, as GCC's and Clang's builtins (freestanding: no libm).
inline bool IsFinite(float x) { return __builtin_isfinite(x); }
inline bool IsNan(float x) { return __builtin_isnan(x); }
// |x| by clearing the sign bit (one instruction; -0 gives +0, unlike Abs below).
inline float AbsClearingSign(float x) { return __builtin_fabsf(x); }

// The bit pattern of a float and back (no aliasing through pointers).
inline uint32_t Bits(float x) {
  uint32_t b;
  __builtin_memcpy(&b, &x, sizeof b);
  return b;
}
inline float FromBits(uint32_t b) {
  float x;
  __builtin_memcpy(&x, &b, sizeof x);
  return x;
}

inline float Clamp(float x, float lo, float hi) { return x < lo ? lo : (x > hi ? hi : x); }
inline float Min(float a, float b) { return a < b ? a : b; }
inline float Max(float a, float b) { return a > b ? a : b; }
inline float Abs(float x) { return x < 0.0f ? -x : x; }

// Wraps an angle difference to (-pi, pi]. |x| must be bounded (the input
// check limits angles to max_abs_angle_rad), so the integer cast is defined.
inline float WrapPi(float x) {
  const int32_t turns = static_cast<int32_t>(x * kInvTwoPi);
  x -= static_cast<float>(turns) * kTwoPi;
  if (x > kPi) x -= kTwoPi;
  if (x <= -kPi) x += kTwoPi;
  return x;
}

// cos(x) for a wrapped |x| <= pi: Taylor series of cos(x/2) to degree 10
// (error < 6e-7 on |x/2| <= pi/2), then cos x = 2 cos^2(x/2) - 1.
inline float CosWrapped(float x) {
  const float h = 0.5f * x;
  const float u = h * h;
  float c = -1.0f / 3628800.0f;
  c = c * u + 1.0f / 40320.0f;
  c = c * u - 1.0f / 720.0f;
  c = c * u + 1.0f / 24.0f;
  c = c * u - 0.5f;
  c = c * u + 1.0f;
  return 2.0f * c * c - 1.0f;
}

// ---- fixed point ---------------------------------------------------------

// Arithmetic shift right with round-half-up; shift may be <= 0 (left).
inline int64_t ShiftRound64(int64_t x, int shift) {
  if (shift <= 0) return x * (static_cast<int64_t>(1) << -shift);
  return (x + (static_cast<int64_t>(1) << (shift - 1))) >> shift;
}
inline int32_t ShiftRound32(int32_t x, int shift) {
  if (shift <= 0) return x * (static_cast<int32_t>(1) << -shift);
  return (x + (static_cast<int32_t>(1) << (shift - 1))) >> shift;
}

// Arithmetic shift right by s in [0, 31] with round-half-up (ShiftRound32
// for s >= 0, without the branch: (1 << s) >> 1 is 0 for s = 0). The sum
// wraps like ShiftRound32's two's-complement add.
inline int32_t RoundShiftRight32(int32_t x, int s) {
  const uint32_t half = (1u << s) >> 1;
  return static_cast<int32_t>(static_cast<uint32_t>(x) + half) >> s;
}

// 64-bit RoundShiftRight32 for s in [0, 63] (ShiftRound64 for s >= 0, without the branch).
inline int64_t RoundShiftRight64(int64_t x, int s) {
  const uint64_t half = (static_cast<uint64_t>(1) << s) >> 1;
  return static_cast<int64_t>(static_cast<uint64_t>(x) + half) >> s;
}

inline int32_t Saturate32(int64_t x, int32_t limit) {
  return x > limit ? limit : (x < -limit ? -limit : static_cast<int32_t>(x));
}
inline int32_t Saturate(int32_t x, int32_t limit) {
  return x > limit ? limit : (x < -limit ? -limit : x);
}

// floor(num / den * 2^bits) for 0 <= num < den, by restoring division: no
// divide instruction (Cortex-M0 has none) and exact on every target. (Q31; the
// Q15 core divides num 2^15 by den, through libgcc's __aeabi_uidiv on the M0.)
inline uint32_t FractionBits(uint64_t num, uint64_t den, int bits) {
  uint32_t q = 0;
  for (int i = 0; i < bits; ++i) {
    num <<= 1;
    q <<= 1;
    if (num >= den) {
      num -= den;
      q |= 1u;
    }
  }
  return q;
}

// cos(pi * t) in Q15 of 1 for a binary angle t (Q15 of pi), same series as
// CosWrapped with coefficients c_n = (-1)^n (pi/2)^(2n) / (2n)! in Q14.
inline int32_t CosQ15(int32_t t_q15) {
  const int32_t u = (t_q15 * t_q15) >> 15;  // t^2, Q15
  // c5 = -2.5e-5 is below one Q14 LSB and is left out (error < 3e-5).
  int32_t c = 15;                            // c4 = 0.000919
  c = ((c * u) >> 15) - 342;                 // c3 = -0.020863
  c = ((c * u) >> 15) + 4156;                // c2 = 0.253669
  c = ((c * u) >> 15) - 20213;               // c1 = -1.233701
  c = ((c * u) >> 15) + 16384;               // c0 = 1
  // cos(x/2) in Q14 -> cos x = 2 c^2 - 1 in Q15
  const int32_t c2 = (c * c) >> 12;          // 2 c^2 in Q15 (Q28 >> 13, times 2)
  int32_t r = c2 - 32768;
  return r > 32767 ? 32767 : r;
}

// The mixer's last step (float and fixed point alike): the collective v0 clipped to the interval
// [lower, upper] of collectives every rotor accepts, the upper bound first; when rounding leaves
// lower > upper, the lower one wins. Raises HL_FLAG_LIMIT_THRUST_HIGH / _LOW and the sign.
template <typename T>
inline T ClipCollective(T v0, T lower, T upper, uint32_t* flags, int8_t* saturation_sign) {
  if (v0 > upper) {
    v0 = upper;
    *flags |= HL_FLAG_LIMIT_THRUST_HIGH;
    *saturation_sign = 1;
  }
  if (v0 < lower) {
    v0 = lower;
    *flags |= HL_FLAG_LIMIT_THRUST_LOW;
    *saturation_sign = -1;
  }
  return v0;
}

}  // namespace hl::core
