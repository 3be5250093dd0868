// Float flight-control core: PD/PID per axis, LQR + LQI, mixer with
// desaturation, thrust curve, arming and failsafe (hl_controller.h).
//
// One step, in order:
//   1. input check: every state and setpoint finite, |angles| bounded, the
//      estimate not older than stale_timeout_us. A failed check restarts the
//      failsafe countdown (hl_state.failsafe = HL_FAILSAFE_RECOVERY_STEPS), a
//      passed one counts it down; while it is not 0 the outputs are the
//      failsafe (armed) or disarmed command and nothing else in the state changes.
//   2. controller -> virtual inputs v = [thrust, tau_x, tau_y, tau_z] using the
//      integrator values of the previous step (candidate new values are kept
//      aside, not committed).
//   3. mixer (FloatMixer<R, P>::Run, firmware/mixer_core.h): rotor i's torque share in
//      collective units w_i = s_i1 v1 + s_i2 v2 + s_i3 v3 (s_ij = A_ij / A_i0), its thrust
//      T_i = A_i0 (v0 + w_i). If every T_i is inside its range, nothing is scaled; else if the
//      whole demand fits some collective, only v0 is clipped; else roll/pitch are scaled by the
//      largest feasible s, then yaw with roll/pitch fixed, then v0 is clipped. Then the
//      per-rotor piecewise-linear thrust curve.
//   4. anti-windup: an integrator whose increment would push a saturated
//      virtual input further in the saturated direction keeps its value; the
//      others commit their candidate if it is finite. The LQR's rotor-thrust
//      predictor (hl_lqr_config.predictor) advances from the realised command.
//
// The step is Step<R, P>, specialised on the rotor count and the curve length
// (firmware/core_dimensions.h): run-time values on the host, the generated
// header's constants in a Cortex-M image.
#include <stddef.h>

#include "firmware/compiler_tricks.h"
#include "firmware/core_dimensions.h"
#include "firmware/core_math.h"
#include "firmware/hl_controller.h"
#include "firmware/mixer_core.h"
#include "firmware/step_gate.h"

namespace {

using namespace hl::core;

// Clamp(Clamp(T, tmin, tmax), x0, xl) = Clamp(T, lo, hi) with [lo, hi] the intersection of the
// two intervals when they overlap; otherwise the composition is the constant x0 (tmax < x0) or
// xl (tmin > xl), which lo = hi = that constant gives too. (Clamp is a selection: same bits.)
void MergedCurveRange(const hl_mixer_config& m, int i, float* lo, float* hi) {
  const float x0 = m.curve_thrust_n[i][0], xl = m.curve_thrust_n[i][m.curve_points - 1];
  const float tmin = m.thrust_min_n[i], tmax = m.thrust_max_n[i];
  if (tmax < x0) {
    *lo = *hi = x0;
  } else if (tmin > xl) {
    *lo = *hi = xl;
  } else {
    *lo = Max(tmin, x0);
    *hi = Min(tmax, xl);
  }
}

bool SameFloat(float a, float b) { return !(a < b) && !(a > b); }

bool StateUsable(const hl_state* state) { return state != nullptr && state->magic == kStateMagic; }

void FillCommands(const hl_config* config, float command, hl_output* output) {
  for (int i = 0; i < HL_MAX_ROTORS; ++i) output->motor[i] = 0.0f;
  const int n = config->mixer.rotor_count <= HL_MAX_ROTORS ? config->mixer.rotor_count : HL_MAX_ROTORS;
  for (int i = 0; i < n; ++i) output->motor[i] = command;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) output->virtual_input[j] = 0.0f;
}

