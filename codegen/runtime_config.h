// Runtime configs of the flight-control core built from a parsed gains.json:
// exactly the data the generated header carries (codegen/header_writer.cpp
// prints these same structs), so host code - the validation's SIL loop in
// particular - runs the very controller, float or quantised, that the
// firmware image would.
//
//   hl_config cfg = BuildFloatConfig(gains, gains.controllers[i], options);
//   FixedBuild q = BuildFixedConfig(gains, gains.controllers[i], 15, options);  // or 31
//   hl_q15_init(&state, &q.config); ... hl_q15_step(&state, &q.config, &in, &out);
//
// Fixed point (hl_controller_fixed.h): every signal is Q_B of a scale chosen
// from the declared ranges in CodegenOptions; every coefficient table gets the
// largest number of fractional bits `frac` for which (a) each entry fits a
// B-bit word and (b) every accumulation over that table, with every sample
// at its saturation bound 2^B - 1 (or the segment width for the thrust
// curve), plus the rounding half-LSB, fits the accumulator (int32 for Q15,
// int64 for Q31). The bound is recorded per table. Entries round to
// nearest, so each error is <= 0.5 LSB; it is recorded per entry.
//
// Throws InputError (exit 2) naming the entry when a value cannot be
// represented: a table whose largest entry overflows even with frac = 0, a
// significant entry (>= min_significant of its table's largest) that rounds
// to zero, a signal outside its scale (a PID output_limit larger than the
// rotors can produce, say).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "firmware/hl_controller.h"
#include "firmware/hl_controller_fixed.h"

