#include "validate/monte_carlo_partial.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>

#include "common/errors.h"
#include "common/file_io.h"

namespace hoverlab::validate {
namespace {

using nlohmann::json;

constexpr int kMaxShards = 100000;

// A double that reads back to the same bits: JSON numbers for finite values
// (nlohmann writes the shortest text that round-trips), strings otherwise.
json Exact(double v) {
  if (std::isfinite(v)) return v;
  if (std::isnan(v)) return "nan";
  return v > 0 ? "inf" : "-inf";
}
json Exact(const std::optional<double>& v) { return v ? Exact(*v) : json(nullptr); }

json MetricsJson(const OutputMetrics& m) {
  return {{"rise_time_s", Exact(m.step.rise_time_s)},
          {"settling_time_s", Exact(m.step.settling_time_s)},
          {"overshoot_pct", Exact(m.step.overshoot_pct)},
          {"steady_state_error", Exact(m.step.steady_state_error)},
          {"iae", Exact(m.step.iae)},
          {"ise", Exact(m.step.ise)},
          {"peak_motor_command", Exact(m.motor.peak_motor_command)},
          {"rms_motor_command", Exact(m.motor.rms_motor_command)},
          {"saturation_fraction", Exact(m.motor.saturation_fraction)},
          {"rms_motor_deviation", Exact(m.motor.rms_motor_deviation)},
          {"rms_motor_deviation_hf", Exact(m.motor.rms_motor_deviation_hf)},
          {"max_tilt_rad", Exact(m.max_tilt_rad)},
          {"diverged", m.diverged},
          {"recovery_time_s", Exact(m.recovery_time_s)}};
}

json RunJson(const MonteCarloRun& run, uint64_t index) {
  json metrics = json::array();
  for (const auto& per_controller : run.metrics) {
    json outputs = json::object();
    for (const auto& [output, m] : per_controller) outputs[output] = MetricsJson(m);
    metrics.push_back(outputs);
  }
  std::vector<int> success(run.success.begin(), run.success.end()), settled(run.settled.begin(), run.settled.end()),
      diverged(run.diverged.begin(), run.diverged.end());
  return {{"index", index}, {"success", success}, {"settled", settled}, {"diverged", diverged},
          {"instantaneous_rotors", run.instantaneous_rotors}, {"metrics", metrics}};
}

// Typed access to a partial's JSON; every failure is an InputError naming
// the file and the dotted key.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void Fail(const std::string& key, const std::string& message) const {
    throw InputError(file_, 0, key, message);
  }
  const json& At(const json& parent, const std::string& name, const std::string& key) const {
    if (!parent.is_object() || !parent.contains(name)) Fail(key, "missing");
    return parent.at(name);
  }
  template <typename T>
  T Get(const json& node, const std::string& key) const {
    try {
      return node.get<T>();
    } catch (const json::exception&) {
      Fail(key, "has the wrong type: " + std::string(node.type_name()));
    }
  }
  template <typename T>
  T Field(const json& parent, const std::string& name, const std::string& key) const {
    return Get<T>(At(parent, name, key), key);
  }
  double Number(const json& node, const std::string& key) const {
    if (node.is_number()) return node.get<double>();
    if (node.is_string()) {
      const std::string s = node.get<std::string>();
      if (s == "nan") return std::numeric_limits<double>::quiet_NaN();
      if (s == "inf") return std::numeric_limits<double>::infinity();
      if (s == "-inf") return -std::numeric_limits<double>::infinity();
    }
    Fail(key, "must be a number, \"nan\", \"inf\" or \"-inf\"");
  }
  std::optional<double> Optional(const json& node, const std::string& key) const {
    if (node.is_null()) return std::nullopt;
    return Number(node, key);
  }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

OutputMetrics ReadMetrics(const Reader& r, const json& j, const std::string& key) {
  const auto number = [&](const char* name) { return r.Number(r.At(j, name, key + "." + name), key + "." + name); };
  const auto optional = [&](const char* name) { return r.Optional(r.At(j, name, key + "." + name), key + "." + name); };
  OutputMetrics m;
  m.step.rise_time_s = optional("rise_time_s");
  m.step.settling_time_s = optional("settling_time_s");
  m.step.overshoot_pct = optional("overshoot_pct");
  m.step.steady_state_error = number("steady_state_error");
  m.step.iae = number("iae");
  m.step.ise = number("ise");
  m.motor.peak_motor_command = number("peak_motor_command");
  m.motor.rms_motor_command = number("rms_motor_command");
  m.motor.saturation_fraction = number("saturation_fraction");
  m.motor.rms_motor_deviation = optional("rms_motor_deviation");
  m.motor.rms_motor_deviation_hf = number("rms_motor_deviation_hf");
  m.max_tilt_rad = number("max_tilt_rad");
  m.diverged = r.Field<bool>(j, "diverged", key + ".diverged");
  m.recovery_time_s = optional("recovery_time_s");
  return m;
}

std::vector<bool> Flags(const Reader& r, const json& j, const char* name, const std::string& key, std::size_t n) {
  const std::vector<int> values = r.Field<std::vector<int>>(j, name, key + "." + name);
  if (values.size() != n) r.Fail(key + "." + name, "needs one entry per controller (" + std::to_string(n) + ")");
  return {values.begin(), values.end()};
}

// The relative spreads and their sources (SpreadsJson) into `spread`.
void ReadSpreads(const Reader& r, const json& j, const std::string& key, MonteCarloSpread& spread) {
  for (int p = 0; p < model::kUncertainParameterCount; ++p) {
    const std::string name = model::kUncertaintyKeys[static_cast<std::size_t>(p)];
    const json& entry = r.At(j, name, key + "." + name);
    RelativeStd(spread, static_cast<model::UncertainParameter>(p)) =
        r.Number(r.At(entry, "rel_std", key + "." + name + ".rel_std"), key + "." + name + ".rel_std");
    spread.source[static_cast<std::size_t>(p)] = r.Field<std::string>(entry, "source", key + "." + name + ".source");
  }
  const json& common = r.At(j, "rotor_common", key + ".rotor_common");
  for (int i = 0; i < kRotorCommonCount; ++i) {
    const std::string name =
        model::kUncertaintyKeys[static_cast<std::size_t>(model::UncertainParameter::kThrustCoefficient) + i];
    const std::string at = key + ".rotor_common." + name;
    const json& entry = r.At(common, name, at);
    spread.rotor_common_rel_std[static_cast<std::size_t>(i)] = r.Number(r.At(entry, "rel_std", at + ".rel_std"), at + ".rel_std");
    spread.rotor_common_source[static_cast<std::size_t>(i)] = r.Field<std::string>(entry, "source", at + ".source");
  }
}

// The runs of one scenario's block, which must be first_run, first_run + 1, ...
MonteCarloResult ReadMonteCarlo(const Reader& r, const json& j, const std::string& key, uint64_t seed) {
  MonteCarloResult mc;
  mc.seed = seed;
  mc.controllers = r.Field<std::vector<std::string>>(j, "controllers", key + ".controllers");
  mc.threads = r.Field<int>(j, "threads", key + ".threads");
  mc.wall_time_s = r.Field<double>(j, "wall_time_s", key + ".wall_time_s");
  mc.first_run = r.Field<uint64_t>(j, "first_run", key + ".first_run");
  ReadSpreads(r, r.At(j, "spreads", key + ".spreads"), key + ".spreads", mc.spread);
  const json& runs = r.At(j, "runs", key + ".runs");
  if (!runs.is_array()) r.Fail(key + ".runs", "must be an array");
  const std::size_t n = mc.controllers.size();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const std::string at = key + ".runs[" + std::to_string(i) + "]";
    const json& run = runs[i];
    if (r.Field<uint64_t>(run, "index", at + ".index") != mc.first_run + i) {
      r.Fail(at + ".index", "runs must follow each other from first_run");
    }
    MonteCarloRun out;
    out.success = Flags(r, run, "success", at, n);
    out.settled = Flags(r, run, "settled", at, n);
    out.diverged = Flags(r, run, "diverged", at, n);
    out.instantaneous_rotors = r.Field<int>(run, "instantaneous_rotors", at + ".instantaneous_rotors");
    const json& metrics = r.At(run, "metrics", at + ".metrics");
    if (!metrics.is_array() || metrics.size() != n) r.Fail(at + ".metrics", "needs one object per controller");
    for (std::size_t c = 0; c < n; ++c) {
      std::map<std::string, OutputMetrics> per_output;
      if (!metrics[c].is_object()) r.Fail(at + ".metrics", "needs one object per controller");
      for (const auto& [output, m] : metrics[c].items()) {
        per_output[output] = ReadMetrics(r, m, at + ".metrics[" + std::to_string(c) + "]." + output);
      }
      out.metrics.push_back(std::move(per_output));
    }
    mc.runs.push_back(std::move(out));
  }
  return mc;
}

