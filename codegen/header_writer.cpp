#include "codegen/header_writer.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "codegen/c_text.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/output_paths.h"

namespace hoverlab::codegen {

namespace {

std::string FloatLiteral(float x) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.9g", static_cast<double>(x));
  std::string s = buffer;
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s + "f";
}

// Positional aggregate initialiser, one leaf per value, with the field
// names as comments (C99 designated initialisers are not C++17).
class Init {
 public:
  void Open(const char* field) { Item(std::string("{ /* ") + field + " */"); ++depth_; first_ = true; }
  void Close() {
    --depth_;
    out_ << "\n" << Indent() << "}";
    first_ = false;
  }
  void Float(const char* field, float x) { Item(FloatLiteral(x) + " /* " + field + " */"); }
  void Int(const char* field, long long x) { Item(std::to_string(x) + " /* " + field + " */"); }
  void Raw(const char* field, const std::string& text) { Item(text + " /* " + field + " */"); }
  template <typename T, size_t N>
  void Floats(const char* field, const T (&a)[N]) {
    Item(std::string("{"));
    for (size_t i = 0; i < N; ++i) out_ << (i ? ", " : " ") << FloatLiteral(a[i]);
    out_ << " } /* " << field << " */";
  }
  template <typename T, size_t N>
  void Ints(const char* field, const T (&a)[N]) {
    Item(std::string("{"));
    for (size_t i = 0; i < N; ++i) out_ << (i ? ", " : " ") << static_cast<long long>(a[i]);
    out_ << " } /* " << field << " */";
  }
  template <typename T, size_t R, size_t C>
  void FloatRows(const char* field, const T (&a)[R][C]) {
    Open(field);
    for (size_t r = 0; r < R; ++r) Floats("row", a[r]);
    Close();
  }
  template <typename T, size_t R, size_t C>
  void IntRows(const char* field, const T (&a)[R][C]) {
    Open(field);
    for (size_t r = 0; r < R; ++r) Ints("row", a[r]);
    Close();
  }
  std::string str() const { return out_.str(); }

