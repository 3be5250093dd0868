/*
 * hoverlab flight-control core, fixed point (Q15 and Q31): the same pipeline
 * and the same shape as hl_controller.h, integers only.
 *
 * Number formats. A "Q_B value of scale S" is an integer q meaning q * S / 2^B,
 * B = 15 (q15: values in int16 range, int32 accumulators) or B = 31 (q31:
 * int32 values, int64 accumulators). Every signal and table has its own scale,
 * chosen by `hoverlab codegen --numeric q15|q31` from the declared signal
 * ranges; a table of coefficients is stored with `frac` fractional bits
 * (coefficient = q / 2^frac). The generated header states, per table, the
 * accumulator bound that proves no overflow for the declared ranges; every
 * conversion and every sum saturates, nothing wraps (except the yaw error,
 * which wraps on purpose: angles are binary angles of scale pi).
 *
 * Inputs are int32 with fixed, documented scales (HL_QIN_*_SCALE, Q31):
 * position 32768 m (LSB 15 um), velocity 128 m/s, angles pi (binary angle),
 * body rates 64 rad/s; angles are wrapped to (-pi, pi] by the conversion. A NaN has no integer form: hl_qinput_from_si() marks an
 * input with a non-finite or out-of-range value invalid (valid = 0), and the
 * step treats it like the float core treats a NaN (bad input: failsafe, state
 * untouched but for the failsafe count).
 *
 * Failsafe and arming are the float core's, byte for byte (hl_controller.h, "Failsafe"):
 * hl_qstate.failsafe counts the good steps still needed (HL_FAILSAFE_RECOVERY_STEPS after
 * hl_q*_init and after every bad step, one less after every good one, armed or not), and
 * hl_qarm returns HL_ERR_NOT_READY, the state unchanged, while it is not 0. The count is the
 * same function of the sequence of good and bad steps in the float, Q15 and Q31 cores; which
 * inputs are bad follows each core's input check (here valid = 0 also for a value beyond its
 * input scale, which the float core accepts).
 *
 * Motor commands are Q_B of 1.0: command = motor[i] / 2^B, in [0, 1).
 */
#ifndef HOVERLAB_FIRMWARE_HL_CONTROLLER_FIXED_H_
#define HOVERLAB_FIRMWARE_HL_CONTROLLER_FIXED_H_

#include <stdint.h>

#include "firmware/hl_controller.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Full scale of each input signal (value = q * scale / 2^31). */
#define HL_QIN_POSITION_SCALE 32768.0f
#define HL_QIN_VELOCITY_SCALE 128.0f
#define HL_QIN_ANGLE_SCALE 3.14159265358979f
#define HL_QIN_RATE_SCALE 64.0f

typedef struct {
  int32_t kp, ki_dt, kd;       /* normalised gains; see hl_qpid_config frac fields */
  int32_t derivative_alpha;    /* Q_B of 1 */
  int32_t integrator_limit;    /* Q31 of the output scale */
  int32_t output_limit;        /* Q_B of the output scale */
  uint8_t measured_index, rate_index, setpoint_index, output_index;
} hl_qaxis_config;

typedef struct {
  uint8_t axis_count;
  uint8_t tilt_compensation;
  int32_t tilt_cos_min;        /* Q_B of 1 */
  int8_t kp_frac, ki_dt_frac, kd_frac;
  hl_qaxis_config axes[HL_MAX_PID_AXES];
} hl_qpid_config;

