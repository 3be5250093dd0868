// Float mixer: see the description at the top of firmware/float_core.cpp; the
// step's code is FloatMixer<R, P> in firmware/mixer_core.h.
#include "firmware/mixer_core.h"

namespace hl::core {

float PairwiseFeasibleScale(const hl_mixer_config& m, const float* base, const float* add) {
  // Feasible iff for every pair (k, i): (base_k + s add_k) - (base_i + s add_i) <= hi_k - lo_i.
  const int n = m.rotor_count <= HL_MAX_ROTORS ? m.rotor_count : HL_MAX_ROTORS;
  float s = 1.0f;
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < n; ++i) {
      const float spread = base != nullptr ? base[k] - base[i] : 0.0f;
      const float room = Max(m.collective_hi[k] - m.collective_lo[i] - spread, 0.0f);
      const float d = add[k] - add[i];
      if (d > room) s = Min(s, room / d);
    }
  }
  return s;
}

float MaxFeasibleScale(const hl_mixer_config& m, const float* base, const float* add) {
  // Fast path, O(N): s = 1 is feasible iff max_i(lo_i - u_i) <= min_k(hi_k - u_k), u = base + add.
  float lower = -1e30f, upper = 1e30f;
  const int n = m.rotor_count <= HL_MAX_ROTORS ? m.rotor_count : HL_MAX_ROTORS;
  for (int i = 0; i < n; ++i) {
    const float u = base != nullptr ? base[i] + add[i] : add[i];
    lower = Max(lower, m.collective_lo[i] - u);
    upper = Min(upper, m.collective_hi[i] - u);
  }
  if (lower <= upper) return 1.0f;
  return PairwiseFeasibleScale(m, base, add);
}

uint32_t MixAndCurve(const hl_mixer_config& m, const float* v, float* motor, float* realised, int8_t* saturation) {
  return FloatMixer<0, 0>::Run(m, v, motor, realised, saturation);
}

}  // namespace hl::core