 private:
  void Item(const std::string& text) {
    if (!first_) out_ << ",";
    out_ << "\n" << Indent() << text;
    first_ = false;
  }
  std::string Indent() const { return std::string(2 * static_cast<size_t>(depth_), ' '); }
  std::ostringstream out_;
  int depth_ = 1;
  bool first_ = true;
};

const char* KindName(hl_controller_kind k) {
  return k == HL_CONTROLLER_PID_AXES ? "HL_CONTROLLER_PID_AXES" : "HL_CONTROLLER_STATE_FEEDBACK";
}

std::string RenderFloat(const hl_config& c) {
  Init in;
  in.Float("loop_rate_hz", c.loop_rate_hz);
  in.Float("dt_s", c.dt_s);
  in.Float("hover_thrust_n", c.hover_thrust_n);
  in.Int("stale_timeout_us", c.stale_timeout_us);
  in.Float("max_abs_angle_rad", c.max_abs_angle_rad);
  in.Float("failsafe_command", c.failsafe_command);
  in.Float("disarmed_command", c.disarmed_command);
  in.Raw("kind", KindName(c.kind));
  in.Open("pid");
  in.Int("axis_count", c.pid.axis_count);
  in.Int("tilt_compensation", c.pid.tilt_compensation);
  in.Float("tilt_cos_min", c.pid.tilt_cos_min);
  in.Open("axes");
  for (const hl_axis_config& a : c.pid.axes) {
    in.Open("axis");
    in.Float("kp", a.kp);
    in.Float("ki", a.ki);
    in.Float("kd", a.kd);
    in.Float("derivative_alpha", a.derivative_alpha);
    in.Float("integrator_limit", a.integrator_limit);
    in.Float("output_limit", a.output_limit);
    in.Int("measured_index", a.measured_index);
    in.Int("rate_index", a.rate_index);
    in.Int("setpoint_index", a.setpoint_index);
    in.Int("output_index", a.output_index);
    in.Close();
  }
  in.Close();
  in.Close();
  in.Open("lqr");
  in.Floats("u_trim", c.lqr.u_trim);
  in.FloatRows("K", c.lqr.K);
  in.Int("integral_count", c.lqr.integral_count);
  in.Ints("integral_state_index", c.lqr.integral_state_index);
  in.FloatRows("Ki", c.lqr.Ki);
  in.Floats("integrator_limit", c.lqr.integrator_limit);
  in.Int("predictor", c.lqr.predictor);
  in.Int("previous_command", c.lqr.previous_command);
  in.Int("shared_lag", c.lqr.shared_lag);
  in.Floats("lag_decay", c.lqr.lag_decay);
  in.FloatRows("K_thrust", c.lqr.K_thrust);
  in.FloatRows("K_previous", c.lqr.K_previous);
  in.FloatRows("K_lagged", c.lqr.K_lagged);
  in.Close();
  in.Open("mixer");
  const hl_mixer_config& m = c.mixer;
  in.Open("rotor");
  for (const hl_rotor_plan& r : m.rotor) {
    in.Open("plan");
    in.Float("thrust_gain", r.thrust_gain);
    in.Floats("share", r.share);
    in.Float("thrust_lo", r.thrust_lo);
    in.Float("thrust_hi", r.thrust_hi);
    in.Float("cell_origin", r.cell_origin);
    in.Float("cell_scale", r.cell_scale);
    in.Close();
  }
  in.Close();
  in.Open("curve_knot");
  for (const auto& rotor : m.curve_knot) {
    in.Open("rotor");
    for (const hl_curve_knot& k : rotor) {
      in.Open("k");
      in.Float("thrust_n", k.thrust_n);
      in.Float("command", k.command);
      in.Float("slope", k.slope);
      in.Close();
    }
    in.Close();
  }
  in.Close();
  in.IntRows("curve_cell_segment", m.curve_cell_segment);
  in.Int("rotor_count", m.rotor_count);
  in.Int("curve_points", m.curve_points);
  in.FloatRows("allocation", m.allocation);
  in.Floats("thrust_min_n", m.thrust_min_n);
  in.Floats("thrust_max_n", m.thrust_max_n);
  in.FloatRows("curve_thrust_n", m.curve_thrust_n);
  in.FloatRows("curve_command", m.curve_command);
  in.Floats("collective_inverse", m.collective_inverse);
  in.Floats("collective_lo", m.collective_lo);
  in.Floats("collective_hi", m.collective_hi);
  in.FloatRows("curve_slope", m.curve_slope);
  in.Floats("curve_lo", m.curve_lo);
  in.Floats("curve_hi", m.curve_hi);
  in.Int("curve_cells_usable", m.curve_cells_usable);
  in.Close();
  return in.str();
}

std::string RenderFixed(const hl_qconfig& c) {
  Init in;
  in.Int("word_bits", c.word_bits);
  in.Int("stale_timeout_us", c.stale_timeout_us);
  in.Int("failsafe_command", c.failsafe_command);
  in.Int("disarmed_command", c.disarmed_command);
  in.Raw("kind", KindName(c.kind));
  in.Ints("error_shift", c.error_shift);
  in.Int("hover_thrust", c.hover_thrust);
  in.Open("lqr");
  const hl_qlqr_config& l = c.lqr;
  in.Ints("u_trim", l.u_trim);
  in.IntRows("K", l.K);
  in.Int("K_frac", l.K_frac);
  in.Int("integral_count", l.integral_count);
  in.Ints("integral_state_index", l.integral_state_index);
  in.IntRows("Ki", l.Ki);
  in.Int("Ki_frac", l.Ki_frac);
  in.Ints("integral_gain", l.integral_gain);
  in.Int("integral_gain_frac", l.integral_gain_frac);
  in.Ints("integrator_limit", l.integrator_limit);
  in.Int("predictor", l.predictor);
  in.Int("previous_command", l.previous_command);
  in.Int("shared_lag", l.shared_lag);
  in.Int("K_lag_frac", l.K_lag_frac);
  in.Int("K_previous_frac", l.K_previous_frac);
  in.Int("lag_frac", l.lag_frac);
  in.IntRows("K_lag", l.K_lag);
  in.IntRows("K_previous", l.K_previous);
  in.Ints("lag_decay", l.lag_decay);
  in.IntRows("lag_input", l.lag_input);
  in.Close();
  in.Open("pid");
  in.Int("axis_count", c.pid.axis_count);
  in.Int("tilt_compensation", c.pid.tilt_compensation);
  in.Int("tilt_cos_min", c.pid.tilt_cos_min);
  in.Int("kp_frac", c.pid.kp_frac);
  in.Int("ki_dt_frac", c.pid.ki_dt_frac);
  in.Int("kd_frac", c.pid.kd_frac);
  in.Open("axes");
  for (const hl_qaxis_config& a : c.pid.axes) {
    in.Open("axis");
    in.Int("kp", a.kp);
    in.Int("ki_dt", a.ki_dt);
    in.Int("kd", a.kd);
    in.Int("derivative_alpha", a.derivative_alpha);
    in.Int("integrator_limit", a.integrator_limit);
    in.Int("output_limit", a.output_limit);
    in.Int("measured_index", a.measured_index);
    in.Int("rate_index", a.rate_index);
    in.Int("setpoint_index", a.setpoint_index);
    in.Int("output_index", a.output_index);
    in.Close();
  }
  in.Close();
  in.Close();
  in.Open("mixer");
  const hl_qmixer_config& m = c.mixer;
  in.Int("rotor_count", m.rotor_count);
  in.Int("curve_points", m.curve_points);
  in.Int("curve_cells_usable", m.curve_cells_usable);
  in.Int("W_frac", m.W_frac);
  in.Int("to_thrust_frac", m.to_thrust_frac);
  in.Int("curve_slope_frac", m.curve_slope_frac);
  in.Open("rotor");
  for (const hl_qrotor& r : m.rotor) {
    in.Open("rotor[i]");
    in.Ints("W", r.W);
    in.Int("collective_lo", r.collective_lo);
    in.Int("collective_hi", r.collective_hi);
    in.Int("to_thrust", r.to_thrust);
    in.Int("curve_cell_shift", r.curve_cell_shift);
    in.Ints("curve_cell", r.curve_cell);
    in.Open("curve: thrust, command, slope, reserved");
    for (const hl_qcurve_point& p : r.curve) {
      const int32_t point[4] = {p.thrust, p.command, p.slope, p.reserved};
      in.Ints("point", point);
    }
    in.Close();
    in.Close();
  }
  in.Close();
  in.Close();
  in.Floats("error_scale", c.error_scale);
  in.Floats("virtual_scale", c.virtual_scale);
  in.Floats("integral_scale", c.integral_scale);
  in.Float("thrust_scale", c.thrust_scale);
  return in.str();
}

std::string Upper(std::string s) {
  for (char& ch : s)
    if (ch >= 'a' && ch <= 'z') ch = static_cast<char>(ch - 'a' + 'A');
  return s;
}

std::string Hex(unsigned x) {
  char buffer[16];
  std::snprintf(buffer, sizeof buffer, "0x%03xu", x);
  return buffer;
}

std::string G(double x) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.17g", x);
  return buffer;
}

