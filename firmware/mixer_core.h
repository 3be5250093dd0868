// Mixer with desaturation and the thrust curve (float), shared by the PID and
// LQR paths of firmware/float_core.cpp. The algorithm is described there.
//
// FloatMixer<R, P> is the step's mixer, specialised on the rotor count R and
// the curve length P (0: from the config at run time; firmware/core_dimensions.h).
// MixAndCurve / MaxFeasibleScale are the run-time-dimension entry points (tests).
#pragma once

#include <stdint.h>

#include "firmware/compiler_tricks.h"
#include "firmware/core_dimensions.h"
#include "firmware/core_math.h"
#include "firmware/hl_controller.h"

namespace hl::core {

// v: demanded virtual inputs. Writes motor commands in [0, 1] (rotor_count
// entries), the realised virtual inputs, and per virtual input the direction
// (+1/-1) in which it was limited (0: not limited). Returns HL_FLAG_LIMIT_* bits.
uint32_t MixAndCurve(const hl_mixer_config& mixer, const float* v, float* motor, float* realised,
                     int8_t* saturation);

// Largest s in [0, 1] such that lo_i <= c + base_i + s add_i <= hi_i has a
// solution c for every rotor; base == nullptr means zero. O(N) when s = 1
// fits (the common case), else the pairwise condition, O(N^2), with divisions.
float MaxFeasibleScale(const hl_mixer_config& mixer, const float* base, const float* add);

// The pairwise O(N^2) part of MaxFeasibleScale, for when s = 1 does not fit
// (out of line: it runs only while saturating).
float PairwiseFeasibleScale(const hl_mixer_config& mixer, const float* base, const float* add);

constexpr float kVirtualBound = 1e6f;

// Cell of thrust t (>= the first knot) in rotor i's segment lookup (hl_mixer_config).
inline int CurveCell(const hl_rotor_plan& r, float t) { return static_cast<int>((t - r.cell_origin) * r.cell_scale); }
inline int CurveCell(const hl_mixer_config& m, int i, float t) { return CurveCell(m.rotor[i], t); }

// Fills m.rotor[i] from the other fields (after collective_inverse, curve_slope, curve_lo/hi),
// its cell tables and curve_cells_usable (mixer_float.cpp).
void DeriveRotorPlans(hl_mixer_config& m);
// hl_init: m.rotor[i] is what DeriveRotorPlans writes (but for the cell tables: CurveCellsInRange).
bool RotorPlansMatch(const hl_mixer_config& m);
// hl_init's check of those fields: every index the step can form is in range.
bool CurveCellsInRange(const hl_mixer_config& m);

// The command at the far end of segment k, computed as the step computes it (FloatMixer::Curve).
inline float CurveSegmentEnd(const hl_mixer_config& m, int i, int k) {
  const float* x = m.curve_thrust_n[i];
  return m.curve_command[i][k] + (x[k + 1] - x[k]) * m.curve_slope[i][k];
}
// hl_config_derive: curve_slope[i][k] = (c[k+1] - c[k]) / (x[k+1] - x[k]), then moved towards 0
// one float step at a time while CurveSegmentEnd is outside [0, 1] (a rounding of the last bits).
// False if that does not end within 64 steps (it does for commands in [0, 1]).
bool DeriveCurveSlopes(hl_mixer_config& m);
// hl_init: every CurveSegmentEnd in [0, 1]. With the commands in [0, 1] and the segment's
// command monotone in t, every command the step computes is then in [0, 1] without a clamp.
bool CurveEndsInUnitInterval(const hl_mixer_config& m);

template <int R, int P>
struct FloatMixer {
  static int Rotors(const hl_mixer_config& m) {
    if (R > 0) return R;
    return m.rotor_count <= HL_MAX_ROTORS ? m.rotor_count : HL_MAX_ROTORS;
  }