// |roll|, |pitch|, |yaw| and their setpoints within max_abs_angle_rad; false for NaN and
// +-Inf too, so these six need no other check. Compared as integers: for floats without the
// sign bit the bit patterns are ordered like the values (NaN and Inf above every finite one),
// and hl_init requires 0 < max_abs_angle_rad <= 1000. Shifting out the sign bit gives |x|.
bool AnglesValid(const hl_config* config, const hl_input* input) {
  const uint32_t limit = Bits(config->max_abs_angle_rad) << 1;
  const float* x = input->state;
  const float* r = input->setpoint;
  return (Bits(x[HL_ROLL]) << 1) <= limit && (Bits(x[HL_PITCH]) << 1) <= limit &&
         (Bits(x[HL_YAW]) << 1) <= limit && (Bits(r[HL_SP_ROLL]) << 1) <= limit &&
         (Bits(r[HL_SP_PITCH]) << 1) <= limit && (Bits(r[HL_SP_YAW]) << 1) <= limit;
}

// The other twelve inputs finite and the position errors too: x - x is 0 for every finite x
// and NaN for NaN and +-Inf, so one compare covers them all. The positions enter as d - d with
// d = x - x_ref: NaN when either is not finite or their difference overflows (3e38 - -3e38),
// so that a step that does not run the controller (disarmed, failsafe counting) rejects what
// the controller would. The same number of operations as x - x and x_ref - x_ref.
bool OthersFinite(const hl_input* input) {
  const float* x = input->state;
  const float* r = input->setpoint;
  const float dx = x[HL_X] - r[HL_SP_X], dy = x[HL_Y] - r[HL_SP_Y], dz = x[HL_Z] - r[HL_SP_Z];
  float probe = (dx - dx) + (dy - dy) + (dz - dz);
  probe += (x[HL_VX] - x[HL_VX]) + (x[HL_VY] - x[HL_VY]) + (x[HL_VZ] - x[HL_VZ]);
  probe += (x[HL_P] - x[HL_P]) + (x[HL_Q] - x[HL_Q]) + (x[HL_R] - x[HL_R]);
  return !IsNan(probe);
}

// v_0..v_3 all finite (same x - x probe).
bool AllFinite4(const float* v) {
  return !IsNan((v[0] - v[0]) + (v[1] - v[1]) + (v[2] - v[2]) + (v[3] - v[3]));
}

// v_0^2 + ... + v_3^2 <= bound^2: then every |v_j| <= bound (false for NaN, Inf, or a sum that
// overflows). A sufficient test: the step tests finiteness separately when it fails.
bool WithinBound4(const float* v, float bound) {
  return v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3] <= bound * bound;
}

// x + dx clamped to [-limit, limit] (limit >= 0), or x when x + dx is NaN: the same value as
// Clamp(x + dx, -limit, limit) committed only if finite, with one compare in the common case.
float Integrate(float x, float dx, float limit) {
  const float y = x + dx;
  if (AbsClearingSign(y) <= limit) return y;
  if (y > limit) return limit;
  if (y < -limit) return -limit;
  return x;
}

int SignOf(float x) { return x > 0.0f ? 1 : (x < 0.0f ? -1 : 0); }

// True when an increment that changes v_j by `dv` pushes a saturated channel further.
bool Winds(const int8_t* saturation, int j, float dv) {
  return saturation[j] != 0 && SignOf(dv) == saturation[j];
}

struct Candidate {
  float integrator[HL_MAX_INTEGRAL > HL_MAX_PID_AXES ? HL_MAX_INTEGRAL : HL_MAX_PID_AXES];
  float rate_filter[HL_MAX_PID_AXES];
};