// The HLG_Q_* block (firmware/core_dimensions.h): what every fixed-point controller of the header
// shares, as constants an image is specialised on (its hl_q*_init refuses a config that differs).
std::string FixedSpecialisation(const GainsFile& g, const std::vector<FixedBuild>& builds) {
  std::ostringstream h;
  uint32_t guarantees = HL_QG_LQR_UNSATURATED | HL_QG_MIXER_W_UNSATURATED | HL_QG_THRUST_IN_CURVE | HL_QG_CURVE_IN_RANGE |
                        HL_QG_PID_TERMS_UNSATURATED | HL_QG_PID_INCREMENTS_SMALL | HL_QG_PREDICTOR_LAG_BOUNDED;
  for (const FixedBuild& b : builds) guarantees &= hl_qconfig_guarantees(&b.config);
  // A value every build (or every state-feedback build) has, else -1 (the image reads the config).
  auto common = [&](auto field, bool state_feedback_only) {
    int value = -1;
    bool first = true;
    for (size_t n = 0; n < builds.size(); ++n) {
      if (state_feedback_only && g.controllers[n].type != "state_feedback") continue;
      const int x = field(builds[n].config);
      if (first) value = x;
      else if (x != value) return -1;
      first = false;
    }
    return value;
  };
  const int w_frac = common([](const hl_qconfig& c) { return int{c.mixer.W_frac}; }, false);
  const int to_thrust_frac = common([](const hl_qconfig& c) { return int{c.mixer.to_thrust_frac}; }, false);
  const int slope_frac = common([](const hl_qconfig& c) { return int{c.mixer.curve_slope_frac}; }, false);
  const int k_frac = common([](const hl_qconfig& c) { return int{c.lqr.K_frac}; }, true);
  const int ki_frac = common([](const hl_qconfig& c) { return int{c.lqr.Ki_frac}; }, true);
  const int gain_frac = common([](const hl_qconfig& c) { return int{c.lqr.integral_gain_frac}; }, true);
  const int lag_gain_frac = common([](const hl_qconfig& c) { return int{c.lqr.K_lag_frac}; }, true);
  const int previous_frac = common([](const hl_qconfig& c) { return int{c.lqr.K_previous_frac}; }, true);
  const int lag_frac = common([](const hl_qconfig& c) { return int{c.lqr.lag_frac}; }, true);
  // The rotors' cell shift when every rotor has the same one (only read with the cell table).
  const int cell_shift = common(
      [](const hl_qconfig& c) {
        int shift = c.mixer.rotor_count > 0 ? int{c.mixer.rotor[0].curve_cell_shift} : -1;
        for (int i = 1; i < c.mixer.rotor_count; ++i)
          if (c.mixer.rotor[i].curve_cell_shift != shift) shift = -1;
        return shift;
      },
      false);
  h << "/* Fixed-point specialisation (firmware/core_dimensions.h): HL_QG_* bounds every controller below\n"
       " * satisfies (hl_qconfig_guarantees), so the image leaves out the saturations they make inactive;\n"
       " * fracs common to every (state-feedback) controller, -1 where they differ (the integral states: HLG_INTEGRAL_*). */\n";
  char hex[16];
  std::snprintf(hex, sizeof hex, "0x%xu", guarantees);
  h << "#define HLG_Q_GUARANTEES " << hex << "\n";
  h << "#define HLG_Q_CURVE_CELLS_USABLE " << (builds.empty() ? 0 : int{builds.front().config.mixer.curve_cells_usable})
    << "\n";
  h << "#define HLG_Q_CURVE_CELL_SHIFT " << cell_shift << "\n";
  h << "#define HLG_Q_W_FRAC " << w_frac << "\n";
  h << "#define HLG_Q_TO_THRUST_FRAC " << to_thrust_frac << "\n";
  h << "#define HLG_Q_CURVE_SLOPE_FRAC " << slope_frac << "\n";
  h << "#define HLG_Q_K_FRAC " << k_frac << "\n";
  h << "#define HLG_Q_KI_FRAC " << ki_frac << "\n";
  h << "#define HLG_Q_INTEGRAL_GAIN_FRAC " << gain_frac << "\n";
  h << "#define HLG_Q_K_LAG_FRAC " << lag_gain_frac << "\n";
  h << "#define HLG_Q_K_PREVIOUS_FRAC " << previous_frac << "\n";
  h << "#define HLG_Q_LAG_FRAC " << lag_frac << "\n";
  return h.str();
}

