// The quantised controllers built by BuildFixedConfig (exactly what the Q15/Q31
// headers carry) run on the host: they track the float controller, fail safe
// on NaN/stale input without touching their state, hold integrators while
// the mixer saturates, and keep commands in range for 10^5 random inputs.
// The mixer keeps roll/pitch whenever the whole demand fits; the thrust-curve cell
// table gives the search's segments; init refuses a corrupted table; the proven
// bounds (hl_qconfig_guarantees) and the image constants the header carries.
#include <gtest/gtest.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <vector>

#include "codegen/header_writer.h"
#include "codegen/runtime_config.h"
#include "firmware/hl_controller.h"
#include "firmware/hl_controller_fixed.h"
#include "tests/codegen/predictor_fixture.h"

namespace {

using namespace hoverlab::codegen;

const std::string kFixture = std::string(HOVERLAB_SOURCE_DIR) + "/tests/codegen/data/gains-fixture.json";

// hl_q*_init, HL_FAILSAFE_RECOVERY_STEPS disarmed steps on a good hover estimate (hl_qarm refuses
// before), hl_qarm; the float core's the same way. The first status that is not HL_OK.
hl_status InitAndArm(hl_qstate* state, const hl_qconfig& config) {
  const hl_status init = config.word_bits == 15 ? hl_q15_init(state, &config) : hl_q31_init(state, &config);
  if (init != HL_OK) return init;
  hl_input si{};
  si.state[HL_Z] = si.setpoint[HL_SP_Z] = 1.0f;
  hl_qinput in;
  hl_qinput_from_si(&si, &in);
  for (int k = 0; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) {
    hl_qoutput out;
    if (config.word_bits == 15) hl_q15_step(state, &config, &in, &out);
    else hl_q31_step(state, &config, &in, &out);
  }
  return hl_qarm(state);
}
hl_status InitAndArm(hl_state* state, const hl_config& config) {
  const hl_status init = hl_init(state, &config);
  if (init != HL_OK) return init;
  hl_input in{};
  in.state[HL_Z] = in.setpoint[HL_SP_Z] = 1.0f;
  for (int k = 0; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) {
    hl_output out;
    hl_step(state, &config, &in, &out);
  }
  return hl_arm(state);
}

struct Fixed {
  int bits;
  hl_qconfig config;
  hl_qstate state{};
  void Init() { ASSERT_EQ(InitAndArm(&state, config), HL_OK); }
  void Step(const hl_input& si, hl_qoutput* out) {
    hl_qinput q;
    hl_qinput_from_si(&si, &q);
    bits == 15 ? hl_q15_step(&state, &config, &q, out) : hl_q31_step(&state, &config, &q, out);
  }
  float Command(int32_t q) const { return static_cast<float>(q) / static_cast<float>((1u << bits) - 1u); }
};

hl_input Hover(int k, std::mt19937* rng) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const float amp[12] = {0.05f, 0.05f, 0.05f, 0.1f, 0.1f, 0.1f, 0.05f, 0.05f, 0.1f, 0.3f, 0.3f, 0.2f};
  hl_input in{};
  for (int i = 0; i < 12; ++i) in.state[i] = amp[i] * u(*rng);
  in.state[HL_Z] += 1.0f;
  in.setpoint[HL_SP_Z] = 1.0f;
  in.now_us = in.estimate_time_us = static_cast<uint32_t>(k) * 2000u;
  return in;
}

class FixedRuntime : public ::testing::TestWithParam<std::tuple<int, const char*>> {
 protected:
  GainsFile gains_ = LoadGains(kFixture);
  int bits() const { return std::get<0>(GetParam()); }
  const ControllerGains& controller() const { return FindController(gains_, std::get<1>(GetParam())); }
};

TEST_P(FixedRuntime, TracksTheFloatControllerAroundHover) {
  hl_config fc = BuildFloatConfig(gains_, controller());
  hl_state fs{};
  ASSERT_EQ(InitAndArm(&fs, fc), HL_OK);
  Fixed q{bits(), BuildFixedConfig(gains_, controller(), bits()).config};
  q.Init();
  std::mt19937 rng(7);
  double worst = 0, mean = 0;  // mean: of fixed - float, over every command
  for (int k = 0; k < 400; ++k) {
    const hl_input in = Hover(k, &rng);
    hl_output fo;
    hl_qoutput qo;
    hl_step(&fs, &fc, &in, &fo);
    q.Step(in, &qo);
    ASSERT_EQ(fo.flags, qo.flags) << k;
    for (int i = 0; i < 4; ++i) {
      worst = std::max(worst, std::fabs(double(fo.motor[i]) - q.Command(qo.motor[i])));
      mean += (q.Command(qo.motor[i]) - double(fo.motor[i])) / (400 * 4);
    }
  }
  // Q15: a few LSB of the signals through ~10 gains. Q31: float-level agreement,
  // except that tilt compensation (PD/PID) uses the Q15 cosine in both formats
  // (error < 6e-5), which dominates there.
  const bool tilt = controller().type == "pid_axes" && controller().tilt_compensation;
  EXPECT_LT(worst, bits() == 15 ? 2e-3 : (tilt ? 5e-4 : 1e-5)) << "largest command difference";
  // No systematic offset beyond 1.5 Q15 LSB (the mixer floors its products: -0.5 LSB on average;
  // measured on this fixture, Q15 LQR: +0.42 LSB, PID -0.17, PD +0.44).
  EXPECT_LT(std::fabs(mean), 1.5 / 32768) << "mean command difference";
}