namespace hoverlab::codegen {

struct CodegenOptions {
  double stale_timeout_s = 0.02;      // 10 periods at 500 Hz
  double failsafe_command = 0.0;      // motors stop: without a valid estimate nothing better is known
  double disarmed_command = 0.0;
  double max_abs_angle_rad = 100.0;   // float input check (angles beyond are a broken estimator)
  double tilt_cos_min = 0.5;          // tilt compensation stops at 60 degrees
  // Declared ranges of the working signals (fixed point). The error scale of
  // a state is its input scale (HL_QIN_*) divided by the largest power of
  // two that keeps it >= the declared range.
  double position_error_range_m = 8.0;
  double velocity_error_range_m_s = 8.0;
  double angle_error_range_rad = 1.5;  // roll, pitch (yaw always uses pi: wrapped)
  double rate_range_rad_s = 16.0;
  double scale_headroom = 1.25;        // virtual, thrust and integral scales = headroom * largest value
  double min_significant = 1e-3;       // see the refusal rule above
  // Float: a K or Ki entry with |k_ji| <= structural_zero_relative * max_i |k_j.| (its row's
  // largest) is a structural zero: set to exactly 0 in the config, listed in sparsity.json and
  // the header with the bound on the output change (GainStructure). 0 keeps every nonzero entry.
  double structural_zero_relative = 1e-9;
};

struct QuantizedEntry {
  std::string name;     // "controllers.lqr.K[1][6]"
  double value = 0;     // the physical value from gains.json
  double normalised = 0;// value in table units (coefficient before scaling by 2^frac)
  int64_t quantised = 0;
  double represented = 0;  // physical value of the quantised entry
  double error_lsb = 0;    // |quantised - normalised * 2^frac|, <= 0.5
};

struct QuantizedTable {
  std::string name;         // "K", "mixer.W", ...
  std::string meaning;      // what the integers stand for
  int frac = 0;             // value = q / 2^frac (times the table's scale factor)
  double max_coefficient = 0;       // largest |q|
  double coefficient_limit = 0;     // 2^B - 1
  double accumulator_bound = 0;     // largest sum_i |q_i| * sample bound + rounding
  double accumulator_limit = 0;     // 2^31 - 1 or 2^63 - 1
  std::vector<QuantizedEntry> entries;
};

// Structural zeros of one state-feedback controller's K (4 x 12) and Ki (4 x m): what the
// Cortex-M image skips (firmware/core_dimensions.h). An entry is zero in the config either
// because gains.json has an exact 0, or because codegen set it to 0: float, |k| at most the
// relative threshold of its row; fixed point, the entry quantises to 0 (value already within
// half an LSB). `dropped` lists the latter; output_change_bound[j] bounds |delta v_j| they
// cause for signals within their declared ranges (CodegenOptions): sum |k_ji| * range_i,
// range_i = the error range of state i (Ki: the integrator limit).
struct DroppedEntry {
  std::string name;      // "controllers.lqr.K[1][0]"
  int row = 0, column = 0;
  bool integral = false; // Ki rather than K
  double value = 0;      // gains.json value
  double threshold = 0;  // float: the row's drop threshold; fixed: half an LSB in physical units
  double signal_range = 0;
};
// GainStructure::predictor_mode values (firmware/core_dimensions.h's HLG_PREDICTOR_MODE).
constexpr int kPredictorModeNone = 0, kPredictorModePerRotor = 1, kPredictorModeShared = 2;
struct GainStructure {
  uint16_t k_nonzero[HL_NUM_VIRTUAL] = {0, 0, 0, 0};  // bit i of row j: K[j][i] != 0 in the config
  uint8_t ki_nonzero[HL_NUM_VIRTUAL] = {0, 0, 0, 0};  // bit m of row j: Ki[j][m] != 0
  uint16_t integral_states = 0;                       // bit of each integral_state_index
  std::vector<DroppedEntry> dropped;
  double output_change_bound[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
  // The rotor-thrust predictor (firmware/core_dimensions.h, HLG_PREDICTOR_MODE / HLG_KL_NONZERO_j /
  // HLG_KP_NONZERO_j): 0 none, 1 per rotor, 2 shared lag; bit l of lag_nonzero[j]: the lag-state
  // gain [j][l] is not 0 (K_thrust per rotor, K_lagged shared); previous_nonzero[j]: K_previous[j][m].
  int predictor_mode = 0;
  uint8_t lag_nonzero[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
  uint8_t previous_nonzero[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
};

// Refuses options no firmware can run (InputError keyed by the option of
// `hoverlab codegen` that sets the field; nothing is built): stale_timeout_s
// from 1e-6 s (the firmware counts whole microseconds, in a uint32) to 10 s;
// failsafe_command and disarmed_command from 0 to 1; each declared error
// range above 0 and at most the full scale of its fixed-point input
// (HL_QIN_*: 32768 m, 128 m/s, pi rad, 64 rad/s), beyond which no error can
// reach. NaN fails every test. BuildFloatConfig and BuildFixedConfig call it.
void CheckCodegenOptions(const CodegenOptions& options);

// Declared range of the working error of state i (CodegenOptions; yaw: pi).
double ErrorRange(const CodegenOptions& options, int state_index);

// The structure of a built state-feedback config (float or fixed point: nonzero = the stored
// entry is not 0) plus the entries codegen dropped on the way.
GainStructure FloatGainStructure(const GainsFile& gains, const ControllerGains& controller, const hl_config& config,
                                 const CodegenOptions& options = {});

struct FixedBuild {
  hl_qconfig config{};
  int word_bits = 15;
  std::vector<QuantizedTable> tables;
  GainStructure structure;  // state feedback only (empty masks for pid_axes)
};

// Float config of one controller, derived fields filled (hl_config_derive).
hl_config BuildFloatConfig(const GainsFile& gains, const ControllerGains& controller,
                           const CodegenOptions& options = {});

// Fixed-point config, word_bits 15 or 31, with the quantisation report.
FixedBuild BuildFixedConfig(const GainsFile& gains, const ControllerGains& controller, int word_bits,
                            const CodegenOptions& options = {});

// Convenience: the controller named `name` (InputError when absent).
const ControllerGains& FindController(const GainsFile& gains, const std::string& name);

}  // namespace hoverlab::codegen