// PD/PID: fills v and the candidate filter and integrator values; flags
// output limits in `output_saturation`.
void PidVirtualInputs(const hl_state* state, const hl_config* config, const hl_input* input, float* v,
                      float* increments, int8_t* output_saturation, Candidate* next, uint32_t* flags,
                      bool* finite) {
  const hl_pid_config& pid = config->pid;
  float axis_out[HL_NUM_VIRTUAL] = {0.0f, 0.0f, 0.0f, 0.0f};
  // u - u and increment - increment summed: 0 when all are finite, NaN otherwise (the overflow of
  // finite inputs: no commit, failsafe); one test after the loop.
  float probe = 0.0f;
HL_UNROLL(4)
  for (int a = 0; a < HL_MAX_PID_AXES; ++a) {
    if (a >= PidAxisCount(pid.axis_count)) break;
    const hl_axis_config& ax = pid.axes[a];
    const PidAxisIndices index = PidIndices(ax, a);
    float e = input->setpoint[index.setpoint] - input->state[index.measured];
    if (index.measured == HL_YAW) e = WrapPi(e);
    const float rate = input->state[index.rate];
    const float d = state->rate_filter_valid ? state->rate_filter[a] + ax.derivative_alpha * (rate - state->rate_filter[a])
                                             : rate;
    next->rate_filter[a] = d;
    float u = ax.kp * e + state->integrator[a] - ax.kd * d;
    probe += u - u;
    if (u > ax.output_limit) {
      u = ax.output_limit;
      output_saturation[index.output] = 1;
      *flags |= HL_FLAG_OUTPUT_LIMIT;
    } else if (u < -ax.output_limit) {
      u = -ax.output_limit;
      output_saturation[index.output] = -1;
      *flags |= HL_FLAG_OUTPUT_LIMIT;
    }
    axis_out[index.output] += u;
    increments[a] = ax.ki * config->dt_s * e;
    probe += increments[a] - increments[a];
  }
  *finite = !IsNan(probe);
  float thrust = config->hover_thrust_n + axis_out[HL_V_THRUST];
  if (pid.tilt_compensation) {
    const float c = CosWrapped(WrapPi(input->state[HL_ROLL])) * CosWrapped(WrapPi(input->state[HL_PITCH]));
    thrust = thrust / Max(c, pid.tilt_cos_min);
  }
  v[HL_V_THRUST] = thrust;
  v[HL_V_TAU_X] = axis_out[HL_V_TAU_X];
  v[HL_V_TAU_Y] = axis_out[HL_V_TAU_Y];
  v[HL_V_TAU_Z] = axis_out[HL_V_TAU_Z];
}

// e[index] for an index among the compiled integral states (hl_init checks it), chosen by
// compares against those constants: indexing e at run time would put every error in memory.
float IntegralError(const float* e, unsigned index) {
  float y = 0.0f;
HL_UNROLL(12)
  for (int i = 0; i < HL_NUM_STATES; ++i)
    if (((kCoreIntegralStates >> i) & 1u) != 0 && index == static_cast<unsigned>(i)) y = e[i];
  return y;
}

// LQR + LQI: v = u_trim - K e - Ki xi, increments dt (y - y_ref). Returns false when an
// input (or a difference of inputs) is not finite.
//
// Only the entries of K and Ki that the generated structure marks as possibly nonzero are
// multiplied (kCoreKNonzero, firmware/core_dimensions.h; every entry on the host); the others
// are exactly 0 and their terms would leave each sum unchanged.
//
// Non-finite inputs: every error e_i of a column K uses enters some v_j through a product
// (0 * Inf is NaN) and a non-finite partial sum stays non-finite; the angles are checked
// before. The errors of the columns no row uses (x, y, vx, vy for an attitude-altitude
// design) are probed here, as e_i - e_i (0 for finite, NaN otherwise). So the result is
// false iff an input is non-finite or a difference overflowed (3e38 - -3e38), as with dense K.
bool LqrVirtualInputs(const hl_state* state, const hl_config* config, const hl_input* input, float* v,
                      float* increments) {
  const hl_lqr_config& lqr = config->lqr;
  float e[HL_NUM_STATES];
HL_UNROLL(12)
  for (int i = 0; i < HL_NUM_STATES; ++i) e[i] = input->state[i];
  e[HL_X] -= input->setpoint[HL_SP_X];
  e[HL_Y] -= input->setpoint[HL_SP_Y];
  e[HL_Z] -= input->setpoint[HL_SP_Z];
  e[HL_ROLL] -= input->setpoint[HL_SP_ROLL];
  e[HL_PITCH] -= input->setpoint[HL_SP_PITCH];
  e[HL_YAW] = WrapPi(e[HL_YAW] - input->setpoint[HL_SP_YAW]);
  float probe = 0.0f;
HL_UNROLL(12)
  for (int i = 0; i < HL_NUM_STATES; ++i)
    if (((kCoreKColumns >> i) & 1u) == 0) probe += e[i] - e[i];
  float acc[HL_NUM_VIRTUAL];
HL_UNROLL(4)
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    float a = UTrim(lqr.u_trim, j);
HL_UNROLL(12)
    for (int i = 0; i < HL_NUM_STATES; ++i)
      if (KUses(j, i)) a -= lqr.K[j][i] * e[i];
    acc[j] = a;
  }
  // Integral terms after all of K e: per v_j the same order of operations. The loop runs to
  // the capacity (unrolled, so that KiUses is a constant) and stops at integral_count.
