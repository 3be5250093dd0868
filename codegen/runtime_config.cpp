#include "codegen/runtime_config.h"

#include <cmath>
#include <functional>

#include "common/errors.h"

namespace hoverlab::codegen {

namespace {

int SetpointOf(int state_index) {
  switch (state_index) {
    case HL_X: return HL_SP_X;
    case HL_Y: return HL_SP_Y;
    case HL_Z: return HL_SP_Z;
    case HL_ROLL: return HL_SP_ROLL;
    case HL_PITCH: return HL_SP_PITCH;
    case HL_YAW: return HL_SP_YAW;
    default: return -1;
  }
}

std::string Idx(size_t i) { return "[" + std::to_string(i) + "]"; }

void RequireConfigOk(hl_status status, const GainsFile& g, const std::string& what) {
  if (status != HL_OK) throw InputError(g.path, 0, what, "the firmware rejects this configuration (hl_init)");
}

double InputScale(int i) {
  if (i <= HL_Z) return HL_QIN_POSITION_SCALE;
  if (i <= HL_VZ) return HL_QIN_VELOCITY_SCALE;
  if (i <= HL_YAW) return HL_QIN_ANGLE_SCALE;
  return HL_QIN_RATE_SCALE;
}

// One accumulation over a table: the entries summed together and the bound
// on the sample each multiplies.
struct Group {
  std::vector<size_t> entries;
  double sample_bound;
};

class Quantiser {
 public:
  Quantiser(const GainsFile& g, int bits) : g_(g), bits_(bits), max_(std::ldexp(1.0, bits) - 1) {}

  // Coefficient table: chooses frac, refuses what cannot be represented.
  // `scale` maps the normalised coefficient back to physical units.
  QuantizedTable Table(const std::string& name, const std::string& meaning, const std::vector<std::string>& names,
                       const std::vector<double>& values, const std::vector<double>& physical_per_normalised,
                       const std::vector<Group>& groups, int accumulator_bits, double min_significant) {
    QuantizedTable t;
    t.name = name;
    t.meaning = meaning;
    t.coefficient_limit = max_;
    t.accumulator_limit = std::ldexp(1.0, accumulator_bits) - 1;
    double largest = 0;
    size_t largest_at = 0;
    for (size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) throw InputError(g_.path, 0, names[i], "not finite");
      if (std::fabs(values[i]) > largest) {
        largest = std::fabs(values[i]);
        largest_at = i;
      }
    }
    int chosen = -1;
    double bound = 0;
    for (int f = 2 * bits_; f >= 0; --f) {
      bool fits = true;
      for (double v : values) fits = fits && std::fabs(std::nearbyint(std::ldexp(v, f))) <= max_;
      double worst = 0;
      for (const Group& gr : groups) {
        double sum = std::ldexp(1.0, f - 1);  // rounding half-LSB added before the shift
        for (size_t i : gr.entries) sum += std::fabs(std::nearbyint(std::ldexp(values[i], f))) * gr.sample_bound;
        worst = std::max(worst, sum);
      }
      if (fits && worst <= t.accumulator_limit) {
        chosen = f;
        bound = worst;
        break;
      }
    }
    if (chosen < 0)
      throw InputError(g_.path, 0, names[largest_at],
                       "value " + Print(values[largest_at] * physical_per_normalised[largest_at]) +
                           " cannot be represented in Q" + std::to_string(bits_) +
                           ": too large for the declared signal ranges even with 0 fractional bits");
    t.frac = chosen;
    t.accumulator_bound = bound;
    for (size_t i = 0; i < values.size(); ++i) {
      QuantizedEntry e;
      e.name = names[i];
      e.normalised = values[i];
      e.value = values[i] * physical_per_normalised[i];
      e.quantised = static_cast<int64_t>(std::nearbyint(std::ldexp(values[i], chosen)));
      e.represented = std::ldexp(static_cast<double>(e.quantised), -chosen) * physical_per_normalised[i];
      e.error_lsb = std::fabs(static_cast<double>(e.quantised) - std::ldexp(values[i], chosen));
      if (e.quantised == 0 && values[i] != 0 && std::fabs(values[i]) >= min_significant * largest)
        throw InputError(g_.path, 0, names[i],
                         "value " + Print(e.value) + " rounds to zero in Q" + std::to_string(bits_) + " (frac " +
                             std::to_string(chosen) + "): the format cannot represent it");
      t.max_coefficient = std::max(t.max_coefficient, std::fabs(static_cast<double>(e.quantised)));
      t.entries.push_back(e);
    }
    return t;
  }

  // Signal table: Q_B of a scale, frac = B; refuses |value| >= scale.
  QuantizedTable Signals(const std::string& name, const std::string& meaning, const std::vector<std::string>& names,
                         const std::vector<double>& values, const std::vector<double>& scales, double full_scale,
                         double limit = 0) {
    if (limit == 0) limit = max_;
    QuantizedTable t;
    t.name = name;
    t.meaning = meaning;
    t.frac = static_cast<int>(std::lround(std::log2(full_scale)));
    t.coefficient_limit = limit;
    t.accumulator_limit = 0;
    for (size_t i = 0; i < values.size(); ++i) {
      if (!std::isfinite(values[i])) throw InputError(g_.path, 0, names[i], "not finite");
      const double normalised = values[i] / scales[i];
      const double q = std::nearbyint(normalised * full_scale);
      if (std::fabs(q) > limit)
        throw InputError(g_.path, 0, names[i],
                         "value " + Print(values[i]) + " is outside the representable range +-" +
                             Print(scales[i] * limit / full_scale) + " of its Q" + std::to_string(bits_) + " signal");
      QuantizedEntry e;
      e.name = names[i];
      e.value = values[i];
      e.normalised = normalised;
      e.quantised = static_cast<int64_t>(q);
      e.represented = q / full_scale * scales[i];
      e.error_lsb = std::fabs(q - normalised * full_scale);
      t.max_coefficient = std::max(t.max_coefficient, std::fabs(q));
      t.entries.push_back(e);
    }
    return t;
  }

  static std::string Print(double x) {
    char buffer[40];
    std::snprintf(buffer, sizeof buffer, "%.9g", x);
    return buffer;
  }

 private:
  const GainsFile& g_;
  int bits_;
  double max_;
};

int32_t Q(const QuantizedTable& t, size_t i) { return static_cast<int32_t>(t.entries.at(i).quantised); }

// Float drop rule: |k| <= relative * (largest |k| of the row), k != 0.
bool DroppedInFloat(double k, const std::vector<double>& row, double relative) {
  double largest = 0;
  for (double x : row) largest = std::max(largest, std::fabs(x));
  return k != 0 && std::fabs(k) <= relative * largest;
}

double RowThreshold(const std::vector<double>& row, double relative) {
  double largest = 0;
  for (double x : row) largest = std::max(largest, std::fabs(x));
  return relative * largest;
}

// The predictor's lag-state gains in double (4 x L): with every rotor_lag_decay the same a (exact
// double equality), the lag runs on the four virtual inputs, w[k+1] = a w + (1 - a) c, and
// dT = allocation w (dT and w start at 0 and follow the same linear recursion), so
// K_rotor_thrust dT = (K_rotor_thrust allocation) w: L = 4. Otherwise L = N, the K_rotor_thrust rows.
struct LagGains {
  bool shared = false;
  std::vector<std::vector<double>> gains;  // 4 rows of L
};
LagGains PredictorLagGains(const GainsFile& g, const ControllerGains& c) {
  LagGains out;
  const size_t n = c.rotor_lag_decay.size();
  out.shared = n > 0;
  for (size_t i = 1; i < n; ++i) out.shared = out.shared && c.rotor_lag_decay[i] == c.rotor_lag_decay[0];
  out.gains.assign(HL_NUM_VIRTUAL, {});
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    if (!out.shared) {
      out.gains[j] = c.K_rotor_thrust[j];
      continue;
    }
    out.gains[j].assign(HL_NUM_VIRTUAL, 0.0);
    for (int m = 0; m < HL_NUM_VIRTUAL; ++m)
      for (size_t i = 0; i < n; ++i) out.gains[j][m] += c.K_rotor_thrust[j][i] * g.allocation[i][m];
  }
  return out;
}

