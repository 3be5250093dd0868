// The failsafe and arming contract of the flight-control core (firmware/hl_controller.h,
// "Failsafe"), in the float, Q15 and Q31 cores alike, on the configs codegen builds from the
// fixture's gains (every controller kind): arming refused from init and while failsafe is
// active, accepted after HL_FAILSAFE_RECOVERY_STEPS good steps; in flight, failsafe held with
// the state untouched until the count, then control resumed exactly where it stopped; a bad
// step within the count restarts it; disarmed outputs; the same counts in the three cores.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/runtime_config.h"
#include "firmware/hl_controller.h"
#include "firmware/hl_controller_fixed.h"

namespace {

using namespace hoverlab::codegen;

const std::string kFixture = std::string(HOVERLAB_SOURCE_DIR) + "/tests/codegen/data/gains-fixture.json";
constexpr int kN = HL_FAILSAFE_RECOVERY_STEPS;

// Distinct failsafe and disarmed commands, so that the outputs say which one the step chose.
CodegenOptions Options() {
  CodegenOptions o;
  o.failsafe_command = 0.25;
  o.disarmed_command = 0.0625;
  return o;
}

// What a step is given.
enum class Input { kGood, kNan, kInf, kStale };

hl_input MakeInput(Input kind, int k) {
  hl_input in{};
  in.state[HL_Z] = 1.0f + 0.01f * std::sin(0.7f * static_cast<float>(k));
  in.state[HL_ROLL] = 0.02f * std::cos(0.3f * static_cast<float>(k));
  in.state[HL_P] = 0.1f;
  in.setpoint[HL_SP_Z] = 1.0f;
  in.now_us = 1000000u + static_cast<uint32_t>(k) * 2000u;
  in.estimate_time_us = in.now_us;
  if (kind == Input::kNan) in.state[HL_PITCH] = NAN;
  if (kind == Input::kInf) in.state[HL_VZ] = -INFINITY;
  if (kind == Input::kStale) in.estimate_time_us = in.now_us - 20001u;  // 1 us past the timeout
  return in;
}

// One core behind one interface: numeric 0 (float), 15 or 31.
class Core {
 public:
  Core(int numeric, const GainsFile& gains, const ControllerGains& controller) : numeric_(numeric) {
    if (numeric == 0) {
      float_config_ = BuildFloatConfig(gains, controller, Options());
    } else {
      fixed_config_ = BuildFixedConfig(gains, controller, numeric, Options()).config;
    }
  }
  hl_status Init() {
    if (numeric_ == 0) return hl_init(&float_state_, &float_config_);
    return numeric_ == 15 ? hl_q15_init(&fixed_state_, &fixed_config_) : hl_q31_init(&fixed_state_, &fixed_config_);
  }
  hl_status Arm() { return numeric_ == 0 ? hl_arm(&float_state_) : hl_qarm(&fixed_state_); }
  void Disarm() { numeric_ == 0 ? hl_disarm(&float_state_) : hl_qdisarm(&fixed_state_); }
  struct Result {
    uint32_t flags;
    std::vector<float> motor;  // rotor_count commands in [0, 1]
    std::vector<int64_t> bits;  // motors and virtual inputs as bits: exact comparisons
  };
  Result Step(const hl_input& si) {
    Result r{};
    if (numeric_ == 0) {
      hl_output out{};
      hl_step(&float_state_, &float_config_, &si, &out);
      r.flags = out.flags;
      for (int i = 0; i < float_config_.mixer.rotor_count; ++i) r.motor.push_back(out.motor[i]);
      for (float x : out.motor) r.bits.push_back(Bits(x));
      for (float x : out.virtual_input) r.bits.push_back(Bits(x));
      return r;
    }
    hl_qinput in;
    hl_qinput_from_si(&si, &in);
    hl_qoutput out{};
    numeric_ == 15 ? hl_q15_step(&fixed_state_, &fixed_config_, &in, &out)
                   : hl_q31_step(&fixed_state_, &fixed_config_, &in, &out);
    r.flags = out.flags;
    for (int i = 0; i < fixed_config_.mixer.rotor_count; ++i)
      r.motor.push_back(hl_qcommand_to_float(out.motor[i], numeric_));
    for (int32_t x : out.motor) r.bits.push_back(x);
    for (int32_t x : out.virtual_input) r.bits.push_back(x);
    return r;
  }
  Result Step(Input kind, int k) { return Step(MakeInput(kind, k)); }
  int Count() const { return numeric_ == 0 ? float_state_.failsafe : fixed_state_.failsafe; }
  int Armed() const { return numeric_ == 0 ? float_state_.armed : fixed_state_.armed; }
  // The state's bytes (a copy of the core is a twin that continues from the same state).
  std::vector<unsigned char> Bytes() const {
    const unsigned char* p = numeric_ == 0 ? reinterpret_cast<const unsigned char*>(&float_state_)
                                           : reinterpret_cast<const unsigned char*>(&fixed_state_);
    const size_t n = numeric_ == 0 ? sizeof float_state_ : sizeof fixed_state_;
    return std::vector<unsigned char>(p, p + n);
  }
  // The bytes with the failsafe count replaced: "the state but for the count".
  std::vector<unsigned char> BytesWithCount(int count) const {
    Core copy = *this;
    (numeric_ == 0 ? copy.float_state_.failsafe : copy.fixed_state_.failsafe) = static_cast<uint8_t>(count);
    return copy.Bytes();
  }
  float FailsafeCommand() const { return static_cast<float>(Options().failsafe_command); }
  float DisarmedCommand() const { return static_cast<float>(Options().disarmed_command); }

