// Fixed-point flight-control core (hl_controller_fixed.h): the algorithm of
// firmware/float_core.cpp in Q15 (int32 accumulators) and Q31 (int64
// accumulators), one template for both.
//
// Overflow: every working signal is saturated to |q| <= 2^B - 1 before it
// meets a table; every table's frac is chosen by codegen so that
// sum_i |coef_i| * (2^B - 1) (+ the rounding half-LSB) fits the accumulator
// (the bound is printed in the generated header), and the terms that can
// exceed full scale are saturated to +-2^(B+1) before they are added.
//
// Step<B, R, P> is specialised on the rotor count and curve length like the
// float core (firmware/core_dimensions.h). Q15 loops are unrolled (32-bit
// products, a few instructions each); Q31 loops stay rolled, since every
// 64-bit multiply-add is a libgcc call or a long inline sequence on a
// Cortex-M0 and unrolling them costs flash, not time.
//
// In an image the step is also specialised on the header's HLG_Q_* constants (core_dimensions.h):
// fracs, integral states, PID axes, the segment lookup, and (Q15) the bounds hl_qconfig_guarantees()
// proves, whose saturations and 64-bit paths it leaves out. hl_q*_init refuses a config that
// differs, so the image computes the host library's bits (tests/firmware compares them in QEMU).
//
// Mixer order (Mixer below): every rotor inside its limits -> nothing scaled; else the whole demand
// kept when some collective fits it; else roll/pitch, then yaw, then the collective.
//
// Tuned for instruction counts with GCC 12 on the Cortex-M0 and M4F: the attributes, unroll pragmas
// and Thumb-1 register barriers it uses are the macros of firmware/compiler_tricks.h, each documented
// there with what it is worth.
#include <stddef.h>

#include "firmware/compiler_tricks.h"
#include "firmware/core_dimensions.h"
#include "firmware/core_math.h"
#include "firmware/hl_controller_fixed.h"
#include "firmware/step_gate.h"