  // The collectives that fit every rotor: [max_i(lo_i - u_i), min_i(hi_i - u_i)].
  struct Interval {
    float lower, upper;
  };
  static Interval Feasible(const hl_mixer_config& m, int n, const float* u) {
    Interval r{-1e30f, 1e30f};
    for (int i = 0; i < n; ++i) {
      r.lower = Max(r.lower, m.collective_lo[i] - u[i]);
      r.upper = Min(r.upper, m.collective_hi[i] - u[i]);
    }
    return r;
  }

  // Command for a thrust t within the curve's range [curve_lo_i, curve_hi_i]. No clamp to
  // [0, 1]: hl_config_derive rounds every slope so that the segment's far end stays within
  // [0, 1], the command is monotone in t inside a segment, and hl_init checks both
  // (CurveEndsInUnitInterval), so every command lies between two values in [0, 1].
  static float Curve(const hl_mixer_config& m, int i, float t) {
    const hl_curve_knot* knot;
    if (kCoreCurveCells == 1 || (kCoreCurveCells < 0 && m.curve_cells_usable)) {
      knot = &m.curve_knot[i][m.curve_cell_segment[i][CurveCell(m.rotor[i], t)]];
      if (t > knot[1].thrust_n) ++knot;
    } else {
      knot = &m.curve_knot[i][CurveSegment<P>(m.curve_thrust_n[i], m.curve_points, t)];
    }
    return knot->command + (t - knot->thrust_n) * knot->slope;
  }

  // Rotor i's share of roll/pitch and of yaw, in collective units.
  static float RollPitchShare(const hl_mixer_config& m, int i, const float* v) {
    return m.rotor[i].share[0] * v[1] + m.rotor[i].share[1] * v[2];
  }
  static float YawShare(const hl_mixer_config& m, int i, const float* v) { return m.rotor[i].share[2] * v[3]; }

  // `bounded`: the caller knows |v_in_j| <= kVirtualBound (the bound is then the identity).
  //
  // The nominal case first: when every rotor's thrust A_i0 (v0 + w_i) already lies in its
  // range [curve_lo_i, curve_hi_i] (within the thrust limits and the curve), nothing is
  // scaled or clipped and the thrusts go to the curves as they are. Otherwise Desaturate.
  static inline HL_ALWAYS_INLINE uint32_t Run(const hl_mixer_config& m, const float* v_in,
                                                             bool bounded, float* motor, float* realised,
                                                             int8_t* saturation) {
    const int n = Rotors(m);
    float v_bounded[HL_NUM_VIRTUAL];
    const float* v = v_in;
    if (!bounded) {
HL_UNROLL(4)
      for (int j = 0; j < HL_NUM_VIRTUAL; ++j) v_bounded[j] = Clamp(v_in[j], -kVirtualBound, kVirtualBound);
      v = v_bounded;
    }
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
    float thrust[HL_MAX_ROTORS];  // entries [0, n) are written before they are read
    bool inside = true;
HL_UNROLL(8)
    for (int i = 0; i < n; ++i) {
      const float w = RollPitchShare(m, i, v) + YawShare(m, i, v);
      thrust[i] = m.rotor[i].thrust_gain * (v[0] + w);
      inside = inside && thrust[i] >= m.rotor[i].thrust_lo && thrust[i] <= m.rotor[i].thrust_hi;
    }
    // The slow path is not specialised (run-time rotor count and curve length, loops not
    // unrolled): it gives the same bits and keeps the image small.
    if (!inside)
      return FloatMixer<0, 0>::Desaturate(m, FloatMixer<0, 0>::Virtual{{v[0], v[1], v[2], v[3]}}, motor, realised,
                                          saturation);
HL_UNROLL(8)
    for (int i = 0; i < n; ++i) motor[i] = Curve(m, i, thrust[i]);
#pragma GCC diagnostic pop
    for (int i = n; i < HL_MAX_ROTORS; ++i) motor[i] = 0.0f;
HL_UNROLL(4)
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) realised[j] = v[j];
    return 0;
  }

