#include "validate/sil_controller.h"

#include <cstring>
#include <vector>

#include "common/errors.h"
#include "validate/pil.h"

namespace hoverlab::validate {

Numeric ParseNumeric(const std::string& text) {
  if (text == "float") return Numeric::kFloat;
  if (text == "q15") return Numeric::kQ15;
  if (text == "q31") return Numeric::kQ31;
  throw InputError("", 0, "--numeric", "must be float, q15 or q31, got \"" + text + "\"");
}

const char* NumericName(Numeric numeric) {
  switch (numeric) {
    case Numeric::kFloat: return "float";
    case Numeric::kQ15: return "q15";
    case Numeric::kQ31: return "q31";
  }
  return "?";
}

SilController::SilController(const codegen::GainsFile& gains, const codegen::ControllerGains& controller,
                             Numeric numeric, const codegen::CodegenOptions& options)
    : name_(controller.name), numeric_(numeric), rotor_count_(gains.rotor_count),
      loop_rate_hz_(gains.loop_rate_hz) {
  if (numeric == Numeric::kFloat) {
    float_config_ = codegen::BuildFloatConfig(gains, controller, options);
  } else {
    fixed_config_ = codegen::BuildFixedConfig(gains, controller, numeric == Numeric::kQ15 ? 15 : 31, options).config;
  }
  Reset();
}

void SilController::AttachPil(PilLink* link) {
  pil_ = nullptr;
  pil_index_ = -1;
  if (!link || stack_) return;  // a flight stack's structure is not in the image: it stays on the host
  if (link->image().numeric != numeric_) {
    throw InputError("", 0, "--pil", std::string("the image runs ") + NumericName(link->image().numeric) +
                                         ", the validation " + NumericName(numeric_));
  }
  const int index = link->IndexOf(name_);
  if (index < 0) throw InputError("", 0, "controllers." + name_, "the processor-in-the-loop image has no such controller");
  pil_ = link;
  pil_index_ = index;
}

SilController::SilController(StackController stack, double loop_rate_hz)
    : name_(stack.name()), numeric_(Numeric::kFloat), rotor_count_(stack.rotor_count()),
      loop_rate_hz_(loop_rate_hz), stack_(std::move(stack)) {
  HOVERLAB_CHECK(loop_rate_hz > 0, "a positive loop rate");
}

void SilController::Reset() {
  if (stack_) {
    stack_->Reset();
    return;
  }
  hl_status status = HL_OK;
  if (pil_) {
    status = static_cast<hl_status>(pil_->Init(pil_index_));
  } else {
    switch (numeric_) {
      case Numeric::kFloat: status = hl_init(&float_state_, &float_config_); break;
      case Numeric::kQ15: status = hl_q15_init(&fixed_state_, &fixed_config_); break;
      case Numeric::kQ31: status = hl_q31_init(&fixed_state_, &fixed_config_); break;
    }
  }
  if (status != HL_OK) {
    throw InputError("", 0, "controllers." + name_,
                     std::string("the firmware core rejects this controller's ") + NumericName(numeric_) +
                         " config (hl_status " + std::to_string(static_cast<int>(status)) + ")");
  }
  armed_ = false;
}

void SilController::Arm(const hl_input& first_estimate) {
  std::vector<double> discarded(static_cast<std::size_t>(rotor_count_));
  for (int k = 0; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) CoreStep(first_estimate, discarded.data(), -1);
  const hl_status status = pil_                            ? static_cast<hl_status>(pil_->Arm())
                           : numeric_ == Numeric::kFloat ? hl_arm(&float_state_)
                                                         : hl_qarm(&fixed_state_);
  if (status != HL_OK) {
    throw InputError("", 0, "controllers." + name_,
                     std::string("the firmware core (") + NumericName(numeric_) +
                         ") refuses to arm on the scenario's first estimate: its input check rejects it (hl_status " +
                         std::to_string(static_cast<int>(status)) + ")");
  }
  armed_ = true;
}

uint32_t SilController::Step(const double* state12, const double* setpoint6, uint32_t now_us,
                             double* motor_out) {
  if (stack_) return stack_->Step(state12, setpoint6, motor_out);
  hl_input input{};
  for (int i = 0; i < HL_NUM_STATES; ++i) input.state[i] = static_cast<float>(state12[i]);
  for (int i = 0; i < HL_NUM_SETPOINTS; ++i) input.setpoint[i] = static_cast<float>(setpoint6[i]);
  input.now_us = now_us;
  input.estimate_time_us = now_us;
  if (!armed_) Arm(input);
  return CoreStep(input, motor_out, pil_record_);
}

uint32_t SilController::CoreStep(const hl_input& input, double* motor_out, int pil_record) {
  if (pil_) {
    // The core's input as words (fixed point: converted here, by the caller, as below); the image
    // answers with the words hl_step (hl_q15_step, hl_q31_step) wrote, converted as below.
    uint32_t in[PilLink::kInputWords] = {};
    if (numeric_ == Numeric::kFloat) {
      std::memcpy(&in[0], input.state, sizeof input.state);
      std::memcpy(&in[HL_NUM_STATES], input.setpoint, sizeof input.setpoint);
      in[18] = input.now_us;
      in[19] = input.estimate_time_us;
    } else {
      hl_qinput q{};
      hl_qinput_from_si(&input, &q);
      std::memcpy(&in[0], q.state, sizeof q.state);
      std::memcpy(&in[HL_NUM_STATES], q.setpoint, sizeof q.setpoint);
      in[18] = q.now_us;
      in[19] = q.estimate_time_us;
      in[20] = q.valid;
    }
    uint32_t words[HL_MAX_ROTORS];
    const uint32_t flags = pil_->Step(in, words, pil_record);
    for (int i = 0; i < rotor_count_; ++i) {
      if (numeric_ == Numeric::kFloat) {
        float f;
        std::memcpy(&f, &words[i], sizeof f);
        motor_out[i] = static_cast<double>(f);
      } else {
        hl_qoutput word{};
        std::memcpy(&word.motor[0], &words[i], sizeof word.motor[0]);
        motor_out[i] = static_cast<double>(hl_qcommand_to_float(word.motor[0], numeric_ == Numeric::kQ15 ? 15 : 31));
      }
    }
    return flags;
  }
  if (numeric_ == Numeric::kFloat) {
    hl_output output{};
    hl_step(&float_state_, &float_config_, &input, &output);
    for (int i = 0; i < rotor_count_; ++i) motor_out[i] = static_cast<double>(output.motor[i]);
    return output.flags;
  }
  hl_qinput qinput{};
  hl_qinput_from_si(&input, &qinput);
  hl_qoutput output{};
  const int bits = numeric_ == Numeric::kQ15 ? 15 : 31;
  if (bits == 15) {
    hl_q15_step(&fixed_state_, &fixed_config_, &qinput, &output);
  } else {
    hl_q31_step(&fixed_state_, &fixed_config_, &qinput, &output);
  }
  for (int i = 0; i < rotor_count_; ++i) {
    motor_out[i] = static_cast<double>(hl_qcommand_to_float(output.motor[i], bits));
  }
  return output.flags;
}

}  // namespace hoverlab::validate