namespace {

using namespace hl::core;

template <int B>
struct Q;

// The guarantees (HLG_Q_GUARANTEES) the B-bit step relies on. Q31 relies on none: its clamps are
// a small part of its 64-bit step, and checking the bounds at init would cost ~1 KiB of flash.
template <int B>
constexpr uint32_t Relied() { return B == 15 ? kCoreQGuarantees : 0u; }
template <int B>
constexpr bool Relies(uint32_t bit) { return (Relied<B>() & bit) != 0; }

// RoundShiftRight32(x, s) of a table sum as two shifts: for s >= 1, floor((floor(x / 2^(s-1)) + 1) / 2)
// = floor((x + 2^(s-1)) / 2^s) for every x (write x = 2^s q + r). The add of the half never wraps
// here, since codegen's accumulator bound of every table includes that half-LSB, so this is
// RoundShiftRight32's value; with a constant s it needs no register for the half.
inline int32_t RoundShiftTwice(int32_t x, int s) { return s == 0 ? x : ((x >> (s - 1)) + 1) >> 1; }

// The same rounding shift by a frac known only at run time (the PID fracs differ between
// controllers), its half made once per step: x + half, then >> s, with half = 2^(s-1) (0 for s = 0).
// Branch-free and RoundShiftTwice's value (no wrap: the bounds include the half).
struct Rounding {
  int shift;
  int32_t half;
};
template <int B>
inline Rounding RoundingBy(int s) { return {s, B == 15 ? static_cast<int32_t>((1u << s) >> 1) : 0}; }
inline int32_t RoundShiftBy(int32_t x, Rounding r) {
  return static_cast<int32_t>(static_cast<uint32_t>(x) + static_cast<uint32_t>(r.half)) >> r.shift;
}
inline int64_t RoundShiftBy(int64_t x, Rounding r) { return RoundShiftRight64(x, r.shift); }

template <>
struct Q<15> {
  using Acc = int32_t;
  static constexpr int32_t kMax = 32767;
  static Acc Mul(int32_t coef, int32_t sample) { return coef * sample; }  // |.| < 2^30
  static int32_t ShiftRound(Acc x, int s) { return RoundShiftTwice(x, s); }  // every frac is >= 0
  static int32_t ShiftFloor(Acc x, int s) { return x >> s; }  // the mixer's products (Mixer)
  // x clamped to [-limit, limit] (0 <= limit <= 2^31 - 1), |x| <= limit tested as one unsigned compare:
  // x + limit wraps to [0, 2 limit] exactly for those x (the value of the two compares).
  static Acc Clamp(Acc x, Acc limit) {
    if (static_cast<uint32_t>(x) + static_cast<uint32_t>(limit) > 2u * static_cast<uint32_t>(limit)) return x < 0 ? -limit : limit;
    return x;
  }
  // floor(num 2^15 / den) for 0 <= num < den < 2^15 by one unsigned division (num 2^15 < 2^30);
  // on a Cortex-M0 libgcc's __aeabi_uidiv, about half the instructions of a 15-pass restoring loop.
  static uint32_t Fraction(int32_t num, int32_t den) {
    return (static_cast<uint32_t>(num) << 15) / static_cast<uint32_t>(den);
  }
};

template <>
struct Q<31> {
  using Acc = int64_t;
  static constexpr int32_t kMax = 2147483647;
  static Acc Mul(int32_t coef, int32_t sample) { return static_cast<int64_t>(coef) * sample; }
  static int64_t ShiftRound(Acc x, int s) { return RoundShiftRight64(x, s); }  // every frac is >= 0
  static int64_t ShiftFloor(Acc x, int s) { return x >> s; }
  static Acc Clamp(Acc x, Acc limit) { return x > limit ? limit : (x < -limit ? -limit : x); }
  // Out of line: the 31-pass 64-bit loop keeps its registers wherever it is called from.
  static HL_NOINLINE uint32_t Fraction(int64_t num, int64_t den) {
    return FractionBits(static_cast<uint64_t>(num), static_cast<uint64_t>(den), 31);
  }
};

int32_t Reference(const hl_qinput* in, int i) {
  switch (i) {
    case HL_X: return in->setpoint[HL_SP_X];
    case HL_Y: return in->setpoint[HL_SP_Y];
    case HL_Z: return in->setpoint[HL_SP_Z];
    case HL_ROLL: return in->setpoint[HL_SP_ROLL];
    case HL_PITCH: return in->setpoint[HL_SP_PITCH];
    case HL_YAW: return in->setpoint[HL_SP_YAW];
    default: return 0;
  }
}

// Saturate(x, 32767): -32767 <= x <= 32767 as one unsigned comparison, x + bias <= span with
// bias = 32767, span = 65534. The LQR step passes the two constants hidden from the optimiser
// (M0), so that it holds them in two registers for all its error conversions instead of loading
// both from the literal pool for each.
struct SaturationBounds {
  uint32_t bias, span;
};
constexpr SaturationBounds kSaturationQ15{32767u, 65534u};
inline int32_t SaturateQ15(int32_t x, SaturationBounds k) {
  if (static_cast<uint32_t>(x) + k.bias > k.span) return x < 0 ? -32767 : 32767;
  return x;
}

// Working error (x_i - ref_i) as Q_B of error_scale_i; yaw wraps (binary angle).
template <int B>
inline HL_ALWAYS_INLINE int32_t Error(const hl_qconfig* c, int i, int32_t x, int32_t ref,
                                      SaturationBounds k = kSaturationQ15) {
  const int shift = kCoreErrorShiftsFixed ? kCoreErrorShift[i] : c->error_shift[i];
  // Q15: the rounding shift as two shifts (RoundShiftTwice). For yaw (|d >> 1| <= 2^30) and the
  // states without a reference (|x >> 1| <= 2^30) that is RoundShiftRight32's value; for x - ref
  // within 2^(s-1) Q31 LSB of +2^32 (x and ref at opposite ends of their scale) the add of the
  // half used to wrap and flip the saturated error's sign, which the two shifts do not.
  if (i == HL_YAW) {
    const int32_t d = static_cast<int32_t>(static_cast<uint32_t>(x) - static_cast<uint32_t>(ref));
    if (B == 15) return SaturateQ15(RoundShiftTwice(d >> 1, 15 - shift), k);
    return Saturate32(static_cast<int64_t>(d) * (static_cast<int64_t>(1) << shift), Q<B>::kMax);
  }
  if (B == 15) {
    const int32_t d = (x >> 1) - (ref >> 1);  // no overflow, one Q31 LSB lost
    return SaturateQ15(RoundShiftTwice(d, 15 - shift), k);
  }
  const int64_t d = static_cast<int64_t>(x) - ref;
  return Saturate32(d * (static_cast<int64_t>(1) << shift), Q<B>::kMax);
}

// Increment of a Q31 integrator: gain (frac bits) times a Q_B error.
template <int B>
int64_t IntegralIncrement(int32_t gain, int frac, int32_t error);
// The same, one copy (the Q15 PID step computes the common case inline).
template <int B>
HL_NOINLINE int64_t IntegralIncrementOutline(int32_t gain, int frac, int32_t error) {
  return IntegralIncrement<B>(gain, frac, error);
}
template <int B>
int64_t IntegralIncrement(int32_t gain, int frac, int32_t error) {
  const int shift = B + frac - 31;
  if (B == 15) {
    // |gain|, |error| <= 2^15 - 1: the product fits 32 bits; only a left shift needs 64.
    const int32_t p = gain * error;
    if (shift > 0) return RoundShiftRight32(p, shift);
    return static_cast<int64_t>(p) * (static_cast<int64_t>(1) << -shift);
  }
  return ShiftRound64(static_cast<int64_t>(gain) * error, shift);
}

int SignOf(int64_t x) { return x > 0 ? 1 : (x < 0 ? -1 : 0); }
int SignOf32(int32_t x) { return x > 0 ? 1 : (x < 0 ? -1 : 0); }
bool Winds(const int8_t* saturation, int j, int64_t dv) { return saturation[j] != 0 && SignOf(dv) == saturation[j]; }

// clamp(x + increment, -limit, limit) for |x| <= 2^31 - 1, 0 <= limit <= 2^31 - 1, in 32 bits:
// the same value as Saturate32(int64 x + increment, limit) (a sum that overflows int32 is
// beyond +-limit on the side of the increment's sign).
// Requires |increment| <= 2^30: then limit - increment and -limit - increment do not overflow, and
// neither does x + increment where it is formed.
inline int32_t AddClamp32(int32_t x, int32_t increment, int32_t limit) {
  if (increment >= 0) {
    if (x > limit - increment) return limit;
    const int32_t s = x + increment;
    return s < -limit ? -limit : s;
  }
  if (x < -limit - increment) return -limit;
  const int32_t s = x + increment;
  return s > limit ? limit : s;
}

// Segment lookup by the cell table (1) or by search (0): the image's HLG_Q_CURVE_CELLS_USABLE, the
// config's flag on the host.
inline bool CurveCells(const hl_qmixer_config& m) { return kCoreQCurveCells >= 0 ? kCoreQCurveCells == 1 : m.curve_cells_usable != 0; }

// The segment of t in [x_0, x_last] (CurveSegment over the rotor's breakpoint records).
template <int P>
int SearchSegment(const hl_qmixer_config& m, const hl_qrotor& r, int32_t t) {
  const int last = (P > 0 ? P : m.curve_points) - 1;
  int k = 0;
  HL_UNROLL(4)
  for (int step = FloorPow2(last); step > 0; step >>= 1) {
    if (k + step <= last && t > r.curve[k + step].thrust) k += step;
  }
  return k;
}

// A segment k <= HL_MAX_CURVE_POINTS - 2 as the byte offset of curve[k] from curve[0] (one byte).
static_assert((HL_MAX_CURVE_POINTS - 2) * sizeof(hl_qcurve_point) <= 255, "curve_cell holds a byte offset");
inline uint8_t CellOffset(int k) { return static_cast<uint8_t>(k * static_cast<int>(sizeof(hl_qcurve_point))); }

// Rotor i's segment lookup (hl_qrotor.curve_cell): the smallest shift that maps the curve's range
// onto at most HL_QCURVE_CELLS cells, and per cell the segment k of its lowest thrust, stored as the
// byte offset of its record, k * sizeof(hl_qcurve_point) (CellOffset). It holds when
// no cell reaches beyond the next segment (then k + (t > x_k+1) is the search's segment for every t
// of the cell: the segment is nondecreasing in t). Fill: write it; else: check the stored one.
template <bool Fill, typename MixerConfig>  // hl_qmixer_config, const unless Fill
bool CurveCellsOf(MixerConfig& m, int i) {
  auto& r = m.rotor[i];
  const int last = m.curve_points - 1;
  const int64_t x0 = r.curve[0].thrust, x_last = r.curve[last].thrust;
  const uint32_t span = static_cast<uint32_t>(x_last - x0);
  int shift = 0;
  while ((span >> shift) >= HL_QCURVE_CELLS) ++shift;
  bool holds = true;
  if constexpr (Fill) r.curve_cell_shift = static_cast<uint8_t>(shift);
  else holds = r.curve_cell_shift == shift;
  for (int cell = 0; cell < HL_QCURVE_CELLS; ++cell) {
    int k = 0;
    if (cell <= static_cast<int>(span >> shift)) {
      const int64_t lowest = x0 + (static_cast<int64_t>(cell) << shift);
      const int64_t highest = lowest + (static_cast<int64_t>(1) << shift) - 1 < x_last ? lowest + (static_cast<int64_t>(1) << shift) - 1 : x_last;
      k = SearchSegment<0>(m, r, static_cast<int32_t>(lowest));
      holds = holds && SearchSegment<0>(m, r, static_cast<int32_t>(highest)) <= k + 1;
    }
    if constexpr (Fill) r.curve_cell[cell] = CellOffset(k);
    else holds = holds && r.curve_cell[cell] == CellOffset(k);
  }
  return holds;
}
bool CurveCellsHold(const hl_qmixer_config& m) {
  bool holds = true;
  for (int i = 0; i < m.rotor_count; ++i) holds = holds && CurveCellsOf<false>(m, i);
  return holds;
}

constexpr bool kThumb1 = HL_TARGET_THUMB1 != 0;  // Cortex-M0: 8 low registers, 5-bit load offsets

// The pointer itself, hidden from the optimiser (HL_IN_LOW_REGISTER): on a Cortex-M0 GCC otherwise
// re-derives every field of rotor i from the config's base, 3 extra instructions a load.
template <typename T>
inline HL_ALWAYS_INLINE const T* OpaqueBase(const T* p) {
  HL_IN_LOW_REGISTER(p);
  return p;
}

template <bool Unrolled, typename F>
inline HL_ALWAYS_INLINE void Loop(int n, F&& f) {
  if constexpr (Unrolled) {
    HL_UNROLL(8)
    for (int i = 0; i < n; ++i) f(i);
  } else {
    HL_UNROLL(1)
    for (int i = 0; i < n; ++i) f(i);
  }
}
// Loops over rotors or rows: unrolled for Q15 (a few 32-bit instructions a pass), rolled for Q31
// (64-bit arithmetic is long on a Cortex-M0; unrolled it would cost flash, not time).
template <int B, typename F>
inline HL_ALWAYS_INLINE void ForEach(int n, F&& f) {
  Loop<B == 15>(n, f);
}
// Loops over PID axes: unrolled only for Q15 on a Cortex-M0, where the constant indices and shifts
// (HLG_PID_AXES, HLG_ERROR_SHIFTS) save most (5-bit load offsets, 8 low registers); elsewhere the
// unrolled copies would cost more flash than the time they save is worth.
template <int B, typename F>
inline HL_ALWAYS_INLINE void ForEachAxis(int n, F&& f) {
  Loop<B == 15 && kThumb1>(n, f);
}

// Mixer in collective units: u_i = v_0 + w_i, w_i = rotor i's roll/pitch share + yaw share,
// lo_i <= u_i <= hi_i. Order (the float mixer's, firmware/mixer_float.cpp):
//  1. every rotor inside its limits: nothing is scaled or clipped (Run's fast path, O(N));
//  2. else, when some collective fits the whole demand ([max_i(lo_i - w_i), min_i(hi_i - w_i)]
//     non-empty): roll, pitch and yaw kept, only the collective clipped;
//  3. else roll/pitch alone scaled (together) by the largest feasible s, then yaw with roll/pitch
//     fixed, then the collective clipped. Flags and saturation signs say which.
// Then thrust T_i = to_thrust_i u_i and the per-rotor piecewise-linear thrust curve.
// The mixer's four products (roll/pitch share, yaw share, thrust, curve interpolation) are floored
// (T::ShiftFloor, an arithmetic shift), not rounded like the controllers' sums: on a Cortex-M0 that
// is one instruction a product instead of three, 32 of a 4-rotor step. Each floor is at most 1 LSB
// below the rounded value (-0.5 LSB on average); tests/codegen bounds the mean and the largest
// difference of the whole step from the float controller (docs/firmware.md, "Fixed point").
template <int B, int R, int P>
struct Mixer {
  using T = Q<B>;
  using Acc = typename T::Acc;
  static constexpr Acc kTwo = static_cast<Acc>(2) * T::kMax + 1;  // |w| bound, 2^(B+1) - 1

  static int Rotors(const hl_qmixer_config& m) {
    if (R > 0) return R;
    return m.rotor_count <= HL_MAX_ROTORS ? m.rotor_count : HL_MAX_ROTORS;
  }

  // Rotor i's shares of roll/pitch and of yaw (|v_j| <= 2^B - 1), each within +-kTwo.
  static Acc RollPitchShare(const hl_qmixer_config& m, const hl_qrotor& r, const int32_t* v) {
    const Acc rp = T::ShiftFloor(T::Mul(r.W[0], v[1]) + T::Mul(r.W[1], v[2]), QFixed(kCoreQWFrac, m.W_frac));
    return Relies<B>(HL_QG_MIXER_W_UNSATURATED) ? rp : T::Clamp(rp, kTwo);
  }
  static Acc YawShare(const hl_qmixer_config& m, const hl_qrotor& r, const int32_t* v) {
    const Acc yaw = T::ShiftFloor(T::Mul(r.W[2], v[3]), QFixed(kCoreQWFrac, m.W_frac));
    return Relies<B>(HL_QG_MIXER_W_UNSATURATED) ? yaw : T::Clamp(yaw, kTwo);
  }

  // The collectives that fit every rotor, [max_i(lo_i - u_i), min_i(hi_i - u_i)],
  // starting from [-bound, bound].
  struct Interval {
    Acc lower, upper;
  };
  static Interval Feasible(const hl_qmixer_config& m, int n, const Acc* u, Acc bound) {
    Interval r{-bound, bound};
    for (int i = 0; i < n; ++i) {
      const Acc lo = m.rotor[i].collective_lo - u[i], hi = m.rotor[i].collective_hi - u[i];
      if (lo > r.lower) r.lower = lo;
      if (hi < r.upper) r.upper = hi;
    }
    return r;
  }