// Largest |v_m - u_trim_m| the rotors can realise (N or N*m; a bound on w_m and dv_m): the largest
// rotor thrust over the smallest nonzero |allocation_im|. A bound for sparsity.json's output change.
double VirtualRange(const GainsFile& g, int m) {
  double range = 0;
  for (int i = 0; i < g.rotor_count; ++i)
    if (g.allocation[i][m] != 0) range = std::max(range, g.rotor_thrust_max_n[i] / std::fabs(g.allocation[i][m]));
  return range;
}
double ThrustRange(const GainsFile& g) {
  double range = 0;
  for (int i = 0; i < g.rotor_count; ++i) range = std::max(range, g.rotor_thrust_max_n[i]);
  return range;
}

void AddBounds(GainStructure* s) {
  for (double& b : s->output_change_bound) b = 0;
  for (const DroppedEntry& d : s->dropped) s->output_change_bound[d.row] += std::fabs(d.value) * d.signal_range;
}

}  // namespace

void CheckCodegenOptions(const CodegenOptions& o) {
  const auto fail = [](const char* option, const std::string& range, double value) {
    throw InputError("", 0, option, "must be " + range + ", is " + Quantiser::Print(value));
  };
  constexpr double kMinStaleTimeoutS = 1e-6, kMaxStaleTimeoutS = 10;
  if (!(o.stale_timeout_s >= kMinStaleTimeoutS && o.stale_timeout_s <= kMaxStaleTimeoutS))
    fail("--stale-timeout", "from 1e-06 to 10 s (the firmware counts whole microseconds)", o.stale_timeout_s);
  if (!(o.failsafe_command >= 0 && o.failsafe_command <= 1)) fail("--failsafe-command", "from 0 to 1", o.failsafe_command);
  if (!(o.disarmed_command >= 0 && o.disarmed_command <= 1)) fail("disarmed_command", "from 0 to 1", o.disarmed_command);
  const struct {
    const char* option;
    double value, full_scale;
    const char* unit;
  } ranges[] = {{"--position-error-range", o.position_error_range_m, HL_QIN_POSITION_SCALE, " m"},
                {"--velocity-error-range", o.velocity_error_range_m_s, HL_QIN_VELOCITY_SCALE, " m/s"},
                {"--angle-error-range", o.angle_error_range_rad, HL_QIN_ANGLE_SCALE, " rad"},
                {"--rate-range", o.rate_range_rad_s, HL_QIN_RATE_SCALE, " rad/s"}};
  for (const auto& r : ranges)
    if (!(r.value > 0 && r.value <= r.full_scale))
      fail(r.option,
           std::string("above 0 and at most the fixed-point input's full scale ") + Quantiser::Print(r.full_scale) +
               r.unit,
           r.value);
}

double ErrorRange(const CodegenOptions& o, int i) {
  if (i <= HL_Z) return o.position_error_range_m;
  if (i <= HL_VZ) return o.velocity_error_range_m_s;
  if (i <= HL_PITCH) return o.angle_error_range_rad;
  if (i == HL_YAW) return HL_QIN_ANGLE_SCALE;
  return o.rate_range_rad_s;
}

namespace {

// The predictor's part of FloatGainStructure: its mode, masks and the entries SetFloatPredictor drops
// (signal ranges: the largest rotor thrust for dT, VirtualRange for w and dv).
void PredictorFloatStructure(const GainsFile& g, const ControllerGains& c, const hl_config& cfg,
                             const CodegenOptions& o, GainStructure* s) {
  const hl_lqr_config& l = cfg.lqr;
  const LagGains lag = PredictorLagGains(g, c);
  s->predictor_mode = lag.shared ? kPredictorModeShared : kPredictorModePerRotor;
  const std::string where = "controllers." + c.name + ".predictor";
  const std::string lag_name = lag.shared ? ".K_lagged" : ".K_rotor_thrust";
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    for (size_t i = 0; i < lag.gains[j].size(); ++i) {
      const float stored = lag.shared ? l.K_lagged[j][i] : l.K_thrust[j][i];
      if (stored > 0.0f || stored < 0.0f) s->lag_nonzero[j] = static_cast<uint8_t>(s->lag_nonzero[j] | (1u << i));
      if (DroppedInFloat(lag.gains[j][i], lag.gains[j], o.structural_zero_relative))
        s->dropped.push_back({where + lag_name + Idx(static_cast<size_t>(j)) + Idx(i), j, static_cast<int>(i), false,
                              lag.gains[j][i], RowThreshold(lag.gains[j], o.structural_zero_relative),
                              lag.shared ? VirtualRange(g, static_cast<int>(i)) : ThrustRange(g)});
    }
    for (int m = 0; m < HL_NUM_VIRTUAL && c.previous_command; ++m) {
      if (l.K_previous[j][m] > 0.0f || l.K_previous[j][m] < 0.0f)
        s->previous_nonzero[j] = static_cast<uint8_t>(s->previous_nonzero[j] | (1u << m));
      if (DroppedInFloat(c.K_previous_command[j][m], c.K_previous_command[j], o.structural_zero_relative))
        s->dropped.push_back({where + ".K_previous_command" + Idx(static_cast<size_t>(j)) + Idx(static_cast<size_t>(m)), j,
                              m, false, c.K_previous_command[j][m],
                              RowThreshold(c.K_previous_command[j], o.structural_zero_relative), VirtualRange(g, m)});
    }
  }
}

}  // namespace

GainStructure FloatGainStructure(const GainsFile& g, const ControllerGains& c, const hl_config& cfg,
                                 const CodegenOptions& o) {
  GainStructure s;
  if (c.type != "state_feedback") return s;
  const std::string where = "controllers." + c.name;
  const hl_lqr_config& l = cfg.lqr;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    for (int i = 0; i < HL_NUM_STATES; ++i) {
      if (l.K[j][i] > 0.0f || l.K[j][i] < 0.0f) s.k_nonzero[j] = static_cast<uint16_t>(s.k_nonzero[j] | (1u << i));
      if (DroppedInFloat(c.K[j][i], c.K[j], o.structural_zero_relative))
        s.dropped.push_back({where + ".K" + Idx(j) + Idx(i), j, i, false, c.K[j][i],
                             RowThreshold(c.K[j], o.structural_zero_relative), ErrorRange(o, i)});
    }
    for (size_t m = 0; m < c.integral_outputs.size(); ++m) {
      if (l.Ki[j][m] > 0.0f || l.Ki[j][m] < 0.0f) s.ki_nonzero[j] = static_cast<uint8_t>(s.ki_nonzero[j] | (1u << m));
      if (DroppedInFloat(c.Ki[j][m], c.Ki[j], o.structural_zero_relative))
        s.dropped.push_back({where + ".Ki" + Idx(j) + Idx(m), j, static_cast<int>(m), true, c.Ki[j][m],
                             RowThreshold(c.Ki[j], o.structural_zero_relative), c.integrator_limit[m]});
    }
  }
  for (size_t m = 0; m < c.integral_outputs.size(); ++m)
    s.integral_states = static_cast<uint16_t>(s.integral_states | (1u << l.integral_state_index[m]));
  if (c.predictor) PredictorFloatStructure(g, c, cfg, o, &s);
  AddBounds(&s);
  return s;
}

