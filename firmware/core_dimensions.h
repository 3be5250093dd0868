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

#include "firmware/compiler_tricks.h"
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

// Structure of the gains (the generated HLG_K_NONZERO_j / HLG_KI_NONZERO_j / HLG_INTEGRAL_STATES):
// bit i of kCoreKNonzero[j] set when K[j][i] may be nonzero, bit m of kCoreKiNonzero[j] when
// Ki[j][m] may be. The step leaves out the products of the other entries. That is exact, not an
// approximation: those entries are exactly 0 in the config (hl_init refuses one that is not), so
// each left-out term is +-0, and a - (+-0) = a in float for every a but -0. A sum starting at
// u_trim_j != -0 is never -0 (x - y is -0 only for x = -0), so the init also refuses u_trim_j = -0
// in an image (codegen never writes one); in fixed point the term is 0. The host library has every bit
// set (dense, any config). Headers without the masks (older codegen) get the dense core too.
#if defined(HL_CORE_DIMENSIONS_FROM_GAINS) && defined(HLG_K_NONZERO_0)
constexpr uint16_t kCoreKNonzero[HL_NUM_VIRTUAL] = {HLG_K_NONZERO_0, HLG_K_NONZERO_1, HLG_K_NONZERO_2, HLG_K_NONZERO_3};
constexpr uint8_t kCoreKiNonzero[HL_NUM_VIRTUAL] = {HLG_KI_NONZERO_0, HLG_KI_NONZERO_1, HLG_KI_NONZERO_2,
                                                    HLG_KI_NONZERO_3};
constexpr uint16_t kCoreIntegralStates = HLG_INTEGRAL_STATES;
#if defined(HLG_U_TRIM_NONZERO)
constexpr uint8_t kCoreUTrimNonzero = HLG_U_TRIM_NONZERO;
#else
constexpr uint8_t kCoreUTrimNonzero = 0xfu;
#endif
#else
constexpr uint8_t kCoreUTrimNonzero = 0xfu;
constexpr uint16_t kCoreKNonzero[HL_NUM_VIRTUAL] = {0xfffu, 0xfffu, 0xfffu, 0xfffu};
constexpr uint8_t kCoreKiNonzero[HL_NUM_VIRTUAL] = {0xfu, 0xfu, 0xfu, 0xfu};
constexpr uint16_t kCoreIntegralStates = 0xfffu;
#endif
// HLG_U_TRIM_NONZERO: bit j set when u_trim_j may be nonzero (a torque trim is 0 at a symmetric hover);
// the others are +0 in the config (hl_init refuses another value), so the step uses the constant.
constexpr bool UTrimUses(int j) { return ((kCoreUTrimNonzero >> j) & 1u) != 0; }
template <typename T>
inline T UTrim(const T* u_trim, int j) { return UTrimUses(j) ? u_trim[j] : T(0); }

// Integral states of the LQI (HLG_INTEGRAL_COUNT / HLG_INTEGRAL_ORDER, written by codegen when
// every state-feedback controller of the header integrates the same states in the same order):
// in an image the count and the state of each integrator are constants, and hl_init refuses a
// state-feedback config with others. kCoreIntegralCount < 0: taken from the config at run time.
#if defined(HL_CORE_DIMENSIONS_FROM_GAINS) && defined(HLG_INTEGRAL_COUNT)
constexpr int kCoreIntegralCount = HLG_INTEGRAL_COUNT;
constexpr uint8_t kCoreIntegralOrder[HL_MAX_INTEGRAL] = HLG_INTEGRAL_ORDER;
static_assert(kCoreIntegralCount >= 0 && kCoreIntegralCount <= HL_MAX_INTEGRAL, "generated integral count");
#else
constexpr int kCoreIntegralCount = -1;
constexpr uint8_t kCoreIntegralOrder[HL_MAX_INTEGRAL] = {0, 0, 0, 0};
#endif
// The number of integrators and the state integrator m integrates (the constants in an image).
inline int IntegralCount(int configured) { return kCoreIntegralCount >= 0 ? kCoreIntegralCount : configured; }
inline unsigned IntegralState(const uint8_t* configured, int m) {
  return kCoreIntegralCount >= 0 ? kCoreIntegralOrder[m] : configured[m];
}
// hl_init: a state-feedback config's integrators are the compiled ones (always true on the host).
inline bool IntegralsMatch(int count, const uint8_t* index) {
  if (kCoreIntegralCount < 0) return true;
  bool ok = count == kCoreIntegralCount;
  for (int m = 0; ok && m < count; ++m) ok = index[m] == kCoreIntegralOrder[m];
  return ok;
}

