// Compile-time dimensions of the flight-control core.
//
// The core is written once as templates over the rotor count R and the thrust
// curve length P. A value of 0 means "taken from the config at run time": the
// host SIL library (hoverlab_firmware_host) is built that way, so validation
// can fly any airframe. A Cortex-M image is built for one generated header
// (HL_CORE_DIMENSIONS_FROM_GAINS, set by firmware/targets/targets.cmake): R and
// P are then HLG_ROTOR_COUNT and HLG_CURVE_POINTS, every loop over rotors and
// curve points has a constant trip count (unrolled, no loop control), and
// hl_init / hl_q*_init refuse a config of other dimensions (HL_ERR_CONFIG).
// The arithmetic is the same expression in the same order in both builds, so
// the image and the host library give the same bits (tests/firmware compares).
#pragma once

#include <stdint.h>

#include "firmware/hl_controller.h"

#if defined(HL_CORE_DIMENSIONS_FROM_GAINS)
#include "hoverlab_gains.h"
#endif

namespace hl::core {

#if defined(HL_CORE_DIMENSIONS_FROM_GAINS)
constexpr int kCoreRotors = HLG_ROTOR_COUNT;
constexpr int kCoreCurvePoints = HLG_CURVE_POINTS;
static_assert(kCoreRotors >= 1 && kCoreRotors <= HL_MAX_ROTORS, "generated rotor count");
static_assert(kCoreCurvePoints >= 2 && kCoreCurvePoints <= HL_MAX_CURVE_POINTS, "generated curve length");
#else
constexpr int kCoreRotors = 0;
constexpr int kCoreCurvePoints = 0;
#endif

// True when a config's run-time dimensions are the ones the core was built for.
inline bool DimensionsMatch(int rotor_count, int curve_points) {
  return (kCoreRotors == 0 || rotor_count == kCoreRotors) && (kCoreCurvePoints == 0 || curve_points == kCoreCurvePoints);
}

// Largest power of two <= x (x >= 1), 0 for x <= 0; constant-folded when x is.
constexpr int FloorPow2(int x) {
  int p = x >= 1 ? 1 : 0;
  while (p > 0 && p <= x / 2) p *= 2;
  return p;
}

// Segment of a piecewise-linear curve: for strictly increasing knots
// x[0] < ... < x[last] and t <= x[last], the k in [0, last-1] with
// x[k] < t <= x[k+1] (k = 0 when t <= x[1]), i.e. the number of interior
// knots x[1..last-1] below t. Binary lifting over that monotone predicate:
// ceil(log2(last)) compares whatever t is (a linear scan costs up to last-1).
// x[last] itself is never below t, so the search may probe it.
template <int P, typename T>
inline int CurveSegment(const T* x, int points, T t) {
  const int last = (P > 0 ? P : points) - 1;
  int k = 0;
#pragma GCC unroll 4
  for (int step = FloorPow2(last); step > 0; step >>= 1) {
    if (k + step <= last && t > x[k + step]) k += step;
  }
  return k;
}

}  // namespace hl::core