const ControllerGains& FindController(const GainsFile& gains, const std::string& name) {
  for (const auto& c : gains.controllers)
    if (c.name == name) return c;
  throw InputError(gains.path, 0, "controllers." + name, "no such controller of a type the firmware runs");
}

namespace {

// The rotor-thrust predictor of a "state_feedback_predictor" controller (hl_lqr_config). Every
// gain goes through the float structural-zero rule of its row, like K (PredictorFloatStructure
// lists what it drops); a shared lag gets K_lagged = K_rotor_thrust allocation.
void SetFloatPredictor(const GainsFile& g, const ControllerGains& c, const CodegenOptions& o, hl_lqr_config& l) {
  l.predictor = c.predictor ? 1 : 0;
  l.previous_command = c.predictor && c.previous_command ? 1 : 0;
  if (!c.predictor) return;
  const LagGains lag = PredictorLagGains(g, c);
  l.shared_lag = lag.shared ? 1 : 0;
  auto zeroed = [&](const std::vector<double>& row, size_t i) {
    return DroppedInFloat(row[i], row, o.structural_zero_relative) ? 0.0f : static_cast<float>(row[i]);
  };
  for (size_t i = 0; i < c.rotor_lag_decay.size(); ++i) l.lag_decay[i] = static_cast<float>(c.rotor_lag_decay[i]);
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    for (size_t i = 0; i < lag.gains[j].size(); ++i) {
      if (lag.shared) l.K_lagged[j][i] = zeroed(lag.gains[j], i);
      else l.K_thrust[j][i] = zeroed(lag.gains[j], i);
    }
    // Shared lag: K_thrust is kept as gains.json has it (the step does not read it).
    if (lag.shared)
      for (size_t i = 0; i < c.rotor_lag_decay.size(); ++i) l.K_thrust[j][i] = static_cast<float>(c.K_rotor_thrust[j][i]);
    for (int m = 0; m < HL_NUM_VIRTUAL && c.previous_command; ++m) l.K_previous[j][m] = zeroed(c.K_previous_command[j], m);
  }
}

}  // namespace

hl_config BuildFloatConfig(const GainsFile& g, const ControllerGains& c, const CodegenOptions& o) {
  CheckCodegenOptions(o);
  hl_config cfg{};
  const double dt = 1.0 / g.loop_rate_hz;
  cfg.loop_rate_hz = static_cast<float>(g.loop_rate_hz);
  cfg.dt_s = static_cast<float>(dt);
  cfg.hover_thrust_n = static_cast<float>(g.hover_thrust_n);
  cfg.stale_timeout_us = static_cast<uint32_t>(std::lround(o.stale_timeout_s * 1e6));
  cfg.max_abs_angle_rad = static_cast<float>(o.max_abs_angle_rad);
  cfg.failsafe_command = static_cast<float>(o.failsafe_command);
  cfg.disarmed_command = static_cast<float>(o.disarmed_command);
  hl_mixer_config& m = cfg.mixer;
  m.rotor_count = static_cast<uint8_t>(g.rotor_count);
  m.curve_points = static_cast<uint8_t>(g.curve_thrust_n[0].size());
  for (int i = 0; i < g.rotor_count; ++i) {
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) m.allocation[i][j] = static_cast<float>(g.allocation[i][j]);
    m.thrust_min_n[i] = static_cast<float>(g.rotor_thrust_min_n[i]);
    m.thrust_max_n[i] = static_cast<float>(g.rotor_thrust_max_n[i]);
    for (int k = 0; k < m.curve_points; ++k) {
      m.curve_thrust_n[i][k] = static_cast<float>(g.curve_thrust_n[i][k]);
      m.curve_command[i][k] = static_cast<float>(g.curve_command[i][k]);
    }
  }
  if (hl_config_derive(&cfg) != HL_OK)
    throw InputError(g.path, 0, "vehicle.thrust_curve", "thrust curve points coincide in float precision");
  if (c.type == "pid_axes") {
    cfg.kind = HL_CONTROLLER_PID_AXES;
    cfg.pid.axis_count = static_cast<uint8_t>(c.axes.size());
    cfg.pid.tilt_compensation = c.tilt_compensation ? 1 : 0;
    cfg.pid.tilt_cos_min = static_cast<float>(o.tilt_cos_min);
    for (size_t a = 0; a < c.axes.size(); ++a) {
      const PidAxisGains& s = c.axes[a];
      hl_axis_config& ax = cfg.pid.axes[a];
      ax.kp = static_cast<float>(s.kp);
      ax.ki = static_cast<float>(s.ki);
      ax.kd = static_cast<float>(s.kd);
      ax.derivative_alpha = static_cast<float>(1.0 - std::exp(-s.derivative_filter_rad_s * dt));
      ax.integrator_limit = static_cast<float>(s.integrator_limit);
      ax.output_limit = static_cast<float>(s.output_limit);
      ax.measured_index = static_cast<uint8_t>(StateIndex(s.measured));
      ax.rate_index = static_cast<uint8_t>(StateIndex(s.rate));
      ax.setpoint_index = static_cast<uint8_t>(SetpointOf(StateIndex(s.measured)));
      ax.output_index = static_cast<uint8_t>(VirtualIndex(s.output));
    }
  } else {
    cfg.kind = HL_CONTROLLER_STATE_FEEDBACK;
    hl_lqr_config& l = cfg.lqr;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      l.u_trim[j] = static_cast<float>(c.u_trim[j]) + 0.0f;  // never -0 (firmware/core_dimensions.h)
      // Structural zeros (FloatGainStructure lists them) are stored as exact zeros, so the
      // host SIL and the image that skips them compute the same v.
      for (int i = 0; i < HL_NUM_STATES; ++i)
        l.K[j][i] = DroppedInFloat(c.K[j][i], c.K[j], o.structural_zero_relative) ? 0.0f : static_cast<float>(c.K[j][i]);
      for (size_t k = 0; k < c.integral_outputs.size(); ++k)
        l.Ki[j][k] =
            DroppedInFloat(c.Ki[j][k], c.Ki[j], o.structural_zero_relative) ? 0.0f : static_cast<float>(c.Ki[j][k]);
    }
    l.integral_count = static_cast<uint8_t>(c.integral_outputs.size());
    for (size_t k = 0; k < c.integral_outputs.size(); ++k) {
      l.integral_state_index[k] = static_cast<uint8_t>(StateIndex(c.integral_outputs[k]));
      l.integrator_limit[k] = static_cast<float>(c.integrator_limit[k]);
    }
    SetFloatPredictor(g, c, o, l);
  }
  hl_state probe;
  RequireConfigOk(hl_init(&probe, &cfg), g, "controllers." + c.name);
  return cfg;
}

