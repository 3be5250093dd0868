/*
 * hoverlab flight-control core: the C-callable API (C99 and C++).
 *
 * One interface, three controllers (PD and PID per axis, LQR state feedback
 * with LQI integral states), two numeric kinds (float; fixed point Q15/Q31 in
 * firmware/hl_controller_fixed.h, same shape). The caller owns every struct:
 * the core never allocates, keeps no globals and does no I/O.
 *
 *   hl_config   what the generated header defines as a const instance
 *               (HLG_CONFIG in hoverlab_gains.h) and what host code may fill at
 *               run time (codegen/runtime_config.h builds one from gains.json;
 *               call hl_config_derive() after filling one by hand).
 *   hl_state    controller memory (integrators, derivative filters, arming).
 *   hl_step()   one control period: estimate + setpoint in SI units -> motor
 *               commands in [0, 1] and flags saying which limit was hit.
 *
 * Pipeline of one step (docs/firmware.md has the equations):
 *   input check (finite, not stale; failsafe count) -> controller -> virtual inputs
 *   v = [thrust N, tau_x, tau_y, tau_z N*m] -> mixer with desaturation
 *   (roll/pitch first, then yaw, then collective) -> rotor thrusts T_i (N)
 *   -> per-rotor piecewise-linear thrust curve -> motor commands [0, 1].
 *
 * Conventions (docs/architecture.md): state x = [x y z vx vy vz roll pitch yaw p q r]
 * (ENU world, FLU body, ZYX Euler), setpoint = [x y z roll pitch yaw].
 */
#ifndef HOVERLAB_FIRMWARE_HL_CONTROLLER_H_
#define HOVERLAB_FIRMWARE_HL_CONTROLLER_H_

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Capacities of the fixed-size tables (the generated header static_asserts
 * its dimensions against these). */
#define HL_NUM_STATES 12
#define HL_NUM_VIRTUAL 4     /* thrust, tau_x, tau_y, tau_z */
#define HL_NUM_SETPOINTS 6   /* x, y, z, roll, pitch, yaw */
#define HL_MAX_ROTORS 8
#define HL_MAX_CURVE_POINTS 16
#define HL_MAX_PID_AXES 4
#define HL_MAX_INTEGRAL 4    /* LQI integral states */
#define HL_CURVE_CELLS 64    /* uniform cells of the thrust curve's segment lookup */

/* State indices (docs/architecture.md order). */
enum {
  HL_X = 0, HL_Y, HL_Z, HL_VX, HL_VY, HL_VZ,
  HL_ROLL, HL_PITCH, HL_YAW, HL_P, HL_Q, HL_R
};
/* Setpoint indices. */
enum { HL_SP_X = 0, HL_SP_Y, HL_SP_Z, HL_SP_ROLL, HL_SP_PITCH, HL_SP_YAW };
/* Virtual input indices. */
enum { HL_V_THRUST = 0, HL_V_TAU_X, HL_V_TAU_Y, HL_V_TAU_Z };

typedef enum {
  HL_CONTROLLER_PID_AXES = 0,      /* "pid_axes": PD or PID per axis */
  HL_CONTROLLER_STATE_FEEDBACK = 1 /* "state_feedback": LQR + LQI */
} hl_controller_kind;

/* Output flags (bit mask in hl_output.flags). */
#define HL_FLAG_LIMIT_ROLL_PITCH  0x0001u /* roll/pitch torque scaled down to fit */
#define HL_FLAG_LIMIT_YAW         0x0002u /* yaw torque scaled down to fit */
#define HL_FLAG_LIMIT_THRUST_HIGH 0x0004u /* collective clipped from above */
#define HL_FLAG_LIMIT_THRUST_LOW  0x0008u /* collective clipped from below */
#define HL_FLAG_OUTPUT_LIMIT      0x0010u /* a PID axis hit its output_limit */
#define HL_FLAG_FAILSAFE          0x0100u /* outputs are the failsafe value */
#define HL_FLAG_INPUT_INVALID     0x0200u /* NaN/Inf or out-of-range input this step */
#define HL_FLAG_INPUT_STALE       0x0400u /* estimate older than stale_timeout_us */
#define HL_FLAG_DISARMED          0x0800u /* not armed: outputs are the disarmed value */
#define HL_FLAG_MIXER_LIMITS \
  (HL_FLAG_LIMIT_ROLL_PITCH | HL_FLAG_LIMIT_YAW | HL_FLAG_LIMIT_THRUST_HIGH | HL_FLAG_LIMIT_THRUST_LOW)