  // Some rotor is outside its range with the demanded collective. In collective units
  // u_i = v0 + w_i, lo_i <= u_i <= hi_i:
  //   1. if the whole demand fits some collective (the interval [max(lo_i - w_i), min(hi_i - w_i)]
  //      is not empty), only the collective is clipped to it;
  //   2. otherwise roll/pitch alone are scaled (together, direction kept) by the largest
  //      feasible s, then yaw with roll/pitch fixed, then the collective is clipped.
  // So roll/pitch authority is given up only when roll/pitch and yaw do not fit together and
  // dropping yaw is not enough.
  // By value: the four floats travel in registers (s0-s3), so the nominal path keeps v there.
  struct Virtual {
    float v[HL_NUM_VIRTUAL];
  };
  static HL_NOINLINE uint32_t Desaturate(const hl_mixer_config& m, Virtual demand, float* motor,
                                                       float* realised, int8_t* saturation) {
    const float* v = demand.v;
    uint32_t flags = 0;
    const int n = Rotors(m);
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
    float w_rp[HL_MAX_ROTORS];
    float w_yaw[HL_MAX_ROTORS];
    float w[HL_MAX_ROTORS];  // w_rp + s_yaw w_yaw: the attitude share the collective is added to
    for (int i = 0; i < n; ++i) {
      w_rp[i] = RollPitchShare(m, i, v);
      w_yaw[i] = YawShare(m, i, v);
      w[i] = w_rp[i] + w_yaw[i];
    }
    float s_rp = 1.0f, s_yaw = 1.0f;
    Interval range = Feasible(m, n, w);
    if (!(range.lower <= range.upper)) {
      // Roll/pitch alone: s_rp = 1 when it fits (MaxFeasibleScale's fast path).
      const Interval rp_only = Feasible(m, n, w_rp);
      if (!(rp_only.lower <= rp_only.upper)) {
        s_rp = PairwiseFeasibleScale(m, nullptr, w_rp);
        if (s_rp < 1.0f) {
          flags |= HL_FLAG_LIMIT_ROLL_PITCH;
          for (int i = 0; i < n; ++i) w_rp[i] *= s_rp;
          if (v[1] > 0.0f) saturation[1] = 1; else if (v[1] < 0.0f) saturation[1] = -1;
          if (v[2] > 0.0f) saturation[2] = 1; else if (v[2] < 0.0f) saturation[2] = -1;
        }
      }
      // Then yaw with roll/pitch fixed.
      s_yaw = PairwiseFeasibleScale(m, w_rp, w_yaw);
      if (s_yaw < 1.0f) {
        flags |= HL_FLAG_LIMIT_YAW;
        if (v[3] > 0.0f) saturation[3] = 1; else if (v[3] < 0.0f) saturation[3] = -1;
      }
      for (int i = 0; i < n; ++i) w[i] = w_rp[i] + s_yaw * w_yaw[i];
      range = Feasible(m, n, w);
    }
    const float collective = ClipCollective(v[0], range.lower, range.upper, &flags, &saturation[0]);
    for (int i = 0; i < n; ++i) {
      // thrust limits and curve range in one clamp (curve_lo/hi, hl_mixer_config)
      const hl_rotor_plan& r = m.rotor[i];
      const float thrust = Clamp(r.thrust_gain * (collective + w[i]), r.thrust_lo, r.thrust_hi);
      motor[i] = Curve(m, i, thrust);
    }
    for (int i = n; i < HL_MAX_ROTORS; ++i) motor[i] = 0.0f;
#pragma GCC diagnostic pop
    realised[0] = collective;
    realised[1] = s_rp * v[1];
    realised[2] = s_rp * v[2];
    realised[3] = s_yaw * v[3];
    return flags;
  }
};

}  // namespace hl::core
