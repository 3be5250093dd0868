#include "codegen/gains_file.h"

#include <cmath>
#include <cstdio>
#include <utility>
#include <nlohmann/json.hpp>

#include "design/design_spec.h"
#include "firmware/hl_controller.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "model/state_names.h"

namespace hoverlab::codegen {

namespace {

using nlohmann::json;

// The firmware's HL_X .. HL_R and HL_V_THRUST .. HL_V_TAU_Z index these lists.
static_assert(HL_NUM_STATES == model::kRigidBodyStateCount && HL_NUM_VIRTUAL == 4);
const std::vector<std::string>& kStateNames = model::RigidBodyStateNames();
const std::vector<std::string>& kVirtualNames = model::VirtualInputNames();
constexpr size_t kMaxControllerNameLength = 40;

std::string Text(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void Fail(const std::string& key, const std::string& message) const {
    throw InputError(path_, 0, key, message);
  }

  const json& Member(const json& object, const std::string& key, const std::string& where) const {
    const std::string full = where.empty() ? key : where + "." + key;
    if (!object.is_object() || !object.contains(key)) Fail(full, "missing");
    return object.at(key);
  }

  double Number(const json& value, const std::string& key) const {
    if (value.is_string()) {
      Fail(key, "expected a finite number, found the string \"" + value.get<std::string>() + "\"");
    }
    if (!value.is_number()) Fail(key, "expected a number");
    const double x = value.get<double>();
    if (!std::isfinite(x)) Fail(key, "not finite (NaN or Inf)");
    return x;
  }

  double Number(const json& object, const std::string& key, const std::string& where) const {
    return Number(Member(object, key, where), where.empty() ? key : where + "." + key);
  }

  std::vector<double> Vector(const json& value, const std::string& key, size_t size) const {
    if (!value.is_array()) Fail(key, "expected an array");
    if (size != 0 && value.size() != size)
      Fail(key, "expected " + std::to_string(size) + " entries, found " + std::to_string(value.size()));
    std::vector<double> out;
    for (size_t i = 0; i < value.size(); ++i) out.push_back(Number(value[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }

  std::vector<std::vector<double>> Matrix(const json& value, const std::string& key, size_t rows,
                                          size_t cols) const {
    if (!value.is_array()) Fail(key, "expected an array of rows");
    if (value.size() != rows)
      Fail(key, "expected " + std::to_string(rows) + " rows, found " + std::to_string(value.size()));
    std::vector<std::vector<double>> out;
    for (size_t i = 0; i < rows; ++i) out.push_back(Vector(value[i], key + "[" + std::to_string(i) + "]", cols));
    return out;
  }

  std::string String(const json& object, const std::string& key, const std::string& where) const {
    const json& v = Member(object, key, where);
    if (!v.is_string()) Fail(where + "." + key, "expected a string");
    return v.get<std::string>();
  }

 private:
  std::string path_;
};

ControllerGains ParsePid(const Reader& r, const json& c, const std::string& where) {
  ControllerGains out;
  out.type = "pid_axes";
  const json& axes = r.Member(c, "axes", where);
  if (!axes.is_object() || axes.empty()) r.Fail(where + ".axes", "expected a non-empty object");
  if (axes.size() > HL_MAX_PID_AXES)
    r.Fail(where + ".axes", "at most " + std::to_string(HL_MAX_PID_AXES) + " axes");
  for (auto it = axes.begin(); it != axes.end(); ++it) {
    const std::string w = where + ".axes." + it.key();
    PidAxisGains a;
    a.name = it.key();
    a.measured = r.String(*it, "measured", w);
    a.rate = r.String(*it, "rate", w);
    a.output = r.String(*it, "output", w);
    if (StateIndex(a.measured) < 0) r.Fail(w + ".measured", "unknown state '" + a.measured + "'");
    if (StateIndex(a.rate) < 0) r.Fail(w + ".rate", "unknown state '" + a.rate + "'");
    if (VirtualIndex(a.output) < 0) r.Fail(w + ".output", "unknown virtual input '" + a.output + "'");
    const int m = StateIndex(a.measured);
    if (!(m <= HL_Z || (m >= HL_ROLL && m <= HL_YAW)))
      r.Fail(w + ".measured", "must be one of the setpoint states x, y, z, roll, pitch, yaw");
    a.kp = r.Number(*it, "kp", w);
    a.ki = r.Number(*it, "ki", w);
    a.kd = r.Number(*it, "kd", w);
    a.derivative_filter_rad_s = r.Number(*it, "derivative_filter_rad_s", w);
    a.integrator_limit = r.Number(*it, "integrator_limit", w);
    a.output_limit = r.Number(*it, "output_limit", w);
    // u = kp e + I - kd d with e = setpoint - measured (docs/gains-format.md): a negative
    // gain feeds the error back with the wrong sign and drives the axis away.
    for (const auto& [key, gain] : {std::pair{"kp", a.kp}, std::pair{"ki", a.ki}, std::pair{"kd", a.kd}})
      if (gain < 0)
        r.Fail(w + "." + key, "must be >= 0 (e = setpoint - measured; a negative gain is positive feedback), is " +
                                  Text(gain));
    if (!(a.derivative_filter_rad_s > 0)) r.Fail(w + ".derivative_filter_rad_s", "must be > 0");
    if (a.integrator_limit < 0) r.Fail(w + ".integrator_limit", "must be >= 0");
    if (!(a.output_limit > 0)) r.Fail(w + ".output_limit", "must be > 0");
    out.axes.push_back(a);
  }
  const json& tilt = r.Member(c, "tilt_compensation", where);
  if (!tilt.is_boolean()) r.Fail(where + ".tilt_compensation", "expected true or false");
  out.tilt_compensation = tilt.get<bool>();
  return out;
}

ControllerGains ParseStateFeedback(const Reader& r, const json& c, const std::string& where) {
  ControllerGains out;
  out.type = "state_feedback";
  const json& states = r.Member(c, "state_names", where);
  const json& inputs = r.Member(c, "input_names", where);
  for (size_t i = 0; i < HL_NUM_STATES; ++i)
    if (!states.is_array() || states.size() != HL_NUM_STATES || states[i] != kStateNames[i])
      r.Fail(where + ".state_names", "must be the 12 states in docs/architecture.md order");
  for (size_t i = 0; i < HL_NUM_VIRTUAL; ++i)
    if (!inputs.is_array() || inputs.size() != HL_NUM_VIRTUAL || inputs[i] != kVirtualNames[i])
      r.Fail(where + ".input_names", "must be [thrust, tau_x, tau_y, tau_z]");
  out.u_trim = r.Vector(r.Member(c, "u_trim", where), where + ".u_trim", HL_NUM_VIRTUAL);
  out.K = r.Matrix(r.Member(c, "K", where), where + ".K", HL_NUM_VIRTUAL, HL_NUM_STATES);
  const json& io = r.Member(c, "integral_outputs", where);
  if (!io.is_array() || io.size() > HL_MAX_INTEGRAL)
    r.Fail(where + ".integral_outputs", "expected an array of at most " + std::to_string(HL_MAX_INTEGRAL) + " names");
  for (size_t i = 0; i < io.size(); ++i) {
    if (!io[i].is_string() || StateIndex(io[i].get<std::string>()) < 0)
      r.Fail(where + ".integral_outputs[" + std::to_string(i) + "]", "unknown state");
    out.integral_outputs.push_back(io[i].get<std::string>());
  }
  const size_t ni = out.integral_outputs.size();
  if (ni > 0) {
    out.Ki = r.Matrix(r.Member(c, "Ki", where), where + ".Ki", HL_NUM_VIRTUAL, ni);
    out.integrator_limit = r.Vector(r.Member(c, "integrator_limit", where), where + ".integrator_limit", ni);
    for (size_t i = 0; i < ni; ++i)
      if (!(out.integrator_limit[i] > 0))
        r.Fail(where + ".integrator_limit[" + std::to_string(i) + "]", "must be > 0");
  } else {
    out.Ki.assign(HL_NUM_VIRTUAL, {});
  }
  return out;
}

// "state_feedback_predictor": a state_feedback controller plus its "predictor" block.
ControllerGains ParseStateFeedbackPredictor(const Reader& r, const json& c, const std::string& where, size_t rotors) {
  ControllerGains out = ParseStateFeedback(r, c, where);
  out.predictor = true;
  const std::string w = where + ".predictor";
  const json& p = r.Member(c, "predictor", where);
  out.rotor_lag_decay = r.Vector(r.Member(p, "rotor_lag_decay", w), w + ".rotor_lag_decay", rotors);
  for (size_t i = 0; i < rotors; ++i)
    if (!(out.rotor_lag_decay[i] >= 0 && out.rotor_lag_decay[i] < 1))
      r.Fail(w + ".rotor_lag_decay[" + std::to_string(i) + "]", "must be in [0, 1) (exp(-dt / tau))");
  out.K_rotor_thrust = r.Matrix(r.Member(p, "K_rotor_thrust", w), w + ".K_rotor_thrust", HL_NUM_VIRTUAL, rotors);
  const json& prev = r.Member(p, "previous_command", w);
  if (!prev.is_boolean()) r.Fail(w + ".previous_command", "expected true or false");
  out.previous_command = prev.get<bool>();
  out.K_previous_command = r.Matrix(r.Member(p, "K_previous_command", w), w + ".K_previous_command", HL_NUM_VIRTUAL,
                                    out.previous_command ? HL_NUM_VIRTUAL : 0);
  return out;
}

// Locates the entry a JSON parse error happened in: a SAX pass that tracks
// the dotted key path, so an overflowing literal (1e999 -> Inf) is refused
// with the entry's name, like every other bad number.
class PathTracker : public nlohmann::json_sax<json> {
 public:
  std::string path, message;
  size_t byte = 0;
  bool null() override { return Value(); }
  bool boolean(bool) override { return Value(); }
  bool number_integer(number_integer_t) override { return Value(); }
  bool number_unsigned(number_unsigned_t) override { return Value(); }
  bool number_float(number_float_t, const string_t&) override { return Value(); }
  bool string(string_t&) override { return Value(); }
  bool binary(binary_t&) override { return Value(); }
  bool start_object(std::size_t) override { return Open(false); }
  bool key(string_t& k) override {
    frames_.back().key = k;
    return true;
  }
  bool end_object() override { return Close(); }
  bool start_array(std::size_t) override { return Open(true); }
  bool end_array() override { return Close(); }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& e) override {
    byte = position;
    message = e.what();
    path = Path();
    return false;
  }

 private:
  struct Frame {
    bool array;
    long index;
    std::string key;
  };
  std::string Path() const {
    std::string out;
    for (const Frame& f : frames_) {
      if (f.array) out += "[" + std::to_string(f.index < 0 ? 0 : f.index) + "]";
      else if (!f.key.empty()) out += (out.empty() ? "" : ".") + f.key;
    }
    return out;
  }
  bool Value() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
    return true;
  }
  bool Open(bool array) {
    Value();
    frames_.push_back({array, array ? -1 : 0, ""});
    return true;
  }
  bool Close() {
    frames_.pop_back();
    return true;
  }
  std::vector<Frame> frames_;
};

[[noreturn]] void FailParse(const std::string& path, const std::string& bytes) {
  PathTracker tracker;
  json::sax_parse(bytes, &tracker);
  int line = 1;
  for (size_t i = 0; i < tracker.byte && i < bytes.size(); ++i)
    if (bytes[i] == '\n') ++line;
  const bool overflow = tracker.message.find(".406]") != std::string::npos;
  throw InputError(path, line, tracker.path,
                   overflow ? "number is not finite in double precision (Inf): " + tracker.message
                            : "not valid JSON: " + tracker.message);
}

}  // namespace

int StateIndex(const std::string& name) {
  for (int i = 0; i < HL_NUM_STATES; ++i)
    if (name == kStateNames[i]) return i;
  return -1;
}

int VirtualIndex(const std::string& name) {
  for (int i = 0; i < HL_NUM_VIRTUAL; ++i)
    if (name == kVirtualNames[i]) return i;
  return -1;
}

GainsFile ParseGains(const std::string& path, const std::string& bytes) {
  Reader r(path);
  json root;
  try {
    root = json::parse(bytes);
  } catch (const json::exception&) {
    FailParse(path, bytes);
  }
  GainsFile g;
  g.path = path;
  g.sha256 = Sha256Hex(bytes);
  if (r.String(root, "format", "") != "hoverlab-gains-1") r.Fail("format", "expected \"hoverlab-gains-1\"");
  g.hoverlab_version = r.String(root, "hoverlab_version", "");
  g.airframe_sha256 = r.String(root, "airframe_sha256", "");
  if (root.contains("airframe") && root["airframe"].is_object()) {
    const json& a = root["airframe"];
    if (a.contains("name") && a["name"].is_string()) g.airframe_name = a["name"].get<std::string>();
    if (a.contains("file") && a["file"].is_string()) g.airframe_file = a["file"].get<std::string>();
  }
  g.loop_rate_hz = r.Number(root, "loop_rate_hz", "");
  if (!(g.loop_rate_hz >= design::kMinLoopRateHz && g.loop_rate_hz <= design::kMaxLoopRateHz))
    r.Fail("loop_rate_hz", "must be from " + Text(design::kMinLoopRateHz) + " to " + Text(design::kMaxLoopRateHz) + " Hz, is " +
                               Text(g.loop_rate_hz));

  const json& v = r.Member(root, "vehicle", "");
  g.mass_kg = r.Number(v, "mass_kg", "vehicle");
  g.gravity_m_s2 = r.Number(v, "gravity_m_s2", "vehicle");
  g.hover_thrust_n = r.Number(v, "hover_thrust_n", "vehicle");
  const double n = r.Number(v, "rotor_count", "vehicle");
  if (n < 1 || n > HL_MAX_ROTORS || n != std::floor(n))
    r.Fail("vehicle.rotor_count", "must be an integer in 1.." + std::to_string(HL_MAX_ROTORS));
  g.rotor_count = static_cast<int>(n);
  const size_t N = static_cast<size_t>(g.rotor_count);
  g.allocation = r.Matrix(r.Member(v, "allocation", "vehicle"), "vehicle.allocation", N, HL_NUM_VIRTUAL);
  if (v.contains("effectiveness"))
    g.effectiveness = r.Matrix(v["effectiveness"], "vehicle.effectiveness", HL_NUM_VIRTUAL, N);
  g.rotor_thrust_min_n = r.Vector(r.Member(v, "rotor_thrust_min_n", "vehicle"), "vehicle.rotor_thrust_min_n", N);
  g.rotor_thrust_max_n = r.Vector(r.Member(v, "rotor_thrust_max_n", "vehicle"), "vehicle.rotor_thrust_max_n", N);
  for (size_t i = 0; i < N; ++i) {
    const std::string k = "[" + std::to_string(i) + "]";
    if (g.rotor_thrust_min_n[i] < 0) r.Fail("vehicle.rotor_thrust_min_n" + k, "must be >= 0");
    if (!(g.rotor_thrust_max_n[i] > g.rotor_thrust_min_n[i]))
      r.Fail("vehicle.rotor_thrust_max_n" + k, "must exceed rotor_thrust_min_n");
    if (!(g.allocation[i][0] > 0))
      r.Fail("vehicle.allocation" + k + "[0]", "the collective column must be > 0 for every rotor");
  }
  const json& curve = r.Member(v, "thrust_curve", "vehicle");
  const json& ct = r.Member(curve, "thrust_n", "vehicle.thrust_curve");
  if (!ct.is_array() || ct.size() != N || !ct[0].is_array())
    r.Fail("vehicle.thrust_curve.thrust_n", "expected one row per rotor");
  const size_t M = ct[0].size();
  if (M < 2 || M > HL_MAX_CURVE_POINTS)
    r.Fail("vehicle.thrust_curve.thrust_n", "expected 2.." + std::to_string(HL_MAX_CURVE_POINTS) + " points per rotor");
  g.curve_thrust_n = r.Matrix(ct, "vehicle.thrust_curve.thrust_n", N, M);
  g.curve_command = r.Matrix(r.Member(curve, "command", "vehicle.thrust_curve"), "vehicle.thrust_curve.command", N, M);
  for (size_t i = 0; i < N; ++i) {
    for (size_t k = 0; k < M; ++k) {
      const std::string key = "[" + std::to_string(i) + "][" + std::to_string(k) + "]";
      if (k + 1 < M && !(g.curve_thrust_n[i][k + 1] > g.curve_thrust_n[i][k]))
        r.Fail("vehicle.thrust_curve.thrust_n[" + std::to_string(i) + "][" + std::to_string(k + 1) + "]",
               "thrust must increase strictly along the curve (not above the previous point)");
      if (g.curve_command[i][k] < 0 || g.curve_command[i][k] > 1)
        r.Fail("vehicle.thrust_curve.command" + key, "command must be in [0, 1]");
      // A motor gives more thrust for a larger command: a curve whose command falls (or stays)
      // while the thrust rises is reversed or broken, and the mixer would invert it wrongly.
      if (k + 1 < M && !(g.curve_command[i][k + 1] > g.curve_command[i][k]))
        r.Fail("vehicle.thrust_curve.command[" + std::to_string(i) + "][" + std::to_string(k + 1) + "]",
               "command must increase strictly along the curve with the thrust (is " +
                   Text(g.curve_command[i][k + 1]) + " after " + Text(g.curve_command[i][k]) + ")");
    }
  }

  const json& controllers = r.Member(root, "controllers", "");
  if (!controllers.is_object()) r.Fail("controllers", "expected an object");
  for (auto it = controllers.begin(); it != controllers.end(); ++it) {
    const std::string where = "controllers." + it.key();
    if (!it->is_object() || !it->contains("type") || !(*it)["type"].is_string()) r.Fail(where + ".type", "missing");
    const std::string type = (*it)["type"].get<std::string>();
    for (char ch : it.key())
      if (!((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_'))
        r.Fail(where, "controller names must be [a-z0-9_] to become C symbols");
    if (it.key().empty() || it.key().size() > kMaxControllerNameLength)
      r.Fail(where, "controller names must have 1 to " + std::to_string(kMaxControllerNameLength) +
                        " characters (C compilers need only 63 significant ones in hlg_<name>_config)");
    ControllerGains c;
    if (type == "pid_axes") {
      c = ParsePid(r, *it, where);
    } else if (type == "state_feedback") {
      c = ParseStateFeedback(r, *it, where);
    } else if (type == "state_feedback_predictor") {
      c = ParseStateFeedbackPredictor(r, *it, where, N);
    } else {
      g.skipped_controllers.push_back(it.key() + " (" + type + ")");
      continue;
    }
    c.name = it.key();
    g.controllers.push_back(std::move(c));
  }
  if (g.controllers.empty()) r.Fail("controllers", "no controller of type pid_axes or state_feedback");
  return g;
}

GainsFile LoadGains(const std::string& path) { return ParseGains(path, ReadFile(path)); }

}  // namespace hoverlab::codegen