  // Largest s (Q_B of 1, s = 2^B meaning 1) with a feasible collective when
  // s = 1 does not fit (the pairwise condition; see mixer_float.cpp).
  static HL_NOINLINE Acc PairwiseScale(const hl_qmixer_config& m, const Acc* base, const Acc* add) {
    Acc s = static_cast<Acc>(T::kMax) + 1;
    const int n = Rotors(m);
    for (int k = 0; k < n; ++k) {
      for (int i = 0; i < n; ++i) {
        Acc room = static_cast<Acc>(m.rotor[k].collective_hi) - m.rotor[i].collective_lo - (base != nullptr ? base[k] - base[i] : 0);
        if (room < 0) room = 0;
        const Acc d = add[k] - add[i];
        if (d > room) {
          const Acc f = static_cast<Acc>(T::Fraction(room, d));
          if (f < s) s = f;
        }
      }
    }
    return s;
  }

  // Command of rotor i for a collective u within [collective_lo_i, collective_hi_i]: thrust
  // (Q_B of thrust_scale) clamped to the curve's range [x0, x_last] (that range lies within
  // +-kMax, hl_q*_init, so the thrust conversion needs no clamp of its own), the segment, the
  // interpolation clamped to [0, kMax]. The two clamps are left out where HL_QG_THRUST_IN_CURVE /
  // HL_QG_CURVE_IN_RANGE prove them inactive.
  static int32_t Command(const hl_qmixer_config& m, const hl_qrotor& r, int32_t u) {
    if constexpr (B == 15) return CommandInline(m, r, u);
    else return CommandOutline(m, r, u);  // one copy of the 64-bit sequence for both paths
  }
  static HL_NOINLINE int32_t CommandOutline(const hl_qmixer_config& m, const hl_qrotor& r, int32_t u) {
    return CommandInline(m, r, u);
  }
  static inline HL_ALWAYS_INLINE int32_t CommandInline(const hl_qmixer_config& m, const hl_qrotor& r,
                                                       int32_t u) {
    const Acc y = T::ShiftFloor(T::Mul(r.to_thrust, u), QFixed(kCoreQToThrustFrac, m.to_thrust_frac));
    const int last = (P > 0 ? P : m.curve_points) - 1;
    const int32_t x0 = r.curve[0].thrust;
    const int32_t t = Relies<B>(HL_QG_THRUST_IN_CURVE)
                          ? static_cast<int32_t>(y)
                          : (y < x0 ? x0 : (y > r.curve[last].thrust ? r.curve[last].thrust : static_cast<int32_t>(y)));
    // The segment's record offset (curve_cell holds it; the search gives k).
    const int offset = CurveCells(m) ? r.curve_cell[(t - x0) >> QFixed(kCoreQCurveCellShift, r.curve_cell_shift)]
                                     : CellOffset(SearchSegment<P>(m, r, t));
    // &r.curve[k] as (rotor base + 16 k) + offsetof(curve), so that the offset goes into the loads.
    constexpr int kPoint = static_cast<int>(sizeof(hl_qcurve_point));
    const char* at = OpaqueBase(reinterpret_cast<const char*>(&r) + offset);
    if (CurveCells(m) && t > reinterpret_cast<const hl_qcurve_point*>(at + offsetof(hl_qrotor, curve))[1].thrust) at += kPoint;
    const hl_qcurve_point* k = reinterpret_cast<const hl_qcurve_point*>(OpaqueBase(at) + offsetof(hl_qrotor, curve));
    const Acc c = static_cast<Acc>(k->command) +
                  T::ShiftFloor(T::Mul(k->slope, t - k->thrust), QFixed(kCoreQCurveSlopeFrac, m.curve_slope_frac));
    if (Relies<B>(HL_QG_CURVE_IN_RANGE)) return static_cast<int32_t>(c);
    return c < 0 ? 0 : (c > T::kMax ? T::kMax : static_cast<int32_t>(c));
  }

  // Cases 2 and 3 (some rotor outside its limits with the demand as it is): out of line, the
  // fast path keeps its registers. Writes every output of Run.
  // Takes the config and the output whole: the fast path then prepares no pointer for it.
  static HL_NOINLINE uint32_t Desaturate(const hl_qconfig* c, hl_qoutput* out, int8_t* saturation) {
    const hl_qmixer_config& m = c->mixer;
    int32_t* motor = out->motor;
    int32_t* realised = out->virtual_input;
    const int32_t v[HL_NUM_VIRTUAL] = {realised[0], realised[1], realised[2], realised[3]};  // the demand
    uint32_t flags = 0;
    // Entries [0, n) are written before they are read (see mixer_float.cpp).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
    Acc w_rp[HL_MAX_ROTORS];
    Acc w_yaw[HL_MAX_ROTORS];
    Acc w[HL_MAX_ROTORS];  // w_rp + s_yaw w_yaw
    const int n = Rotors(m);
    for (int i = 0; i < n; ++i) {
      w_rp[i] = RollPitchShare(m, m.rotor[i], v);
      w_yaw[i] = YawShare(m, m.rotor[i], v);
      w[i] = w_rp[i] + w_yaw[i];
    }
    const Acc one = static_cast<Acc>(T::kMax) + 1;
    Acc s_rp = one;
    Acc s_yaw = one;
    // With nothing scaled, this interval is also the collective's: its bounds differ from the
    // +-4 kTwo start only where no |v_0| <= 2^B - 1 reaches them.
    Interval range = Feasible(m, n, w, 4 * kTwo);
    if (range.lower > range.upper) {  // case 3: the whole demand does not fit
      const Interval rp_only = Feasible(m, n, w_rp, 4 * kTwo);
      if (rp_only.lower > rp_only.upper) {
        s_rp = PairwiseScale(m, nullptr, w_rp);
        if (s_rp < one) {
          flags |= HL_FLAG_LIMIT_ROLL_PITCH;
          for (int i = 0; i < n; ++i) w_rp[i] = (w_rp[i] * s_rp) >> B;  // |w| < 2^(B+1), s <= 2^B
          saturation[1] = static_cast<int8_t>(SignOf(v[1]));
          saturation[2] = static_cast<int8_t>(SignOf(v[2]));
        }
        for (int i = 0; i < n; ++i) w[i] = w_rp[i] + w_yaw[i];
        range = Feasible(m, n, w, 4 * kTwo);
      }
      if (range.lower > range.upper) {
        s_yaw = PairwiseScale(m, w_rp, w_yaw);
        if (s_yaw < one) {
          flags |= HL_FLAG_LIMIT_YAW;
          saturation[3] = static_cast<int8_t>(SignOf(v[3]));
        }
        for (int i = 0; i < n; ++i) w[i] = w_rp[i] + (s_yaw < one ? (w_yaw[i] * s_yaw) >> B : w_yaw[i]);
        range = Feasible(m, n, w, 2 * kTwo);
      }
    }
    const Acc collective = ClipCollective<Acc>(v[0], range.lower, range.upper, &flags, &saturation[0]);
    for (int i = 0; i < n; ++i) {
      Acc u = collective + w[i];
      if (u < m.rotor[i].collective_lo) u = m.rotor[i].collective_lo;
      if (u > m.rotor[i].collective_hi) u = m.rotor[i].collective_hi;
      motor[i] = Command(m, m.rotor[i], static_cast<int32_t>(u));
    }
#pragma GCC diagnostic pop
    for (int i = n; i < HL_MAX_ROTORS; ++i) motor[i] = 0;
    realised[0] = static_cast<int32_t>(T::Clamp(collective, T::kMax));
    realised[1] = s_rp < one ? static_cast<int32_t>((static_cast<Acc>(v[1]) * s_rp) >> B) : v[1];
    realised[2] = s_rp < one ? static_cast<int32_t>((static_cast<Acc>(v[2]) * s_rp) >> B) : v[2];
    realised[3] = s_yaw < one ? static_cast<int32_t>((static_cast<Acc>(v[3]) * s_yaw) >> B) : v[3];
    return flags;
  }

  // The demanded virtual inputs v are in out->virtual_input (|v_j| <= 2^B - 1: both controllers
  // clamp or prove it), which the mixer overwrites with the realised ones (v itself when nothing is
  // scaled or clipped, so the fast path writes nothing there).
  // Q15 on a Cortex-M0: out of line, so that the per-rotor code has its own registers (inlined in
  // the step, the values the step keeps for the commit crowd the 8 low registers into spills).
  static uint32_t Run(const hl_qconfig* c, hl_qoutput* out, int8_t* saturation) {
    if constexpr (B == 15 && kThumb1) return RunOutline(c, out, saturation);
    else return RunInline(c, out, saturation);
  }
  static HL_NOINLINE uint32_t RunOutline(const hl_qconfig* c, hl_qoutput* out, int8_t* saturation) {
    return RunInline(c, out, saturation);
  }
  static inline HL_ALWAYS_INLINE uint32_t RunInline(const hl_qconfig* c, hl_qoutput* out, int8_t* saturation) {
    const hl_qmixer_config& m = c->mixer;
    int32_t* motor = out->motor;
    const int32_t* v = out->virtual_input;
    const int n = Rotors(m);
    bool inside = true;
    // Case 1, the nominal fast path: the commands of the unscaled demand, abandoned (and
    // overwritten by Desaturate) at the first rotor outside its limits.
    const hl_qrotor* rotor = OpaqueBase(&m.rotor[0]);  // advanced by one record a rotor
    ForEach<B>(n, [&](int i) HL_ALWAYS_INLINE {
      if (!inside) return;
      const hl_qrotor& r = *rotor;
      const Acc u = v[0] + RollPitchShare(m, r, v) + YawShare(m, r, v);
      if (u < r.collective_lo || u > r.collective_hi) {
        inside = false;
        return;
      }
      motor[i] = Command(m, r, static_cast<int32_t>(u));
      rotor = OpaqueBase(rotor + 1);
      // M0: v is reloaded for the next rotor rather than held in 4 of the 8 low registers.
      HL_RELOAD_FROM_MEMORY();
    });
    if (!inside) return Desaturate(c, out, saturation);
    for (int i = n; i < HL_MAX_ROTORS; ++i) motor[i] = 0;
    // realised = v (|v_0| <= kMax: its clamp is the identity), already in place.
    return 0;
  }
};

void Fill(const hl_qconfig* c, int32_t command, hl_qoutput* out) {
  const int n = c->mixer.rotor_count <= HL_MAX_ROTORS ? c->mixer.rotor_count : HL_MAX_ROTORS;
  for (int i = 0; i < HL_MAX_ROTORS; ++i) out->motor[i] = i < n ? command : 0;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) out->virtual_input[j] = 0;
}