// PID axes (HLG_PID_AXIS_COUNT / HLG_PID_AXES, written by codegen when every PID controller of the
// header has the same axes: per axis {measured_index, rate_index, setpoint_index, output_index}):
// in an image they are constants, and hl_init refuses a PID config with other axes.
// kCorePidAxisCount < 0: taken from the config at run time.
#if defined(HL_CORE_DIMENSIONS_FROM_GAINS) && defined(HLG_PID_AXIS_COUNT)
constexpr int kCorePidAxisCount = HLG_PID_AXIS_COUNT;
constexpr uint8_t kCorePidAxes[HL_MAX_PID_AXES][4] = HLG_PID_AXES;
static_assert(kCorePidAxisCount >= 0 && kCorePidAxisCount <= HL_MAX_PID_AXES, "generated PID axis count");
#else
constexpr int kCorePidAxisCount = -1;
constexpr uint8_t kCorePidAxes[HL_MAX_PID_AXES][4] = {};
#endif
// Axis a's indices: the constants in an image, the config's on the host (T: hl_axis_config or
// hl_qaxis_config, which name them alike).
struct PidAxisIndices {
  unsigned measured, rate, setpoint, output;
};
template <typename Axis>
inline PidAxisIndices PidIndices(const Axis& ax, int a) {
  if (kCorePidAxisCount >= 0) return {kCorePidAxes[a][0], kCorePidAxes[a][1], kCorePidAxes[a][2], kCorePidAxes[a][3]};
  return {ax.measured_index, ax.rate_index, ax.setpoint_index, ax.output_index};
}
inline int PidAxisCount(int configured) { return kCorePidAxisCount >= 0 ? kCorePidAxisCount : configured; }
template <typename Axis>
inline bool PidAxesMatch(int count, const Axis* axes) {
  if (kCorePidAxisCount < 0) return true;
  bool ok = count == kCorePidAxisCount;
  for (int a = 0; ok && a < count; ++a)
    ok = axes[a].measured_index == kCorePidAxes[a][0] && axes[a].rate_index == kCorePidAxes[a][1] &&
         axes[a].setpoint_index == kCorePidAxes[a][2] && axes[a].output_index == kCorePidAxes[a][3];
  return ok;
}

// The LQR's rotor-thrust predictor (hl_lqr_config.predictor, hl_qlqr_config.predictor), written by
// codegen as the union over the state-feedback controllers of the header:
//  HLG_PREDICTOR_MODE: 0 none, 1 per rotor (K_thrust on dT), 2 shared lag (K_lagged on w); -1 when
//    the controllers differ (the config decides at run time). hl_init refuses another mode.
//  HLG_KL_NONZERO_j: bit l set when the lag-state gain [j][l] may be nonzero (float K_thrust[j][l]
//    per rotor or K_lagged[j][l] shared; fixed point K_lag[j][l]); HLG_KP_NONZERO_j: K_previous[j][m].
// As for K, the others are exactly 0 (hl_init refuses a config that is not) and their products are
// left out. The host library: run-time mode, every bit set.
#if defined(HL_CORE_DIMENSIONS_FROM_GAINS) && defined(HLG_PREDICTOR_MODE)
constexpr int kCorePredictorMode = HLG_PREDICTOR_MODE;
constexpr uint8_t kCoreLagNonzero[HL_NUM_VIRTUAL] = {HLG_KL_NONZERO_0, HLG_KL_NONZERO_1, HLG_KL_NONZERO_2,
                                                     HLG_KL_NONZERO_3};