typedef struct {
  int32_t u_trim[HL_NUM_VIRTUAL];                 /* Q_B of virtual_scale */
  int32_t K[HL_NUM_VIRTUAL][HL_NUM_STATES];       /* K_ji * error_scale_i / virtual_scale_j */
  int8_t K_frac;
  uint8_t integral_count;
  uint8_t integral_state_index[HL_MAX_INTEGRAL];
  int32_t Ki[HL_NUM_VIRTUAL][HL_MAX_INTEGRAL];    /* Ki_jm * integral_scale_m / virtual_scale_j */
  int8_t Ki_frac;
  int32_t integral_gain[HL_MAX_INTEGRAL];         /* dt * error_scale / integral_scale */
  int8_t integral_gain_frac;
  int32_t integrator_limit[HL_MAX_INTEGRAL];      /* Q31 of integral_scale */
  /* Rotor-thrust predictor (hl_lqr_config.predictor) in integers, on L lag states s_l (Q_B):
   *   shared_lag = 0: L = rotor_count, s_i = dT_i, Q_B of thrust_scale;
   *   shared_lag = 1: L = 4, s_l = w_l (dT = allocation w), Q_B of virtual_scale[l];
   * and dv_j = realised v_j - u_trim_j, Q_B of virtual_scale[j], saturated to +-(2^B - 1).
   *   v_j -= ShiftRound(sum_l K_lag[j][l] s_l, K_lag_frac) + ShiftRound(sum_m K_previous[j][m] dv_m, K_previous_frac)
   * and after the mixer, c = dv (previous_command = 1) or the new dv:
   *   s_l <- Saturate(ShiftRound(lag_decay[l] s_l + sum_j lag_input[l][j] c_j, lag_frac), 2^B - 1)
   * with lag_decay[l] = a_l and lag_input[l][j] = (1 - a_l) allocation[l][j] virtual_scale[j] /
   * thrust_scale (shared_lag = 0) or (1 - a) when j = l, else 0 (shared_lag = 1), in lag_frac bits. */
  uint8_t predictor;                              /* 1: run it (0: every table below is 0) */
  uint8_t previous_command;                       /* 1: dv is a state (K_previous used) */
  uint8_t shared_lag;
  int8_t K_lag_frac, K_previous_frac, lag_frac;
  int32_t K_lag[HL_NUM_VIRTUAL][HL_MAX_ROTORS];   /* K_thrust * thrust_scale / virtual_scale_j, or
                                                     (K_thrust allocation)_jl * virtual_scale_l / virtual_scale_j */
  int32_t K_previous[HL_NUM_VIRTUAL][HL_NUM_VIRTUAL];  /* K_previous_jm * virtual_scale_m / virtual_scale_j */
  int32_t lag_decay[HL_MAX_ROTORS];
  int32_t lag_input[HL_MAX_ROTORS][HL_NUM_VIRTUAL];
} hl_qlqr_config;

/* Cells of a rotor's thrust-curve segment lookup (hl_qrotor.curve_cell). */
#define HL_QCURVE_CELLS 64

/* One breakpoint of a rotor's thrust curve and the segment that starts there. */
typedef struct {
  int32_t thrust;    /* x_k, Q_B of thrust_scale, strictly increasing in k */
  int32_t command;   /* command at x_k, Q_B of 1 */
  int32_t slope;     /* d command / d thrust from x_k to x_k+1 (curve_slope_frac); 0 at the last point */
  int32_t reserved;  /* 0: a record is 16 bytes, so a segment's address is one shift */
} hl_qcurve_point;

/* Everything the mixer reads of one rotor, together: one base address per rotor on the M0. */
typedef struct {
  /* Collective units: Q_B of virtual_scale[0] (N of total thrust).
   * w_i = sum_{j=1..3} W[j-1] v_j is the rotor's attitude share in those units (W_frac). */
  int32_t W[3];
  int32_t collective_lo;  /* thrust_min_n / allocation[i][0], Q_B */
  int32_t collective_hi;  /* thrust_max_n / allocation[i][0], Q_B */
  int32_t to_thrust;      /* allocation[i][0] * virtual_scale[0] / thrust_scale (to_thrust_frac) */
  /* Segment lookup (derived: hl_qmixer_derive; hl_q*_init checks it): for t in the curve's range,
   * cell c = (t - curve[0].thrust) >> curve_cell_shift < HL_QCURVE_CELLS, curve_cell[c] =
   * 16 k (k * sizeof(hl_qcurve_point), the byte offset of curve[k]) for the segment k of the cell's
   * lowest t, and the segment of t is k + (t > curve[k + 1].thrust). */
  uint8_t curve_cell_shift;
  uint8_t curve_cell[HL_QCURVE_CELLS];
  hl_qcurve_point curve[HL_MAX_CURVE_POINTS];
} hl_qrotor;