// sum + term, saturating at 2^64 - 1 (bounds below: a saturated bound proves nothing).
inline uint64_t AddBound(uint64_t sum, uint64_t term) { return sum > ~static_cast<uint64_t>(0) - term ? ~static_cast<uint64_t>(0) : sum + term; }
inline uint64_t AbsOf(int32_t x) { return x < 0 ? static_cast<uint64_t>(-static_cast<int64_t>(x)) : static_cast<uint64_t>(x); }
// Largest |ShiftRound(a, frac)| for |a| <= sum: (sum >> frac) + 1 (the rounding half-LSB).
inline uint64_t RoundedBound(uint64_t sum, int frac) { return (sum >> frac) + 1; }

// hl_qconfig_guarantees for a config Init<B> has validated (indices and counts in range).
// Runs once per init: optimised for size (cold), like Init.
template <int B>
HL_COLD uint32_t Guarantees(const hl_qconfig* c) {
  using T = Q<B>;
  using Acc = typename T::Acc;
  const uint64_t max = static_cast<uint64_t>(T::kMax);
  const uint64_t two = 2 * max + 1;
  const hl_qmixer_config& m = c->mixer;
  uint32_t g = HL_QG_LQR_UNSATURATED | HL_QG_MIXER_W_UNSATURATED | HL_QG_THRUST_IN_CURVE | HL_QG_CURVE_IN_RANGE |
               HL_QG_PID_TERMS_UNSATURATED | HL_QG_PID_INCREMENTS_SMALL | HL_QG_PREDICTOR_LAG_BOUNDED;
  if (c->kind == HL_CONTROLLER_PID_AXES) {
    const hl_qpid_config& p = c->pid;
    // |e|, |d| <= max. Q15: |gain| * max < 2^30, in 32 bits (this runs in the image's init).
    auto bound = [&](int32_t gain, int frac) {
      if constexpr (B == 15) return ((static_cast<uint32_t>(AbsOf(gain)) * 32767u) >> frac) + 1u > 65535u;
      else return RoundedBound(AbsOf(gain) * max, frac) > two;
    };
    for (int a = 0; a < p.axis_count; ++a)
      if (bound(p.axes[a].kp, p.kp_frac) || bound(p.axes[a].kd, p.kd_frac)) g &= ~HL_QG_PID_TERMS_UNSATURATED;
    if (B + p.ki_dt_frac - 31 < 0) g &= ~HL_QG_PID_INCREMENTS_SMALL;
  }
  if (c->kind == HL_CONTROLLER_STATE_FEEDBACK) {
    const hl_qlqr_config& l = c->lqr;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      uint64_t k_sum = 0, ki_sum = 0;
      for (int i = 0; i < HL_NUM_STATES; ++i) k_sum = AddBound(k_sum, AbsOf(l.K[j][i]) * max);  // |e_i| <= max
      for (int k = 0; k < l.integral_count; ++k) ki_sum = AddBound(ki_sum, AbsOf(l.Ki[j][k]) * (max + 1));  // |xi| <= 2^B
      uint64_t total = AddBound(AddBound(AbsOf(l.u_trim[j]), RoundedBound(k_sum, l.K_frac)), RoundedBound(ki_sum, l.Ki_frac));
      if (l.predictor) {  // |s_l|, |dv_m| <= max
        uint64_t lag_sum = 0, previous_sum = 0;
        for (int t = 0; t < HL_MAX_ROTORS; ++t) lag_sum = AddBound(lag_sum, AbsOf(l.K_lag[j][t]) * max);
        for (int k = 0; k < HL_NUM_VIRTUAL; ++k) previous_sum = AddBound(previous_sum, AbsOf(l.K_previous[j][k]) * max);
        total = AddBound(AddBound(total, RoundedBound(lag_sum, l.K_lag_frac)), RoundedBound(previous_sum, l.K_previous_frac));
      }
      if (total > max) g &= ~HL_QG_LQR_UNSATURATED;
    }
    for (int t = 0; l.predictor && t < HL_MAX_ROTORS; ++t) {  // unused lag states are all 0 (init)
      uint64_t gain = AbsOf(l.lag_decay[t]);
      for (int j = 0; j < HL_NUM_VIRTUAL; ++j) gain += AbsOf(l.lag_input[t][j]);
      if (gain > (static_cast<uint64_t>(1) << l.lag_frac)) g &= ~HL_QG_PREDICTOR_LAG_BOUNDED;
    }
  }
  for (int i = 0; i < m.rotor_count; ++i) {
    const hl_qrotor& r = m.rotor[i];
    const uint64_t rp = (AbsOf(r.W[0]) + AbsOf(r.W[1])) * max, yaw = AbsOf(r.W[2]) * max;  // |v_j| <= max
    if (RoundedBound(rp, m.W_frac) > two || RoundedBound(yaw, m.W_frac) > two) g &= ~HL_QG_MIXER_W_UNSATURATED;
    // The thrust is nondecreasing in the collective (to_thrust > 0): its ends decide.
    const int last = m.curve_points - 1;
    const Acc lo = T::ShiftFloor(T::Mul(r.to_thrust, r.collective_lo), m.to_thrust_frac);  // as the step computes it
    const Acc hi = T::ShiftFloor(T::Mul(r.to_thrust, r.collective_hi), m.to_thrust_frac);
    if (lo < r.curve[0].thrust || hi > r.curve[last].thrust) g &= ~HL_QG_THRUST_IN_CURVE;
    // On segment k the interpolation is monotone in t in [x_k, x_k+1]; it starts at command_k.
    for (int k = 0; k < last; ++k) {
      const Acc end = static_cast<Acc>(r.curve[k].command) +
                      T::ShiftFloor(T::Mul(r.curve[k].slope, r.curve[k + 1].thrust - r.curve[k].thrust), m.curve_slope_frac);
      if (end < 0 || end > T::kMax) g &= ~HL_QG_CURVE_IN_RANGE;
    }
  }
  return g;
}

// hl_q*_init's checks of the predictor (hl_qlqr_config): flags 0 or 1, a shared lag only with a
// predictor, the compiled mode, fracs and masks; entries within +-(2^B - 1), decays >= 0. A shared lag
// has one decay and one input gain, on the diagonal of lag_input; every table of a config without a
// predictor, and K_previous without previous_command, is 0 (nothing unread may be nonzero).
template <int B>
HL_COLD bool PredictorValid(const hl_qlqr_config& l, int rotors) {
  const int32_t max = Q<B>::kMax;
  auto in_range = [max](int32_t x) { return x >= -max && x <= max; };
  auto frac_ok = [](int f) { return f >= 0 && f <= 2 * B; };
  // The gain tables' fracs >= 2 with a predictor: the step adds their two rounded sums (Step's row).
  auto gain_frac_ok = [&](int f) { return frac_ok(f) && (l.predictor == 0 || f >= 2); };
  bool ok = l.predictor <= 1 && l.previous_command <= 1 && l.shared_lag <= 1 && (l.predictor || !l.shared_lag) &&
            PredictorModeMatches(l.predictor, l.shared_lag) && PreviousCommandMatches(l.predictor, l.previous_command) &&
            gain_frac_ok(l.K_lag_frac) && (l.previous_command ? gain_frac_ok(l.K_previous_frac) : l.K_previous_frac == 0) &&
            frac_ok(l.lag_frac) && QMatches(kCoreQKLagFrac, l.K_lag_frac) &&
            QMatches(kCoreQKPreviousFrac, l.K_previous_frac) && QMatches(kCoreQLagFrac, l.lag_frac);
  const int lags = l.shared_lag ? HL_NUM_VIRTUAL : rotors;
  for (int t = 0; ok && t < HL_MAX_ROTORS; ++t) {
    const bool used = l.predictor && t < lags;
    ok = used ? l.lag_decay[t] >= 0 && l.lag_decay[t] <= max : l.lag_decay[t] == 0;
    if (used && l.shared_lag) ok = ok && l.lag_decay[t] == l.lag_decay[0] && l.lag_input[t][t] == l.lag_input[0][0];
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      const bool input_used = used && (!l.shared_lag || j == t);
      ok = ok && (input_used ? in_range(l.lag_input[t][j]) : l.lag_input[t][j] == 0);
      ok = ok && (used ? in_range(l.K_lag[j][t]) : l.K_lag[j][t] == 0);
    }
  }
  for (int j = 0; ok && j < HL_NUM_VIRTUAL; ++j)
    for (int m = 0; m < HL_NUM_VIRTUAL; ++m)
      ok = ok && (l.predictor && l.previous_command ? in_range(l.K_previous[j][m]) : l.K_previous[j][m] == 0);
  return ok && PredictorMatchesStructure(l.K_lag, l.K_previous, lags);
}