HL_UNROLL(4)
  for (int m = 0; m < HL_MAX_INTEGRAL; ++m) {
    if (m >= IntegralCount(lqr.integral_count)) break;
    const float xi = state->integrator[m];
HL_UNROLL(4)
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
      if (KiUses(j, m)) acc[j] -= lqr.Ki[j][m] * xi;
    increments[m] = config->dt_s * IntegralError(e, IntegralState(lqr.integral_state_index, m));
  }
HL_UNROLL(4)
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) v[j] = acc[j];
  return !IsNan(probe);
}

// The predictor's feedback (hl_lqr_config): acc -= K_thrust dT + K_previous dv, or with a shared lag
// acc -= K_lagged w + K_previous dv. Only the entries the structure marks (kCoreLagNonzero,
// kCorePreviousNonzero; all on the host) are multiplied: the others are exactly 0. The state's dT, w
// and dv are finite (committed only when finite), so acc stays finite when it was.
template <int R>
void PredictorFeedback(const hl_state* state, const hl_config* config, float* acc) {
  const hl_lqr_config& lqr = config->lqr;
  const int mode = PredictorModeOf(lqr.predictor, lqr.shared_lag);
  const int n = R > 0 ? R : config->mixer.rotor_count;
HL_UNROLL(4)
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    float a = acc[j];
    if (mode == kPredictorSharedLag) {
HL_UNROLL(4)
      for (int m = 0; m < HL_NUM_VIRTUAL; ++m)
        if (LagUses(j, m)) a -= lqr.K_lagged[j][m] * state->lagged_command[m];
    } else {
HL_UNROLL(8)
      for (int i = 0; i < HL_MAX_ROTORS; ++i) {
        if (i >= n) break;
        if (LagUses(j, i)) a -= lqr.K_thrust[j][i] * state->predicted_thrust[i];
      }
    }
    if (PreviousCommandOf(lqr.previous_command)) {
HL_UNROLL(4)
      for (int m = 0; m < HL_NUM_VIRTUAL; ++m)
        if (PreviousUses(j, m)) a -= lqr.K_previous[j][m] * state->previous_command[m];
    }
    acc[j] = a;
  }
}