namespace {

// The predictor's tables of a fixed-point config (hl_qlqr_config), like K's: lag states s_l of
// scale thrust_scale (per rotor, dT_i) or virtual_scale[l] (shared lag, w_l); dv of virtual_scale.
//   predictor.K_lag[j][l]      = gain_jl * scale(s_l) / virtual_scale_j, one accumulation per row;
//   predictor.K_previous[j][m] = K_previous_command_jm * virtual_scale_m / virtual_scale_j, per row;
//   predictor.lag, per lag state one accumulation: a_l, then (1 - a_l) allocation_lj
//     virtual_scale_j / thrust_scale (per rotor) or (1 - a) (shared lag), every sample <= 2^B - 1.
// The firmware adds the two rounded predictor sums in one accumulator word, which needs fracs >= 2
// (hl_q*_init refuses fewer): a gain table with fewer would mean gains of 2^(B-2) times the scale
// ratio, refused here naming its largest entry.
void RequirePredictorFrac(const GainsFile& g, const QuantizedTable& t) {
  if (t.frac >= 2) return;
  size_t largest = 0;
  for (size_t i = 0; i < t.entries.size(); ++i)
    if (std::fabs(t.entries[i].normalised) > std::fabs(t.entries[largest].normalised)) largest = i;
  throw InputError(g.path, 0, t.entries.at(largest).name,
                   "value " + Quantiser::Print(t.entries[largest].value) +
                       " is too large for the fixed-point predictor (its table would have " + std::to_string(t.frac) +
                       " fractional bits, the firmware needs 2)");
}

void AddFixedPredictor(const GainsFile& g, const ControllerGains& c, Quantiser& quant, const double* sv, double st,
                       double kmax, int acc_bits, const CodegenOptions& o, FixedBuild* out) {
  hl_qlqr_config& l = out->config.lqr;
  const std::string where = "controllers." + c.name + ".predictor";
  const LagGains lag = PredictorLagGains(g, c);
  const size_t lags = lag.gains[0].size();
  l.predictor = 1;
  l.previous_command = c.previous_command ? 1 : 0;
  l.shared_lag = lag.shared ? 1 : 0;
  auto scale = [&](size_t t) { return lag.shared ? sv[t] : st; };
  std::vector<std::string> names;
  std::vector<double> values, phys;
  std::vector<Group> groups;
  const std::string lag_name = lag.shared ? ".K_lagged" : ".K_rotor_thrust";
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    Group row{{}, kmax};
    for (size_t t = 0; t < lags; ++t) {
      names.push_back(where + lag_name + Idx(static_cast<size_t>(j)) + Idx(t));
      values.push_back(lag.gains[j][t] * scale(t) / sv[j]);
      phys.push_back(sv[j] / scale(t));
      row.entries.push_back(values.size() - 1);
    }
    groups.push_back(row);
  }
  QuantizedTable t_lag = quant.Table(where + ".K_lag",
                                     lag.shared ? "(K_rotor_thrust allocation)[j][l] * virtual_scale[l] / virtual_scale[j]"
                                                : "K_rotor_thrust[j][i] * thrust_scale / virtual_scale[j]",
                                     names, values, phys, groups, acc_bits, o.min_significant);
  RequirePredictorFrac(g, t_lag);
  l.K_lag_frac = static_cast<int8_t>(t_lag.frac);
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
    for (size_t t = 0; t < lags; ++t) l.K_lag[j][t] = Q(t_lag, static_cast<size_t>(j) * lags + t);
  out->tables.push_back(t_lag);

  if (c.previous_command) {
    names.clear(); values.clear(); phys.clear(); groups.clear();
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      Group row{{}, kmax};
      for (int m = 0; m < HL_NUM_VIRTUAL; ++m) {
        names.push_back(where + ".K_previous_command" + Idx(static_cast<size_t>(j)) + Idx(static_cast<size_t>(m)));
        values.push_back(c.K_previous_command[j][m] * sv[m] / sv[j]);
        phys.push_back(sv[j] / sv[m]);
        row.entries.push_back(values.size() - 1);
      }
      groups.push_back(row);
    }
    QuantizedTable t_prev =
        quant.Table(where + ".K_previous", "K_previous_command[j][m] * virtual_scale[m] / virtual_scale[j]", names,
                    values, phys, groups, acc_bits, o.min_significant);
    RequirePredictorFrac(g, t_prev);
    l.K_previous_frac = static_cast<int8_t>(t_prev.frac);
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
      for (int m = 0; m < HL_NUM_VIRTUAL; ++m) l.K_previous[j][m] = Q(t_prev, static_cast<size_t>(j * HL_NUM_VIRTUAL + m));
    out->tables.push_back(t_prev);
  }

  // The lag: per lag state its decay, then its input coefficients (shared: one, on the diagonal).
  names.clear(); values.clear(); phys.clear(); groups.clear();
  struct Slot {
    size_t lag, input;  // input: HL_NUM_VIRTUAL for the decay
  };
  std::vector<Slot> slots;
  for (size_t t = 0; t < lags; ++t) {
    const double a = lag.shared ? c.rotor_lag_decay[0] : c.rotor_lag_decay[t];
    const std::string decay_name = where + ".rotor_lag_decay" + Idx(lag.shared ? 0 : t);
    Group group{{}, kmax};
    names.push_back(decay_name);
    values.push_back(a);
    phys.push_back(1.0);
    group.entries.push_back(values.size() - 1);
    slots.push_back({t, HL_NUM_VIRTUAL});
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      if (lag.shared && static_cast<size_t>(j) != t) continue;
      names.push_back(lag.shared ? "1 - " + decay_name
                                 : "(1 - " + decay_name + ") vehicle.allocation" + Idx(t) + Idx(static_cast<size_t>(j)));
      const double per = lag.shared ? 1.0 : sv[j] / st;
      values.push_back(lag.shared ? 1.0 - a : (1.0 - a) * g.allocation[t][j] * per);
      phys.push_back(1.0 / per);
      group.entries.push_back(values.size() - 1);
      slots.push_back({t, static_cast<size_t>(j)});
    }
    groups.push_back(group);
  }
  QuantizedTable t_lag_update = quant.Table(
      where + ".lag",
      lag.shared ? "a and 1 - a (w <- a w + (1 - a) c)" : "a_i, then (1 - a_i) A[i][j] virtual_scale[j] / thrust_scale",
      names, values, phys, groups, acc_bits, o.min_significant);
  if (lag.shared) {
    // 1 - a as 2^frac minus the quantised a: the lag's DC gain is exactly 1 in fixed point (and
    // HL_QG_PREDICTOR_LAG_BOUNDED holds), still within half an LSB of 1 - a.
    const int64_t one = static_cast<int64_t>(1) << t_lag_update.frac;
    double bound = std::ldexp(1.0, t_lag_update.frac - 1);
    for (size_t n = 0; n + 1 < slots.size(); n += 2) {
      QuantizedEntry& e = t_lag_update.entries[n + 1];
      e.quantised = one - t_lag_update.entries[n].quantised;
      e.represented = std::ldexp(static_cast<double>(e.quantised), -t_lag_update.frac) * phys[n + 1];
      e.error_lsb = std::fabs(static_cast<double>(e.quantised) - std::ldexp(e.normalised, t_lag_update.frac));
      t_lag_update.max_coefficient = std::max(t_lag_update.max_coefficient, std::fabs(static_cast<double>(e.quantised)));
      bound = std::max(bound, std::ldexp(1.0, t_lag_update.frac - 1) +
                                  (std::fabs(static_cast<double>(t_lag_update.entries[n].quantised)) +
                                   std::fabs(static_cast<double>(e.quantised))) * kmax);
    }
    t_lag_update.accumulator_bound = bound;
    if (t_lag_update.max_coefficient > kmax || bound > t_lag_update.accumulator_limit)
      throw InputError(g.path, 0, where + ".rotor_lag_decay[0]", "1 - a does not fit the lag's fixed-point table");
  }
  l.lag_frac = static_cast<int8_t>(t_lag_update.frac);
  for (size_t n = 0; n < slots.size(); ++n) {
    if (slots[n].input == HL_NUM_VIRTUAL) l.lag_decay[slots[n].lag] = Q(t_lag_update, n);
    else l.lag_input[slots[n].lag][slots[n].input] = Q(t_lag_update, n);
  }
  out->tables.push_back(t_lag_update);
}