template <int B>
HL_COLD hl_status Init(hl_qstate* state, const hl_qconfig* c) {
  if (state == nullptr || c == nullptr) return HL_ERR_CONFIG;
  *state = hl_qstate{};
  const int32_t max = Q<B>::kMax;
  const hl_qmixer_config& m = c->mixer;
  bool ok = c->word_bits == B && m.rotor_count >= 1 && m.rotor_count <= HL_MAX_ROTORS && m.curve_points >= 2 &&
            m.curve_points <= HL_MAX_CURVE_POINTS && DimensionsMatch(m.rotor_count, m.curve_points) && c->failsafe_command >= 0 && c->failsafe_command <= max &&
            c->disarmed_command >= 0 && c->disarmed_command <= max && c->error_shift[HL_YAW] == 0;
  for (int i = 0; i < HL_NUM_STATES; ++i)
    ok = ok && c->error_shift[i] >= 0 && c->error_shift[i] <= 15 &&
         (!kCoreErrorShiftsFixed || c->error_shift[i] == kCoreErrorShift[i]);
  auto in_range = [max](int32_t x) { return x >= -max && x <= max; };
  auto frac_ok = [](int f) { return f >= 0 && f <= 2 * B; };
  ok = ok && frac_ok(m.W_frac) && frac_ok(m.to_thrust_frac) && frac_ok(m.curve_slope_frac);
  for (int i = 0; ok && i < m.rotor_count; ++i) {
    const hl_qrotor& r = m.rotor[i];
    ok = r.collective_lo >= 0 && r.collective_lo <= r.collective_hi && r.collective_hi <= max && in_range(r.to_thrust) &&
         r.to_thrust > 0;
    for (int j = 0; j < 3; ++j) ok = ok && in_range(r.W[j]);
    for (int k = 0; k < m.curve_points; ++k) {
      ok = ok && r.curve[k].command >= 0 && r.curve[k].command <= max && in_range(r.curve[k].thrust);
      if (k + 1 < m.curve_points) ok = ok && r.curve[k + 1].thrust > r.curve[k].thrust && in_range(r.curve[k].slope);
    }
  }
  // The segment lookup must be the one the curves give (hl_qmixer_derive), where it is used.
  ok = ok && (kCoreQCurveCells < 0 || m.curve_cells_usable == kCoreQCurveCells) && (!m.curve_cells_usable || CurveCellsHold(m));
  if (c->kind == HL_CONTROLLER_PID_AXES) {
    const hl_qpid_config& p = c->pid;
    ok = ok && p.axis_count <= HL_MAX_PID_AXES && frac_ok(p.kp_frac) && frac_ok(p.ki_dt_frac) && frac_ok(p.kd_frac) &&
         p.tilt_cos_min > 0 && p.tilt_cos_min <= max && c->hover_thrust >= 0 && c->hover_thrust <= max;
    for (int a = 0; ok && a < p.axis_count; ++a) {
      const hl_qaxis_config& ax = p.axes[a];
      ok = ax.measured_index < HL_NUM_STATES && ax.rate_index < HL_NUM_STATES && ax.setpoint_index < HL_NUM_SETPOINTS &&
           ax.output_index < HL_NUM_VIRTUAL && in_range(ax.kp) && in_range(ax.ki_dt) && in_range(ax.kd) &&
           ax.derivative_alpha > 0 && ax.derivative_alpha <= max && ax.integrator_limit >= 0 &&
           ax.output_limit > 0 && ax.output_limit <= max;
    }
  } else if (c->kind == HL_CONTROLLER_STATE_FEEDBACK) {
    const hl_qlqr_config& l = c->lqr;
    ok = ok && l.integral_count <= HL_MAX_INTEGRAL && frac_ok(l.K_frac) && frac_ok(l.Ki_frac) &&
         frac_ok(l.integral_gain_frac);
    for (int j = 0; ok && j < HL_NUM_VIRTUAL; ++j) {
      ok = in_range(l.u_trim[j]);
      for (int i = 0; i < HL_NUM_STATES; ++i) ok = ok && in_range(l.K[j][i]);
      for (int k = 0; k < l.integral_count; ++k) ok = ok && in_range(l.Ki[j][k]);
    }
    for (int k = 0; ok && k < l.integral_count; ++k)
      ok = l.integral_state_index[k] < HL_NUM_STATES && l.integrator_limit[k] >= 0 && in_range(l.integral_gain[k]);
    ok = ok && GainsMatchStructure(l.u_trim, l.K, l.Ki, l.integral_count, l.integral_state_index);
    ok = ok && QMatches(kCoreQKFrac, l.K_frac) && QMatches(kCoreQKiFrac, l.Ki_frac) &&
         QMatches(kCoreQIntegralGainFrac, l.integral_gain_frac) && IntegralsMatch(l.integral_count, l.integral_state_index);
    ok = ok && PredictorValid<B>(l, m.rotor_count);
  } else {
    ok = false;
  }
  ok = ok && (c->kind != HL_CONTROLLER_PID_AXES || PidAxesMatch(c->pid.axis_count, c->pid.axes));
  ok = ok && QMatches(kCoreQWFrac, m.W_frac) && QMatches(kCoreQToThrustFrac, m.to_thrust_frac) &&
       QMatches(kCoreQCurveSlopeFrac, m.curve_slope_frac);
  for (int i = 0; ok && i < m.rotor_count; ++i) ok = !m.curve_cells_usable || QMatches(kCoreQCurveCellShift, m.rotor[i].curve_cell_shift);
  // Last: the guarantees read the tables the checks above validated.
  ok = ok && (Relied<B>() == 0 || (Guarantees<B>(c) & Relied<B>()) == Relied<B>());
  if (!ok) return HL_ERR_CONFIG;
  state->magic = kStateMagic;
  state->failsafe = HL_FAILSAFE_RECOVERY_STEPS;  // no estimate seen yet
  return HL_OK;
}

// Q15 LQR tables by byte offset from the config. A Thumb-1 word load reaches kLoadReach bytes past
// its base register; the K, Ki, integral-gain and limit entries the step loads span ~300 bytes of
// hl_qconfig. They are read from the config base where it reaches, else from at most two more
// bases at compile-time offsets (kTableAnchors: each the first entry the previous base misses),
// one register each instead of an address computed per row.
constexpr int kLoadReach = HL_THUMB1_LOAD_REACH;
constexpr int kLqrOffset = static_cast<int>(offsetof(hl_qconfig, lqr));
constexpr int OffsetK(int j, int i) {
  return kLqrOffset + static_cast<int>(offsetof(hl_qlqr_config, K)) + 4 * (HL_NUM_STATES * j + i);
}
constexpr int OffsetKi(int j, int m) {
  return kLqrOffset + static_cast<int>(offsetof(hl_qlqr_config, Ki)) + 4 * (HL_MAX_INTEGRAL * j + m);
}
constexpr int OffsetGain(int m) { return kLqrOffset + static_cast<int>(offsetof(hl_qlqr_config, integral_gain)) + 4 * m; }
constexpr int OffsetLimit(int m) { return kLqrOffset + static_cast<int>(offsetof(hl_qlqr_config, integrator_limit)) + 4 * m; }
struct TableAnchors {
  int at[2];  // byte offsets from the config, -1: none
};
constexpr TableAnchors MakeTableAnchors() {
  TableAnchors a{{-1, -1}};
  int covered = kLoadReach, n = 0;
  // In the order of hl_qlqr_config (increasing offsets).
  const int integrals = kCoreIntegralCount >= 0 ? kCoreIntegralCount : HL_MAX_INTEGRAL;
  int used[HL_NUM_VIRTUAL * (HL_NUM_STATES + HL_MAX_INTEGRAL) + 2 * HL_MAX_INTEGRAL] = {};
  int count = 0;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
    for (int i = 0; i < HL_NUM_STATES; ++i)
      if (KUses(j, i)) used[count++] = OffsetK(j, i);
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
    for (int m = 0; m < integrals; ++m)
      if (KiUses(j, m)) used[count++] = OffsetKi(j, m);
  for (int m = 0; m < integrals; ++m) used[count++] = OffsetGain(m);
  for (int m = 0; m < integrals; ++m) used[count++] = OffsetLimit(m);
  for (int k = 0; k < count; ++k) {
    if (used[k] > covered && n < 2) {
      a.at[n++] = used[k];
      covered = used[k] + kLoadReach;
    }
  }
  return a;
}
constexpr TableAnchors kTableAnchors = MakeTableAnchors();
struct TableBases {
  const char* config;
  const char* anchor[2];
  explicit TableBases(const hl_qconfig* c) : config(reinterpret_cast<const char*>(c)), anchor{config, config} {
    for (int k = 0; k < 2; ++k)
      if (kTableAnchors.at[k] >= 0) anchor[k] = OpaqueBase(config + kTableAnchors.at[k]);
  }
  // The int32 field at byte offset off of the config (a constant once the loops are unrolled).
  inline HL_ALWAYS_INLINE int32_t Word(int off) const {
    for (int k = 1; k >= 0; --k) {
      const int at = kTableAnchors.at[k];
      if (at >= 0 && off >= at && off - at <= kLoadReach) return *reinterpret_cast<const int32_t*>(anchor[k] + (off - at));
    }
    return *reinterpret_cast<const int32_t*>(config + off);
  }
};