/* Status of hl_init / hl_arm. */
typedef enum {
  HL_OK = 0,
  HL_ERR_CONFIG = 1,     /* dimensions out of range, non-finite or inconsistent table */
  HL_ERR_NOT_READY = 2   /* hl_arm before hl_init, or with failsafe active (below) */
} hl_status;

/* Failsafe (float and fixed point alike; docs/firmware.md, "Failsafe and arming").
 *
 * A step's input is bad when a state or setpoint is NaN/Inf, an angle or angle setpoint
 * exceeds max_abs_angle_rad, the arithmetic of finite inputs overflows (float), the fixed-point
 * input is marked invalid (hl_qinput.valid = 0), or the estimate is stale
 * (now_us - estimate_time_us > stale_timeout_us). Failsafe is active while
 * state.failsafe != 0; state.failsafe counts the consecutive good steps still needed:
 *   hl_init                    failsafe = HL_FAILSAFE_RECOVERY_STEPS (no estimate seen yet)
 *   a step with bad input      failsafe = HL_FAILSAFE_RECOVERY_STEPS, armed or not
 *   a step with good input     failsafe = failsafe - 1 if it was not 0, armed or not
 *   hl_arm, hl_disarm          failsafe unchanged
 * So failsafe clears after HL_FAILSAFE_RECOVERY_STEPS consecutive good steps, and only then:
 *   - hl_arm succeeds (HL_ERR_NOT_READY while failsafe is active, the state untouched and still
 *     disarmed). A disarmed vehicle must be stepped on its estimate before it can be armed.
 *   - an armed step runs the controller. An armed step while failsafe is active (its own input
 *     bad, or good but fewer than HL_FAILSAFE_RECOVERY_STEPS in a row) outputs
 *     failsafe_command with HL_FLAG_FAILSAFE and changes nothing in the state but the count;
 *     the step whose good input brings the count to 0 is a normal step.
 * A disarmed step outputs disarmed_command with HL_FLAG_DISARMED (never HL_FLAG_FAILSAFE) and
 * counts the same way. Not latched while armed: an estimate that comes back after a dropout
 * gives control back after the count (integrators and filters as they were before it), instead
 * of holding failsafe_command (0, motors off, by default) until the vehicle hits the ground; the
 * decision to land or disarm on a lost estimate belongs to the supervisor that reads
 * HL_FLAG_FAILSAFE, as in PX4 and ArduPilot, whose estimator failsafes clear when the estimate
 * recovers while their arming checks refuse an unhealthy one. The count is in steps, not
 * estimates: one estimate presented again within its timeout counts once per step.
 * 10 steps are 20 ms at the 500 Hz loop of the shipped airframes, the default stale timeout:
 * an estimator that was declared lost must then stay fresh for as long as it took to lose it. */
#define HL_FAILSAFE_RECOVERY_STEPS 10

/* One axis of a PD/PID controller (gains.json controllers.<pd|pid>.axes.*).
 *   e = setpoint - measured            (yaw error wrapped to (-pi, pi])
 *   d[k] = d[k-1] + alpha (rate - d[k-1])   first-order filter on the MEASURED
 *                                           rate: no derivative kick
 *   u = kp e + I - kd d,   |u| <= output_limit
 *   I[k+1] = clamp(I[k] + ki dt e, +-integrator_limit), not integrated in the
 *            direction the mixer (or output_limit) saturates; committed only
 *            when finite. */
