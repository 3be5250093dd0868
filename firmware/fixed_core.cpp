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
#include "firmware/core_dimensions.h"
#include "firmware/core_math.h"
#include "firmware/hl_controller_fixed.h"

namespace {

using namespace hl::core;

template <int B>
struct Q;

template <>
struct Q<15> {
  using Acc = int32_t;
  static constexpr int32_t kMax = 32767;
  static Acc Mul(int32_t coef, int32_t sample) { return coef * sample; }  // |.| < 2^30
  static int32_t ShiftRound(Acc x, int s) { return RoundShiftRight32(x, s); }  // every frac is >= 0
  static Acc Clamp(Acc x, Acc limit) { return x > limit ? limit : (x < -limit ? -limit : x); }
  static uint32_t Fraction(int32_t num, int32_t den) {
    return FractionBits32(static_cast<uint32_t>(num), static_cast<uint32_t>(den), 15);
  }
};

template <>
struct Q<31> {
  using Acc = int64_t;
  static constexpr int32_t kMax = 2147483647;
  static Acc Mul(int32_t coef, int32_t sample) { return static_cast<int64_t>(coef) * sample; }
  static int64_t ShiftRound(Acc x, int s) { return RoundShiftRight64(x, s); }  // every frac is >= 0
  static Acc Clamp(Acc x, Acc limit) { return x > limit ? limit : (x < -limit ? -limit : x); }
  static uint32_t Fraction(int64_t num, int64_t den) {
    return FractionBits(static_cast<uint64_t>(num), static_cast<uint64_t>(den), 31);
  }
};

constexpr int kIntegralSlots = HL_MAX_INTEGRAL > HL_MAX_PID_AXES ? HL_MAX_INTEGRAL : HL_MAX_PID_AXES;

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

// Working error (x_i - ref_i) as Q_B of error_scale_i; yaw wraps (binary angle).
template <int B>
inline __attribute__((always_inline)) int32_t Error(const hl_qconfig* c, int i, int32_t x, int32_t ref) {
  const int shift = kCoreErrorShiftsFixed ? kCoreErrorShift[i] : c->error_shift[i];
  if (i == HL_YAW) {
    const int32_t d = static_cast<int32_t>(static_cast<uint32_t>(x) - static_cast<uint32_t>(ref));
    if (B == 15) return Saturate(RoundShiftRight32(d >> 1, 15 - shift), Q<B>::kMax);
    return Saturate32(static_cast<int64_t>(d) * (static_cast<int64_t>(1) << shift), Q<B>::kMax);
  }
  if (B == 15) {
    const int32_t d = (x >> 1) - (ref >> 1);  // no overflow, one Q31 LSB lost
    return Saturate(RoundShiftRight32(d, 15 - shift), Q<B>::kMax);
  }
  const int64_t d = static_cast<int64_t>(x) - ref;
  return Saturate32(d * (static_cast<int64_t>(1) << shift), Q<B>::kMax);
}

// Increment of a Q31 integrator: gain (frac bits) times a Q_B error.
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

template <int B, int R, int P>
struct Mixer {
  using T = Q<B>;
  using Acc = typename T::Acc;
  static constexpr Acc kTwo = static_cast<Acc>(2) * T::kMax + 1;  // |w| bound, 2^(B+1) - 1

  static int Rotors(const hl_qmixer_config& m) {
    if (R > 0) return R;
    return m.rotor_count <= HL_MAX_ROTORS ? m.rotor_count : HL_MAX_ROTORS;
  }

  // The collectives that fit every rotor, [max_i(lo_i - u_i), min_i(hi_i - u_i)],
  // starting from [-bound, bound].
  struct Interval {
    Acc lower, upper;
  };
  static Interval Feasible(const hl_qmixer_config& m, int n, const Acc* u, Acc bound) {
    Interval r{-bound, bound};
    for (int i = 0; i < n; ++i) {
      const Acc lo = m.collective_lo[i] - u[i], hi = m.collective_hi[i] - u[i];
      if (lo > r.lower) r.lower = lo;
      if (hi < r.upper) r.upper = hi;
    }
    return r;
  }