PartialInputs ReadInputs(const Reader& r, const json& root) {
  PartialInputs in;
  const json& airframe = r.At(root, "airframe", "airframe");
  in.airframe_path = r.Field<std::string>(airframe, "path", "airframe.path");
  in.airframe_text = r.Field<std::string>(airframe, "text", "airframe.text");
  if (r.Field<std::string>(airframe, "sha256", "airframe.sha256") != Sha256Hex(in.airframe_text)) {
    r.Fail("airframe.sha256", "does not match airframe.text (the file was edited)");
  }
  const json& gains = r.At(root, "gains", "gains");
  in.gains_path = r.Field<std::string>(gains, "path", "gains.path");
  in.gains_text = r.Field<std::string>(gains, "text", "gains.text");
  if (r.Field<std::string>(gains, "sha256", "gains.sha256") != Sha256Hex(in.gains_text)) {
    r.Fail("gains.sha256", "does not match gains.text (the file was edited)");
  }
  in.scenarios = r.Field<std::vector<std::string>>(root, "scenarios", "scenarios");
  in.numeric = r.Field<std::string>(root, "numeric", "numeric");
  in.seed = r.Field<uint64_t>(root, "seed", "seed");
  in.runs = r.Field<int>(root, "monte_carlo_runs", "monte_carlo_runs");
  in.allow_airframe_mismatch = r.Field<bool>(root, "allow_airframe_mismatch", "allow_airframe_mismatch");
  if (root.contains("stacks")) in.stacks = r.Field<std::vector<std::string>>(root, "stacks", "stacks");
  if (root.contains("stack_controller")) {
    in.stack_controller = r.Field<std::string>(root, "stack_controller", "stack_controller");
  }
  const json& shard = r.At(root, "shard", "shard");
  in.shard.index = r.Field<int>(shard, "index", "shard.index");
  in.shard.count = r.Field<int>(shard, "count", "shard.count");
  if (in.runs < 1) r.Fail("monte_carlo_runs", "must be at least 1");
  if (in.shard.count < 1 || in.shard.count > kMaxShards || in.shard.index < 1 || in.shard.index > in.shard.count) {
    r.Fail("shard", "must be k/n with 1 <= k <= n <= " + std::to_string(kMaxShards));
  }
  return in;
}