// The predictor's part of the fixed-point GainStructure: mode, masks (quantised entries not 0) and
// the entries that quantise to 0 (half an LSB in physical units; signal ranges: the lag state's and
// dv's full scales).
void FixedPredictorStructure(const GainsFile& g, const ControllerGains& c, const std::vector<QuantizedTable>& tables,
                             const double* sv, double st, GainStructure* s) {
  const LagGains lag = PredictorLagGains(g, c);
  s->predictor_mode = lag.shared ? kPredictorModeShared : kPredictorModePerRotor;
  const std::string where = "controllers." + c.name + ".predictor";
  for (const QuantizedTable& t : tables) {
    const bool is_lag = t.name == where + ".K_lag", is_previous = t.name == where + ".K_previous";
    if (!is_lag && !is_previous) continue;
    const size_t cols = is_lag ? lag.gains[0].size() : HL_NUM_VIRTUAL;
    for (size_t n = 0; n < t.entries.size(); ++n) {
      const QuantizedEntry& e = t.entries[n];
      const int j = static_cast<int>(n / cols), i = static_cast<int>(n % cols);
      uint8_t* mask = is_lag ? &s->lag_nonzero[j] : &s->previous_nonzero[j];
      if (e.quantised != 0) {
        *mask = static_cast<uint8_t>(*mask | (1u << i));
      } else if (e.value != 0) {
        const double half_lsb = std::ldexp(0.5, -t.frac) * std::fabs(e.value / e.normalised);
        const double range = is_lag && !lag.shared ? st : sv[i];
        s->dropped.push_back({e.name, j, i, false, e.value, half_lsb, range});
      }
    }
  }
}

// The scales every table of one fixed-point build is expressed in (hl_qconfig): word_bits B,
// full = 2^B, kmax = 2^B - 1, the accumulator bits of a B-bit product sum, the loop period, the
// error scales es_i (of the working errors), the virtual input scales sv_j and the thrust scale st.
struct FixedScales {
  int bits = 15;
  double full = 0, kmax = 0;
  int acc_bits = 31;
  double dt = 0;
  std::string where;  // "controllers.NAME"
  size_t N = 0, M = 0;  // rotors, thrust curve points
  double sv[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
  double st = 0;
  double es[HL_NUM_STATES] = {};
};

// The config's header fields: word bits, stale timeout, and the failsafe and disarmed commands as
// q / (2^B - 1), so that 1.0 is exact.
void SetFixedHeader(const CodegenOptions& o, const FixedScales& f, hl_qconfig& q) {
  q.word_bits = static_cast<uint8_t>(f.bits);
  q.stale_timeout_us = static_cast<uint32_t>(std::lround(o.stale_timeout_s * 1e6));
  q.failsafe_command = static_cast<int32_t>(std::nearbyint(o.failsafe_command * f.kmax));
  q.disarmed_command = static_cast<int32_t>(std::nearbyint(o.disarmed_command * f.kmax));
}

// Working error scales from the declared ranges: error_scale_i = input scale_i / 2^shift_i, the
// largest shift (0..15) whose scale still covers the declared range; yaw keeps the binary angle.
void SetErrorScales(const CodegenOptions& o, hl_qconfig& q, FixedScales* f) {
  for (int i = 0; i < HL_NUM_STATES; ++i) {
    double declared = o.rate_range_rad_s;
    if (i <= HL_Z) declared = o.position_error_range_m;
    else if (i <= HL_VZ) declared = o.velocity_error_range_m_s;
    else if (i <= HL_PITCH) declared = o.angle_error_range_rad;
    else if (i == HL_YAW) declared = HL_QIN_ANGLE_SCALE;
    int shift = static_cast<int>(std::floor(std::log2(InputScale(i) / declared) + 1e-12));
    shift = std::max(0, std::min(15, shift));
    if (i == HL_YAW) shift = 0;
    q.error_shift[i] = static_cast<int8_t>(shift);
    q.error_scale[i] = static_cast<float>(InputScale(i) / std::ldexp(1.0, shift));
  }
  for (int i = 0; i < HL_NUM_STATES; ++i) f->es[i] = q.error_scale[i];
}

// Virtual input scales sv_j = headroom * max_i(rotor thrust max_i / |A[i][j]|) and the thrust scale
// st = headroom * max_i thrust max_i. An allocation entry within kNumericalZero of its column's
// largest is a zero the pseudo-inverse left as rounding (1e-16 for a rotor on the x axis of a 5- or
// 7-rotor ring): counting it would make the scale tmax / 1e-16 and nothing else representable.
void SetVirtualScales(const GainsFile& g, const CodegenOptions& o, hl_qconfig& q, FixedScales* f) {
  constexpr double kNumericalZero = 1e-9;
  const size_t N = f->N;
  double column_max[HL_NUM_VIRTUAL] = {0, 0, 0, 0};
  for (size_t i = 0; i < N; ++i)
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) column_max[j] = std::max(column_max[j], std::fabs(g.allocation[i][j]));
  double* sv = f->sv;
  double tmax = 0;
  for (size_t i = 0; i < N; ++i) {
    sv[0] = std::max(sv[0], g.rotor_thrust_max_n[i] / g.allocation[i][0]);
    for (int j = 1; j < HL_NUM_VIRTUAL; ++j)
      if (std::fabs(g.allocation[i][j]) > kNumericalZero * column_max[j])
        sv[j] = std::max(sv[j], g.rotor_thrust_max_n[i] / std::fabs(g.allocation[i][j]));
    tmax = std::max(tmax, g.rotor_thrust_max_n[i]);
  }
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    if (sv[j] == 0) sv[j] = 1;  // an input no rotor realises: any scale
    sv[j] *= o.scale_headroom;
    q.virtual_scale[j] = static_cast<float>(sv[j]);
  }
  f->st = tmax * o.scale_headroom;
  q.thrust_scale = static_cast<float>(f->st);
}