TEST_P(FixedRuntime, NanAndStaleInputFailSafeWithoutTouchingState) {
  Fixed q{bits(), BuildFixedConfig(gains_, controller(), bits()).config};
  q.Init();
  std::mt19937 rng(3);
  hl_qoutput out;
  for (int k = 0; k < 20; ++k) q.Step(Hover(k, &rng), &out);
  hl_qstate before = q.state;
  before.failsafe = HL_FAILSAFE_RECOVERY_STEPS;  // everything but the failsafe count is kept
  hl_input bad = Hover(20, &rng);
  bad.state[HL_ROLL] = NAN;
  q.Step(bad, &out);
  EXPECT_EQ(out.flags & (HL_FLAG_FAILSAFE | HL_FLAG_INPUT_INVALID), HL_FLAG_FAILSAFE | HL_FLAG_INPUT_INVALID);
  EXPECT_EQ(std::memcmp(&before, &q.state, sizeof before), 0);
  bad = Hover(21, &rng);
  bad.estimate_time_us -= 30000;
  q.Step(bad, &out);
  EXPECT_TRUE(out.flags & HL_FLAG_INPUT_STALE);
  EXPECT_EQ(std::memcmp(&before, &q.state, sizeof before), 0);
  // Good input again: failsafe held, the state kept, for HL_FAILSAFE_RECOVERY_STEPS - 1 steps.
  for (int k = 1; k < HL_FAILSAFE_RECOVERY_STEPS; ++k) {
    q.Step(Hover(21 + k, &rng), &out);
    EXPECT_EQ(out.flags, HL_FLAG_FAILSAFE) << k;
    before.failsafe = static_cast<uint8_t>(HL_FAILSAFE_RECOVERY_STEPS - k);
    EXPECT_EQ(std::memcmp(&before, &q.state, sizeof before), 0) << k;
  }
  q.Step(Hover(21 + HL_FAILSAFE_RECOVERY_STEPS, &rng), &out);
  EXPECT_EQ(out.flags & HL_FLAG_FAILSAFE, 0u);
  EXPECT_EQ(q.state.failsafe, 0);
}

TEST_P(FixedRuntime, IntegratorsHoldWhileCollectiveSaturatesHigh) {
  Fixed q{bits(), BuildFixedConfig(gains_, controller(), bits()).config};
  q.Init();
  std::mt19937 rng(5);
  hl_qoutput out;
  for (int k = 0; k < 100; ++k) {
    hl_input in = Hover(k, &rng);
    in.setpoint[HL_SP_Z] = 4.0f;
    q.Step(in, &out);
    ASSERT_TRUE(out.flags & (HL_FLAG_LIMIT_THRUST_HIGH | HL_FLAG_OUTPUT_LIMIT)) << k;
  }
  // Find the integrator that belongs to z and check it did not wind up.
  if (q.config.kind == HL_CONTROLLER_STATE_FEEDBACK) {
    EXPECT_EQ(q.state.integrator[0], 0);
  } else {
    for (int a = 0; a < q.config.pid.axis_count; ++a)
      if (q.config.pid.axes[a].measured_index == HL_Z) EXPECT_EQ(q.state.integrator[a], 0) << a;
  }
}