// sum_i K[j][i] e_i over the columns row j uses (kCoreKRows: all 12 on the host; the
// generated structure in an image, firmware/core_dimensions.h; the others are exactly 0): a
// rolled loop of 64-bit multiply-adds for Q31 (see the top of the file). The Q15 step runs the
// same sum unrolled, reading K through TableBases.
template <int B>
inline typename Q<B>::Acc SparseDot(const int32_t* k, const int32_t* e, int j) {
  typename Q<B>::Acc acc = 0;
  const int count = kCoreKRows.count[j];
  const uint8_t* columns = kCoreKRows.columns[j];
  HL_UNROLL(1)
  for (int t = 0; t < count; ++t) acc += Q<B>::Mul(k[columns[t]], e[columns[t]]);
  return acc;
}

// The step's last stores: the saturation signs, the flags.
inline HL_ALWAYS_INLINE void Finish(hl_qstate* state, hl_qoutput* out, uint32_t flags, uint32_t saturation_word) {
  // Byte by byte from the word (GCC merges the four into one store: the field is word aligned).
  static_assert(HL_LITTLE_ENDIAN, "saturation_word holds saturation[0] in its low byte");
  state->saturation_sign[0] = static_cast<int8_t>(saturation_word);
  state->saturation_sign[1] = static_cast<int8_t>(saturation_word >> 8);
  state->saturation_sign[2] = static_cast<int8_t>(saturation_word >> 16);
  state->saturation_sign[3] = static_cast<int8_t>(saturation_word >> 24);
  state->last_flags = static_cast<uint16_t>(flags);
  out->flags = flags;
}

// A PID controller's part of the step: Demand before the mixer, Commit after it. Q15 on a Cortex-M0
// runs them in a step of their own (Own), so that the state-feedback step's registers are not the
// PID's; elsewhere Step calls them in its branches (one copy of the mixer: smaller).
template <int B, int R, int P>
struct Pid {
  using T = Q<B>;
  using Acc = typename T::Acc;
  static constexpr bool kOwnStep = B == 15 && kThumb1;
  // The step after the input checks (Step): demand, mixer, integrators and filters, last stores.
  static HL_NOINLINE void Own(hl_qstate* state, const hl_qconfig* c, const hl_qinput* in,
                              hl_qoutput* out, uint32_t flags) {
    // Entries [0, axis_count) are written (Demand) before they are read (Commit); an initialiser
    // would cost a memset a step.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
    int64_t increments[HL_MAX_PID_AXES];
    int32_t next_filter[HL_MAX_PID_AXES];
    alignas(4) int8_t saturation[HL_NUM_VIRTUAL] = {0, 0, 0, 0};  // read as one word below
    flags |= Demand(c, state, in, out->virtual_input, saturation, increments, next_filter);
    flags |= Mixer<B, R, P>::Run(c, out, saturation);
    Commit(c, state, saturation, increments, next_filter);
#pragma GCC diagnostic pop
    uint32_t saturation_word;
    HL_COPY_BYTES(&saturation_word, saturation, sizeof saturation_word);
    Finish(state, out, flags, saturation_word);
  }
  // The demand v, the output-limit saturation signs, the integrator increments and the next filter
  // states; returns the flags.
  static inline HL_ALWAYS_INLINE uint32_t Demand(const hl_qconfig* c, const hl_qstate* state,
                                                 const hl_qinput* in, int32_t* v, int8_t* saturation,
                                                 int64_t* increments, int32_t* next_filter) {
    const int32_t max = T::kMax;
    const Acc two = static_cast<Acc>(2) * max + 1;
    uint32_t flags = 0;
    const hl_qpid_config& p = c->pid;
    Acc axis_out[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
    const Rounding kp_round = RoundingBy<B>(p.kp_frac), kd_round = RoundingBy<B>(p.kd_frac);
    // Q15: an increment of a Q31 integrator by a right shift (ki_dt_frac >= 16) is ki_dt e rounded,
    // |.| < 2^30, in 32 bits; a left shift needs 64 (IntegralIncrement).
    const int ki_shift = B + p.ki_dt_frac - 31;
    const bool ki_right = B == 15 && (Relies<B>(HL_QG_PID_INCREMENTS_SMALL) || ki_shift >= 0);
    const Rounding ki_round = RoundingBy<B>(ki_right ? ki_shift : 0);
    const bool filter_valid = state->rate_filter_valid != 0;
    // Saturations to +-(2^B - 1); Q15: SaturateQ15, its two constants in registers.
    SaturationBounds bounds = kSaturationQ15;
    HL_IN_LOW_REGISTERS(bounds.bias, bounds.span);
    auto saturate = [&](Acc x) HL_ALWAYS_INLINE {
      if constexpr (B == 15) return SaturateQ15(x, bounds);
      else return static_cast<int32_t>(T::Clamp(x, max));
    };
    // Q15 in a Cortex-M0 image: unrolled over the header's axes (HLG_PID_AXES, ForEachAxis), so
    // indices and error shifts are constants.
    ForEachAxis<B>(PidAxisCount(p.axis_count), [&](int a) HL_ALWAYS_INLINE {
      const hl_qaxis_config& ax = p.axes[a];
      const PidAxisIndices ix = PidIndices(ax, a);
      const int32_t e = Error<B>(c, ix.measured, in->setpoint[ix.setpoint], in->state[ix.measured], bounds);
      const int32_t rate = Error<B>(c, ix.rate, in->state[ix.rate], 0, bounds);
      int32_t d = rate;
      if (filter_valid) {
        const int32_t prev = state->rate_filter[a];
        // A jump of more than full scale in one period is clipped to full scale.
        const int32_t jump = saturate(static_cast<Acc>(rate) - prev);
        d = saturate(prev + T::ShiftRound(T::Mul(ax.derivative_alpha, jump), B));
      }
      next_filter[a] = d;
      const Acc p_raw = RoundShiftBy(T::Mul(ax.kp, e), kp_round);
      const Acc d_raw = RoundShiftBy(T::Mul(ax.kd, d), kd_round);
      const bool terms_bounded = Relies<B>(HL_QG_PID_TERMS_UNSATURATED);
      const Acc pterm = terms_bounded ? p_raw : T::Clamp(p_raw, two);
      const Acc dterm = terms_bounded ? d_raw : T::Clamp(d_raw, two);
      const Acc iterm = static_cast<Acc>(state->integrator[a] >> (31 - B));
      Acc u = pterm + iterm - dterm;
      if (u > ax.output_limit) {
        u = ax.output_limit;
        saturation[ix.output] = 1;
        flags |= HL_FLAG_OUTPUT_LIMIT;
      } else if (u < -ax.output_limit) {
        u = -ax.output_limit;
        saturation[ix.output] = -1;
        flags |= HL_FLAG_OUTPUT_LIMIT;
      }
      axis_out[ix.output] += u;
      if (ki_right) increments[a] = RoundShiftBy(ax.ki_dt * e, ki_round);
      else if (B == 15) increments[a] = IntegralIncrementOutline<B>(ax.ki_dt, p.ki_dt_frac, e);  // unrolled: one copy
      else increments[a] = IntegralIncrement<B>(ax.ki_dt, p.ki_dt_frac, e);
    });
    Acc thrust = static_cast<Acc>(c->hover_thrust) + axis_out[HL_V_THRUST];
    if (thrust < 0) thrust = 0;
    if (thrust > max) thrust = max;
    if (p.tilt_compensation) {
      // cos(roll) cos(pitch) in Q15 from the binary angles (Q31 of pi -> Q15 of pi)
      const int32_t cr = CosQ15(in->state[HL_ROLL] >> 16);
      const int32_t cp = CosQ15(in->state[HL_PITCH] >> 16);
      int32_t cc = (cr * cp) >> 15;  // Q15
      // * 65536, not << 16: cc is negative past 90 deg of tilt, and a left shift of a negative value is
      // undefined in C++17 (found by the UBSan build; GCC emits the same shift for both).
      Acc cosine = B == 15 ? static_cast<Acc>(cc) : static_cast<Acc>(cc) * 65536;
      if (cosine < p.tilt_cos_min) cosine = p.tilt_cos_min;
      thrust = thrust >= cosine ? static_cast<Acc>(max) : static_cast<Acc>(T::Fraction(thrust, cosine));
    }
    v[HL_V_THRUST] = static_cast<int32_t>(thrust);
    for (int j = 1; j < HL_NUM_VIRTUAL; ++j) v[j] = static_cast<int32_t>(T::Clamp(axis_out[j], max));
    return flags;
  }
  // The filter states and the integrators after the mixer (anti-windup: the saturation signs).
  static inline HL_ALWAYS_INLINE void Commit(const hl_qconfig* c, hl_qstate* state,
                                             const int8_t* saturation, const int64_t* increments,
                                             const int32_t* next_filter) {
    // Q15 with ki_dt_frac >= 16: |increment| < 2^30 (Demand), the sum in 32 bits (AddClamp32).
    const bool small_increments =
        B == 15 && (Relies<B>(HL_QG_PID_INCREMENTS_SMALL) || B + c->pid.ki_dt_frac - 31 >= 0);
    ForEachAxis<B>(PidAxisCount(c->pid.axis_count), [&](int a) HL_ALWAYS_INLINE {
      const hl_qaxis_config& ax = c->pid.axes[a];
      state->rate_filter[a] = next_filter[a];
      if (Winds(saturation, PidIndices(ax, a).output, increments[a])) return;
      state->integrator[a] = small_increments
                                 ? AddClamp32(state->integrator[a], static_cast<int32_t>(increments[a]), ax.integrator_limit)
                                 : Saturate32(static_cast<int64_t>(state->integrator[a]) + increments[a], ax.integrator_limit);
    });
    state->rate_filter_valid = 1;
  }
};

// Loops over the predictor's columns (lag states, previous-command entries): unrolled for Q15 (the
// masks become constants), rolled for Q31, as ForEach.
template <int B, typename F>
inline HL_ALWAYS_INLINE void ForEachColumn(int n, F&& f) {
  if constexpr (B == 15) {
    HL_UNROLL(8)
    for (int i = 0; i < HL_MAX_ROTORS; ++i) {
      if (i >= n) break;
      f(i);
    }
  } else {
    HL_UNROLL(1)
    for (int i = 0; i < n; ++i) f(i);
  }
}

// The predictor's update after the mixer (hl_qlqr_config): dv = Saturate(realised v - u_trim), the
// command in flight c = the stored dv (previous_command) or the new one, then every lag state
// s_l <- Saturate(ShiftRound(lag_decay_l s_l + sum_j lag_input[l][j] c_j, lag_frac)) (shared lag:
// only lag_input[l][l], the others are 0), then the stored dv. Integers: always committed.
template <int B, int R>
inline HL_ALWAYS_INLINE void PredictorCommit(const hl_qconfig* c, hl_qstate* state, const int32_t* realised) {
  using T = Q<B>;
  using Acc = typename T::Acc;
  const hl_qlqr_config& l = c->lqr;
  const int32_t max = T::kMax;
  int32_t dv[HL_NUM_VIRTUAL];
  // A trim that is the constant 0 (HLG_U_TRIM_NONZERO) leaves dv_j = realised v_j, within +-max already
  // (the demand is, and the mixer only scales or clips it): its saturation is the identity, left out.
  HL_UNROLL(4)
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
    dv[j] = UTrimUses(j) ? static_cast<int32_t>(T::Clamp(static_cast<Acc>(realised[j]) - l.u_trim[j], max)) : realised[j];
  const int32_t* command = PreviousCommandOf(l.previous_command) ? state->previous_command : dv;
  const int frac = QFixed(kCoreQLagFrac, l.lag_frac);
  auto bounded = [&](Acc a) HL_ALWAYS_INLINE {
    return static_cast<int32_t>(Relies<B>(HL_QG_PREDICTOR_LAG_BOUNDED) ? a : T::Clamp(a, max));
  };
  if (PredictorModeOf(l.predictor, l.shared_lag) == kPredictorSharedLag) {
    // One decay and one input gain for every w_m (hl_q*_init checks the copies are equal): two loads.
    const int32_t decay = l.lag_decay[0], gain = l.lag_input[0][0];
    ForEachColumn<B>(HL_NUM_VIRTUAL, [&](int m) HL_ALWAYS_INLINE {
      const Acc a = T::Mul(decay, state->lag_state[m]) + T::Mul(gain, command[m]);
      state->lag_state[m] = bounded(T::ShiftRound(a, frac));
    });
  } else {
    const int n = R > 0 ? R : (c->mixer.rotor_count <= HL_MAX_ROTORS ? c->mixer.rotor_count : HL_MAX_ROTORS);
    ForEachColumn<B>(n, [&](int i) HL_ALWAYS_INLINE {
      Acc a = T::Mul(l.lag_decay[i], state->lag_state[i]);
      HL_UNROLL(4)
      for (int j = 0; j < HL_NUM_VIRTUAL; ++j) a += T::Mul(l.lag_input[i][j], command[j]);
      state->lag_state[i] = bounded(T::ShiftRound(a, frac));
    });
  }
  HL_UNROLL(4)
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) state->previous_command[j] = dv[j];
}