// Key of the first input two partials differ in; empty when they agree.
std::string FirstDifference(const Partial& a, const Partial& b) {
  const PartialInputs &x = a.inputs, &y = b.inputs;
  if (a.hoverlab_version != b.hoverlab_version) return "hoverlab_version";
  if (x.airframe_text != y.airframe_text) return "airframe.sha256";
  if (x.gains_text != y.gains_text) return "gains.sha256";
  if (x.scenarios != y.scenarios) return "scenarios";
  if (x.numeric != y.numeric) return "numeric";
  if (x.seed != y.seed) return "seed";
  if (x.runs != y.runs) return "monte_carlo_runs";
  if (x.shard.count != y.shard.count) return "shard.count";
  if (x.allow_airframe_mismatch != y.allow_airframe_mismatch) return "allow_airframe_mismatch";
  if (x.stacks != y.stacks) return "stacks";
  if (x.stack_controller != y.stack_controller) return "stack_controller";
  if (a.monte_carlo.size() != b.monte_carlo.size()) return "monte_carlo";
  for (std::size_t s = 0; s < a.monte_carlo.size(); ++s) {
    if (a.monte_carlo[s].scenario != b.monte_carlo[s].scenario) return "monte_carlo";
    if (a.monte_carlo[s].controllers != b.monte_carlo[s].controllers) return "monte_carlo." + a.monte_carlo[s].scenario + ".controllers";
    if (SpreadsJson(a.monte_carlo[s].spread) != SpreadsJson(b.monte_carlo[s].spread)) {
      return "monte_carlo." + a.monte_carlo[s].scenario + ".spreads";
    }
  }
  return "";
}

}  // namespace