// The mixer's allocation tables: mixer.W (rotor i's roll, pitch and yaw shares in collective
// units, A[i][j] v_j / A[i][0]; roll and pitch accumulate together), the collective limits (rotor
// thrust limits / A[i][0]) and mixer.to_thrust (collective to rotor thrust).
void AddFixedAllocation(const GainsFile& g, const CodegenOptions& o, const FixedScales& f, Quantiser& quant,
                        FixedBuild* out) {
  hl_qconfig& q = out->config;
  const size_t N = f.N;
  const double* sv = f.sv;
  const double st = f.st, kmax = f.kmax;
  std::vector<std::string> names;
  std::vector<double> values, phys;
  std::vector<Group> groups;
  for (size_t i = 0; i < N; ++i) {
    Group rp{{}, kmax};
    for (int j = 1; j < HL_NUM_VIRTUAL; ++j) {
      names.push_back("vehicle.allocation" + Idx(i) + Idx(j));
      const double per = sv[j] / (g.allocation[i][0] * sv[0]);
      values.push_back(g.allocation[i][j] * per);
      phys.push_back(1.0 / per);
      if (j < 3) rp.entries.push_back(values.size() - 1);
      else groups.push_back(Group{{values.size() - 1}, kmax});
    }
    groups.push_back(rp);
  }
  QuantizedTable t = quant.Table("mixer.W", "rotor attitude share in collective units: A[i][j] v_j / A[i][0]", names,
                                 values, phys, groups, f.acc_bits, o.min_significant);
  q.mixer.W_frac = static_cast<int8_t>(t.frac);
  for (size_t i = 0; i < N; ++i)
    for (int j = 0; j < 3; ++j) q.mixer.rotor[i].W[j] = Q(t, 3 * i + j);
  out->tables.push_back(t);

  names.clear(); values.clear(); phys.clear(); groups.clear();
  std::vector<double> scales;
  for (size_t i = 0; i < N; ++i) {
    names.push_back("vehicle.rotor_thrust_min_n" + Idx(i));
    values.push_back(g.rotor_thrust_min_n[i] / g.allocation[i][0]);
    scales.push_back(sv[0]);
  }
  for (size_t i = 0; i < N; ++i) {
    names.push_back("vehicle.rotor_thrust_max_n" + Idx(i));
    values.push_back(g.rotor_thrust_max_n[i] / g.allocation[i][0]);
    scales.push_back(sv[0]);
  }
  t = quant.Signals("mixer.collective_limits", "rotor thrust limits / A[i][0], Q_B of virtual_scale[0]", names, values,
                    scales, f.full);
  for (size_t i = 0; i < N; ++i) {
    q.mixer.rotor[i].collective_lo = Q(t, i);
    q.mixer.rotor[i].collective_hi = Q(t, N + i);
  }
  out->tables.push_back(t);

  names.clear(); values.clear(); phys.clear(); groups.clear();
  for (size_t i = 0; i < N; ++i) {
    names.push_back("vehicle.allocation" + Idx(i) + "[0]");
    values.push_back(g.allocation[i][0] * sv[0] / st);
    phys.push_back(st / sv[0]);
    groups.push_back(Group{{i}, kmax});
  }
  t = quant.Table("mixer.to_thrust", "A[i][0] * virtual_scale[0] / thrust_scale", names, values, phys, groups,
                  f.acc_bits, o.min_significant);
  q.mixer.to_thrust_frac = static_cast<int8_t>(t.frac);
  for (size_t i = 0; i < N; ++i) q.mixer.rotor[i].to_thrust = Q(t, i);
  out->tables.push_back(t);
}

// The rotor curves: breakpoints (Q_B of thrust_scale), commands (q / (2^B - 1)) and the slopes
// between them (command LSB per thrust LSB; refused where two breakpoints quantise to one), then
// the segment lookup (hl_qmixer_derive).
void AddFixedThrustCurves(const GainsFile& g, const CodegenOptions& o, const FixedScales& f, Quantiser& quant,
                          FixedBuild* out) {
  hl_qconfig& q = out->config;
  const size_t N = f.N, M = f.M;
  const double st = f.st, kmax = f.kmax, full = f.full;
  std::vector<std::string> names;
  std::vector<double> values, phys, scales;
  std::vector<Group> groups;
  for (size_t i = 0; i < N; ++i)
    for (size_t k = 0; k < M; ++k) {
      names.push_back("vehicle.thrust_curve.thrust_n" + Idx(i) + Idx(k));
      values.push_back(g.curve_thrust_n[i][k]);
      scales.push_back(st);
    }
  QuantizedTable t =
      quant.Signals("mixer.curve_thrust", "thrust curve breakpoints, Q_B of thrust_scale", names, values, scales, full);
  for (size_t i = 0; i < N; ++i)
    for (size_t k = 0; k < M; ++k) q.mixer.rotor[i].curve[k].thrust = Q(t, i * M + k);
  const QuantizedTable breakpoints = t;
  out->tables.push_back(t);

  names.clear(); values.clear(); scales.clear();
  for (size_t i = 0; i < N; ++i)
    for (size_t k = 0; k < M; ++k) {
      names.push_back("vehicle.thrust_curve.command" + Idx(i) + Idx(k));
      values.push_back(g.curve_command[i][k]);
      scales.push_back(1.0);
    }
  t = quant.Signals("mixer.curve_command", "motor command * (2^B - 1)", names, values, scales, kmax);
  for (size_t i = 0; i < N; ++i)
    for (size_t k = 0; k < M; ++k) q.mixer.rotor[i].curve[k].command = Q(t, i * M + k);
  out->tables.push_back(t);

  names.clear(); values.clear(); phys.clear(); groups.clear();
  for (size_t i = 0; i < N; ++i)
    for (size_t k = 0; k + 1 < M; ++k) {
      names.push_back("vehicle.thrust_curve.slope" + Idx(i) + Idx(k));
      const double slope =
          (g.curve_command[i][k + 1] - g.curve_command[i][k]) / (g.curve_thrust_n[i][k + 1] - g.curve_thrust_n[i][k]);
      const double per = st * kmax / full;  // command LSB per thrust LSB, per unit slope
      values.push_back(slope * per);
      phys.push_back(1.0 / per);
      const double width = static_cast<double>(breakpoints.entries[i * M + k + 1].quantised -
                                               breakpoints.entries[i * M + k].quantised);
      if (width <= 0)
        throw InputError(g.path, 0, "vehicle.thrust_curve.thrust_n" + Idx(i) + Idx(k + 1),
                         "breakpoints coincide in Q" + std::to_string(f.bits));
      groups.push_back(Group{{values.size() - 1}, width});
    }
  t = quant.Table("mixer.curve_slope", "d command / d thrust, command LSB per thrust LSB", names, values, phys, groups,
                  f.acc_bits, o.min_significant);
  q.mixer.curve_slope_frac = static_cast<int8_t>(t.frac);
  for (size_t i = 0; i < N; ++i)
    for (size_t k = 0; k + 1 < M; ++k) q.mixer.rotor[i].curve[k].slope = Q(t, i * (M - 1) + k);
  out->tables.push_back(t);
  q.mixer.rotor_count = static_cast<uint8_t>(N);
  q.mixer.curve_points = static_cast<uint8_t>(M);
  hl_qmixer_derive(&q.mixer);  // the segment lookup
}