// A step that is disarmed, or has failsafe active, or bad input (GateStep, firmware/step_gate.h,
// shared with the float core). True when the controller runs this step after all.
inline HL_ALWAYS_INLINE bool OutsideControl(hl_qstate* state, const hl_qconfig* c, bool valid, bool stale,
                                            hl_qoutput* out) {
  const auto fill = [c, out](Held held) {
    Fill(c, held == Held::kDisarmed ? c->disarmed_command : c->failsafe_command, out);
  };
  return GateStep(state, valid, stale, fill, &out->flags);
}
// The same out of line, for the Q31 step: its 64-bit arithmetic keeps more registers when the
// rare path is a call (the M0 LQR step 4992 -> 4949 instructions; Q15 is shorter inline).
HL_NOINLINE HL_COLD bool OutsideControlCall(hl_qstate* state, const hl_qconfig* c, bool valid, bool stale,
                                            hl_qoutput* out) {
  return OutsideControl(state, c, valid, stale, out);
}

// The LQR step's loop bodies as named closures (Step): each holds references to the step's locals
// it reads, as the lambda it replaces captured them, so that GCC 12 sees the same code (the object
// code of every image is unchanged, instruction for instruction). A local initialised by a constant
// (max, two) is computed in the body instead: bound by reference it would be kept in memory.
//
// Row j of the demand: v_j = u_trim_j - (K e)_j - (Ki xi)_j - the predictor's term, each rounded
// from its accumulator, saturated unless HL_QG_LQR_UNSATURATED proves that no clamp acts.
template <int B, int R, int P>
struct LqrRow {
  using T = Q<B>;
  using Acc = typename T::Acc;
  const TableBases& tables;
  int32_t (&errors)[HL_NUM_STATES];
  const int& integral_count;
  hl_qstate*& state;
  const hl_qlqr_config& l;
  const int& k_frac;
  const int& ki_frac;
  const int& predictor_mode;
  const int& lags;
  const int& lag_gain_frac;
  const int& previous_frac;
  int32_t*& v;
  inline HL_ALWAYS_INLINE void operator()(int j) const {
    const int32_t max = T::kMax;
    const Acc two = static_cast<Acc>(2) * max + 1;
    Acc acc = 0;
    Acc acc_i = 0;
    if constexpr (B == 15) {
      const int count = kCoreKRows.count[j];
      HL_UNROLL(12)
      for (int t = 0; t < count; ++t) {
        const int i = kCoreKRows.columns[j][t];
        acc += T::Mul(tables.Word(OffsetK(j, i)), errors[i]);
      }
      HL_UNROLL(4)
      for (int m = 0; m < HL_MAX_INTEGRAL; ++m) {
        if (m >= integral_count) break;
        if (KiUses(j, m)) acc_i += T::Mul(tables.Word(OffsetKi(j, m)), state->integrator[m] >> (31 - B));
      }
    } else {
      acc = SparseDot<B>(l.K[j], errors, j);
      HL_UNROLL(1)
      for (int m = 0; m < integral_count; ++m)
        if (KiUses(j, m)) acc_i += T::Mul(l.Ki[j][m], state->integrator[m] >> (31 - B));
    }
    const Acc k_term = T::ShiftRound(acc, k_frac);
    const Acc i_term = T::ShiftRound(acc_i, ki_frac);
    // The predictor's term (0 without one): K_lag s and K_previous dv, each rounded like K e.
    Acc predictor_term = 0;
    if (predictor_mode != kPredictorNone) {
      Acc acc_lag = 0, acc_previous = 0;
      ForEachColumn<B>(lags, [&](int t) HL_ALWAYS_INLINE {
        if (LagUses(j, t)) acc_lag += T::Mul(l.K_lag[j][t], state->lag_state[t]);
      });
      if (PreviousCommandOf(l.previous_command)) {
        ForEachColumn<B>(HL_NUM_VIRTUAL, [&](int m) HL_ALWAYS_INLINE {
          if (PreviousUses(j, m)) acc_previous += T::Mul(l.K_previous[j][m], state->previous_command[m]);
        });
      }
      // One term, saturated once: each rounded sum is at most 2^(W-2) + 1 in magnitude (fracs >= 2,
      // hl_q*_init), so their sum fits the accumulator word W.
      predictor_term = T::ShiftRound(acc_lag, lag_gain_frac) + T::ShiftRound(acc_previous, previous_frac);
    }
    if (Relies<B>(HL_QG_LQR_UNSATURATED)) {  // |u_trim_j| + the terms' bounds <= max: no clamp acts
      v[j] = static_cast<int32_t>(static_cast<Acc>(UTrim(l.u_trim, j)) - k_term - i_term - predictor_term);
    } else {
      v[j] = static_cast<int32_t>(T::Clamp(static_cast<Acc>(UTrim(l.u_trim, j)) - T::Clamp(k_term, two) -
                                               T::Clamp(i_term, two) - T::Clamp(predictor_term, two),
                                           max));
    }
  }
};

// Whether an increment of integrator m with sign `direction` winds up: v_j moves by
// -Ki[j][m] * increment, in a saturated direction when -sign(Ki[j][m]) * direction is the sign
// v_j saturated with (0 for a Ki entry that is 0).
template <int B>
struct LqrWinds {
  int8_t (&saturation)[HL_NUM_VIRTUAL];
  const hl_qlqr_config& l;
  inline HL_ALWAYS_INLINE bool operator()(int m, int direction) const {
    bool w = false;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
      w = w || (KiUses(j, m) && saturation[j] != 0 && -SignOf32(l.Ki[j][m]) * direction == saturation[j]);
    return w;
  }
};