// The predictor's update after the mixer from the realised command v[k] (output->virtual_input),
// with c = the command in flight this period (dv with the one-sample delay, else v[k] - u_trim):
// per rotor dT_i <- a_i dT_i + (1 - a_i) allocation_i c; shared lag w <- a w + (1 - a) c (then
// allocation w is the per-rotor dT, docs/firmware.md); then dv <- v[k] - u_trim. Committed only if
// finite: the new values are summed and s - s tested, NaN iff some value is NaN or +-Inf (Inf + -Inf
// is NaN too) or the sum of finite values overflows (then nothing is committed either: a safe skip of
// an absurd state, one compare instead of one per value).
template <int R>
void PredictorCommit(hl_state* state, const hl_config* config, const float* realised) {
  const hl_lqr_config& lqr = config->lqr;
  const int n = R > 0 ? R : config->mixer.rotor_count;
  float dv[HL_NUM_VIRTUAL];
HL_UNROLL(4)
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) dv[j] = realised[j] - UTrim(lqr.u_trim, j);
  const float* c = PreviousCommandOf(lqr.previous_command) ? state->previous_command : dv;
  float sum = (dv[0] + dv[1]) + (dv[2] + dv[3]);
  if (PredictorModeOf(lqr.predictor, lqr.shared_lag) == kPredictorSharedLag) {
    const float decay = lqr.lag_decay[0], gain = 1.0f - decay;
    float next[HL_NUM_VIRTUAL];
HL_UNROLL(4)
    for (int m = 0; m < HL_NUM_VIRTUAL; ++m) {
      next[m] = decay * state->lagged_command[m] + gain * c[m];
      sum += next[m];
    }
    if (IsNan(sum - sum)) return;
HL_UNROLL(4)
    for (int m = 0; m < HL_NUM_VIRTUAL; ++m) state->lagged_command[m] = next[m];
  } else {
    float next[HL_MAX_ROTORS];
HL_UNROLL(8)
    for (int i = 0; i < HL_MAX_ROTORS; ++i) {
      if (i >= n) break;
      const float* a = config->mixer.allocation[i];
      const float t = a[0] * c[0] + a[1] * c[1] + a[2] * c[2] + a[3] * c[3];
      next[i] = lqr.lag_decay[i] * state->predicted_thrust[i] + (1.0f - lqr.lag_decay[i]) * t;
      sum += next[i];
    }
    if (IsNan(sum - sum)) return;
HL_UNROLL(8)
    for (int i = 0; i < HL_MAX_ROTORS; ++i) {
      if (i >= n) break;
      state->predicted_thrust[i] = next[i];
    }
  }
HL_UNROLL(4)
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) state->previous_command[j] = dv[j];
}

// A step that is disarmed, or has failsafe active, or bad input (GateStep, firmware/step_gate.h,
// shared with the fixed-point core): out of line and cold, off the armed step's path. True when
// the controller runs this step after all: armed, and its good input ended the count.
HL_NOINLINE HL_COLD bool OutsideControl(hl_state* state, const hl_config* config, bool valid, bool stale,
                                        hl_output* output) {
  const auto fill = [config, output](Held held) {
    FillCommands(config, held == Held::kDisarmed ? config->disarmed_command : config->failsafe_command, output);
  };
  return GateStep(state, valid, stale, fill, &output->flags);
}