  // Largest s (Q_B of 1, s = 2^B meaning 1) with a feasible collective when
  // s = 1 does not fit (the pairwise condition; see mixer_float.cpp).
  static __attribute__((noinline)) Acc PairwiseScale(const hl_qmixer_config& m, const Acc* base, const Acc* add) {
    Acc s = static_cast<Acc>(T::kMax) + 1;
    const int n = Rotors(m);
    for (int k = 0; k < n; ++k) {
      for (int i = 0; i < n; ++i) {
        Acc room = static_cast<Acc>(m.collective_hi[k]) - m.collective_lo[i] - (base != nullptr ? base[k] - base[i] : 0);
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

  // Command for a thrust y (Q_B of thrust_scale, any Acc): clamped to the curve's range
  // [x0, x_last] in one step. That range lies within +-kMax (hl_q*_init), so the +-kMax clamp of
  // the thrust conversion that used to come first is implied: same result.
  static int32_t Curve(const hl_qmixer_config& m, int i, Acc y) {
    const int last = (P > 0 ? P : m.curve_points) - 1;
    const int32_t* x = m.curve_thrust[i];
    const int32_t t = y < x[0] ? x[0] : (y > x[last] ? x[last] : static_cast<int32_t>(y));
    const int k = CurveSegment<P>(x, m.curve_points, t);
    const int32_t* slope = m.curve_slope[i] + k;
    const int32_t* command = m.curve_command[i] + k;
    const Acc delta = T::ShiftRound(T::Mul(*slope, t - x[k]), m.curve_slope_frac);
    const Acc c = static_cast<Acc>(*command) + delta;
    return c < 0 ? 0 : (c > T::kMax ? T::kMax : static_cast<int32_t>(c));
  }

  static uint32_t Run(const hl_qmixer_config& m, const int32_t* v, int32_t* motor, int32_t* realised,
                      int8_t* saturation) {
    uint32_t flags = 0;
    // Entries [0, n) are written before they are read (see mixer_float.cpp).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
    Acc w_rp[HL_MAX_ROTORS];
    Acc w_yaw[HL_MAX_ROTORS];
    Acc w[HL_MAX_ROTORS];  // w_rp + s_yaw w_yaw
    const int n = Rotors(m);
    for (int i = 0; i < n; ++i) {
      const Acc rp = T::ShiftRound(T::Mul(m.W[i][0], v[1]) + T::Mul(m.W[i][1], v[2]), m.W_frac);
      w_rp[i] = T::Clamp(rp, kTwo);
      w_yaw[i] = T::Clamp(T::ShiftRound(T::Mul(m.W[i][2], v[3]), m.W_frac), kTwo);
    }
    const Acc one = static_cast<Acc>(T::kMax) + 1;
    Acc s_rp = one;
    const Interval rp_only = Feasible(m, n, w_rp, 4 * kTwo);
    if (rp_only.lower > rp_only.upper) {
      s_rp = PairwiseScale(m, nullptr, w_rp);
      if (s_rp < one) {
        flags |= HL_FLAG_LIMIT_ROLL_PITCH;
        for (int i = 0; i < n; ++i) w_rp[i] = (w_rp[i] * s_rp) >> B;  // |w| < 2^(B+1), s <= 2^B
        saturation[1] = static_cast<int8_t>(SignOf(v[1]));
        saturation[2] = static_cast<int8_t>(SignOf(v[2]));
      }
    }
    for (int i = 0; i < n; ++i) w[i] = w_rp[i] + w_yaw[i];
    Acc s_yaw = one;
    // With yaw unscaled, this interval is also the collective's: its bounds
    // differ from the +-2 kTwo start below only where no |v_0| <= 2^B - 1 reaches them.
    Interval range = Feasible(m, n, w, 4 * kTwo);
    if (range.lower > range.upper) {
      s_yaw = PairwiseScale(m, w_rp, w_yaw);
      if (s_yaw < one) {
        flags |= HL_FLAG_LIMIT_YAW;
        saturation[3] = static_cast<int8_t>(SignOf(v[3]));
      }
      for (int i = 0; i < n; ++i) w[i] = w_rp[i] + (s_yaw < one ? (w_yaw[i] * s_yaw) >> B : w_yaw[i]);
      range = Feasible(m, n, w, 2 * kTwo);
    }
    Acc collective = v[0];
    if (collective > range.upper) {
      collective = range.upper;
      flags |= HL_FLAG_LIMIT_THRUST_HIGH;
      saturation[0] = 1;
    }
    if (collective < range.lower) {
      collective = range.lower;
      flags |= HL_FLAG_LIMIT_THRUST_LOW;
      saturation[0] = -1;
    }
    for (int i = 0; i < n; ++i) {
      Acc u = collective + w[i];
      if (u < m.collective_lo[i]) u = m.collective_lo[i];
      if (u > m.collective_hi[i]) u = m.collective_hi[i];
      motor[i] = Curve(m, i, T::ShiftRound(T::Mul(m.to_thrust[i], static_cast<int32_t>(u)), m.to_thrust_frac));
    }
    for (int i = n; i < HL_MAX_ROTORS; ++i) motor[i] = 0;
#pragma GCC diagnostic pop
    realised[0] = static_cast<int32_t>(T::Clamp(collective, T::kMax));
    realised[1] = s_rp < one ? static_cast<int32_t>((static_cast<Acc>(v[1]) * s_rp) >> B) : v[1];
    realised[2] = s_rp < one ? static_cast<int32_t>((static_cast<Acc>(v[2]) * s_rp) >> B) : v[2];
    realised[3] = s_yaw < one ? static_cast<int32_t>((static_cast<Acc>(v[3]) * s_yaw) >> B) : v[3];
    return flags;
  }
};

void Fill(const hl_qconfig* c, int32_t command, hl_qoutput* out) {
  const int n = c->mixer.rotor_count <= HL_MAX_ROTORS ? c->mixer.rotor_count : HL_MAX_ROTORS;
  for (int i = 0; i < HL_MAX_ROTORS; ++i) out->motor[i] = i < n ? command : 0;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) out->virtual_input[j] = 0;
}

template <int B>
hl_status Init(hl_qstate* state, const hl_qconfig* c) {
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
    ok = m.collective_lo[i] >= 0 && m.collective_lo[i] <= m.collective_hi[i] && m.collective_hi[i] <= max &&
         in_range(m.to_thrust[i]) && m.to_thrust[i] > 0;
    for (int j = 0; j < 3; ++j) ok = ok && in_range(m.W[i][j]);
    for (int k = 0; k < m.curve_points; ++k) {
      ok = ok && m.curve_command[i][k] >= 0 && m.curve_command[i][k] <= max && in_range(m.curve_thrust[i][k]);
      if (k + 1 < m.curve_points) ok = ok && m.curve_thrust[i][k + 1] > m.curve_thrust[i][k] && in_range(m.curve_slope[i][k]);
    }
  }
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
  } else {
    ok = false;
  }
  if (!ok) return HL_ERR_CONFIG;
  state->magic = kStateMagic;
  return HL_OK;
}

// sum_i K[j][i] e_i over the columns row j uses (kCoreKRows: all 12 on the host; the
// generated structure in an image, firmware/core_dimensions.h; the others are exactly 0):
// unrolled 32-bit multiply-adds for Q15, a rolled loop of 64-bit ones for Q31 (see the top of
// the file).
template <int B>
inline typename Q<B>::Acc SparseDot(const int32_t* k, const int32_t* e, int j) {
  typename Q<B>::Acc acc = 0;
  const int count = kCoreKRows.count[j];
  const uint8_t* columns = kCoreKRows.columns[j];
  if constexpr (B == 15) {
#pragma GCC unroll 12
    for (int t = 0; t < count; ++t) acc += Q<B>::Mul(k[columns[t]], e[columns[t]]);
  } else {
#pragma GCC unroll 1
    for (int t = 0; t < count; ++t) acc += Q<B>::Mul(k[columns[t]], e[columns[t]]);
  }
  return acc;
}

template <int B, int R, int P>
void Step(hl_qstate* state, const hl_qconfig* c, const hl_qinput* in, hl_qoutput* out) {
  using T = Q<B>;
  using Acc = typename T::Acc;
  if (out == nullptr) return;
  if (c == nullptr || in == nullptr || state == nullptr || state->magic != kStateMagic || c->word_bits != B) {
    for (int i = 0; i < HL_MAX_ROTORS; ++i) out->motor[i] = 0;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) out->virtual_input[j] = 0;
    out->flags = HL_FLAG_FAILSAFE | HL_FLAG_DISARMED;
    return;
  }
  uint32_t flags = 0;
  const bool stale = static_cast<uint32_t>(in->now_us - in->estimate_time_us) > c->stale_timeout_us;
  if (!in->valid) flags |= HL_FLAG_INPUT_INVALID;
  if (stale) flags |= HL_FLAG_INPUT_STALE;
  if (!state->armed) {
    Fill(c, c->disarmed_command, out);
    out->flags = flags | HL_FLAG_DISARMED;
    return;
  }
  if (!in->valid || stale) {
    Fill(c, c->failsafe_command, out);
    out->flags = flags | HL_FLAG_FAILSAFE;
    state->failsafe = 1;
    return;
  }
  const int32_t max = T::kMax;
  const Acc two = static_cast<Acc>(2) * max + 1;
  int32_t v[HL_NUM_VIRTUAL];
  int64_t increments[kIntegralSlots];
  int32_t next_filter[HL_MAX_PID_AXES];
  int8_t saturation[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
  const bool is_pid = c->kind == HL_CONTROLLER_PID_AXES;
  if (is_pid) {
    const hl_qpid_config& p = c->pid;
    Acc axis_out[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
    for (int a = 0; a < p.axis_count; ++a) {
      const hl_qaxis_config& ax = p.axes[a];
      const int32_t e = Error<B>(c, ax.measured_index, in->setpoint[ax.setpoint_index], in->state[ax.measured_index]);
      const int32_t rate = Error<B>(c, ax.rate_index, in->state[ax.rate_index], 0);
      int32_t d = rate;
      if (state->rate_filter_valid) {
        const int32_t prev = state->rate_filter[a];
        // A jump of more than full scale in one period is clipped to full scale.
        const int32_t jump = static_cast<int32_t>(T::Clamp(static_cast<Acc>(rate) - prev, max));
        d = static_cast<int32_t>(T::Clamp(prev + T::ShiftRound(T::Mul(ax.derivative_alpha, jump), B), max));
      }
      next_filter[a] = d;
      const Acc pterm = T::Clamp(T::ShiftRound(T::Mul(ax.kp, e), p.kp_frac), two);
      const Acc dterm = T::Clamp(T::ShiftRound(T::Mul(ax.kd, d), p.kd_frac), two);
      const Acc iterm = static_cast<Acc>(state->integrator[a] >> (31 - B));
      Acc u = pterm + iterm - dterm;
      if (u > ax.output_limit) {
        u = ax.output_limit;
        saturation[ax.output_index] = 1;
        flags |= HL_FLAG_OUTPUT_LIMIT;
      } else if (u < -ax.output_limit) {
        u = -ax.output_limit;
        saturation[ax.output_index] = -1;
        flags |= HL_FLAG_OUTPUT_LIMIT;
      }
      axis_out[ax.output_index] += u;
      increments[a] = IntegralIncrement<B>(ax.ki_dt, p.ki_dt_frac, e);
    }
    Acc thrust = static_cast<Acc>(c->hover_thrust) + axis_out[HL_V_THRUST];
    if (thrust < 0) thrust = 0;
    if (thrust > max) thrust = max;
    if (p.tilt_compensation) {
      // cos(roll) cos(pitch) in Q15 from the binary angles (Q31 of pi -> Q15 of pi)
      const int32_t cr = CosQ15(in->state[HL_ROLL] >> 16);
      const int32_t cp = CosQ15(in->state[HL_PITCH] >> 16);
      int32_t cc = (cr * cp) >> 15;  // Q15
      Acc cosine = B == 15 ? static_cast<Acc>(cc) : static_cast<Acc>(cc) << 16;
      if (cosine < p.tilt_cos_min) cosine = p.tilt_cos_min;
      thrust = thrust >= cosine ? static_cast<Acc>(max) : static_cast<Acc>(T::Fraction(thrust, cosine));
    }
    v[HL_V_THRUST] = static_cast<int32_t>(thrust);
    for (int j = 1; j < HL_NUM_VIRTUAL; ++j) v[j] = static_cast<int32_t>(T::Clamp(axis_out[j], max));
  } else {
    const hl_qlqr_config& l = c->lqr;
    // Only the errors K and the integrators use (kCoreErrorColumns); the rest are 0, never read.
    int32_t e[HL_NUM_STATES];
    if constexpr (B == 15) {
#pragma GCC unroll 12
      for (int i = 0; i < HL_NUM_STATES; ++i) e[i] = ErrorNeeded(i) ? Error<B>(c, i, in->state[i], Reference(in, i)) : 0;
    } else {  // rolled: the 64-bit shift and saturation are long on a Cortex-M0
#pragma GCC unroll 1
      for (int i = 0; i < HL_NUM_STATES; ++i) e[i] = ErrorNeeded(i) ? Error<B>(c, i, in->state[i], Reference(in, i)) : 0;
    }
    int32_t xi[HL_MAX_INTEGRAL];
    for (int m = 0; m < l.integral_count; ++m) xi[m] = state->integrator[m] >> (31 - B);
    // Q15: rows unrolled, so the masks are constants. Q31: rolled (each row's 64-bit shifts and
    // clamps are long on a Cortex-M0; unrolled they would not fit 8 KiB), masks read from a table.
    auto row = [&](int j) __attribute__((always_inline)) {
      const Acc acc = SparseDot<B>(l.K[j], e, j);
      Acc acc_i = 0;
      if constexpr (B == 15) {
#pragma GCC unroll 4
        for (int m = 0; m < HL_MAX_INTEGRAL; ++m) {
          if (m >= l.integral_count) break;
          if (KiUses(j, m)) acc_i += T::Mul(l.Ki[j][m], xi[m]);
        }
      } else {
#pragma GCC unroll 1
        for (int m = 0; m < l.integral_count; ++m)
          if (KiUses(j, m)) acc_i += T::Mul(l.Ki[j][m], xi[m]);
      }
      const Acc k_term = T::Clamp(T::ShiftRound(acc, l.K_frac), two);
      const Acc i_term = T::Clamp(T::ShiftRound(acc_i, l.Ki_frac), two);
      v[j] = static_cast<int32_t>(T::Clamp(static_cast<Acc>(l.u_trim[j]) - k_term - i_term, max));
    };
    if constexpr (B == 15) {
#pragma GCC unroll 4
      for (int j = 0; j < HL_NUM_VIRTUAL; ++j) row(j);
    } else {
#pragma GCC unroll 1
      for (int j = 0; j < HL_NUM_VIRTUAL; ++j) row(j);
    }
    for (int m = 0; m < l.integral_count; ++m)
      increments[m] = IntegralIncrement<B>(l.integral_gain[m], l.integral_gain_frac, e[l.integral_state_index[m]]);
  }

  flags |= Mixer<B, R, P>::Run(c->mixer, v, out->motor, out->virtual_input, saturation);
  const bool any_saturation = (saturation[0] | saturation[1] | saturation[2] | saturation[3]) != 0;

  if (is_pid) {
    for (int a = 0; a < c->pid.axis_count; ++a) {
      const hl_qaxis_config& ax = c->pid.axes[a];
      state->rate_filter[a] = next_filter[a];
      if (Winds(saturation, ax.output_index, increments[a])) continue;
      state->integrator[a] = Saturate32(static_cast<int64_t>(state->integrator[a]) + increments[a], ax.integrator_limit);
    }
    state->rate_filter_valid = 1;
  } else {
    const hl_qlqr_config& l = c->lqr;
    auto commit = [&](int m) __attribute__((always_inline)) {
      // Winds when v_j moves by -Ki[j][m] * increment in a saturated direction: the sign of
      // that move is -sign(Ki[j][m]) * sign(increment), 0 for a Ki entry that is 0.
      bool winds = false;
      if (any_saturation) {
        const int direction = SignOf(increments[m]);
        for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
          winds = winds || (KiUses(j, m) && saturation[j] != 0 && -SignOf32(l.Ki[j][m]) * direction == saturation[j]);
      }
      if (!winds)
        state->integrator[m] = Saturate32(static_cast<int64_t>(state->integrator[m]) + increments[m], l.integrator_limit[m]);
    };
    if constexpr (B == 15) {
#pragma GCC unroll 4
      for (int m = 0; m < HL_MAX_INTEGRAL; ++m) {
        if (m >= l.integral_count) break;
        commit(m);
      }
    } else {
#pragma GCC unroll 1
      for (int m = 0; m < l.integral_count; ++m) commit(m);
    }
  }
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) state->saturation_sign[j] = saturation[j];
  state->failsafe = 0;
  state->last_flags = static_cast<uint16_t>(flags);
  out->flags = flags;
}

}  // namespace

extern "C" {

hl_status hl_q15_init(hl_qstate* state, const hl_qconfig* config) { return Init<15>(state, config); }
hl_status hl_q31_init(hl_qstate* state, const hl_qconfig* config) { return Init<31>(state, config); }

hl_status hl_qarm(hl_qstate* state) {
  if (state == nullptr || state->magic != kStateMagic) return HL_ERR_NOT_READY;
  *state = hl_qstate{};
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
