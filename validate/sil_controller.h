// The flight-control core in the loop: the firmware's host library
// (hoverlab_firmware_host) driven through its C API with exactly the config
// the generated header would carry (codegen/runtime_config.h), float or
// fixed point. Software-in-the-loop: no re-implementation of hoverlab's control
// laws lives on the validation side. A flight stack's controller (`--stack px4`,
// validate/stack_controller.h) is the one law written here, from the stack's
// documentation; it flies through the same class so that every consumer
// (scenarios, Monte Carlo, metrics, report) treats it as one more controller.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/runtime_config.h"
#include "firmware/hl_controller.h"
#include "firmware/hl_controller_fixed.h"
#include "validate/stack_controller.h"

namespace hoverlab::validate {

class PilLink;

enum class Numeric { kFloat, kQ15, kQ31 };

// "float", "q15", "q31"; throws InputError(key "--numeric") otherwise.
Numeric ParseNumeric(const std::string& text);
const char* NumericName(Numeric numeric);

// One controller of a gains file, built for one numeric kind. Cheap to copy:
// a Monte Carlo worker takes its own copy and its own state.
class SilController {
 public:
  // Throws InputError when the config cannot be built (codegen's rules) or
  // hl_init rejects it.
  SilController(const codegen::GainsFile& gains, const codegen::ControllerGains& controller,
                Numeric numeric, const codegen::CodegenOptions& options = {});
  // A flight stack's controller at the gains' loop rate (numeric() is float: it runs in double).
  SilController(StackController stack, double loop_rate_hz);

  const std::string& name() const { return name_; }
  Numeric numeric() const { return numeric_; }
  int rotor_count() const { return rotor_count_; }
  double loop_rate_hz() const { return loop_rate_hz_; }

  // hl_init: integrators and filters zero, disarmed, failsafe active. The first Step arms.
  void Reset();

  // One control period: 12-state estimate and the 6 setpoints (SI) ->
  // motor commands in [0, 1] (rotor_count of them). Returns the HL_FLAG_* mask.
  // The first Step after Reset arms the core first, as a vehicle that has held its first
  // estimate on the ground: HL_FAILSAFE_RECOVERY_STEPS disarmed steps on that estimate (their
  // outputs discarded), then hl_arm, which resets everything those steps touched but the
  // failsafe count, so the closed loop starts where an armed init would. Throws InputError
  // when the core refuses to arm on it (an estimate the input check rejects).
  uint32_t Step(const double* state12, const double* setpoint6, uint32_t now_us, double* motor_out);

  // Processor-in-the-loop (pil.h): from the next Reset on, the steps run on `link`'s image
  // (the controller of this name, this numeric kind) instead of the host library; nullptr goes
  // back to the host library. The link is not owned and serves one caller at a time: copies of
  // this controller share it. InputError when the image has no controller of this name or runs
  // another numeric kind.
  // A flight stack's controller (validate/stack_controller.h) is not in the image and stays on the host.
  void AttachPil(PilLink* link);
  bool on_pil() const { return pil_ != nullptr; }
  // Which record of the link the steps after arming are counted under (PilLink::Step).
  void set_pil_record(int record) { pil_record_ = record; }

 private:
  std::string name_;
  Numeric numeric_;
  int rotor_count_ = 0;
  double loop_rate_hz_ = 0;
  hl_config float_config_{};
  hl_qconfig fixed_config_{};
  hl_state float_state_{};
  hl_qstate fixed_state_{};
  bool armed_ = false;
  PilLink* pil_ = nullptr;
  int pil_index_ = -1;
  int pil_record_ = -1;
  std::optional<StackController> stack_;

  uint32_t CoreStep(const hl_input& input, double* motor_out, int pil_record);
  void Arm(const hl_input& first_estimate);
};

}  // namespace hoverlab::validate
