// libFuzzer target for the gains.json reader and everything built from a
// parsed file. Any input either parses or throws InputError. A parsed file
// then goes through codegen for one of float, q15 and q31 (the runtime
// configs, the firmware's hl_init, the header and report text), which may
// refuse it with InputError too; every config codegen accepts is run for a few periods by
// the firmware host library, whose outputs must stay finite and in [0, 1].
// Any other exception, a crash or a sanitizer report is a bug.
//
// The flight-stack exports too: the input as a PX4 or ArduPilot parameter file and as Betaflight
// CLI text (each parser parses or throws InputError), and every pd/pid controller of a parsed
// file exported to PX4, ArduPilot and Betaflight (or refused with InputError), each file read
// back with the same number of entries, all finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "codegen/ardupilot_export.h"
#include "codegen/betaflight_export.h"
#include "codegen/gains_file.h"
#include "codegen/header_writer.h"
#include "codegen/px4_export.h"
#include "codegen/runtime_config.h"
#include "firmware/hl_controller.h"
#include "firmware/hl_controller_fixed.h"
#include "common/errors.h"

namespace {

using namespace hoverlab::codegen;

// Hover at 10 m with an attitude and position error, then a large one, then
// a stale estimate: the step's normal, saturating and failsafe paths.
hl_input Input(int k) {
  hl_input in{};
  in.state[HL_Z] = 10.0f;
  in.setpoint[HL_SP_Z] = 10.5f;
  in.state[HL_ROLL] = k == 1 ? 1.2f : 0.1f;
  in.state[HL_PITCH] = -0.05f;
  in.state[HL_P] = k == 1 ? 9.0f : 0.2f;
  in.setpoint[HL_SP_YAW] = 0.3f;
  in.now_us = 1000u * static_cast<uint32_t>(k + 1);
  in.estimate_time_us = k == 2 ? 0u : in.now_us;
  return in;
}

void CheckMotors(const float* motor, int count) {
  for (int i = 0; i < count; ++i)
    if (!(motor[i] >= 0.0f && motor[i] <= 1.0f)) __builtin_trap();
}

void FlyFloat(const GainsFile& g, const ControllerGains& c) {
  const hl_config cfg = BuildFloatConfig(g, c);
  hl_state state{};
  if (hl_init(&state, &cfg) != HL_OK) __builtin_trap();
  // Armed after HL_FAILSAFE_RECOVERY_STEPS good (disarmed) steps, refused before.
  for (int k = 0; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) {
    if (hl_arm(&state) != HL_ERR_NOT_READY) __builtin_trap();
    const hl_input in = Input(0);
    hl_output out{};
    hl_step(&state, &cfg, &in, &out);
    if (!(out.flags & HL_FLAG_DISARMED)) __builtin_trap();
  }
  if (hl_arm(&state) != HL_OK) __builtin_trap();
  for (int k = 0; k < 3; ++k) {
    const hl_input in = Input(k);
    hl_output out{};
    hl_step(&state, &cfg, &in, &out);
    CheckMotors(out.motor, g.rotor_count);
  }
}

void FlyFixed(const GainsFile& g, const ControllerGains& c, int bits) {
  const FixedBuild build = BuildFixedConfig(g, c, bits);
  hl_qstate state{};
  const hl_status init = bits == 15 ? hl_q15_init(&state, &build.config) : hl_q31_init(&state, &build.config);
  if (init != HL_OK) __builtin_trap();
  for (int k = 0; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) {
    if (hl_qarm(&state) != HL_ERR_NOT_READY) __builtin_trap();
    const hl_input si = Input(0);
    hl_qinput in{};
    hl_qinput_from_si(&si, &in);
    hl_qoutput out{};
    if (bits == 15) hl_q15_step(&state, &build.config, &in, &out);
    else hl_q31_step(&state, &build.config, &in, &out);
    if (!(out.flags & HL_FLAG_DISARMED)) __builtin_trap();
  }
  if (hl_qarm(&state) != HL_OK) __builtin_trap();
  for (int k = 0; k < 3; ++k) {
    const hl_input si = Input(k);
    hl_qinput in{};
    hl_qinput_from_si(&si, &in);
    hl_qoutput out{};
    if (bits == 15) hl_q15_step(&state, &build.config, &in, &out);
    else hl_q31_step(&state, &build.config, &in, &out);
    for (int i = 0; i < g.rotor_count; ++i) {
      const float m = hl_qcommand_to_float(out.motor[i], bits);
      CheckMotors(&m, 1);
    }
  }
}


void CheckFinite(const std::vector<StackParameter>& parameters) {
  for (const StackParameter& p : parameters)
    if (!std::isfinite(p.value)) __builtin_trap();
}

void ExportToStacks(const GainsFile& gains) {
  for (const char* name : {"pd", "pid"}) {
    try {
      const Px4Export e = ExportPx4(gains, name);
      const std::vector<Px4Parameter> back =
          ParsePx4ParameterFile("fuzz.params", Px4ParameterFile(gains, name, e));
      if (back.size() != e.parameters.size()) __builtin_trap();
      CheckFinite(back);
    } catch (const hoverlab::InputError&) {
    }
    try {
      const ArduPilotExport e = ExportArduPilot(gains, name);
      const std::vector<StackParameter> back =
          ParseArduPilotParameterFile("fuzz.param", ArduPilotParameterFile(gains, name, e));
      if (back.size() != e.parameters.size()) __builtin_trap();
      CheckFinite(back);
    } catch (const hoverlab::InputError&) {
    }
    try {
      const BetaflightExport e = ExportBetaflight(gains, name);
      const BetaflightCli back = ParseBetaflightCliFile("fuzz.txt", BetaflightCliFile(gains, name, e));
      const size_t rows = e.mixer == "CUSTOM" ? e.mix.size() : 0;
      if (back.settings.size() != e.settings.size() || back.mix.size() != rows || back.mixer != e.mixer) __builtin_trap();
      CheckFinite(back.settings);
    } catch (const hoverlab::InputError&) {
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    ParsePx4ParameterFile("fuzz.params", bytes);
  } catch (const hoverlab::InputError&) {
  }
  try {
    ParseArduPilotParameterFile("fuzz.param", bytes);
  } catch (const hoverlab::InputError&) {
  }
  try {
    ParseBetaflightCliFile("fuzz.txt", bytes);
  } catch (const hoverlab::InputError&) {
  }
  GainsFile gains;
  try {
    gains = ParseGains("fuzz.json", bytes);
  } catch (const hoverlab::InputError&) {
    return 0;  // rejected: the expected outcome for most mutations
  }
  ExportToStacks(gains);
  // One numeric per input, chosen by its size, keeps an execution short; mutations change
  // the size often, so every numeric sees every kind of file.
  const Numeric numeric = size % 3 == 0 ? Numeric::kFloat : (size % 3 == 1 ? Numeric::kQ15 : Numeric::kQ31);
  try {
    RenderCodegen(gains, numeric);
  } catch (const hoverlab::InputError&) {
    return 0;  // codegen refuses what it cannot represent: nothing to fly
  }
  for (const ControllerGains& c : gains.controllers) {
    if (numeric == Numeric::kFloat) FlyFloat(gains, c);
    else FlyFixed(gains, c, numeric == Numeric::kQ15 ? 15 : 31);
  }
  return 0;
}