constexpr uint8_t kCorePreviousNonzero[HL_NUM_VIRTUAL] = {HLG_KP_NONZERO_0, HLG_KP_NONZERO_1, HLG_KP_NONZERO_2,
                                                          HLG_KP_NONZERO_3};
#if defined(HLG_PREDICTOR_PREVIOUS_COMMAND)
constexpr int kCorePredictorPrevious = HLG_PREDICTOR_PREVIOUS_COMMAND;
#else
constexpr int kCorePredictorPrevious = -1;
#endif
#else
constexpr int kCorePredictorPrevious = -1;
constexpr int kCorePredictorMode = -1;
constexpr uint8_t kCoreLagNonzero[HL_NUM_VIRTUAL] = {0xffu, 0xffu, 0xffu, 0xffu};
constexpr uint8_t kCorePreviousNonzero[HL_NUM_VIRTUAL] = {0xfu, 0xfu, 0xfu, 0xfu};
#endif
enum PredictorMode { kPredictorNone = 0, kPredictorPerRotor = 1, kPredictorSharedLag = 2 };
// The mode of a config (predictor, shared_lag fields), and the one the step runs: the compiled one in
// an image (hl_init checks they agree), the config's on the host.
inline int ConfiguredPredictorMode(int predictor, int shared_lag) {
  return predictor == 0 ? kPredictorNone : (shared_lag != 0 ? kPredictorSharedLag : kPredictorPerRotor);
}
inline int PredictorModeOf(int predictor, int shared_lag) {
  return kCorePredictorMode >= 0 ? kCorePredictorMode : ConfiguredPredictorMode(predictor, shared_lag);
}
inline bool PredictorModeMatches(int predictor, int shared_lag) {
  return kCorePredictorMode < 0 || kCorePredictorMode == ConfiguredPredictorMode(predictor, shared_lag);
}
// previous_command of a predictor config: HLG_PREDICTOR_PREVIOUS_COMMAND (0 or 1, -1: the config's) in an
// image, where hl_init refuses a predictor config with the other value.
inline bool PreviousCommandOf(int configured) { return kCorePredictorPrevious >= 0 ? kCorePredictorPrevious != 0 : configured != 0; }
inline bool PreviousCommandMatches(int predictor, int configured) {
  return predictor == 0 || kCorePredictorPrevious < 0 || kCorePredictorPrevious == configured;
}
constexpr bool LagUses(int j, int l) { return ((kCoreLagNonzero[j] >> l) & 1u) != 0; }
constexpr bool PreviousUses(int j, int m) { return ((kCorePreviousNonzero[j] >> m) & 1u) != 0; }
// True when the lag-state gains (4 x lags) and K_previous are zero outside the compiled masks.
template <typename T>
bool PredictorMatchesStructure(const T (&k_lag)[HL_NUM_VIRTUAL][HL_MAX_ROTORS],
                               const T (&k_previous)[HL_NUM_VIRTUAL][HL_NUM_VIRTUAL], int lags) {
  bool ok = true;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    for (int l = 0; l < lags; ++l) ok = ok && (LagUses(j, l) || !(k_lag[j][l] > T(0) || k_lag[j][l] < T(0)));
    for (int m = 0; m < HL_NUM_VIRTUAL; ++m)
      ok = ok && (PreviousUses(j, m) || !(k_previous[j][m] > T(0) || k_previous[j][m] < T(0)));
  }
  return ok;
}

// Columns some row of K uses: a non-finite error in one of them reaches v (float core).
constexpr uint16_t kCoreKColumns = kCoreKNonzero[0] | kCoreKNonzero[1] | kCoreKNonzero[2] | kCoreKNonzero[3];
constexpr bool KUses(int j, int i) { return ((kCoreKNonzero[j] >> i) & 1u) != 0; }
constexpr bool KiUses(int j, int m) { return ((kCoreKiNonzero[j] >> m) & 1u) != 0; }