// A pid_axes controller (hl_qpid_config): per axis kp, kd and ki dt in virtual_scale per error
// scale (ki dt into a Q31 integrator), the derivative filter's 1 - exp(-w dt), the output and
// integrator limits.
void AddFixedPid(const ControllerGains& c, const CodegenOptions& o, const FixedScales& f, Quantiser& quant,
                 FixedBuild* out) {
  hl_qconfig& q = out->config;
  const double* sv = f.sv;
  const double* es = f.es;
  const double dt = f.dt, kmax = f.kmax, full = f.full;
  const std::string& where = f.where;
  q.kind = HL_CONTROLLER_PID_AXES;
  hl_qpid_config& p = q.pid;
  p.axis_count = static_cast<uint8_t>(c.axes.size());
  p.tilt_compensation = c.tilt_compensation ? 1 : 0;
  p.tilt_cos_min = static_cast<int32_t>(std::nearbyint(o.tilt_cos_min * kmax));
  std::vector<std::string> nkp, nki, nkd, nalpha, nlim, nint;
  std::vector<double> vkp, vki, vkd, pkp, pki, pkd, valpha, vlim, slim, vint, sint;
  std::vector<Group> gkp, gki, gkd;
  for (size_t a = 0; a < c.axes.size(); ++a) {
    const PidAxisGains& s = c.axes[a];
    const std::string w = where + ".axes." + s.name;
    const int meas = StateIndex(s.measured), rate = StateIndex(s.rate), outj = VirtualIndex(s.output);
    const double per_p = es[meas] / sv[outj], per_d = es[rate] / sv[outj], per_i = dt * es[meas] / sv[outj];
    nkp.push_back(w + ".kp"); vkp.push_back(s.kp * per_p); pkp.push_back(1.0 / per_p); gkp.push_back({{a}, kmax});
    nkd.push_back(w + ".kd"); vkd.push_back(s.kd * per_d); pkd.push_back(1.0 / per_d); gkd.push_back({{a}, kmax});
    nki.push_back(w + ".ki"); vki.push_back(s.ki * per_i); pki.push_back(1.0 / per_i); gki.push_back({{a}, kmax});
    nalpha.push_back(w + ".derivative_filter_rad_s");
    valpha.push_back(1.0 - std::exp(-s.derivative_filter_rad_s * dt));
    nlim.push_back(w + ".output_limit"); vlim.push_back(s.output_limit); slim.push_back(sv[outj]);
    nint.push_back(w + ".integrator_limit"); vint.push_back(s.integrator_limit); sint.push_back(sv[outj]);
    hl_qaxis_config& ax = p.axes[a];
    ax.measured_index = static_cast<uint8_t>(meas);
    ax.rate_index = static_cast<uint8_t>(rate);
    ax.setpoint_index = static_cast<uint8_t>(SetpointOf(meas));
    ax.output_index = static_cast<uint8_t>(outj);
    q.integral_scale[a] = static_cast<float>(sv[outj]);
  }
  QuantizedTable tkp = quant.Table(where + ".kp", "kp * error_scale / virtual_scale", nkp, vkp, pkp, gkp, f.acc_bits,
                                   o.min_significant);
  QuantizedTable tkd = quant.Table(where + ".kd", "kd * error_scale(rate) / virtual_scale", nkd, vkd, pkd, gkd,
                                   f.acc_bits, o.min_significant);
  QuantizedTable tki = quant.Table(where + ".ki_dt", "ki * dt * error_scale / virtual_scale (into a Q31 integrator)",
                                   nki, vki, pki, gki, 63, o.min_significant);
  QuantizedTable talpha = quant.Signals(where + ".derivative_alpha", "1 - exp(-w dt), Q_B of 1", nalpha, valpha,
                                        std::vector<double>(valpha.size(), 1.0), full);
  QuantizedTable tlim = quant.Signals(where + ".output_limit", "Q_B of virtual_scale", nlim, vlim, slim, full);
  QuantizedTable tint = quant.Signals(where + ".integrator_limit", "Q31 of virtual_scale", nint, vint, sint, 2147483648.0,
                                      2147483647.0);
  p.kp_frac = static_cast<int8_t>(tkp.frac);
  p.kd_frac = static_cast<int8_t>(tkd.frac);
  p.ki_dt_frac = static_cast<int8_t>(tki.frac);
  for (size_t a = 0; a < c.axes.size(); ++a) {
    p.axes[a].kp = Q(tkp, a);
    p.axes[a].kd = Q(tkd, a);
    p.axes[a].ki_dt = Q(tki, a);
    p.axes[a].derivative_alpha = Q(talpha, a);
    p.axes[a].output_limit = Q(tlim, a);
    p.axes[a].integrator_limit = Q(tint, a);
  }
  for (auto* t : {&tkp, &tkd, &tki, &talpha, &tlim, &tint}) out->tables.push_back(*t);
}

// The LQR's K: K[j][i] * error_scale[i] / virtual_scale[j], one accumulation per row.
void AddFixedK(const ControllerGains& c, const CodegenOptions& o, const FixedScales& f, Quantiser& quant,
               FixedBuild* out) {
  hl_qlqr_config& l = out->config.lqr;
  const double* sv = f.sv;
  const double* es = f.es;
  std::vector<std::string> names;
  std::vector<double> values, phys;
  std::vector<Group> groups;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    Group row{{}, f.kmax};
    for (int i = 0; i < HL_NUM_STATES; ++i) {
      names.push_back(f.where + ".K" + Idx(j) + Idx(i));
      values.push_back(c.K[j][i] * es[i] / sv[j]);
      phys.push_back(sv[j] / es[i]);
      row.entries.push_back(values.size() - 1);
    }
    groups.push_back(row);
  }
  QuantizedTable tK = quant.Table(f.where + ".K", "K[j][i] * error_scale[i] / virtual_scale[j]", names, values, phys,
                                  groups, f.acc_bits, o.min_significant);
  l.K_frac = static_cast<int8_t>(tK.frac);
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
    for (int i = 0; i < HL_NUM_STATES; ++i) l.K[j][i] = Q(tK, static_cast<size_t>(j * HL_NUM_STATES + i));
  out->tables.push_back(tK);
}