typedef struct {
  float kp, ki, kd;               /* SI units of gains.json */
  float derivative_alpha;         /* 1 - exp(-derivative_filter_rad_s * dt), in (0, 1] */
  float integrator_limit;         /* |I| bound, units of the output */
  float output_limit;             /* |u| bound, units of the output */
  uint8_t measured_index;         /* HL_X.. state the loop regulates */
  uint8_t rate_index;             /* state used for the derivative */
  uint8_t setpoint_index;         /* HL_SP_.. */
  uint8_t output_index;           /* HL_V_.. virtual input it drives */
} hl_axis_config;

typedef struct {
  uint8_t axis_count;             /* <= HL_MAX_PID_AXES */
  uint8_t tilt_compensation;      /* thrust /= max(cos(roll)cos(pitch), tilt_cos_min) */
  float tilt_cos_min;
  hl_axis_config axes[HL_MAX_PID_AXES];
} hl_pid_config;

/* LQR about hover with LQI integral states, exactly docs/gains-format.md:
 *   e = x - x_ref, x_ref = [x y z 0 0 0 roll pitch yaw 0 0 0] (yaw wrapped)
 *   v = u_trim - K e - Ki xi
 *   xi[k+1] = clamp(xi[k] + dt (y - y_ref), +-integrator_limit), y = x[integral_state_index]
 * The integration is held for a channel whose sign would push a mixer limit
 * further (same anti-windup rule as the PID). */
typedef struct {
  float u_trim[HL_NUM_VIRTUAL];
  float K[HL_NUM_VIRTUAL][HL_NUM_STATES];
  uint8_t integral_count;                         /* <= HL_MAX_INTEGRAL */
  uint8_t integral_state_index[HL_MAX_INTEGRAL];  /* e.g. HL_Z, HL_YAW */
  float Ki[HL_NUM_VIRTUAL][HL_MAX_INTEGRAL];
  float integrator_limit[HL_MAX_INTEGRAL];
  /* Rotor-thrust predictor and previous command (gains.json "state_feedback_predictor";
   * predictor = 0 and all zero for "state_feedback", which is then the law above). In
   * deviations from hover, dT_i = T^_i - T_hover,i (T_hover = allocation u_trim) and
   * dv = v[k-1] - u_trim (v as realised by the mixer), both zero after hl_arm:
   *   v -= K_thrust dT + K_previous dv
   * and after the mixer, with c = dv (previous_command = 1: one-sample delay) or the
   * realised v[k] - u_trim (previous_command = 0):
   *   dT_i = lag_decay_i dT_i + (1 - lag_decay_i) sum_j allocation_ij c_j,   dv = v[k] - u_trim.
   * lag_decay_i = exp(-dt / tau_i): the zero-order hold of the first-order thrust lag.
   * Shared lag (shared_lag = 1, every lag_decay_i the same a): dT = allocation w exactly, with
   * w[k+1] = a w + (1 - a) c a 4-vector (both start at 0 and obey the same linear recursion), so
   *   K_thrust dT = (K_thrust allocation) w = K_lagged w,
   * a 4 x 4 gain on the four lagged virtual inputs instead of 4 x N gains and N x 4 allocation
   * products a step. Then the step reads K_lagged (codegen computes the product in double and
   * applies the structural-zero rule to it) and lag_decay[0], not K_thrust. */
  uint8_t predictor;                               /* 1: run the predictor */
  uint8_t previous_command;                        /* 1: dv is a state (K_previous used) */
  uint8_t shared_lag;                              /* 1: the lag runs on w (K_lagged) */
  float lag_decay[HL_MAX_ROTORS];                  /* in [0, 1) */
  float K_thrust[HL_NUM_VIRTUAL][HL_MAX_ROTORS];
  float K_previous[HL_NUM_VIRTUAL][HL_NUM_VIRTUAL];
  float K_lagged[HL_NUM_VIRTUAL][HL_NUM_VIRTUAL];  /* shared_lag: K_thrust allocation; else 0 */
} hl_lqr_config;

/* One knot of rotor i's thrust curve as the step reads it (hl_rotor_plan.knot). */
typedef struct {
  float thrust_n;   /* curve_thrust_n[i][k] */
  float command;    /* curve_command[i][k] */
  float slope;      /* curve_slope[i][k]; 0 for the last knot */
} hl_curve_knot;