json SpreadsJson(const MonteCarloSpread& spread) {
  json out = json::object();
  for (int p = 0; p < model::kUncertainParameterCount; ++p) {
    out[model::kUncertaintyKeys[static_cast<std::size_t>(p)]] = {
        {"rel_std", RelativeStd(spread, static_cast<model::UncertainParameter>(p))},
        {"source", spread.source[static_cast<std::size_t>(p)]}};
  }
  json common = json::object();
  for (int i = 0; i < kRotorCommonCount; ++i) {
    const std::size_t key = static_cast<std::size_t>(model::UncertainParameter::kThrustCoefficient) + i;
    common[model::kUncertaintyKeys[key]] = {{"rel_std", spread.rotor_common_rel_std[static_cast<std::size_t>(i)]},
                                            {"source", spread.rotor_common_source[static_cast<std::size_t>(i)]}};
  }
  out["rotor_common"] = std::move(common);
  return out;
}

Shard ParseShard(const std::string& text, const std::string& option) {
  const auto number = [](const std::string& s, int& out) {
    if (s.empty() || s.size() > 6 || s.find_first_not_of("0123456789") != std::string::npos || s[0] == '0') {
      return false;
    }
    out = std::atoi(s.c_str());
    return true;
  };
  const std::size_t slash = text.find('/');
  Shard shard;
  const bool parsed = slash != std::string::npos && number(text.substr(0, slash), shard.index) &&
                      number(text.substr(slash + 1), shard.count);
  if (!parsed || shard.index > shard.count || shard.count > kMaxShards) {
    throw InputError("", 0, option,
                     "must be k/n with 1 <= k <= n <= " + std::to_string(kMaxShards) + ", is '" + text + "'");
  }
  return shard;
}

json PartialJson(const PartialInputs& in, const Validation& v) {
  json mcs = json::object();
  for (const MonteCarloResult& mc : v.monte_carlo) {
    json runs = json::array();
    for (std::size_t i = 0; i < mc.runs.size(); ++i) runs.push_back(RunJson(mc.runs[i], mc.first_run + i));
    mcs[mc.scenario] = {{"controllers", mc.controllers}, {"threads", mc.threads}, {"wall_time_s", mc.wall_time_s},
                        {"first_run", mc.first_run}, {"spreads", SpreadsJson(mc.spread)}, {"runs", runs}};
  }
  // Scenario order of the Monte Carlo blocks, which the merged report keeps.
  json order = json::array();
  for (const MonteCarloResult& mc : v.monte_carlo) order.push_back(mc.scenario);
  return {{"format", kPartialFormat},
          {"hoverlab_version", Version()},
          {"airframe", {{"path", in.airframe_path}, {"sha256", Sha256Hex(in.airframe_text)}, {"text", in.airframe_text}}},
          {"gains", {{"path", in.gains_path}, {"sha256", Sha256Hex(in.gains_text)}, {"text", in.gains_text}}},
          {"scenarios", in.scenarios},
          {"numeric", in.numeric},
          {"seed", in.seed},
          {"monte_carlo_runs", in.runs},
          {"shard", {{"index", in.shard.index}, {"count", in.shard.count}}},
          {"allow_airframe_mismatch", in.allow_airframe_mismatch},
          {"stacks", in.stacks},
          {"stack_controller", in.stack_controller},
          {"monte_carlo_order", order},
          {"monte_carlo", mcs}};
}