// The LQR's integral part, integral_scale[m] (sxi) = headroom * integrator_limit[m]: Ki[j][m] *
// sxi[m] / virtual_scale[j] (per row), the integrator gain dt * error_scale / sxi into a Q31
// integrator, and the integrator limits (Q31 of sxi).
void AddFixedIntegrals(const ControllerGains& c, const CodegenOptions& o, const FixedScales& f, Quantiser& quant,
                       const double* sxi, FixedBuild* out) {
  hl_qlqr_config& l = out->config.lqr;
  const double* sv = f.sv;
  const double* es = f.es;
  const double dt = f.dt, kmax = f.kmax;
  const std::string& where = f.where;
  const size_t ni = c.integral_outputs.size();
  std::vector<std::string> names;
  std::vector<double> values, phys;
  std::vector<Group> groups;
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
    Group row{{}, kmax};
    for (size_t m = 0; m < ni; ++m) {
      names.push_back(where + ".Ki" + Idx(j) + Idx(m));
      values.push_back(c.Ki[j][m] * sxi[m] / sv[j]);
      phys.push_back(sv[j] / sxi[m]);
      row.entries.push_back(values.size() - 1);
    }
    groups.push_back(row);
  }
  QuantizedTable tKi = quant.Table(where + ".Ki", "Ki[j][m] * integral_scale[m] / virtual_scale[j]", names, values,
                                   phys, groups, f.acc_bits, o.min_significant);
  l.Ki_frac = static_cast<int8_t>(tKi.frac);
  for (int j = 0; j < HL_NUM_VIRTUAL; ++j)
    for (size_t m = 0; m < ni; ++m) l.Ki[j][m] = Q(tKi, j * ni + m);
  out->tables.push_back(tKi);

  names.clear(); values.clear(); phys.clear(); groups.clear();
  std::vector<std::string> nlim;
  std::vector<double> vlim, slim;
  for (size_t m = 0; m < ni; ++m) {
    const int idx = l.integral_state_index[m];
    names.push_back(where + ".integral_outputs" + Idx(m) + ".dt");
    values.push_back(dt * es[idx] / sxi[m]);
    phys.push_back(sxi[m] / es[idx]);
    groups.push_back(Group{{m}, kmax});
    nlim.push_back(where + ".integrator_limit" + Idx(m));
    vlim.push_back(c.integrator_limit[m]);
    slim.push_back(sxi[m]);
  }
  QuantizedTable tg = quant.Table(where + ".integral_gain", "dt * error_scale / integral_scale (into Q31)", names,
                                  values, phys, groups, 63, o.min_significant);
  l.integral_gain_frac = static_cast<int8_t>(tg.frac);
  for (size_t m = 0; m < ni; ++m) l.integral_gain[m] = Q(tg, m);
  out->tables.push_back(tg);
  QuantizedTable tl = quant.Signals(where + ".integrator_limit", "Q31 of integral_scale", nlim, vlim, slim,
                                    2147483648.0, 2147483647.0);
  for (size_t m = 0; m < ni; ++m) l.integrator_limit[m] = Q(tl, m);
  out->tables.push_back(tl);
}

// A state-feedback controller (hl_qlqr_config): the integral states and scales, K, the integral
// tables, u_trim (Q_B of virtual_scale) and the predictor's tables.
void AddFixedStateFeedback(const GainsFile& g, const ControllerGains& c, const CodegenOptions& o, const FixedScales& f,
                           Quantiser& quant, FixedBuild* out) {
  hl_qconfig& q = out->config;
  q.kind = HL_CONTROLLER_STATE_FEEDBACK;
  hl_qlqr_config& l = q.lqr;
  const size_t ni = c.integral_outputs.size();
  l.integral_count = static_cast<uint8_t>(ni);
  double sxi[HL_MAX_INTEGRAL] = {1, 1, 1, 1};
  for (size_t m = 0; m < ni; ++m) {
    sxi[m] = c.integrator_limit[m] * o.scale_headroom;
    q.integral_scale[m] = static_cast<float>(sxi[m]);
    l.integral_state_index[m] = static_cast<uint8_t>(StateIndex(c.integral_outputs[m]));
  }
  AddFixedK(c, o, f, quant, out);
  if (ni > 0) AddFixedIntegrals(c, o, f, quant, sxi, out);
  {
    std::vector<std::string> nu;
    std::vector<double> vu, su;
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) {
      nu.push_back(f.where + ".u_trim" + Idx(j));
      vu.push_back(c.u_trim[j]);
      su.push_back(f.sv[j]);
    }
    QuantizedTable tu = quant.Signals(f.where + ".u_trim", "Q_B of virtual_scale", nu, vu, su, f.full);
    for (int j = 0; j < HL_NUM_VIRTUAL; ++j) l.u_trim[j] = Q(tu, j);
    out->tables.push_back(tu);
  }
  if (c.predictor) AddFixedPredictor(g, c, quant, f.sv, f.st, f.kmax, f.acc_bits, o, out);
}

// The fixed-point GainStructure of a state_feedback controller: K and Ki masks (quantised entries
// not 0), the entries that quantise to 0 (half an LSB in physical units, the signal's range), the
// integral states, the predictor's part and the output-change bounds.
void FixedStateFeedbackStructure(const GainsFile& g, const ControllerGains& c, const CodegenOptions& o,
                                 const FixedScales& f, FixedBuild* out) {
  GainStructure& s = out->structure;
  const hl_qlqr_config& l = out->config.lqr;
  for (const QuantizedTable& t : out->tables) {
    const bool is_k = t.name == f.where + ".K", is_ki = t.name == f.where + ".Ki";
    if (!is_k && !is_ki) continue;
    const size_t cols = is_k ? HL_NUM_STATES : c.integral_outputs.size();
    for (size_t n = 0; n < t.entries.size(); ++n) {
      const QuantizedEntry& e = t.entries[n];
      const int j = static_cast<int>(n / cols), i = static_cast<int>(n % cols);
      if (e.quantised != 0) {
        if (is_k) s.k_nonzero[j] = static_cast<uint16_t>(s.k_nonzero[j] | (1u << i));
        else s.ki_nonzero[j] = static_cast<uint8_t>(s.ki_nonzero[j] | (1u << i));
      } else if (e.value != 0) {
        // half an LSB of this entry in physical units
        const double half_lsb = std::ldexp(0.5, -t.frac) * std::fabs(e.value / e.normalised);
        s.dropped.push_back({e.name, j, i, is_ki, e.value, half_lsb,
                             is_k ? ErrorRange(o, i) : c.integrator_limit[static_cast<size_t>(i)]});
      }
    }
  }
  for (size_t m = 0; m < c.integral_outputs.size(); ++m)
    s.integral_states = static_cast<uint16_t>(s.integral_states | (1u << l.integral_state_index[m]));
  if (c.predictor) FixedPredictorStructure(g, c, out->tables, f.sv, f.st, &s);
  AddBounds(&s);
}

}  // namespace

FixedBuild BuildFixedConfig(const GainsFile& g, const ControllerGains& c, int bits, const CodegenOptions& o) {
  if (bits != 15 && bits != 31) throw std::invalid_argument("word_bits must be 15 or 31");
  CheckCodegenOptions(o);
  FixedBuild out;
  out.word_bits = bits;
  hl_qconfig& q = out.config;
  Quantiser quant(g, bits);
  FixedScales f;
  f.bits = bits;
  f.full = std::ldexp(1.0, bits);
  f.kmax = f.full - 1;
  f.acc_bits = bits == 15 ? 31 : 63;
  f.dt = 1.0 / g.loop_rate_hz;
  f.where = "controllers." + c.name;
  f.N = static_cast<size_t>(g.rotor_count);
  f.M = g.curve_thrust_n[0].size();

  SetFixedHeader(o, f, q);
  SetErrorScales(o, q, &f);
  SetVirtualScales(g, o, q, &f);
  AddFixedAllocation(g, o, f, quant, &out);
  AddFixedThrustCurves(g, o, f, quant, &out);
  {
    QuantizedTable t = quant.Signals("hover_thrust", "Q_B of virtual_scale[0]", {"vehicle.hover_thrust_n"},
                                     {g.hover_thrust_n}, {f.sv[0]}, f.full);
    q.hover_thrust = Q(t, 0);
    out.tables.push_back(t);
  }
  if (c.type == "pid_axes") AddFixedPid(c, o, f, quant, &out);
  else AddFixedStateFeedback(g, c, o, f, quant, &out);
  if (c.type == "state_feedback") FixedStateFeedbackStructure(g, c, o, f, &out);
  hl_qstate probe;
  const hl_status st_init = bits == 15 ? hl_q15_init(&probe, &q) : hl_q31_init(&probe, &q);
  RequireConfigOk(st_init, g, f.where);
  return out;
}

}  // namespace hoverlab::codegen