// Thrust-curve segment lookup (hl_mixer_config.curve_cell_*): in an image the generated
// HLG_CURVE_CELLS_USABLE (1: the table, 0: the search) selects one code path at compile time and
// hl_init refuses a config whose curve_cells_usable differs; on the host (-1) the config decides.
#if defined(HL_CORE_DIMENSIONS_FROM_GAINS) && defined(HLG_CURVE_CELLS_USABLE)
constexpr int kCoreCurveCells = HLG_CURVE_CELLS_USABLE;
#else
constexpr int kCoreCurveCells = -1;
#endif
inline bool CurveCellsMatch(int usable) { return kCoreCurveCells < 0 || usable == kCoreCurveCells; }

// The nonzero columns of each row of K as a list (the masks above), for loops that run over
// the nonzeros only: columns[j][0 .. count[j]-1], increasing.
struct SparseRows {
  uint8_t count[HL_NUM_VIRTUAL];
  uint8_t columns[HL_NUM_VIRTUAL][HL_NUM_STATES];
};
constexpr SparseRows MakeSparseRows() {
  SparseRows r{};
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
    for (int i = 0; i < HL_NUM_STATES; ++i)
      if (KUses(j, i)) r.columns[j][r.count[j]++] = static_cast<uint8_t>(i);
  return r;
}
constexpr SparseRows kCoreKRows = MakeSparseRows();

// The errors the LQR step needs: columns of K and the integral states.
constexpr uint16_t kCoreErrorColumns = kCoreKColumns | kCoreIntegralStates;
constexpr bool ErrorNeeded(int i) { return ((kCoreErrorColumns >> i) & 1u) != 0; }

// Fixed point: the working-error shifts (hl_qconfig.error_shift), the same for every
// controller of a header (they follow from the declared signal ranges only). In an image they
// are constants (HLG_ERROR_SHIFTS) and hl_q*_init refuses a config with other shifts.
#if defined(HL_CORE_DIMENSIONS_FROM_GAINS) && defined(HLG_ERROR_SHIFTS)
constexpr bool kCoreErrorShiftsFixed = true;
constexpr int8_t kCoreErrorShift[HL_NUM_STATES] = HLG_ERROR_SHIFTS;
#else
constexpr bool kCoreErrorShiftsFixed = false;
constexpr int8_t kCoreErrorShift[HL_NUM_STATES] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
#endif

// ---- Fixed point only: structure and proven bounds an image is specialised on ----------------
// Written by `hoverlab codegen --numeric q15|q31` (absent from float headers and from the host
// library, which then reads everything from the config and keeps every saturation). In an image,
// hl_q15_init / hl_q31_init refuse a config that differs from these constants or that does not
// satisfy a guarantee the image relies on, so the step may leave out what they make redundant and
// still compute the host library's bits.
//  HLG_Q_GUARANTEES: HL_QG_* bits (hl_controller_fixed.h), each a property of every controller in
//    the header (hl_qconfig_guarantees()); a bit's saturation is left out of the Q15 step (the Q31
//    step relies on none, fixed_core.cpp).
//  HLG_Q_CURVE_CELLS_USABLE: the mixer's curve_cells_usable (1: cell table, 0: search).
//  HLG_Q_CURVE_CELL_SHIFT: every rotor's curve_cell_shift when they agree (-1: per rotor, read).
//  HLG_Q_W_FRAC, HLG_Q_TO_THRUST_FRAC, HLG_Q_CURVE_SLOPE_FRAC: the mixer's fracs (the vehicle's:
//    the same in every controller), so its shifts are immediates.
//  HLG_Q_K_FRAC, HLG_Q_KI_FRAC, HLG_Q_INTEGRAL_GAIN_FRAC, HLG_Q_K_LAG_FRAC, HLG_Q_K_PREVIOUS_FRAC,
//    HLG_Q_LAG_FRAC: the state-feedback (and predictor) fracs when every state-feedback controller of
//    the header has the same ones (-1: not fixed, read the config).
#if defined(HL_CORE_DIMENSIONS_FROM_GAINS) && defined(HLG_Q_GUARANTEES)
constexpr uint32_t kCoreQGuarantees = HLG_Q_GUARANTEES;
constexpr int kCoreQCurveCells = HLG_Q_CURVE_CELLS_USABLE;
constexpr int kCoreQCurveCellShift = HLG_Q_CURVE_CELL_SHIFT;
constexpr int kCoreQWFrac = HLG_Q_W_FRAC;
constexpr int kCoreQToThrustFrac = HLG_Q_TO_THRUST_FRAC;
constexpr int kCoreQCurveSlopeFrac = HLG_Q_CURVE_SLOPE_FRAC;
constexpr int kCoreQKFrac = HLG_Q_K_FRAC;
constexpr int kCoreQKiFrac = HLG_Q_KI_FRAC;
constexpr int kCoreQIntegralGainFrac = HLG_Q_INTEGRAL_GAIN_FRAC;
constexpr int kCoreQKLagFrac = HLG_Q_K_LAG_FRAC;
constexpr int kCoreQKPreviousFrac = HLG_Q_K_PREVIOUS_FRAC;
constexpr int kCoreQLagFrac = HLG_Q_LAG_FRAC;
#else
constexpr uint32_t kCoreQGuarantees = 0;
constexpr int kCoreQCurveCells = -1;
constexpr int kCoreQCurveCellShift = -1;
constexpr int kCoreQWFrac = -1;
constexpr int kCoreQToThrustFrac = -1;
constexpr int kCoreQCurveSlopeFrac = -1;
constexpr int kCoreQKFrac = -1;
constexpr int kCoreQKiFrac = -1;
constexpr int kCoreQIntegralGainFrac = -1;
constexpr int kCoreQKLagFrac = -1;
constexpr int kCoreQKPreviousFrac = -1;
constexpr int kCoreQLagFrac = -1;
#endif
// The compiled value when there is one (>= 0), else the config's.
constexpr int QFixed(int compiled, int configured) { return compiled >= 0 ? compiled : configured; }
inline bool QMatches(int compiled, int configured) { return compiled < 0 || compiled == configured; }