TEST_P(FixedRuntime, RandomInputsIncludingNanInfDenormalsKeepCommandsInRange) {
  Fixed q{bits(), BuildFixedConfig(gains_, controller(), bits()).config};
  q.Init();
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<float> uniform(-3.0f, 3.0f);
  std::uniform_int_distribution<int> pick(0, 15);
  const float specials[] = {NAN, INFINITY, -INFINITY, 1e-40f, -1e-42f, 3e38f, -3e38f, 0.0f, -0.0f, 1e6f, 99.0f};
  const int32_t kmax = static_cast<int32_t>((1u << bits()) - 1u);
  int failsafes = 0;
  for (int n = 0; n < 100000; ++n) {
    hl_input in;
    for (float& s : in.state) s = pick(rng) < 12 ? uniform(rng) : specials[pick(rng) % 11];
    for (float& s : in.setpoint) s = pick(rng) < 14 ? uniform(rng) : specials[pick(rng) % 11];
    in.now_us = static_cast<uint32_t>(n) * 2000u;
    in.estimate_time_us = pick(rng) == 0 ? in.now_us - 100000u : in.now_us;
    hl_qoutput out;
    // Most steps have a bad entry: with the recovery count running, almost none would reach the
    // controller. Every step starts from a cleared failsafe (the count has its own tests), so
    // each one's arithmetic meets its random input.
    q.state.failsafe = 0;
    q.Step(in, &out);
    if (out.flags & HL_FLAG_FAILSAFE) ++failsafes;
    for (int i = 0; i < 4; ++i) {
      ASSERT_GE(out.motor[i], 0) << n;
      ASSERT_LE(out.motor[i], kmax) << n;
    }
  }
  EXPECT_GT(failsafes, 1000);
  EXPECT_LT(failsafes, 99000);
}


hl_input HoverAt(float roll, float yaw) {
  hl_input in{};
  in.state[HL_Z] = 1.0f;
  in.setpoint[HL_SP_Z] = 1.0f;
  in.state[HL_ROLL] = roll;
  in.state[HL_YAW] = yaw;
  return in;
}

// floor(coefficient * v / 2^frac), a share as the mixer computes it.
int64_t Share(int64_t coefficient, int64_t v, int frac) {
  return (coefficient * v) >> frac;
}

TEST(FixedMixer, WholeDemandThatFitsKeepsRollPitchEvenWhenRollPitchAloneDoesNot) {
  // Rotors 0 and 1 get opposite roll shares and yaw shares that cancel them, rotors 2 and 3 none:
  // roll alone spreads the rotors further apart than their limits allow, roll + yaw fits.
  const GainsFile gains = LoadGains(kFixture);
  hl_qconfig c = BuildFixedConfig(gains, FindController(gains, "pd"), 15).config;
  hl_qmixer_config& m = c.mixer;
  const int f = m.W_frac;
  const int32_t F = int32_t{1} << (f - 2);
  for (int i = 0; i < m.rotor_count; ++i) {
    m.rotor[i].collective_lo = 0;
    m.rotor[i].collective_hi = 32767;
    for (int32_t& w : m.rotor[i].W) w = 0;
  }
  // The demand with wide limits (nothing limited): realised = demanded.
  const hl_input in = HoverAt(-0.2f, -0.3f);
  hl_qinput q;
  hl_qinput_from_si(&in, &q);
  hl_qstate s;
  hl_qoutput wide;
  ASSERT_EQ(InitAndArm(&s, c), HL_OK);
  hl_q15_step(&s, &c, &q, &wide);
  ASSERT_EQ(wide.flags, 0u);
  const int32_t* v = wide.virtual_input;
  ASSERT_GT(v[1], 100);
  ASSERT_GT(v[3], 100);
  // Yaw cancels 90% of the roll share: the whole demand spreads the rotors by about a tenth of roll alone.
  const int32_t G = static_cast<int32_t>(std::lround(0.9 * F * v[1] / v[3]));
  ASSERT_LT(G, 32767);
  m.rotor[0].W[0] = F;
  m.rotor[0].W[2] = -G;
  m.rotor[1].W[0] = -F;
  m.rotor[1].W[2] = G;
  int64_t w[4], rp[4];
  for (int i = 0; i < 4; ++i) {
    rp[i] = Share(m.rotor[i].W[0], v[1], f);
    w[i] = rp[i] + Share(m.rotor[i].W[2], v[3], f);
  }
  const int64_t w_lo = *std::min_element(w, w + 4), w_hi = *std::max_element(w, w + 4);
  const int64_t rp_spread = *std::max_element(rp, rp + 4) - *std::min_element(rp, rp + 4);
  // Tight limits: every rotor exactly inside with the whole demand.
  for (int i = 0; i < m.rotor_count; ++i) {
    m.rotor[i].collective_lo = static_cast<int32_t>(v[0] + w_lo);
    m.rotor[i].collective_hi = static_cast<int32_t>(v[0] + w_hi);
  }
  ASSERT_GT(rp_spread, w_hi - w_lo) << "roll/pitch alone must not fit for this fixture to mean anything";
  hl_qoutput tight;
  ASSERT_EQ(InitAndArm(&s, c), HL_OK);
  hl_q15_step(&s, &c, &q, &tight);
  EXPECT_EQ(tight.flags, 0u) << "nothing scaled or clipped";
  for (int j = 0; j < 4; ++j) EXPECT_EQ(tight.virtual_input[j], v[j]) << j;
  for (int j = 0; j < 4; ++j) EXPECT_EQ(s.saturation_sign[j], 0) << j;

  // The limits one LSB higher: the whole demand still fits, for a collective one LSB higher. Only
  // the collective is clipped; roll, pitch and yaw are kept.
  for (int i = 0; i < m.rotor_count; ++i) {
    m.rotor[i].collective_lo += 1;
    m.rotor[i].collective_hi += 1;
  }
  ASSERT_EQ(InitAndArm(&s, c), HL_OK);
  hl_q15_step(&s, &c, &q, &tight);
  EXPECT_EQ(tight.flags, HL_FLAG_LIMIT_THRUST_LOW);
  EXPECT_EQ(tight.virtual_input[0], v[0] + 1);
  for (int j = 1; j < 4; ++j) EXPECT_EQ(tight.virtual_input[j], v[j]) << j;

  // One LSB less room than the whole demand needs: it no longer fits for any collective. Roll/pitch
  // (which alone does not fit either) is scaled first, as before.
  ASSERT_GE(w_hi - w_lo, 2);
  for (int i = 0; i < m.rotor_count; ++i) {
    m.rotor[i].collective_lo = static_cast<int32_t>(v[0] + w_lo);
    m.rotor[i].collective_hi = static_cast<int32_t>(v[0] + w_hi - 1);
  }
  ASSERT_EQ(InitAndArm(&s, c), HL_OK);
  hl_q15_step(&s, &c, &q, &tight);
  EXPECT_TRUE(tight.flags & HL_FLAG_LIMIT_ROLL_PITCH);
  EXPECT_LT(tight.virtual_input[1], v[1]);
}