// Every controller of the gains file built for one numeric: float configs or fixed builds (the
// other vector empty), and each one's gain structure, in the order of g.controllers.
struct ControllerBuilds {
  bool fixed = false;
  std::vector<hl_config> float_configs;
  std::vector<FixedBuild> fixed_builds;
  std::vector<GainStructure> structures;
};

ControllerBuilds BuildControllers(const GainsFile& g, bool fixed, int bits, const CodegenOptions& options) {
  ControllerBuilds b;
  b.fixed = fixed;
  for (const ControllerGains& c : g.controllers) {
    if (!fixed) {
      b.float_configs.push_back(BuildFloatConfig(g, c, options));
      b.structures.push_back(FloatGainStructure(g, c, b.float_configs.back(), options));
    } else {
      b.fixed_builds.push_back(BuildFixedConfig(g, c, bits, options));
      b.structures.push_back(b.fixed_builds.back().structure);
    }
  }
  return b;
}

// The header's provenance comment, include, static-assert macro, dimensions, controller list and
// the dimension checks against the firmware's capacities.
void RenderPreamble(const GainsFile& g, Numeric numeric, std::ostringstream& h) {
  const bool fixed = numeric != Numeric::kFloat;
  const int bits = numeric == Numeric::kQ31 ? 31 : 15;
  h << "/* Generated by hoverlab " << Version() << " codegen --numeric " << NumericName(numeric)
    << ". Do not edit; re-run the pipeline.\n"
    << " * gains.json sha256: " << g.sha256 << "\n"
    << " * airframe_sha256: " << EscapeForC(g.airframe_sha256) << "\n"
    << " * airframe: " << EscapeForC(g.airframe_name) << " (" << EscapeForC(g.airframe_file)
    << "), gains written by hoverlab " << EscapeForC(g.hoverlab_version) << "\n"
    << " * Units: SI (docs/gains-format.md). Structs: firmware/hl_controller" << (fixed ? "_fixed" : "") << ".h.\n";
  if (!g.skipped_controllers.empty()) {
    h << " * Not generated (types the firmware does not run):";
    for (const auto& s : g.skipped_controllers) h << " " << EscapeForC(s);
    h << "\n";
  }
  h << " */\n#ifndef HOVERLAB_GENERATED_GAINS_H_\n#define HOVERLAB_GENERATED_GAINS_H_\n\n";
  h << (fixed ? "#include \"firmware/hl_controller_fixed.h\"\n\n" : "#include \"firmware/hl_controller.h\"\n\n");
  h << "#if defined(__cplusplus)\n#define HLG_STATIC_ASSERT(c, m) static_assert(c, #m)\n"
       "#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L\n"
       "#define HLG_STATIC_ASSERT(c, m) _Static_assert(c, #m)\n#else\n"
       "#define HLG_STATIC_ASSERT(c, m) typedef char hlg_static_assert_##m[(c) ? 1 : -1]\n#endif\n\n";
  h << "#define HLG_NUMERIC_" << Upper(NumericName(numeric)) << " 1\n";
  h << "#define HLG_WORD_BITS " << (fixed ? bits : 32) << "\n";
  h << "#define HLG_LOOP_RATE_HZ " << G(g.loop_rate_hz) << "\n";
  h << "#define HLG_NUM_STATES 12\n#define HLG_NUM_VIRTUAL 4\n";
  h << "#define HLG_ROTOR_COUNT " << g.rotor_count << "\n";
  h << "#define HLG_CURVE_POINTS " << g.curve_thrust_n[0].size() << "\n";
  h << "#define HLG_CONTROLLER_COUNT " << g.controllers.size() << "\n";
  h << "/* X-macro over the generated controllers: X(name) for hlg_<name>_config. */\n";
  h << "#define HLG_CONTROLLER_LIST(X)";
  for (const ControllerGains& c : g.controllers) h << " X(" << c.name << ")";
  h << "\n";
  h << "HLG_STATIC_ASSERT(HLG_ROTOR_COUNT <= HL_MAX_ROTORS, rotor_count);\n";
  h << "HLG_STATIC_ASSERT(HLG_CURVE_POINTS <= HL_MAX_CURVE_POINTS, curve_points);\n";
  h << "HLG_STATIC_ASSERT(HLG_NUM_STATES == HL_NUM_STATES, num_states);\n";
  h << "HLG_STATIC_ASSERT(HLG_NUM_VIRTUAL == HL_NUM_VIRTUAL, num_virtual);\n\n";
}