typedef struct {
  uint8_t rotor_count;
  uint8_t curve_points;
  uint8_t curve_cells_usable;  /* 1: every rotor's cell table holds (derived), 0: the step searches */
  int8_t W_frac;
  int8_t to_thrust_frac;
  int8_t curve_slope_frac;
  hl_qrotor rotor[HL_MAX_ROTORS];
} hl_qmixer_config;

typedef struct {
  uint8_t word_bits;                      /* 15 or 31: must match the step function */
  uint32_t stale_timeout_us;
  int32_t failsafe_command;               /* Q_B of 1 */
  int32_t disarmed_command;               /* Q_B of 1 */
  hl_controller_kind kind;
  /* Working error of state i = (x_i - ref_i), Q_B of error_scale_i, obtained
   * from the Q31 input difference by error_shift[i] (left if > 0 for Q31,
   * right by 16 - error_shift for Q15): error_scale_i = input_scale_i / 2^error_shift_i. */
  int8_t error_shift[HL_NUM_STATES];
  int32_t hover_thrust;                   /* Q_B of virtual_scale[0] */
  hl_qlqr_config lqr;                     /* before pid: the LQR step's loads stay near the base */
  hl_qpid_config pid;
  hl_qmixer_config mixer;
  /* The physical scales, for conversion on the host (not used by the step). */
  float error_scale[HL_NUM_STATES];
  float virtual_scale[HL_NUM_VIRTUAL];
  float integral_scale[HL_MAX_INTEGRAL > HL_MAX_PID_AXES ? HL_MAX_INTEGRAL : HL_MAX_PID_AXES];
  float thrust_scale;
} hl_qconfig;

typedef struct {
  uint32_t magic;
  uint8_t armed;
  uint8_t failsafe;                       /* good steps still needed: 0 = failsafe inactive */
  uint16_t last_flags;
  int32_t integrator[HL_MAX_INTEGRAL > HL_MAX_PID_AXES ? HL_MAX_INTEGRAL : HL_MAX_PID_AXES]; /* Q31 */
  int32_t rate_filter[HL_MAX_PID_AXES];   /* Q_B of error_scale[rate_index] */
  int8_t saturation_sign[HL_NUM_VIRTUAL]; /* word aligned: the step writes it as one word */
  uint8_t rate_filter_valid;
  int32_t lag_state[HL_MAX_ROTORS];       /* LQR predictor: s_l, Q_B (hl_qlqr_config) */
  int32_t previous_command[HL_NUM_VIRTUAL]; /* LQR predictor: dv, Q_B of virtual_scale */
} hl_qstate;

typedef struct {
  int32_t state[HL_NUM_STATES];           /* Q31 of HL_QIN_*_SCALE */
  int32_t setpoint[HL_NUM_SETPOINTS];
  uint32_t now_us;
  uint32_t estimate_time_us;
  uint8_t valid;                          /* 0: the source had a NaN/Inf/out-of-range value */
} hl_qinput;

typedef struct {
  int32_t motor[HL_MAX_ROTORS];           /* Q_B of 1, in [0, 2^B) */
  int32_t virtual_input[HL_NUM_VIRTUAL];  /* Q_B of virtual_scale */
  uint32_t flags;                         /* HL_FLAG_* */
} hl_qoutput;