TEST(FixedMixer, CurveCellTableGivesTheSearchedSegmentForEveryInput) {
  const GainsFile gains = LoadGains(kFixture);
  for (int bits : {15, 31}) {
    const hl_qconfig table = BuildFixedConfig(gains, FindController(gains, "lqr"), bits).config;
    ASSERT_EQ(table.mixer.curve_cells_usable, 1);
    hl_qconfig search = table;
    search.mixer.curve_cells_usable = 0;
    Fixed a{bits, table}, b{bits, search};
    a.Init();
    b.Init();
    std::mt19937 rng(11);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f);
    for (int n = 0; n < 20000; ++n) {
      hl_input in = Hover(n, &rng);
      in.setpoint[HL_SP_Z] += 3.0f * u(rng);  // the whole thrust range, limits included
      in.setpoint[HL_SP_ROLL] = 0.5f * u(rng);
      hl_qoutput oa, ob;
      a.Step(in, &oa);
      b.Step(in, &ob);
      ASSERT_EQ(std::memcmp(&oa, &ob, sizeof oa), 0) << bits << " " << n;
    }
  }
}

TEST(FixedMixer, CellTableHoldsTheByteOffsetOfEachCellsSegment) {
  const GainsFile gains = LoadGains(kFixture);
  const hl_qconfig c = BuildFixedConfig(gains, FindController(gains, "lqr"), 15).config;
  ASSERT_EQ(c.mixer.curve_cells_usable, 1);
  const int last = c.mixer.curve_points - 1;
  for (int i = 0; i < c.mixer.rotor_count; ++i) {
    const hl_qrotor& r = c.mixer.rotor[i];
    const int64_t x0 = r.curve[0].thrust, span = r.curve[last].thrust - x0;
    for (int cell = 0; cell < HL_QCURVE_CELLS && (static_cast<int64_t>(cell) << r.curve_cell_shift) <= span; ++cell) {
      const int64_t lowest = x0 + (static_cast<int64_t>(cell) << r.curve_cell_shift);
      int k = 0;  // x_k < lowest <= x_k+1, k = 0 at x_0 (linear scan)
      while (k + 1 < last && r.curve[k + 1].thrust < lowest) ++k;
      EXPECT_EQ(r.curve_cell[cell], k * static_cast<int>(sizeof(hl_qcurve_point))) << i << " " << cell;
    }
  }
  // A valid offset of the wrong segment is refused too.
  hl_qconfig bad = c;
  bad.mixer.rotor[0].curve_cell[0] = static_cast<uint8_t>(bad.mixer.rotor[0].curve_cell[0] + sizeof(hl_qcurve_point));
  hl_qstate s;
  EXPECT_EQ(hl_q15_init(&s, &bad), HL_ERR_CONFIG);
}

