// Mixer with desaturation and the thrust curve (float), shared by the PID and
// LQR paths of firmware/float_core.cpp. The algorithm is described there.
//
// MixAndCurveT<R, P> is the step's mixer, specialised on the rotor count R and
// the curve length P (0: from the config at run time; firmware/core_dimensions.h).
// MixAndCurve / MaxFeasibleScale are the run-time-dimension entry points (tests).
#pragma once

#include <stdint.h>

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
inline int CurveCell(const hl_mixer_config& m, int i, float t) {
  return static_cast<int>((t - m.curve_thrust_n[i][0]) * m.curve_cell_scale[i]);
}

// Fills curve_cell_scale / curve_cell_segment / curve_cells_usable (mixer_float.cpp).
void DeriveCurveCells(hl_mixer_config& m);
// hl_init's check of those fields: every index the step can form is in range.
bool CurveCellsInRange(const hl_mixer_config& m);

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
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) {
      r.lower = Max(r.lower, m.collective_lo[i] - u[i]);
      r.upper = Min(r.upper, m.collective_hi[i] - u[i]);
    }
    return r;
  }

  // Command for a thrust t already within the curve's range (curve_lo/hi).
  static float Curve(const hl_mixer_config& m, int i, float t) {
    const float* x = m.curve_thrust_n[i];
    int k;
    if (kCoreCurveCells == 1 || (kCoreCurveCells < 0 && m.curve_cells_usable)) {
      k = m.curve_cell_segment[i][CurveCell(m, i, t)];
      k += t > x[k + 1];
    } else {
      k = CurveSegment<P>(x, m.curve_points, t);
    }
    const float c = m.curve_command[i][k] + (t - x[k]) * m.curve_slope[i][k];
    return Clamp(c, 0.0f, 1.0f);
  }

  // `bounded`: the caller knows |v_in_j| <= kVirtualBound (the bound is then the identity).
  static uint32_t Run(const hl_mixer_config& m, const float* v_in, bool bounded, float* motor, float* realised,
                      int8_t* saturation) {
    uint32_t flags = 0;
    const int n = Rotors(m);
    // Entries [0, n) are written before they are read; GCC 12 cannot see it
    // through the const pointers and clearing the arrays costs a store each.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
    float w_rp[HL_MAX_ROTORS];
    float w_yaw[HL_MAX_ROTORS];
    float w[HL_MAX_ROTORS];  // w_rp + s_yaw w_yaw: the attitude share the collective is added to
    // Finite but absurd demands (a diverging estimate) are bounded first so the
    // products below cannot overflow; 1e6 N or N m is beyond any multirotor.
    float v[HL_NUM_VIRTUAL];
#pragma GCC unroll 4
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) v[j] = bounded ? v_in[j] : Clamp(v_in[j], -kVirtualBound, kVirtualBound);
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) {
      const float inv = m.collective_inverse[i];
      w_rp[i] = (m.allocation[i][1] * v[1] + m.allocation[i][2] * v[2]) * inv;
      w_yaw[i] = m.allocation[i][3] * v[3] * inv;
    }
    // Roll/pitch alone: s_rp = 1 when it fits (MaxFeasibleScale's fast path).
    float s_rp = 1.0f;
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
    // Then yaw with roll/pitch fixed. With s_yaw = 1, w_rp + s_yaw w_yaw is
    // w_rp + w_yaw bit for bit, so the sums of the feasibility test are kept.
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) w[i] = w_rp[i] + w_yaw[i];
    float s_yaw = 1.0f;
    Interval range = Feasible(m, n, w);
    if (!(range.lower <= range.upper)) {
      s_yaw = PairwiseFeasibleScale(m, w_rp, w_yaw);
      if (s_yaw < 1.0f) {
        flags |= HL_FLAG_LIMIT_YAW;
        if (v[3] > 0.0f) saturation[3] = 1; else if (v[3] < 0.0f) saturation[3] = -1;
      }
      for (int i = 0; i < n; ++i) w[i] = w_rp[i] + s_yaw * w_yaw[i];
      range = Feasible(m, n, w);
    }
    float collective = v[0];
    if (collective > range.upper) {
      collective = range.upper;
      flags |= HL_FLAG_LIMIT_THRUST_HIGH;
      saturation[0] = 1;
    }
    if (collective < range.lower) {  // after the upper clip: when rounding makes lower > upper, keep the minimum
      collective = range.lower;
      flags |= HL_FLAG_LIMIT_THRUST_LOW;
      saturation[0] = -1;
    }
#pragma GCC unroll 8
    for (int i = 0; i < n; ++i) {
      // thrust limits and curve range in one clamp (curve_lo/hi, hl_mixer_config)
      const float thrust = Clamp(m.allocation[i][0] * (collective + w[i]), m.curve_lo[i], m.curve_hi[i]);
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