// The union of the state-feedback controllers' structures: K, Ki, integral-state, lag and
// previous-command masks, and the predictor mode (one mode for all of them, or -1).
GainStructure UnionStructure(const GainsFile& g, const std::vector<GainStructure>& structures) {
  GainStructure all;
  for (size_t n = 0; n < structures.size(); ++n) {
    if (g.controllers[n].type != "state_feedback") continue;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      all.k_nonzero[j] = static_cast<uint16_t>(all.k_nonzero[j] | structures[n].k_nonzero[j]);
      all.ki_nonzero[j] = static_cast<uint8_t>(all.ki_nonzero[j] | structures[n].ki_nonzero[j]);
    }
    all.integral_states = static_cast<uint16_t>(all.integral_states | structures[n].integral_states);
  }
  int mode = 0;
  bool first = true;
  for (size_t n = 0; n < structures.size(); ++n) {
    if (g.controllers[n].type != "state_feedback") continue;
    const int m = structures[n].predictor_mode;
    mode = first ? m : (m == mode ? mode : -1);
    first = false;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      all.lag_nonzero[j] = static_cast<uint8_t>(all.lag_nonzero[j] | structures[n].lag_nonzero[j]);
      all.previous_nonzero[j] = static_cast<uint8_t>(all.previous_nonzero[j] | structures[n].previous_nonzero[j]);
    }
  }
  all.predictor_mode = mode;
  return all;
}

// The structure constants the Cortex-M core is specialised on (firmware/core_dimensions.h): the
// masks of `all`, the u_trim entries that are 0 in every state-feedback controller, the predictor's
// mode and previous_command when every predictor agrees (-1: the config's).
void RenderStructureConstants(const GainsFile& g, const ControllerBuilds& b, const GainStructure& all,
                              std::ostringstream& h) {
  h << "/* Structure the Cortex-M core is specialised on (firmware/core_dimensions.h), the union over the\n"
       " * state-feedback controllers below: bit i of HLG_K_NONZERO_j is set when some K[j][i] is not 0\n"
       " * (bit m of HLG_KI_NONZERO_j: Ki[j][m]); HLG_INTEGRAL_STATES has the bit of every integral state.\n"
       " * The image skips the zero entries (exact: they are stored as 0) and hl_init refuses a config\n"
       " * with a nonzero entry outside these masks. Entries set to 0 by codegen: see sparsity.json. */\n";
  unsigned u_trim_nonzero = 0;
  int previous_command = -2;  // -2: no predictor yet
  for (size_t n = 0; n < g.controllers.size(); ++n) {
    if (g.controllers[n].type != "state_feedback") continue;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      const float trim = b.fixed ? 0.0f : b.float_configs[n].lqr.u_trim[j];
      const bool nonzero = b.fixed ? b.fixed_builds[n].config.lqr.u_trim[j] != 0 : (trim > 0.0f || trim < 0.0f);
      if (nonzero) u_trim_nonzero |= 1u << j;
    }
    if (!g.controllers[n].predictor) continue;
    const int p = g.controllers[n].previous_command ? 1 : 0;
    previous_command = previous_command == -2 ? p : (previous_command == p ? p : -1);
  }
  if (previous_command == -2) previous_command = -1;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) h << "#define HLG_K_NONZERO_" << j << " " << Hex(all.k_nonzero[j]) << "\n";
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) h << "#define HLG_KI_NONZERO_" << j << " " << Hex(all.ki_nonzero[j]) << "\n";
  h << "#define HLG_INTEGRAL_STATES " << Hex(all.integral_states) << "\n";
  h << "/* Bit j: u_trim[j] is not 0 in some state-feedback controller (the others are 0: constants in the image). */\n";
  h << "#define HLG_U_TRIM_NONZERO " << Hex(u_trim_nonzero) << "\n";
  h << "/* Rotor-thrust predictor: 0 none, 1 per rotor (K_thrust on dT), 2 shared lag (K_lagged on the four\n"
       " * lagged virtual inputs w), -1 mixed; bit l of HLG_KL_NONZERO_j: lag-state gain [j][l] not 0, bit m of\n"
       " * HLG_KP_NONZERO_j: K_previous[j][m] not 0. */\n";
  h << "#define HLG_PREDICTOR_MODE " << all.predictor_mode << "\n";
  h << "/* previous_command of every predictor (1: K_previous on dv), -1: they differ or there is none. */\n";
  h << "#define HLG_PREDICTOR_PREVIOUS_COMMAND " << previous_command << "\n";
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) h << "#define HLG_KL_NONZERO_" << j << " " << Hex(all.lag_nonzero[j]) << "\n";
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) h << "#define HLG_KP_NONZERO_" << j << " " << Hex(all.previous_nonzero[j]) << "\n";
}