TEST(FixedMixer, InitRefusesACorruptedCellTableAndDeriveFallsBackToTheSearch) {
  const GainsFile gains = LoadGains(kFixture);
  hl_qconfig c = BuildFixedConfig(gains, FindController(gains, "lqr"), 15).config;
  hl_qstate s;
  ASSERT_EQ(hl_q15_init(&s, &c), HL_OK);
  hl_qconfig bad = c;
  bad.mixer.rotor[1].curve_cell[5] = static_cast<uint8_t>(bad.mixer.rotor[1].curve_cell[5] + 1);
  EXPECT_EQ(hl_q15_init(&s, &bad), HL_ERR_CONFIG);
  bad = c;
  bad.mixer.rotor[2].curve_cell_shift = static_cast<uint8_t>(bad.mixer.rotor[2].curve_cell_shift + 1);
  EXPECT_EQ(hl_q15_init(&s, &bad), HL_ERR_CONFIG);
  // Two interior knots one LSB apart share a cell: no table, the step searches.
  hl_qconfig close = c;
  for (int i = 0; i < close.mixer.rotor_count; ++i) close.mixer.rotor[i].curve[2].thrust = close.mixer.rotor[i].curve[1].thrust + 1;
  hl_qmixer_derive(&close.mixer);
  EXPECT_EQ(close.mixer.curve_cells_usable, 0);
  EXPECT_EQ(hl_q15_init(&s, &close), HL_OK);
  // A table forced on such a curve is refused.
  close.mixer.curve_cells_usable = 1;
  EXPECT_EQ(hl_q15_init(&s, &close), HL_ERR_CONFIG);
}

TEST(FixedGuarantees, HoldForTheFixtureAndFailWhereASaturationCanAct) {
  const GainsFile gains = LoadGains(kFixture);
  const uint32_t all = HL_QG_LQR_UNSATURATED | HL_QG_MIXER_W_UNSATURATED | HL_QG_THRUST_IN_CURVE | HL_QG_CURVE_IN_RANGE |
                       HL_QG_PID_TERMS_UNSATURATED | HL_QG_PID_INCREMENTS_SMALL | HL_QG_PREDICTOR_LAG_BOUNDED;
  for (int bits : {15, 31}) {
    // PID: the fixture's terms can leave 2^(B+1) - 1 for a full-scale error; gains a sixteenth as
    // large (fracs + 4) cannot. A gain of full scale with frac 0 can, and (Q15) an integral gain
    // whose frac asks for a left shift makes increments beyond 32 bits possible.
    hl_qconfig pid = BuildFixedConfig(gains, FindController(gains, "pid"), bits).config;
    EXPECT_EQ(hl_qconfig_guarantees(&pid), all & ~HL_QG_PID_TERMS_UNSATURATED) << bits;
    pid.pid.kp_frac = static_cast<int8_t>(pid.pid.kp_frac + 4);
    pid.pid.kd_frac = static_cast<int8_t>(pid.pid.kd_frac + 4);
    EXPECT_EQ(hl_qconfig_guarantees(&pid), all) << bits;
    hl_qconfig y = pid;
    y.pid.axes[1].kd = static_cast<int32_t>((1u << bits) - 1u);
    y.pid.kd_frac = 0;
    EXPECT_EQ(hl_qconfig_guarantees(&y), all & ~HL_QG_PID_TERMS_UNSATURATED) << bits;
    if (bits == 15) {
      y = pid;
      y.pid.ki_dt_frac = 15;
      EXPECT_EQ(hl_qconfig_guarantees(&y), all & ~HL_QG_PID_INCREMENTS_SMALL);
    }
    hl_qconfig c = BuildFixedConfig(gains, FindController(gains, "lqr"), bits).config;
    // The fixture's LQR can saturate v (its bound exceeds full scale); the mixer and curve bounds hold.
    EXPECT_EQ(hl_qconfig_guarantees(&c), all & ~HL_QG_LQR_UNSATURATED) << bits;
    // Gains a tenth as large (the rounding shifts then cannot leave the bound either way) hold it.
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      c.lqr.u_trim[j] /= 10;
      for (int32_t& k : c.lqr.K[j]) k /= 10;
      for (int32_t& k : c.lqr.Ki[j]) k /= 10;
    }
    EXPECT_EQ(hl_qconfig_guarantees(&c), all) << bits;
    hl_qconfig x = c;
    x.lqr.u_trim[1] = static_cast<int32_t>((1u << bits) - 1u);  // full scale plus the term bound exceeds it
    EXPECT_EQ(hl_qconfig_guarantees(&x) & HL_QG_LQR_UNSATURATED, 0u) << bits;
    x = c;
    // Beyond the curve (in 64 bits: twice a Q31 thrust overflows int32_t).
    x.mixer.rotor[0].collective_hi = static_cast<int32_t>(
        std::min<int64_t>(int64_t{x.mixer.rotor[0].curve[x.mixer.curve_points - 1].thrust} * 2, INT32_MAX));
    if (x.mixer.rotor[0].collective_hi > 0)
      EXPECT_EQ(hl_qconfig_guarantees(&x) & HL_QG_THRUST_IN_CURVE, 0u) << bits;
    x = c;
    // A first segment that starts at full scale with its rising slope: its far end lies beyond
    // full scale (multiplying a Q31 slope instead would overflow int32_t).
    ASSERT_GT(x.mixer.rotor[0].curve[0].slope, 0) << bits;
    x.mixer.rotor[0].curve[0].command = static_cast<int32_t>((1u << bits) - 1u);
    EXPECT_EQ(hl_qconfig_guarantees(&x) & HL_QG_CURVE_IN_RANGE, 0u) << bits;
    x = c;
    x.mixer.rotor[3].W[2] = static_cast<int32_t>((1u << bits) - 1u);
    x.mixer.W_frac = 0;
    EXPECT_EQ(hl_qconfig_guarantees(&x) & HL_QG_MIXER_W_UNSATURATED, 0u) << bits;
  }
}