 private:
  static int64_t Bits(float x) {
    uint32_t u;
    std::memcpy(&u, &x, sizeof u);
    return u;
  }
  int numeric_;
  hl_config float_config_{};
  hl_qconfig fixed_config_{};
  hl_state float_state_{};
  hl_qstate fixed_state_{};
};

void ExpectCommands(const Core::Result& r, float command, const char* what) {
  for (size_t i = 0; i < r.motor.size(); ++i) EXPECT_NEAR(r.motor[i], command, 1e-4) << what << " rotor " << i;
}

class Failsafe : public ::testing::TestWithParam<std::tuple<int, const char*>> {
 protected:
  GainsFile gains_ = LoadGains(kFixture);
  Core MakeCore() const { return Core(std::get<0>(GetParam()), gains_, FindController(gains_, std::get<1>(GetParam()))); }
  // Init, kN good disarmed steps, arm: the shortest way to an armed core.
  Core Armed() const {
    Core core = MakeCore();
    EXPECT_EQ(core.Init(), HL_OK);
    for (int k = 0; k < kN; ++k) core.Step(Input::kGood, k);
    EXPECT_EQ(core.Arm(), HL_OK);
    return core;
  }
};

TEST_P(Failsafe, ArmingIsRefusedFromInitUntilRecoveryStepsOfGoodInput) {
  Core core = MakeCore();
  ASSERT_EQ(core.Init(), HL_OK);
  EXPECT_EQ(core.Count(), kN) << "no estimate seen yet: failsafe active";
  for (int k = 0; k < kN; ++k) {
    const std::vector<unsigned char> before = core.Bytes();
    EXPECT_EQ(core.Arm(), HL_ERR_NOT_READY) << k;
    EXPECT_EQ(core.Bytes(), before) << "a refused arm changes nothing, " << k;
    EXPECT_EQ(core.Armed(), 0);
    const Core::Result r = core.Step(Input::kGood, k);
    EXPECT_EQ(r.flags, HL_FLAG_DISARMED) << "disarmed output, never the failsafe flag, " << k;
    ExpectCommands(r, core.DisarmedCommand(), "disarmed");
    EXPECT_EQ(core.Count(), kN - 1 - k);
  }
  EXPECT_EQ(core.Arm(), HL_OK);
  EXPECT_EQ(core.Armed(), 1);
  const Core::Result r = core.Step(Input::kGood, kN);
  EXPECT_EQ(r.flags & (HL_FLAG_FAILSAFE | HL_FLAG_DISARMED), 0u) << "armed after the count: control";
  for (float m : r.motor) EXPECT_GT(std::fabs(m - core.FailsafeCommand()), 1e-3) << "not the failsafe command";
}

TEST_P(Failsafe, BadInputWhileDisarmedRestartsTheCountAndBlocksArming) {
  for (Input bad : {Input::kNan, Input::kInf, Input::kStale}) {
    Core core = MakeCore();
    ASSERT_EQ(core.Init(), HL_OK);
    for (int k = 0; k < kN + 5; ++k) core.Step(Input::kGood, k);
    EXPECT_EQ(core.Count(), 0);
    const Core::Result r = core.Step(bad, kN + 5);
    EXPECT_TRUE(r.flags & HL_FLAG_DISARMED);
    EXPECT_FALSE(r.flags & HL_FLAG_FAILSAFE);
    EXPECT_TRUE(r.flags & (bad == Input::kStale ? HL_FLAG_INPUT_STALE : HL_FLAG_INPUT_INVALID));
    ExpectCommands(r, core.DisarmedCommand(), "disarmed");
    EXPECT_EQ(core.Count(), kN);
    EXPECT_EQ(core.Arm(), HL_ERR_NOT_READY) << "armed on a bad estimate";
    for (int k = 1; k < kN; ++k) {
      core.Step(Input::kGood, kN + 5 + k);
      EXPECT_EQ(core.Arm(), HL_ERR_NOT_READY) << "armed after " << k << " good steps";
    }
    core.Step(Input::kGood, 2 * kN + 5);
    EXPECT_EQ(core.Arm(), HL_OK);
  }
}

// In flight: the bad step and the next kN - 1 good ones output the failsafe command and change
// nothing but the count; the kN-th good step is the step a twin that never saw the bad input
// computes from the same state, bit for bit.
TEST_P(Failsafe, ArmedFailsafeHoldsTheStateAndClearsAfterTheCount) {
  for (Input bad : {Input::kNan, Input::kInf, Input::kStale}) {
    Core core = Armed();
    for (int k = 0; k < 30; ++k) core.Step(Input::kGood, k);
    const Core twin = core;
    const std::vector<unsigned char> before = core.Bytes();
    const Core::Result r = core.Step(bad, 30);
    EXPECT_EQ(r.flags & ~(HL_FLAG_INPUT_INVALID | HL_FLAG_INPUT_STALE), HL_FLAG_FAILSAFE);
    ExpectCommands(r, core.FailsafeCommand(), "failsafe");
    EXPECT_EQ(core.BytesWithCount(0), before) << "the state but for the count is kept";
    EXPECT_EQ(core.Count(), kN);
    for (int k = 1; k < kN; ++k) {
      const Core::Result held = core.Step(Input::kGood, 30 + k);
      EXPECT_EQ(held.flags, HL_FLAG_FAILSAFE) << k;
      ExpectCommands(held, core.FailsafeCommand(), "failsafe while counting");
      EXPECT_EQ(core.Count(), kN - k);
      EXPECT_EQ(core.BytesWithCount(0), before) << k;
      EXPECT_EQ(core.Armed(), 1);
    }
    Core resumed_twin = twin;
    const Core::Result resumed = core.Step(Input::kGood, 30 + kN);
    const Core::Result expected = resumed_twin.Step(Input::kGood, 30 + kN);
    EXPECT_EQ(resumed.flags & HL_FLAG_FAILSAFE, 0u);
    EXPECT_EQ(core.Count(), 0);
    EXPECT_EQ(resumed.flags, expected.flags);
    EXPECT_EQ(resumed.bits, expected.bits) << "control resumes where it stopped";
    EXPECT_EQ(core.Bytes(), resumed_twin.Bytes());
  }
}

TEST_P(Failsafe, ABadStepWithinTheCountRestartsIt) {
  Core core = Armed();
  for (int k = 0; k < 10; ++k) core.Step(Input::kGood, k);
  core.Step(Input::kStale, 10);
  for (int k = 1; k < kN; ++k) core.Step(Input::kGood, 10 + k);  // one good step short
  EXPECT_EQ(core.Count(), 1);
  core.Step(Input::kNan, 10 + kN);
  EXPECT_EQ(core.Count(), kN) << "restarted, not resumed";
  for (int k = 1; k < kN; ++k) EXPECT_EQ(core.Step(Input::kGood, 10 + kN + k).flags, HL_FLAG_FAILSAFE) << k;
  EXPECT_EQ(core.Step(Input::kGood, 10 + 2 * kN).flags & HL_FLAG_FAILSAFE, 0u);
}

TEST_P(Failsafe, DisarmAndArmLeaveTheCountAlone) {
  Core core = Armed();
  for (int k = 0; k < 5; ++k) core.Step(Input::kGood, k);
  core.Step(Input::kInf, 5);
  core.Step(Input::kGood, 6);
  core.Disarm();
  EXPECT_EQ(core.Count(), kN - 1);
  EXPECT_EQ(core.Arm(), HL_ERR_NOT_READY) << "re-armed in failsafe";
  EXPECT_EQ(core.Armed(), 0);
  const Core::Result r = core.Step(Input::kGood, 7);
  EXPECT_EQ(r.flags, HL_FLAG_DISARMED);
  ExpectCommands(r, core.DisarmedCommand(), "disarmed");
  for (int k = 8; k < 6 + kN; ++k) core.Step(Input::kGood, k);
  EXPECT_EQ(core.Count(), 0);
  EXPECT_EQ(core.Arm(), HL_OK);
  EXPECT_EQ(core.Count(), 0);
  // Disarming a healthy core and arming it again needs no count.
  core.Disarm();
  EXPECT_EQ(core.Arm(), HL_OK);
}

INSTANTIATE_TEST_SUITE_P(Cores, Failsafe,
                         ::testing::Combine(::testing::Values(0, 15, 31), ::testing::Values("lqr", "pid", "pd")),
                         [](const auto& info) {
                           const int n = std::get<0>(info.param);
                           return std::string(n == 0 ? "float" : (n == 15 ? "q15" : "q31")) + "_" +
                                  std::get<1>(info.param);
                         });

// The count and the arm answers are the same in the three cores for one random sequence of good
// and bad steps, arm and disarm requests (the state bytes mean the same).
TEST(FailsafeAcrossCores, CountAndArmAnswersAreTheSameInFloatQ15AndQ31) {
  const GainsFile gains = LoadGains(kFixture);
  for (const char* name : {"lqr", "pid"}) {
    std::vector<Core> cores;
    for (int numeric : {0, 15, 31}) cores.emplace_back(numeric, gains, FindController(gains, name));
    for (Core& c : cores) ASSERT_EQ(c.Init(), HL_OK);
    std::mt19937 rng(17);
    std::uniform_int_distribution<int> pick(0, 99);
    int armed_steps = 0, refused = 0, accepted = 0;
    for (int k = 0; k < 3000; ++k) {
      const int p = pick(rng);
      const Input kind = p < 3 ? Input::kNan : (p < 5 ? Input::kStale : (p < 6 ? Input::kInf : Input::kGood));
      const int action = pick(rng);
      std::vector<int> answers, counts, armed;
      for (Core& c : cores) {
        if (action < 4) answers.push_back(c.Arm());
        if (action == 4) c.Disarm();
        const Core::Result r = c.Step(kind, k);
        counts.push_back(c.Count());
        armed.push_back(c.Armed());
        armed.push_back(static_cast<int>(r.flags & (HL_FLAG_FAILSAFE | HL_FLAG_DISARMED)));
      }
      for (size_t i = 1; i < cores.size(); ++i) {
        if (!answers.empty()) {
          ASSERT_EQ(answers[i], answers[0]) << name << " step " << k;
        }
        ASSERT_EQ(counts[i], counts[0]) << name << " step " << k;
        ASSERT_EQ(armed[2 * i], armed[0]) << name << " step " << k;
        ASSERT_EQ(armed[2 * i + 1], armed[1]) << name << " step " << k;
      }
      if (!answers.empty()) (answers[0] == HL_OK ? accepted : refused) += 1;
      armed_steps += armed[0];
    }
    // The sequence visits every case: refused and accepted arms, flight.
    EXPECT_GT(refused, 10) << name;
    EXPECT_GT(accepted, 10) << name;
    EXPECT_GT(armed_steps, 500) << name;
  }
}

}  // namespace