// The integral states as constants, when every state-feedback controller has the same ones.
void RenderIntegralConstants(const GainsFile& g, const ControllerBuilds& b, std::ostringstream& h) {
  std::vector<std::vector<int>> lists;
  for (size_t n = 0; n < g.controllers.size(); ++n) {
    if (g.controllers[n].type != "state_feedback") continue;
    const int count = b.fixed ? b.fixed_builds[n].config.lqr.integral_count : b.float_configs[n].lqr.integral_count;
    const uint8_t* index =
        b.fixed ? b.fixed_builds[n].config.lqr.integral_state_index : b.float_configs[n].lqr.integral_state_index;
    lists.emplace_back(index, index + count);
  }
  const bool same = !lists.empty() && std::all_of(lists.begin(), lists.end(), [&](const std::vector<int>& l) {
    return l == lists.front();
  });
  if (!same) return;
  const std::vector<int>& order = lists.front();
  h << "/* Integral states (every state-feedback controller above): constants in the image. */\n";
  h << "#define HLG_INTEGRAL_COUNT " << order.size() << "\n";
  h << "#define HLG_INTEGRAL_ORDER {";
  for (size_t m = 0; m < HL_MAX_INTEGRAL; ++m) h << (m ? ", " : " ") << (m < order.size() ? order[m] : 0);
  h << " }\n";
}

// The PID axes {measured, rate, setpoint, output} as constants, when every PID controller has the
// same ones.
void RenderPidAxisConstants(const GainsFile& g, const ControllerBuilds& b, std::ostringstream& h) {
  std::vector<std::vector<int>> axes;
  for (size_t n = 0; n < g.controllers.size(); ++n) {
    if (g.controllers[n].type != "pid_axes") continue;
    std::vector<int> list;
    const int count = b.fixed ? b.fixed_builds[n].config.pid.axis_count : b.float_configs[n].pid.axis_count;
    for (int a = 0; a < count; ++a) {
      if (b.fixed) {
        const hl_qaxis_config& x = b.fixed_builds[n].config.pid.axes[a];
        list.insert(list.end(), {x.measured_index, x.rate_index, x.setpoint_index, x.output_index});
      } else {
        const hl_axis_config& x = b.float_configs[n].pid.axes[a];
        list.insert(list.end(), {x.measured_index, x.rate_index, x.setpoint_index, x.output_index});
      }
    }
    axes.push_back(list);
  }
  const bool same = !axes.empty() && std::all_of(axes.begin(), axes.end(), [&](const std::vector<int>& l) {
    return l == axes.front();
  });
  if (!same) return;
  const std::vector<int>& list = axes.front();
  h << "/* PID axes {measured, rate, setpoint, output} (every PID controller above): constants in the image. */\n";
  h << "#define HLG_PID_AXIS_COUNT " << list.size() / 4 << "\n";
  h << "#define HLG_PID_AXES {";
  for (size_t a = 0; a < HL_MAX_PID_AXES; ++a) {
    h << (a ? ", {" : " {");
    for (size_t k = 0; k < 4; ++k) h << (k ? ", " : "") << (4 * a + k < list.size() ? list[4 * a + k] : 0);
    h << "}";
  }
  h << " }\n";
}

// The constants of one numeric: float, the segment lookup (the mixer, and so the curve table, is
// the vehicle's: the same in every controller); fixed point, the working-error shifts (from the
// declared signal ranges only: the same for every controller) and FixedSpecialisation.
void RenderNumericConstants(const GainsFile& g, const ControllerBuilds& b, std::ostringstream& h) {
  if (!b.fixed) {
    const int usable = b.float_configs.empty() ? 0 : b.float_configs.front().mixer.curve_cells_usable;
    h << "/* Thrust-curve segment lookup: 1 = the uniform cell table (hl_mixer_config.curve_cell_*), 0 = search. */\n";
    h << "#define HLG_CURVE_CELLS_USABLE " << usable << "\n";
    return;
  }
  h << "/* Working-error shifts (hl_qconfig.error_shift, the same for every controller): constants in the image. */\n";
  h << "#define HLG_ERROR_SHIFTS {";
  for (int i = 0; i < HL_NUM_STATES; ++i) {
    const int shift = b.fixed_builds.empty() ? 0 : b.fixed_builds.front().config.error_shift[i];
    h << (i ? ", " : " ") << shift;
  }
  h << " }\n";
  h << FixedSpecialisation(g, b.fixed_builds);
}