TEST(FixedPid, IntegratorIncrementsAgreeAcrossTheLeftAndRightShiftPaths) {
  // The same integral gain as (ki_dt, frac 16) and as (ki_dt / 16, frac 12): Q15 increments
  // ki_dt * e exactly either way, by the 32-bit path (shift 0) and by the 64-bit one (left shift 4).
  const GainsFile gains = LoadGains(kFixture);
  Fixed right{15, BuildFixedConfig(gains, FindController(gains, "pid"), 15).config};
  Fixed left = right;
  bool any = false;
  for (int a = 0; a < right.config.pid.axis_count; ++a) {
    hl_qaxis_config& r = right.config.pid.axes[a];
    r.ki_dt = 16 * (a + 1) * 37;  // a multiple of 16, nonzero on every axis
    r.integrator_limit = 1 << 30;
    left.config.pid.axes[a].ki_dt = r.ki_dt / 16;
    left.config.pid.axes[a].integrator_limit = r.integrator_limit;
  }
  right.config.pid.ki_dt_frac = 16;
  left.config.pid.ki_dt_frac = 12;
  right.Init();
  left.Init();
  std::mt19937 rng(11);
  hl_qoutput a_out, b_out;
  for (int k = 0; k < 50; ++k) {
    const hl_input in = Hover(k, &rng);
    right.Step(in, &a_out);
    left.Step(in, &b_out);
    for (int a = 0; a < right.config.pid.axis_count; ++a) {
      ASSERT_EQ(right.state.integrator[a], left.state.integrator[a]) << k << " axis " << a;
      any = any || right.state.integrator[a] != 0;
    }
  }
  EXPECT_TRUE(any) << "the integrators must move for the comparison to mean anything";
}

TEST(FixedGuarantees, HeaderCarriesTheImageConstantsOfEveryController) {
  const GainsFile gains = LoadGains(kFixture);
  const std::string h = RenderCodegen(gains, Numeric::kQ15).at("hoverlab_gains.h");
  uint32_t common = ~0u;
  for (const ControllerGains& c : gains.controllers) {
    const hl_qconfig q = BuildFixedConfig(gains, c, 15).config;
    common &= hl_qconfig_guarantees(&q);
  }
  char line[64];
  std::snprintf(line, sizeof line, "#define HLG_Q_GUARANTEES 0x%xu\n", common);
  EXPECT_NE(h.find(line), std::string::npos) << line;
  const hl_qconfig lqr = BuildFixedConfig(gains, FindController(gains, "lqr"), 15).config;
  EXPECT_NE(h.find("#define HLG_Q_K_FRAC " + std::to_string(lqr.lqr.K_frac) + "\n"), std::string::npos);
  EXPECT_NE(h.find("#define HLG_INTEGRAL_COUNT " + std::to_string(lqr.lqr.integral_count) + "\n"), std::string::npos);
  EXPECT_NE(h.find("#define HLG_Q_CURVE_CELLS_USABLE 1\n"), std::string::npos);
  EXPECT_NE(h.find("#define HLG_Q_CURVE_CELL_SHIFT " + std::to_string(lqr.mixer.rotor[0].curve_cell_shift) + "\n"),
            std::string::npos);
  EXPECT_NE(h.find("#define HLG_Q_W_FRAC " + std::to_string(lqr.mixer.W_frac) + "\n"), std::string::npos);
}