/* What the step reads for rotor i before the curve, in one block (derived by hl_config_derive,
 * checked by hl_init): one base address and short offsets instead of six tables.
 *   w_i = share[0] v1 + share[1] v2 + share[2] v3    (rotor i's torque share, collective units)
 *   T_i = thrust_gain (v0 + w_i),   nominal when thrust_lo <= T_i <= thrust_hi
 * Segment of the curve without a search (the curve itself is unchanged):
 *   cell = (int)((t - cell_origin) * cell_scale),  k = curve_cell_segment[i][cell],
 *   k += (t > curve_knot[i][k + 1].thrust_n).
 * Exact: hl_config_derive builds the table from this same float arithmetic so that every
 * thrust of a cell lies in segment k or k + 1; where some cell would span more segments
 * (a segment narrower than a cell), curve_cells_usable = 0 and the step searches. */
typedef struct {
  float thrust_gain;                        /* allocation[i][0] */
  float share[HL_NUM_VIRTUAL - 1];          /* allocation[i][j] * collective_inverse[i], j = 1..3 */
  float thrust_lo, thrust_hi;               /* curve_lo[i], curve_hi[i] */
  float cell_origin;                        /* curve_thrust_n[i][0] */
  float cell_scale;                         /* HL_CURVE_CELLS / (last - first knot) */
} hl_rotor_plan;

/* Mixer T = allocation v, desaturated, then the thrust curve per rotor.
 * Derived fields (filled by codegen or hl_config_derive) let the step run
 * without divisions: collective_inverse[i] = 1 / allocation[i][0] (the
 * collective column must be > 0), the thrust limits in collective units,
 * curve_slope[i][k] = dcommand/dthrust of segment k (rounded towards 0 in its last
 * bits so that the segment's far end stays in [0, 1]), and the per-rotor plan. */
typedef struct {
  /* derived, first so that the step's offsets are short: */
  hl_rotor_plan rotor[HL_MAX_ROTORS];
  hl_curve_knot curve_knot[HL_MAX_ROTORS][HL_MAX_CURVE_POINTS];  /* knot k of rotor i's curve */
  uint8_t curve_cell_segment[HL_MAX_ROTORS][HL_CURVE_CELLS + 1];
  /* given: */
  uint8_t rotor_count;                               /* <= HL_MAX_ROTORS */
  uint8_t curve_points;                              /* 2..HL_MAX_CURVE_POINTS */
  float allocation[HL_MAX_ROTORS][HL_NUM_VIRTUAL];   /* N per unit of v_j */
  float thrust_min_n[HL_MAX_ROTORS];
  float thrust_max_n[HL_MAX_ROTORS];
  float curve_thrust_n[HL_MAX_ROTORS][HL_MAX_CURVE_POINTS];  /* increasing */
  float curve_command[HL_MAX_ROTORS][HL_MAX_CURVE_POINTS];   /* in [0, 1] */
  /* derived */
  float collective_inverse[HL_MAX_ROTORS];
  float collective_lo[HL_MAX_ROTORS];   /* thrust_min_n[i] * collective_inverse[i] */
  float collective_hi[HL_MAX_ROTORS];   /* thrust_max_n[i] * collective_inverse[i] */
  float curve_slope[HL_MAX_ROTORS][HL_MAX_CURVE_POINTS - 1];
  /* Rotor thrust clamped to [thrust_min_n, thrust_max_n] and then to the curve's range
   * [curve_thrust_n[i][0], curve_thrust_n[i][last]] in one clamp to [curve_lo, curve_hi]:
   * the intersection, or the constant the two clamps give when they do not overlap. */
  float curve_lo[HL_MAX_ROTORS];
  float curve_hi[HL_MAX_ROTORS];
  uint8_t curve_cells_usable;           /* 1: curve_cell_segment, 0: binary search */
} hl_mixer_config;