// sparsity.json without its controllers: provenance, the structural-zero rule, the declared signal
// ranges and the union masks.
nlohmann::ordered_json SparsityReport(const GainsFile& g, Numeric numeric, const CodegenOptions& options,
                                      const GainStructure& all) {
  const bool fixed = numeric != Numeric::kFloat;
  nlohmann::ordered_json sparsity;
  sparsity["hoverlab_version"] = Version();
  sparsity["gains_sha256"] = g.sha256;
  sparsity["airframe_sha256"] = g.airframe_sha256;
  sparsity["numeric"] = NumericName(numeric);
  sparsity["rule"] = fixed ? "an entry is a structural zero when it is 0 in gains.json or quantises to 0 (|q| < 0.5 LSB)"
                           : "an entry is a structural zero when it is 0 in gains.json or |k_ji| <= relative_threshold * "
                             "max_i |k_j.| of its row (then stored as exactly 0)";
  if (!fixed) sparsity["relative_threshold"] = options.structural_zero_relative;
  sparsity["signal_ranges"] = {{"position_error_m", options.position_error_range_m},
                               {"velocity_error_m_s", options.velocity_error_range_m_s},
                               {"angle_error_rad", options.angle_error_range_rad},
                               {"yaw_error_rad", HL_QIN_ANGLE_SCALE},
                               {"rate_rad_s", options.rate_range_rad_s},
                               {"integral", "integrator_limit of the integral state"}};
  sparsity["masks"] = {{"K_nonzero", std::vector<int>(all.k_nonzero, all.k_nonzero + HL_NUM_VIRTUAL)},
                       {"Ki_nonzero", std::vector<int>(all.ki_nonzero, all.ki_nonzero + HL_NUM_VIRTUAL)},
                       {"integral_states", all.integral_states}};
  sparsity["controllers"] = nlohmann::ordered_json::object();
  return sparsity;
}

// A controller's heading: its name and type, HLG_HAS_<NAME> and its axis or integral count with
// the check against the firmware's capacity.
void RenderControllerHeading(const ControllerGains& c, std::ostringstream& h) {
  const std::string up = Upper(c.name);
  h << "/* ---- controller '" << EscapeForC(c.name) << "' (" << c.type << ") ---- */\n";
  h << "#define HLG_HAS_" << up << " 1\n";
  if (c.type == "pid_axes") {
    h << "#define HLG_" << up << "_AXIS_COUNT " << c.axes.size() << "\n";
    h << "HLG_STATIC_ASSERT(HLG_" << up << "_AXIS_COUNT <= HL_MAX_PID_AXES, " << c.name << "_axes);\n";
  } else {
    h << "#define HLG_" << up << "_INTEGRAL_COUNT " << c.integral_outputs.size() << "\n";
    h << "HLG_STATIC_ASSERT(HLG_" << up << "_INTEGRAL_COUNT <= HL_MAX_INTEGRAL, " << c.name << "_integrals);\n";
  }
}

// A state-feedback controller's structural zeros: the header comment (row masks, every entry set
// to 0, the bound on |delta v_j| they cause) and its sparsity.json entry.
nlohmann::ordered_json RenderSparsity(const ControllerGains& c, const GainStructure& st, std::ostringstream& h) {
  nlohmann::ordered_json js;
  nlohmann::ordered_json columns = nlohmann::ordered_json::array(), icolumns = nlohmann::ordered_json::array();
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    std::vector<int> cols, icols;
    for (int i = 0; i < HL_NUM_STATES; ++i)
      if (st.k_nonzero[j] & (1u << i)) cols.push_back(i);
    for (int m = 0; m < HL_MAX_INTEGRAL; ++m)
      if (st.ki_nonzero[j] & (1u << m)) icols.push_back(m);
    columns.push_back(cols);
    icolumns.push_back(icols);
  }
  js["K_nonzero_columns"] = columns;
  js["Ki_nonzero_columns"] = icolumns;
  nlohmann::ordered_json dropped = nlohmann::ordered_json::array();
  h << "/* Structural zeros of '" << EscapeForC(c.name) << "': K row nonzero masks";
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) h << " " << Hex(st.k_nonzero[j]);
  h << ", Ki";
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) h << " " << Hex(st.ki_nonzero[j]);
  h << ".\n";
  if (st.dropped.empty()) h << " * No nonzero gain was set to 0.\n";
  for (const DroppedEntry& d : st.dropped) {
    h << " * set to 0: " << EscapeForC(d.name) << " = " << G(d.value) << " (|k| <= " << G(d.threshold) << ")\n";
    dropped.push_back({{"name", d.name},
                       {"value", d.value},
                       {"threshold", d.threshold},
                       {"signal_range", d.signal_range},
                       {"output_change", std::fabs(d.value) * d.signal_range}});
  }
  h << " * Bound on |delta v_j| from these for the declared signal ranges:";
  for (double b : st.output_change_bound) h << " " << G(b);
  h << " */\n";
  js["dropped"] = dropped;
  js["output_change_bound"] = std::vector<double>(st.output_change_bound, st.output_change_bound + HL_NUM_VIRTUAL);
  return js;
}

// One quantised table's quantization.json entry: frac, limits, bounds and every entry's value,
// integer, represented value and error.
nlohmann::ordered_json TableReport(const QuantizedTable& t) {
  nlohmann::ordered_json jt;
  jt["table"] = t.name;
  jt["meaning"] = t.meaning;
  jt["frac"] = t.frac;
  jt["max_abs_quantised"] = t.max_coefficient;
  jt["coefficient_limit"] = t.coefficient_limit;
  if (t.accumulator_limit > 0) {
    jt["accumulator_bound"] = t.accumulator_bound;
    jt["accumulator_limit"] = t.accumulator_limit;
  }
  double worst = 0;
  nlohmann::ordered_json entries = nlohmann::ordered_json::array();
  for (const QuantizedEntry& e : t.entries) {
    worst = std::max(worst, e.error_lsb);
    entries.push_back({{"name", e.name},
                       {"value", e.value},
                       {"quantised", e.quantised},
                       {"represented", e.represented},
                       {"error", std::fabs(e.represented - e.value)},
                       {"error_lsb", e.error_lsb}});
  }
  jt["max_error_lsb"] = worst;
  jt["entries"] = entries;
  return jt;
}