// The rotor-thrust predictor in fixed point against the float core on 400 hover steps of the
// fixture's LQR with design-sized predictor gains (tests/codegen/predictor_fixture.h), shared lag
// (w) and per-rotor lags (dT): lag states, stored dv and the demand v, in LSB of their own Q_B
// signals. Bounds (Q15): dv is v - u_trim, so it inherits v's difference (a few LSB: the K, Ki and
// input roundings); a lag state adds its rounding deadband, the largest s with round(a s) = s,
// 0.5 / (1 - a) = 12.7 LSB at a = 0.9608, to the averaged dv difference. Q31: float's own rounding
// (24-bit mantissas) is the larger error, ~2^7 Q31 LSB of a full-scale signal, through the same
// sums. The figures the comments give were measured on this fixture.
struct PredictorBounds {
  double state_lsb, previous_lsb, demand_lsb;
};
class FixedPredictor : public ::testing::TestWithParam<std::tuple<int, bool>> {
 protected:
  int bits() const { return std::get<0>(GetParam()); }
  bool shared() const { return std::get<1>(GetParam()); }
  // The largest differences over 400 hover steps, and the largest |lag state| of the float core (LSB).
  struct Run {
    double state = 0, previous = 0, demand = 0, moved = 0;
  };
  Run Compare(const GainsFile& gains, const hl_qconfig& fixed_config) const {
    const ControllerGains& c = FindController(gains, "lqr");
    hl_config fc = BuildFloatConfig(gains, c);
    hl_state fs{};
    EXPECT_EQ(InitAndArm(&fs, fc), HL_OK);
    Fixed q{bits(), fixed_config};
    q.Init();
    const double full = std::ldexp(1.0, bits());
    const int lags = shared() ? 4 : gains.rotor_count;
    std::mt19937 rng(11);
    Run r;
    for (int k = 0; k < 400; ++k) {
      const hl_input in = Hover(k, &rng);
      hl_output fo;
      hl_qoutput qo;
      hl_step(&fs, &fc, &in, &fo);
      q.Step(in, &qo);
      EXPECT_EQ(fo.flags, qo.flags) << k;
      for (int t = 0; t < lags; ++t) {
        const double value = shared() ? fs.lagged_command[t] : fs.predicted_thrust[t];
        const double scale = shared() ? q.config.virtual_scale[t] : q.config.thrust_scale;
        r.state = std::max(r.state, std::fabs(q.state.lag_state[t] - value / scale * full));
        r.moved = std::max(r.moved, std::fabs(value / scale * full));
      }
      for (int j = 0; j < 4; ++j) {
        const double scale = q.config.virtual_scale[j];
        r.previous = std::max(r.previous, std::fabs(q.state.previous_command[j] - fs.previous_command[j] / scale * full));
        r.demand = std::max(r.demand, std::fabs(qo.virtual_input[j] - fo.virtual_input[j] / scale * full));
      }
    }
    return r;
  }
  // Q15: measured 2.2 / 2.6 LSB (lag state, per rotor / shared), 4.1 / 5.1 LSB (dv and v). Q31: the
  // inputs' own quantisation dominates (one Q31 LSB of the position input is 15 um, times K's z
  // column), InputBound: measured 1534 / 1135 LSB (lag state), 5965 / 5969 (dv), 5941 / 5954 (v).
  PredictorBounds Bounds(const hl_qconfig& q, const ControllerGains& c) const {
    if (bits() == 15) return {0.5 / (1 - 0.9607894391523232) + 2, 8.0, 8.0};
    const double input = InputBound(q, c);
    return {input, 2 * input, 2 * input};
  }
  // Largest over j of sum_i |K_ji| input_scale_i / virtual_scale_j: the change of v_j, in Q31 LSB of
  // v_j, from one Q31 LSB of every input (the float core's inputs are exact, the fixed core's are
  // rounded to that LSB).
  static double InputBound(const hl_qconfig& q, const ControllerGains& c) {
    const double scale[12] = {HL_QIN_POSITION_SCALE, HL_QIN_POSITION_SCALE, HL_QIN_POSITION_SCALE,
                              HL_QIN_VELOCITY_SCALE, HL_QIN_VELOCITY_SCALE, HL_QIN_VELOCITY_SCALE,
                              HL_QIN_ANGLE_SCALE,    HL_QIN_ANGLE_SCALE,    HL_QIN_ANGLE_SCALE,
                              HL_QIN_RATE_SCALE,     HL_QIN_RATE_SCALE,     HL_QIN_RATE_SCALE};
    double worst = 0;
    for (int j = 0; j < 4; ++j) {
      double sum = 0;
      for (int i = 0; i < 12; ++i) sum += std::fabs(c.K[j][i]) * scale[i] / q.virtual_scale[j];
      worst = std::max(worst, sum);
    }
    return worst;
  }
};