typedef struct {
  float loop_rate_hz;
  float dt_s;                     /* 1 / loop_rate_hz: the discrete design's period */
  float hover_thrust_n;           /* m g; the PID z loop adds to it */
  uint32_t stale_timeout_us;      /* estimate older than this -> failsafe */
  float max_abs_angle_rad;        /* |roll|,|pitch|,|yaw| and setpoints above: invalid input */
  float failsafe_command;         /* motor command while failsafe is active, in [0, 1] */
  float disarmed_command;         /* motor command while disarmed, in [0, 1] */
  hl_controller_kind kind;
  hl_pid_config pid;              /* used when kind == HL_CONTROLLER_PID_AXES */
  hl_lqr_config lqr;              /* used when kind == HL_CONTROLLER_STATE_FEEDBACK */
  hl_mixer_config mixer;
} hl_config;

/* Controller memory; zero-initialisable, set up by hl_init. */
typedef struct {
  uint32_t magic;                              /* set by hl_init */
  uint8_t armed;
  uint8_t failsafe;                            /* good steps still needed: 0 = failsafe inactive */
  uint16_t last_flags;                         /* mixer/output limits of the last step */
  int8_t saturation_sign[HL_NUM_VIRTUAL];      /* +1/-1: v_j pushed a limit last step */
  float integrator[HL_MAX_INTEGRAL > HL_MAX_PID_AXES ? HL_MAX_INTEGRAL : HL_MAX_PID_AXES];
  float rate_filter[HL_MAX_PID_AXES];
  uint8_t rate_filter_valid;
  float predicted_thrust[HL_MAX_ROTORS];       /* LQR predictor: dT_i (hl_lqr_config); 0 with shared_lag */
  float previous_command[HL_NUM_VIRTUAL];      /* LQR predictor: dv */
  float lagged_command[HL_NUM_VIRTUAL];        /* LQR predictor with shared_lag: w (dT = allocation w) */
} hl_state;

typedef struct {
  float state[HL_NUM_STATES];       /* 12-state estimate, SI */
  float setpoint[HL_NUM_SETPOINTS]; /* x, y, z, roll, pitch, yaw */
  uint32_t now_us;                  /* controller clock at this step */
  uint32_t estimate_time_us;        /* when the estimate was produced (same clock) */
} hl_input;

typedef struct {
  float motor[HL_MAX_ROTORS];       /* normalised commands in [0, 1]; rotor_count used */
  float virtual_input[HL_NUM_VIRTUAL]; /* v after desaturation (what the rotors realise) */
  uint32_t flags;                   /* HL_FLAG_* */
} hl_output;

/* Checks the config (dimensions, finite entries, monotone thrust curve) and
 * resets the state: disarmed, integrators and filters zero, failsafe active
 * (HL_FAILSAFE_RECOVERY_STEPS good steps needed before hl_arm succeeds). */
hl_status hl_init(hl_state* state, const hl_config* config);

/* Fills the derived mixer fields of a hand-filled config (collective_inverse,
 * collective_lo/hi, curve_slope, curve_lo/hi, the per-rotor plan with its cell table). HL_ERR_CONFIG when a collective allocation is <= 0 or a curve
 * is not strictly increasing in thrust. */
hl_status hl_config_derive(hl_config* config);

/* Arming: HL_ERR_NOT_READY before hl_init or while failsafe is active (the state is then
 * unchanged, still disarmed); otherwise resets integrators, filters and the predictor and arms.
 * Disarming forces disarmed_command from the next step on; neither touches the failsafe count. */
hl_status hl_arm(hl_state* state);
void hl_disarm(hl_state* state);

/* One control period. Never fails: armed with failsafe active (an invalid or stale input,
 * or fewer than HL_FAILSAFE_RECOVERY_STEPS good ones since the last) the outputs are
 * failsafe_command, HL_FLAG_FAILSAFE is set and `state` is left as it was but for the failsafe
 * count (see above). Output commands are always finite and in [0, 1]. The four structs
 * must be distinct objects (the step reads and writes them as non-overlapping). */
void hl_step(hl_state* state, const hl_config* config, const hl_input* input, hl_output* output);

#ifdef __cplusplus
}
#endif

#endif /* HOVERLAB_FIRMWARE_HL_CONTROLLER_H_ */