hl_status hl_q15_init(hl_qstate* state, const hl_qconfig* config);
hl_status hl_q31_init(hl_qstate* state, const hl_qconfig* config);
/* HL_ERR_NOT_READY before init or while failsafe is active (state unchanged), as hl_arm. */
hl_status hl_qarm(hl_qstate* state);
void hl_qdisarm(hl_qstate* state);
void hl_q15_step(hl_qstate* state, const hl_qconfig* config, const hl_qinput* input, hl_qoutput* output);
void hl_q31_step(hl_qstate* state, const hl_qconfig* config, const hl_qinput* input, hl_qoutput* output);

/* Bounds a config satisfies for every input (|v_j|, |e_i| <= 2^B - 1, |integrator| < 2^31), each
 * making one saturation of the step redundant (it cannot trigger):
 *   HL_QG_LQR_UNSATURATED: every state-feedback row, |u_trim_j| + |K_j e| + |Ki_j xi| (after the
 *     rounding shifts) <= 2^B - 1, so neither the terms' nor v_j's clamp acts (true for pid_axes);
 *   HL_QG_MIXER_W_UNSATURATED: every rotor's roll/pitch and yaw shares stay within 2^(B+1) - 1;
 *   HL_QG_THRUST_IN_CURVE: the thrust of collective_lo_i / _hi_i lies within rotor i's curve range;
 *   HL_QG_CURVE_IN_RANGE: every curve segment ends within [0, 2^B - 1] (it starts there: init);
 *   HL_QG_PID_TERMS_UNSATURATED: every PID axis's proportional and derivative terms stay within
 *     2^(B+1) - 1, so their clamps do not act (true for state_feedback);
 *   HL_QG_PID_INCREMENTS_SMALL: ki_dt_frac >= 31 - B, so every PID integrator increment is a right
 *     shift of the gain-error product, |increment| < 2^(2B) (true for state_feedback).
 * codegen writes the bits every controller of a header has as HLG_Q_GUARANTEES; a Q15 image built
 * with them refuses (hl_q15_init) a config without them and leaves those saturations out (the Q31
 * step keeps every saturation). Only for a config hl_q*_init accepts on the host (else 0). */
#define HL_QG_LQR_UNSATURATED 0x1u
#define HL_QG_MIXER_W_UNSATURATED 0x2u
#define HL_QG_THRUST_IN_CURVE 0x4u
#define HL_QG_CURVE_IN_RANGE 0x8u
#define HL_QG_PID_TERMS_UNSATURATED 0x10u
#define HL_QG_PID_INCREMENTS_SMALL 0x20u
/*   HL_QG_PREDICTOR_LAG_BOUNDED: every lag state of the predictor has |lag_decay[l]| + sum_j
 *     |lag_input[l][j]| <= 2^lag_frac, so with |s_l|, |c_j| <= 2^B - 1 the update's rounded value stays
 *     within +-(2^B - 1) and its saturation does not act (codegen makes a + (1 - a) exactly 2^lag_frac
 *     for a shared lag; true without a predictor). */
#define HL_QG_PREDICTOR_LAG_BOUNDED 0x40u
uint32_t hl_qconfig_guarantees(const hl_qconfig* config);

/* Fills the mixer's derived segment lookup (curve_cell_shift, curve_cell, curve_cells_usable)
 * from the curves: after filling a mixer by hand. usable = 0 when some cell would hold two knots. */
void hl_qmixer_derive(hl_qmixer_config* mixer);

/* SI -> Q31 input, saturating at the input scales; valid = 0 when any value
 * is NaN/Inf or beyond its scale. Uses float: host side or the self-test only. */
void hl_qinput_from_si(const hl_input* si, hl_qinput* q);

/* Q_B motor command -> [0, 1]. */
float hl_qcommand_to_float(int32_t command, int word_bits);

#ifdef __cplusplus
}
#endif

#endif /* HOVERLAB_FIRMWARE_HL_CONTROLLER_FIXED_H_ */