TEST_P(FixedPredictor, TracksTheFloatPredictorAroundHoverWithinStatedLsb) {
  const GainsFile gains = ParseGains("mem.json", hl_test::FixtureWithPredictor(shared()).dump());
  const FixedBuild b = BuildFixedConfig(gains, FindController(gains, "lqr"), bits());
  ASSERT_EQ(b.config.lqr.shared_lag, shared() ? 1 : 0);
  // The lag's saturation is provably inactive for a shared lag (a + (1 - a) = 1 exactly), not for
  // per-rotor lags, whose inputs sum |(1 - a) allocation_ij| over four virtual inputs.
  EXPECT_EQ((hl_qconfig_guarantees(&b.config) & HL_QG_PREDICTOR_LAG_BOUNDED) != 0, shared());
  const Run r = Compare(gains, b.config);
  std::printf("q%d %s: lag state %.2f LSB, dv %.2f LSB, v %.2f LSB, largest lag state %.0f LSB\n", bits(),
              shared() ? "shared" : "per rotor", r.state, r.previous, r.demand, r.moved);
  const PredictorBounds bound = Bounds(b.config, FindController(gains, "lqr"));
  EXPECT_LE(r.state, bound.state_lsb);
  EXPECT_LE(r.previous, bound.previous_lsb);
  EXPECT_LE(r.demand, bound.demand_lsb);
  // The predictor moved well beyond the bounds: a core that ignored it would not pass.
  EXPECT_GT(r.moved, 4 * bound.state_lsb);
}

// Negative control: the same comparison with a decay 1/64 too small in the fixed config (a =
// 0.945 instead of 0.961) breaks the lag-state bound, so the bound is tight enough to catch a
// predictor with a wrong lag.
TEST_P(FixedPredictor, AWrongDecayBreaksTheBound) {
  const GainsFile gains = ParseGains("mem.json", hl_test::FixtureWithPredictor(shared()).dump());
  FixedBuild b = BuildFixedConfig(gains, FindController(gains, "lqr"), bits());
  hl_qlqr_config& l = b.config.lqr;
  const int lags = shared() ? 4 : gains.rotor_count;
  for (int t = 0; t < lags; ++t) l.lag_decay[t] -= static_cast<int32_t>(std::ldexp(1.0, l.lag_frac - 6));
  const Run r = Compare(gains, b.config);
  EXPECT_GT(r.state, Bounds(b.config, FindController(gains, "lqr")).state_lsb);
}

// Bad predictor configs are refused by hl_q*_init, like the rest of the config.
TEST_P(FixedPredictor, InitRefusesABrokenPredictor) {
  const GainsFile gains = ParseGains("mem.json", hl_test::FixtureWithPredictor(shared()).dump());
  const hl_qconfig good = BuildFixedConfig(gains, FindController(gains, "lqr"), bits()).config;
  auto init = [&](const hl_qconfig& c) {
    hl_qstate s{};
    return bits() == 15 ? hl_q15_init(&s, &c) : hl_q31_init(&s, &c);
  };
  ASSERT_EQ(init(good), HL_OK);
  std::vector<std::function<void(hl_qlqr_config&)>> breaks = {
      [](hl_qlqr_config& l) { l.predictor = 2; },
      [](hl_qlqr_config& l) { l.lag_decay[0] = -1; },
      [](hl_qlqr_config& l) { l.lag_frac = 100; },
      [](hl_qlqr_config& l) { l.K_lag[1][7] = 5; },          // a lag state no rotor has
      [](hl_qlqr_config& l) { l.previous_command = 0; },     // K_previous nonzero but unread
      [](hl_qlqr_config& l) { l.predictor = 0; },            // tables nonzero but unread
      [&](hl_qlqr_config& l) { l.K_lag[0][0] = bits() == 15 ? 32768 : INT32_MIN; },  // beyond +-(2^B - 1)
  };
  if (!shared()) breaks.push_back([](hl_qlqr_config& l) { l.shared_lag = 1; });  // the decays differ
  if (shared()) breaks.push_back([](hl_qlqr_config& l) { l.lag_decay[3] += 1; });  // one decay for every w
  if (shared()) breaks.push_back([](hl_qlqr_config& l) { l.lag_input[1][2] = 1; });  // off the diagonal
  for (size_t n = 0; n < breaks.size(); ++n) {
    hl_qconfig bad = good;
    breaks[n](bad.lqr);
    EXPECT_EQ(init(bad), HL_ERR_CONFIG) << n;
  }
}

INSTANTIATE_TEST_SUITE_P(Lags, FixedPredictor, ::testing::Combine(::testing::Values(15, 31), ::testing::Bool()),
                         [](const auto& info) {
                           return std::string("q") + std::to_string(std::get<0>(info.param)) +
                                  (std::get<1>(info.param) ? "_shared" : "_per_rotor");
                         });

INSTANTIATE_TEST_SUITE_P(Controllers, FixedRuntime,
                         ::testing::Combine(::testing::Values(15, 31), ::testing::Values("lqr", "pid", "pd")),
                         [](const auto& info) {
                           return std::string("q") + std::to_string(std::get<0>(info.param)) + "_" +
                                  std::get<1>(info.param);
                         });

}  // namespace