template <int R, int P>
// The four structs are distinct objects (hl_step's contract): __restrict lets the compiler keep
// values in registers across the stores into `output`.
void Step(hl_state* __restrict state, const hl_config* __restrict config, const hl_input* __restrict input,
          hl_output* __restrict output) {
  if (output == nullptr) return;
  if (config == nullptr || input == nullptr || !StateUsable(state)) {
    for (int i = 0; i < HL_MAX_ROTORS; ++i) output->motor[i] = 0.0f;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) output->virtual_input[j] = 0.0f;
    output->flags = HL_FLAG_FAILSAFE | HL_FLAG_DISARMED;
    return;
  }
  const bool is_pid = config->kind == HL_CONTROLLER_PID_AXES;
  const bool stale = static_cast<uint32_t>(input->now_us - input->estimate_time_us) > config->stale_timeout_us;
  const bool flying = ArmedWithoutFailsafe(state);
  // The LQR path finds non-finite inputs through v (LqrVirtualInputs); the explicit test runs
  // whenever the step answers without computing v (PID, stale, disarmed, failsafe active).
  bool valid = AnglesValid(config, input);
  if (valid && (is_pid || stale || !flying)) valid = OthersFinite(input);
  if (!flying || !valid || stale) {
    if (!OutsideControl(state, config, valid, stale, output)) return;
  }
  uint32_t flags = 0;

  float v[HL_NUM_VIRTUAL];
  float increments[HL_MAX_INTEGRAL > HL_MAX_PID_AXES ? HL_MAX_INTEGRAL : HL_MAX_PID_AXES];
  int8_t saturation[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
  Candidate next;  // only the entries of configured axes are written and read
  bool finite = true;
  if (is_pid) {
    PidVirtualInputs(state, config, input, v, increments, saturation, &next, &flags, &finite);
  } else {
    finite = LqrVirtualInputs(state, config, input, v, increments);
    if (PredictorModeOf(config->lqr.predictor, config->lqr.shared_lag) != kPredictorNone)
      PredictorFeedback<R>(state, config, v);
  }
  // Sum of squares <= kVirtualBound^2: finite, and the mixer's bound is the identity. Otherwise
  // test finiteness; a finite v beyond the bound is clamped by the mixer.
  const bool bounded = WithinBound4(v, kVirtualBound);
  if (!(finite && (bounded || AllFinite4(v)))) {  // non-finite LQR inputs, or finite ones that overflow: invalid
    FillCommands(config, config->failsafe_command, output);
    output->flags = flags | HL_FLAG_FAILSAFE | HL_FLAG_INPUT_INVALID;
    state->failsafe = HL_FAILSAFE_RECOVERY_STEPS;
    return;
  }

  const uint32_t limits = FloatMixer<R, P>::Run(config->mixer, v, bounded, output->motor, output->virtual_input, saturation);
  flags |= limits;
  // saturation[j] != 0 only with a limit flag (mixer or, for the PID, output limit).
  const bool any_saturation = (flags & (HL_FLAG_MIXER_LIMITS | HL_FLAG_OUTPUT_LIMIT)) != 0;

  // Commit: integrators (with anti-windup) and filters, only finite values. Entries [0, count)
  // were written above; GCC 12 cannot see it through the run-time count on the host.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
  if (is_pid) {
HL_UNROLL(4)
    for (int a = 0; a < HL_MAX_PID_AXES; ++a) {
      if (a >= PidAxisCount(config->pid.axis_count)) break;
      const hl_axis_config& ax = config->pid.axes[a];
      if (IsFinite(next.rate_filter[a])) state->rate_filter[a] = next.rate_filter[a];
      if (any_saturation && Winds(saturation, PidIndices(ax, a).output, increments[a])) continue;
      state->integrator[a] = Integrate(state->integrator[a], increments[a], ax.integrator_limit);
    }
    state->rate_filter_valid = 1;
  } else {
    const hl_lqr_config& l = config->lqr;
HL_UNROLL(4)
    for (int m = 0; m < HL_MAX_INTEGRAL; ++m) {
      if (m >= IntegralCount(l.integral_count)) break;
      bool winds = false;  // a Ki entry that is 0 cannot wind (SignOf(+-0) = 0)
      if (any_saturation) {
HL_UNROLL(4)
        for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
          winds = winds || (KiUses(j, m) && Winds(saturation, j, -l.Ki[j][m] * increments[m]));
      }
      if (winds) continue;
      state->integrator[m] = Integrate(state->integrator[m], increments[m], l.integrator_limit[m]);
    }
    if (PredictorModeOf(l.predictor, l.shared_lag) != kPredictorNone)
      PredictorCommit<R>(state, config, output->virtual_input);
  }
#pragma GCC diagnostic pop
  HL_COPY_BYTES(state->saturation_sign, saturation, sizeof saturation);
  state->last_flags = static_cast<uint16_t>(flags);
  output->flags = flags;
}


}  // namespace