// A fixed-point controller: the comment listing each table's frac and bounds, the hl_qconfig
// initialiser; returns the controller's quantization.json tables.
nlohmann::ordered_json RenderFixedController(const ControllerGains& c, const FixedBuild& b, std::ostringstream& h) {
  h << "/* Fixed-point tables (value = q / 2^frac in table units; bound = sum |q| * sample bound + rounding):\n";
  nlohmann::ordered_json tables = nlohmann::ordered_json::array();
  for (const QuantizedTable& t : b.tables) {
    h << " *   " << EscapeForC(t.name) << ": frac " << t.frac << ", max |q| " << G(t.max_coefficient) << " <= "
      << G(t.coefficient_limit);
    if (t.accumulator_limit > 0)
      h << ", accumulator bound " << G(t.accumulator_bound) << " <= " << G(t.accumulator_limit);
    h << "\n";
    tables.push_back(TableReport(t));
  }
  h << " * Signal scales: error_scale, virtual_scale, integral_scale, thrust_scale at the end of the struct.\n */\n";
  h << "static const hl_qconfig hlg_" << c.name << "_config = {" << RenderFixed(b.config) << "\n};\n\n";
  return tables;
}

}  // namespace

Numeric ParseNumeric(const std::string& name) {
  if (name == "float") return Numeric::kFloat;
  if (name == "q15") return Numeric::kQ15;
  if (name == "q31") return Numeric::kQ31;
  throw InputError("", 0, "--numeric", "expected float, q15 or q31, got '" + name + "'");
}

const char* NumericName(Numeric n) { return n == Numeric::kFloat ? "float" : (n == Numeric::kQ15 ? "q15" : "q31"); }

std::map<std::string, std::string> RenderCodegen(const GainsFile& gains, Numeric numeric, const CodegenOptions& options) {
  const GainsFile& g = gains;
  std::ostringstream h;
  const bool fixed = numeric != Numeric::kFloat;
  const int bits = numeric == Numeric::kQ31 ? 31 : 15;
  RenderPreamble(g, numeric, h);
  // Build every controller first: the structure constants below are the union over them.
  const ControllerBuilds builds = BuildControllers(g, fixed, bits, options);
  const GainStructure all = UnionStructure(g, builds.structures);
  RenderStructureConstants(g, builds, all, h);
  RenderIntegralConstants(g, builds, h);
  RenderPidAxisConstants(g, builds, h);
  RenderNumericConstants(g, builds, h);
  h << "\n";

  nlohmann::ordered_json report;
  report["hoverlab_version"] = Version();
  report["gains_sha256"] = g.sha256;
  report["airframe_sha256"] = g.airframe_sha256;
  report["numeric"] = NumericName(numeric);
  report["word_bits"] = bits;
  report["controllers"] = nlohmann::ordered_json::object();
  nlohmann::ordered_json sparsity = SparsityReport(g, numeric, options, all);

  for (size_t n = 0; n < g.controllers.size(); ++n) {
    const ControllerGains& c = g.controllers[n];
    RenderControllerHeading(c, h);
    if (c.type == "state_feedback") sparsity["controllers"][c.name] = RenderSparsity(c, builds.structures[n], h);
    if (!fixed) {
      const hl_config& cfg = builds.float_configs[n];
      h << "static const hl_config hlg_" << c.name << "_config = {" << RenderFloat(cfg) << "\n};\n\n";
    } else {
      const nlohmann::ordered_json tables = RenderFixedController(c, builds.fixed_builds[n], h);
      report["controllers"][c.name] = {{"type", c.type}, {"tables", tables}};
    }
  }
  h << "#endif /* HOVERLAB_GENERATED_GAINS_H_ */\n";
  std::map<std::string, std::string> files;
  files["hoverlab_gains.h"] = h.str();
  if (fixed) files["quantization.json"] = report.dump(2) + "\n";
  files["sparsity.json"] = sparsity.dump(2) + "\n";
  return files;
}

void WriteCodegenInto(const std::map<std::string, std::string>& files, const std::string& dir) {
  for (const auto& [name, text] : files) WriteFileAtomic((std::filesystem::path(dir) / name).string(), text);
}

void WriteCodegen(const std::string& gains_path, Numeric numeric, const std::string& out_dir,
                  const CodegenOptions& options) {
  const GainsFile gains = LoadGains(gains_path);
  const auto files = RenderCodegen(gains, numeric, options);  // throws before anything is written
  OutputDirectory out(out_dir, "--output", "codegen", {gains_path});
  WriteCodegenInto(files, out.staging().string());
  out.Commit();
}

}  // namespace hoverlab::codegen