// Integrator m after the mixer: + gain_m * e (the Q31 increment), left as it is when `saturated`
// (some v_j saturated) and the increment winds (anti-windup), clamped to the integrator limit.
template <int B, int R, int P>
struct LqrIntegratorCommit {
  int32_t (&errors)[HL_NUM_STATES];
  const hl_qlqr_config& l;
  const int& gain_frac;
  const TableBases& tables;
  const LqrWinds<B>& winds;
  hl_qstate*& state;
  inline HL_ALWAYS_INLINE void operator()(int m, bool saturated) const {
    const int32_t error = errors[IntegralState(l.integral_state_index, m)];
    const int shift = B + gain_frac - 31;
    if (B == 15 && shift >= 0) {
      // |gain|, |error| <= 2^15 - 1: |increment| <= 2^30, so the sum is exact in 32 bits (AddClamp32).
      const int32_t increment = RoundShiftRight32(tables.Word(OffsetGain(m)) * error, shift);
      if (saturated && winds(m, SignOf32(increment))) return;
      state->integrator[m] = AddClamp32(state->integrator[m], increment, tables.Word(OffsetLimit(m)));
    } else {
      const int64_t increment = IntegralIncrement<B>(l.integral_gain[m], gain_frac, error);
      if (saturated && winds(m, SignOf(increment))) return;
      state->integrator[m] = Saturate32(static_cast<int64_t>(state->integrator[m]) + increment, l.integrator_limit[m]);
    }
  }
};

// One control step: the input checks, the disarmed, failsafe and bad-input cases (OutsideControl),
// the controller's demand, the mixer, the controller's commit and the last stores.
template <int B, int R, int P>
void Step(hl_qstate* state, const hl_qconfig* c, const hl_qinput* in, hl_qoutput* out) {
  if (out == nullptr) return;
  if (c == nullptr || in == nullptr || state == nullptr || state->magic != kStateMagic || c->word_bits != B) {
    for (int i = 0; i < HL_MAX_ROTORS; ++i) out->motor[i] = 0;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) out->virtual_input[j] = 0;
    out->flags = HL_FLAG_FAILSAFE | HL_FLAG_DISARMED;
    return;
  }
  const bool stale = static_cast<uint32_t>(in->now_us - in->estimate_time_us) > c->stale_timeout_us;
  if (!state->armed || !in->valid || stale || state->failsafe != 0) {
    const bool run = B == 31 ? OutsideControlCall(state, c, in->valid != 0, stale, out)
                             : OutsideControl(state, c, in->valid != 0, stale, out);
    if (!run) return;
  }
  uint32_t flags = 0;
  int32_t* v = out->virtual_input;  // the demand, in place of the realised inputs (Mixer::Run)
  if constexpr (Pid<B, R, P>::kOwnStep) {
    if (c->kind == HL_CONTROLLER_PID_AXES) {
      Pid<B, R, P>::Own(state, c, in, out, flags);
      return;
    }
  }
  int64_t increments[HL_MAX_PID_AXES];
  int32_t next_filter[HL_MAX_PID_AXES];
  alignas(4) int8_t saturation[HL_NUM_VIRTUAL] = {0, 0, 0, 0};  // read as one word below
  // LQR: working errors, kept for the integrator increments. Entries are written (the LQR branch)
  // before they are read (the LQR commit); GCC 12 cannot see it in the Q15 step of a Q31 image,
  // and an initialiser would keep the array in memory instead of registers.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
  int32_t errors[HL_NUM_STATES];
  const bool is_pid = !Pid<B, R, P>::kOwnStep && c->kind == HL_CONTROLLER_PID_AXES;
  if (is_pid) {
    flags |= Pid<B, R, P>::Demand(c, state, in, v, saturation, increments, next_filter);
  } else {
    const hl_qlqr_config& l = c->lqr;
    // Only the errors K and the integrators use (kCoreErrorColumns); the rest are 0, never read.
    if constexpr (B == 15) {
      SaturationBounds bounds = kSaturationQ15;
      HL_IN_LOW_REGISTERS(bounds.bias, bounds.span);  // two registers, not literal loads (SaturateQ15)
      HL_UNROLL(12)
      for (int i = 0; i < HL_NUM_STATES; ++i) errors[i] = ErrorNeeded(i) ? Error<B>(c, i, in->state[i], Reference(in, i), bounds) : 0;
    } else {  // rolled: the 64-bit shift and saturation are long on a Cortex-M0
      HL_UNROLL(1)
      for (int i = 0; i < HL_NUM_STATES; ++i) errors[i] = ErrorNeeded(i) ? Error<B>(c, i, in->state[i], Reference(in, i)) : 0;
    }
    const int integral_count = IntegralCount(l.integral_count);
    const int k_frac = QFixed(kCoreQKFrac, l.K_frac), ki_frac = QFixed(kCoreQKiFrac, l.Ki_frac);
    const int predictor_mode = PredictorModeOf(l.predictor, l.shared_lag);
    const int lags = predictor_mode == kPredictorSharedLag ? HL_NUM_VIRTUAL : Mixer<B, R, P>::Rotors(c->mixer);
    const int lag_gain_frac = QFixed(kCoreQKLagFrac, l.K_lag_frac);
    const int previous_frac = QFixed(kCoreQKPreviousFrac, l.K_previous_frac);
    // Q15: rows unrolled, so the masks are constants. Q31: rolled (each row's 64-bit shifts and
    // clamps are long on a Cortex-M0; unrolled they would not fit 8 KiB), masks read from a table.
    const TableBases tables(c);
    const LqrRow<B, R, P> row{tables, errors, integral_count, state, l, k_frac, ki_frac, predictor_mode,
                              lags, lag_gain_frac, previous_frac, v};
    ForEach<B>(HL_NUM_VIRTUAL, row);
  }

  flags |= Mixer<B, R, P>::Run(c, out, saturation);
  uint32_t saturation_word;
  HL_COPY_BYTES(&saturation_word, saturation, sizeof saturation_word);
  const bool any_saturation = saturation_word != 0;

  if (is_pid) {
    Pid<B, R, P>::Commit(c, state, saturation, increments, next_filter);
  } else {
    const hl_qlqr_config& l = c->lqr;
    const int integral_count = IntegralCount(l.integral_count);
    const int gain_frac = QFixed(kCoreQIntegralGainFrac, l.integral_gain_frac);
    const LqrWinds<B> winds{saturation, l};
    const TableBases tables(c);
    // saturated: any_saturation, a constant in each copy of the Q15 loop below.
    const LqrIntegratorCommit<B, R, P> commit{errors, l, gain_frac, tables, winds, state};
    if constexpr (B == 15) {
      auto commit_all = [&](bool saturated) HL_ALWAYS_INLINE {
        HL_UNROLL(4)
        for (int m = 0; m < HL_MAX_INTEGRAL; ++m) {
          if (m >= integral_count) break;
          commit(m, saturated);
        }
      };
      if (HL_UNLIKELY(any_saturation)) commit_all(true);
      else commit_all(false);
    } else {
      HL_UNROLL(1)
      for (int m = 0; m < integral_count; ++m) commit(m, any_saturation);
    }
    if (PredictorModeOf(l.predictor, l.shared_lag) != kPredictorNone) PredictorCommit<B, R>(c, state, out->virtual_input);
  }
  Finish(state, out, flags, saturation_word);
#pragma GCC diagnostic pop
}

}  // namespace

extern "C" {

hl_status hl_q15_init(hl_qstate* state, const hl_qconfig* config) { return Init<15>(state, config); }
hl_status hl_q31_init(hl_qstate* state, const hl_qconfig* config) { return Init<31>(state, config); }

void hl_qmixer_derive(hl_qmixer_config* mixer) {
  if (mixer == nullptr || mixer->rotor_count > HL_MAX_ROTORS || mixer->curve_points < 2 ||
      mixer->curve_points > HL_MAX_CURVE_POINTS)
    return;
  bool usable = true;
  for (int i = 0; i < mixer->rotor_count; ++i) {
    for (int k = 0; k + 1 < mixer->curve_points; ++k)
      usable = usable && mixer->rotor[i].curve[k + 1].thrust > mixer->rotor[i].curve[k].thrust;
    if (usable) usable = CurveCellsOf<true>(*mixer, i);
  }
  mixer->curve_cells_usable = usable ? 1 : 0;
}

uint32_t hl_qconfig_guarantees(const hl_qconfig* config) {
  // Only for a config the matching init accepts on the host (a dense build checks no guarantee).
  if (config == nullptr) return 0;
  hl_qstate probe;
  if (config->word_bits == 15) return hl_q15_init(&probe, config) == HL_OK ? Guarantees<15>(config) : 0;
  if (config->word_bits == 31) return hl_q31_init(&probe, config) == HL_OK ? Guarantees<31>(config) : 0;
  return 0;
}

hl_status hl_qarm(hl_qstate* state) {
  if (state == nullptr || state->magic != kStateMagic || state->failsafe != 0) return HL_ERR_NOT_READY;
  *state = hl_qstate{};  // failsafe stays 0: it was
  state->magic = kStateMagic;
  state->armed = 1;
  return HL_OK;
}

void hl_qdisarm(hl_qstate* state) {
  if (state != nullptr) state->armed = 0;
}

void hl_q15_step(hl_qstate* state, const hl_qconfig* config, const hl_qinput* input, hl_qoutput* output) {
  Step<15, kCoreRotors, kCoreCurvePoints>(state, config, input, output);
}
void hl_q31_step(hl_qstate* state, const hl_qconfig* config, const hl_qinput* input, hl_qoutput* output) {
  Step<31, kCoreRotors, kCoreCurvePoints>(state, config, input, output);
}

}  // extern "C"