extern "C" {

hl_status hl_config_derive(hl_config* config) {
  if (config == nullptr) return HL_ERR_CONFIG;
  hl_mixer_config& m = config->mixer;
  if (m.rotor_count < 1 || m.rotor_count > HL_MAX_ROTORS || m.curve_points < 2 ||
      m.curve_points > HL_MAX_CURVE_POINTS)
    return HL_ERR_CONFIG;
  for (int i = 0; i < m.rotor_count; ++i) {
    if (!(m.allocation[i][0] > 0.0f) || !IsFinite(m.allocation[i][0])) return HL_ERR_CONFIG;
    m.collective_inverse[i] = 1.0f / m.allocation[i][0];
    m.collective_lo[i] = m.thrust_min_n[i] * m.collective_inverse[i];
    m.collective_hi[i] = m.thrust_max_n[i] * m.collective_inverse[i];
    MergedCurveRange(m, i, &m.curve_lo[i], &m.curve_hi[i]);
  }
  if (!DeriveCurveSlopes(m)) return HL_ERR_CONFIG;
  DeriveRotorPlans(m);
  return HL_OK;
}

hl_status hl_init(hl_state* state, const hl_config* config) {
  if (state == nullptr || config == nullptr) return HL_ERR_CONFIG;
  *state = hl_state{};
  const hl_mixer_config& m = config->mixer;
  bool ok = m.rotor_count >= 1 && m.rotor_count <= HL_MAX_ROTORS && m.curve_points >= 2 &&
            m.curve_points <= HL_MAX_CURVE_POINTS && DimensionsMatch(m.rotor_count, m.curve_points) &&
            config->dt_s > 0.0f && IsFinite(config->dt_s) &&
            IsFinite(config->hover_thrust_n) && config->max_abs_angle_rad > 0.0f &&
            config->max_abs_angle_rad <= 1000.0f && config->failsafe_command >= 0.0f &&
            config->failsafe_command <= 1.0f && config->disarmed_command >= 0.0f &&
            config->disarmed_command <= 1.0f;
  if (!ok) return HL_ERR_CONFIG;
  float max_lo = -1e30f, min_hi = 1e30f;
  for (int i = 0; i < m.rotor_count; ++i) {
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) ok = ok && IsFinite(m.allocation[i][j]);
    ok = ok && m.allocation[i][0] > 0.0f && IsFinite(m.collective_inverse[i]) && m.collective_inverse[i] > 0.0f;
    ok = ok && IsFinite(m.collective_lo[i]) && IsFinite(m.collective_hi[i]) && m.collective_lo[i] >= 0.0f &&
         m.collective_lo[i] <= m.collective_hi[i];
    ok = ok && m.thrust_min_n[i] >= 0.0f && m.thrust_min_n[i] < m.thrust_max_n[i];
    if (ok) {
      float lo = 0.0f, hi = 0.0f;
      MergedCurveRange(m, i, &lo, &hi);
      ok = SameFloat(m.curve_lo[i], lo) && SameFloat(m.curve_hi[i], hi);  // derived fields filled
    }
    for (int k = 0; k < m.curve_points; ++k) {
      ok = ok && IsFinite(m.curve_thrust_n[i][k]) && m.curve_command[i][k] >= 0.0f && m.curve_command[i][k] <= 1.0f;
      if (k + 1 < m.curve_points)
        ok = ok && m.curve_thrust_n[i][k + 1] > m.curve_thrust_n[i][k] && IsFinite(m.curve_slope[i][k]);
    }
    if (ok) {
      max_lo = Max(max_lo, m.collective_lo[i]);
      min_hi = Min(min_hi, m.collective_hi[i]);
    }
  }
  // Zero torque must be feasible for some collective: the desaturation relies on it.
  ok = ok && max_lo <= min_hi && CurveCellsMatch(m.curve_cells_usable) && CurveCellsInRange(m) &&
       CurveEndsInUnitInterval(m) && RotorPlansMatch(m);
  if (config->kind == HL_CONTROLLER_PID_AXES) {
    const hl_pid_config& p = config->pid;
    ok = ok && p.axis_count <= HL_MAX_PID_AXES && p.tilt_cos_min > 0.0f && p.tilt_cos_min <= 1.0f;
    for (int a = 0; ok && a < p.axis_count; ++a) {
      const hl_axis_config& ax = p.axes[a];
      ok = ax.measured_index < HL_NUM_STATES && ax.rate_index < HL_NUM_STATES &&
           ax.setpoint_index < HL_NUM_SETPOINTS && ax.output_index < HL_NUM_VIRTUAL && IsFinite(ax.kp) &&
           IsFinite(ax.ki) && IsFinite(ax.kd) && ax.derivative_alpha > 0.0f && ax.derivative_alpha <= 1.0f &&
           ax.integrator_limit >= 0.0f && IsFinite(ax.integrator_limit) && ax.output_limit > 0.0f &&
           IsFinite(ax.output_limit);
    }
    ok = ok && PidAxesMatch(p.axis_count, p.axes);
  } else if (config->kind == HL_CONTROLLER_STATE_FEEDBACK) {
    const hl_lqr_config& l = config->lqr;
    ok = ok && l.integral_count <= HL_MAX_INTEGRAL;
    for (int j = 0; ok && j < HL_NUM_VIRTUAL; ++j) {
      ok = IsFinite(l.u_trim[j]);
      for (int i = 0; i < HL_NUM_STATES; ++i) ok = ok && IsFinite(l.K[j][i]);
      for (int k = 0; k < l.integral_count; ++k) ok = ok && IsFinite(l.Ki[j][k]);
    }
    for (int k = 0; ok && k < l.integral_count; ++k)
      ok = l.integral_state_index[k] < HL_NUM_STATES && l.integrator_limit[k] >= 0.0f &&
           IsFinite(l.integrator_limit[k]);
    ok = ok && GainsMatchStructure(l.u_trim, l.K, l.Ki, l.integral_count, l.integral_state_index) &&
         IntegralsMatch(l.integral_count, l.integral_state_index);
    ok = ok && l.predictor <= 1 && l.previous_command <= 1 && l.shared_lag <= 1 && (l.predictor || !l.shared_lag) &&
         PredictorModeMatches(l.predictor, l.shared_lag) && PreviousCommandMatches(l.predictor, l.previous_command);
    for (int i = 0; ok && l.predictor && i < m.rotor_count; ++i) {
      ok = l.lag_decay[i] >= 0.0f && l.lag_decay[i] < 1.0f;
      // A shared lag is one a for every rotor (w stands for dT only then).
      ok = ok && (!l.shared_lag || SameFloat(l.lag_decay[i], l.lag_decay[0]));
      for (int j = 0; j < HL_NUM_VIRTUAL; ++j) ok = ok && IsFinite(l.K_thrust[j][i]);
    }
    for (int j = 0; ok && l.predictor && j < HL_NUM_VIRTUAL; ++j)
      for (int k = 0; k < HL_NUM_VIRTUAL; ++k)
        ok = ok && IsFinite(l.K_previous[j][k]) && IsFinite(l.K_lagged[j][k]) &&
             (l.previous_command || !(l.K_previous[j][k] < 0.0f || l.K_previous[j][k] > 0.0f)) &&
             (l.shared_lag || !(l.K_lagged[j][k] < 0.0f || l.K_lagged[j][k] > 0.0f));  // nothing unread nonzero
    // The gains the step reads lie within the compiled structure.
    if (ok && l.predictor) {
      float lag_gains[HL_NUM_VIRTUAL][HL_MAX_ROTORS] = {};
      for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
        for (int i = 0; i < (l.shared_lag ? HL_NUM_VIRTUAL : m.rotor_count); ++i)
          lag_gains[j][i] = l.shared_lag ? l.K_lagged[j][i] : l.K_thrust[j][i];
      ok = PredictorMatchesStructure(lag_gains, l.K_previous, l.shared_lag ? HL_NUM_VIRTUAL : m.rotor_count);
    }
  } else {
    ok = false;
  }
  if (!ok) return HL_ERR_CONFIG;
  state->magic = kStateMagic;
  state->failsafe = HL_FAILSAFE_RECOVERY_STEPS;  // no estimate seen yet
  return HL_OK;
}

hl_status hl_arm(hl_state* state) {
  if (!StateUsable(state) || state->failsafe != 0) return HL_ERR_NOT_READY;
  const uint32_t magic = state->magic;
  *state = hl_state{};  // failsafe stays 0: it was
  state->magic = magic;
  state->armed = 1;
  return HL_OK;
}

void hl_disarm(hl_state* state) {
  if (state != nullptr) state->armed = 0;
}

void hl_step(hl_state* state, const hl_config* config, const hl_input* input, hl_output* output) {
  Step<kCoreRotors, kCoreCurvePoints>(state, config, input, output);
}

}  // extern "C"