inline bool IsNegativeZero(float x) { return !(x < 0.0f) && !(x > 0.0f) && __builtin_signbit(x); }
inline bool IsNegativeZero(int32_t) { return false; }

// True when a config's K (4 x 12) and Ki (4 x HL_MAX_INTEGRAL) are zero outside the compiled
// masks and its integral states are among kCoreIntegralStates (T = float or int32_t).
template <typename T>
bool GainsMatchStructure(const T (&u_trim)[HL_NUM_VIRTUAL], const T (&K)[HL_NUM_VIRTUAL][HL_NUM_STATES],
                         const T (&Ki)[HL_NUM_VIRTUAL][HL_MAX_INTEGRAL], int integral_count,
                         const uint8_t* integral_state_index) {
  bool ok = true;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    uint32_t k_used = 0, ki_used = 0;
    for (int i = 0; i < HL_NUM_STATES; ++i) k_used |= static_cast<uint32_t>(K[j][i] > T(0) || K[j][i] < T(0)) << i;
    for (int m = 0; m < integral_count; ++m) ki_used |= static_cast<uint32_t>(Ki[j][m] > T(0) || Ki[j][m] < T(0)) << m;
    const bool dense = kCoreKNonzero[j] == 0xfffu && kCoreKiNonzero[j] == 0xfu;
    const bool trim_zero = !(u_trim[j] > T(0) || u_trim[j] < T(0)) && !IsNegativeZero(u_trim[j]);
    ok = ok && (UTrimUses(j) || trim_zero) && (k_used & ~static_cast<uint32_t>(kCoreKNonzero[j])) == 0 &&
         (ki_used & ~static_cast<uint32_t>(kCoreKiNonzero[j])) == 0 && (dense || !IsNegativeZero(u_trim[j]));
  }
  for (int m = 0; m < integral_count; ++m)
    ok = ok && integral_state_index[m] < HL_NUM_STATES && ((kCoreIntegralStates >> integral_state_index[m]) & 1u) != 0;
  return ok;
}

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
HL_UNROLL(4)
  for (int step = FloorPow2(last); step > 0; step >>= 1) {
    if (k + step <= last && t > x[k + step]) k += step;
  }
  return k;
}

}  // namespace hl::core