Partial ParsePartial(const std::string& file, const std::string& text) {
  const Reader r(file);
  json root;
  try {
    root = json::parse(text);
  } catch (const json::parse_error& e) {
    r.Fail("", std::string("not JSON: ") + e.what());
  }
  if (!root.is_object() || !root.contains("format") || root["format"] != kPartialFormat) {
    r.Fail("format", std::string("not a Monte Carlo partial (") + kPartialFormat + ") of `validate --shard`");
  }
  Partial p;
  p.file = file;
  p.hoverlab_version = r.Field<std::string>(root, "hoverlab_version", "hoverlab_version");
  p.inputs = ReadInputs(r, root);
  const RunBlock block = ShardRuns(p.inputs.runs, p.inputs.shard);
  const json& mcs = r.At(root, "monte_carlo", "monte_carlo");
  for (const std::string& name : r.Field<std::vector<std::string>>(root, "monte_carlo_order", "monte_carlo_order")) {
    const std::string key = "monte_carlo." + name;
    MonteCarloResult mc = ReadMonteCarlo(r, r.At(mcs, name, key), key, p.inputs.seed);
    mc.scenario = name;
    if (mc.first_run != block.first || mc.runs.size() != static_cast<std::size_t>(block.count)) {
      r.Fail(key + ".runs", "shard " + std::to_string(p.inputs.shard.index) + "/" + std::to_string(p.inputs.shard.count) +
                                " of " + std::to_string(p.inputs.runs) + " runs must hold runs " +
                                std::to_string(block.first) + " to " + std::to_string(block.first + block.count) +
                                " (exclusive)");
    }
    p.monte_carlo.push_back(std::move(mc));
  }
  return p;
}

std::vector<MonteCarloResult> MergePartials(const std::vector<Partial>& partials) {
  HOVERLAB_CHECK(!partials.empty(), "at least one partial to merge");
  const Partial& first = partials.front();
  std::vector<const Partial*> by_shard(static_cast<std::size_t>(first.inputs.shard.count), nullptr);
  for (const Partial& p : partials) {
    if (const std::string key = FirstDifference(first, p); !key.empty()) {
      throw InputError(p.file, 0, key, "differs from " + first.file + ": the partials are not shards of one Monte Carlo");
    }
    const Partial*& slot = by_shard[static_cast<std::size_t>(p.inputs.shard.index - 1)];
    if (slot != nullptr) {
      throw InputError(p.file, 0, "shard", "shard " + std::to_string(p.inputs.shard.index) + "/" +
                                               std::to_string(p.inputs.shard.count) + " is also " + slot->file);
    }
    slot = &p;
  }
  for (std::size_t k = 0; k < by_shard.size(); ++k) {
    if (by_shard[k] == nullptr) {
      throw InputError(first.file, 0, "shard", "shard " + std::to_string(k + 1) + "/" + std::to_string(by_shard.size()) +
                                                   " is missing: merge needs every shard");
    }
  }
  std::vector<MonteCarloResult> merged;
  for (std::size_t s = 0; s < first.monte_carlo.size(); ++s) {
    MonteCarloResult mc;
    mc.scenario = first.monte_carlo[s].scenario;
    mc.seed = first.inputs.seed;
    mc.controllers = first.monte_carlo[s].controllers;
    mc.spread = first.monte_carlo[s].spread;
    mc.shards = first.inputs.shard.count;
    for (const Partial* p : by_shard) {
      const MonteCarloResult& part = p->monte_carlo[s];
      mc.threads = std::max(mc.threads, part.threads);
      mc.wall_time_s += part.wall_time_s;
      mc.runs.insert(mc.runs.end(), part.runs.begin(), part.runs.end());
    }
    merged.push_back(std::move(mc));
  }
  return merged;
}

}  // namespace hoverlab::validate
