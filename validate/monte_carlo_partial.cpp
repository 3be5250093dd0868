#include "validate/monte_carlo_partial.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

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

json SummaryJson(const MetricSummary& m) {
  const auto bins = [](const std::map<int, uint64_t>& bins) {
    json out = json::array();
    for (const auto& [bin, n] : bins) out.push_back(json::array({bin, n}));
    return out;
  };
  json sum = json::array();
  for (double x : m.sum().partials()) sum.push_back(Exact(x));
  return {{"count", m.count()}, {"min", Exact(m.min())}, {"max", Exact(m.max())}, {"max_run", m.max_run()},
          {"sum", sum}, {"zeros", m.zeros()}, {"positive", bins(m.positive())}, {"negative", bins(m.negative())}};
}

json ControllerSummaryJson(const ControllerSummary& s) {
  json metrics = json::object();
  for (const auto& [output, per_metric] : s.metrics) {
    json o = json::object();
    for (const auto& [metric, summary] : per_metric) o[metric] = SummaryJson(summary);
    metrics[output] = o;
  }
  return {{"successes", s.successes}, {"settled", s.settled}, {"crashes", s.crashes},
          {"crash_runs", s.crash_runs}, {"unrecovered_runs", s.unrecovered_runs}, {"metrics", metrics}};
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
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      return Integer<T>(node, key);
    } else if constexpr (std::is_same_v<T, std::vector<uint64_t>>) {
      if (!node.is_array()) Fail(key, "must be an array of integers");
      T out;
      for (std::size_t i = 0; i < node.size(); ++i) out.push_back(Integer<uint64_t>(node[i], key + "[" + std::to_string(i) + "]"));
      return out;
    } else {
      try {
        return node.get<T>();
      } catch (const json::exception&) {
        Fail(key, "has the wrong type: " + std::string(node.type_name()));
      }
    }
  }
  // A JSON integer within T's range. nlohmann's get<int>() casts without a check: a float such
  // as -1e61 is undefined behaviour there, an integer out of range silently another number.
  template <typename T>
  T Integer(const json& node, const std::string& key) const {
    constexpr T kMin = std::numeric_limits<T>::min();
    constexpr T kMax = std::numeric_limits<T>::max();
    if (node.is_number_unsigned()) {
      const uint64_t v = node.get<uint64_t>();
      if (v <= static_cast<uint64_t>(kMax)) return static_cast<T>(v);
    } else if (node.is_number_integer()) {
      const int64_t v = node.get<int64_t>();
      const bool fits = v >= 0 ? static_cast<uint64_t>(v) <= static_cast<uint64_t>(kMax)
                               : std::is_signed_v<T> && v >= static_cast<int64_t>(kMin);
      if (fits) return static_cast<T>(v);
    }
    Fail(key, "must be an integer from " + std::to_string(kMin) + " to " + std::to_string(kMax));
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

std::map<int, uint64_t> ReadBins(const Reader& r, const json& parent, const char* name, const std::string& key) {
  const std::string at = key + "." + name;
  const json& bins = r.At(parent, name, at);
  if (!bins.is_array()) r.Fail(at, "must be an array of [bin, count]");
  std::map<int, uint64_t> out;
  for (std::size_t i = 0; i < bins.size(); ++i) {
    const std::string at_i = at + "[" + std::to_string(i) + "]";
    if (!bins[i].is_array() || bins[i].size() != 2) r.Fail(at_i, "must be [bin, count]");
    const std::pair<int, uint64_t> pair{r.Integer<int>(bins[i][0], at_i), r.Integer<uint64_t>(bins[i][1], at_i)};
    if (pair.second == 0 || !out.emplace(pair.first, pair.second).second) {
      r.Fail(at_i, "a bin must appear once, with a count of at least 1");
    }
  }
  return out;
}

MetricSummary ReadSummary(const Reader& r, const json& j, const std::string& key) {
  std::vector<double> partials;
  const json& sum = r.At(j, "sum", key + ".sum");
  if (!sum.is_array()) r.Fail(key + ".sum", "must be an array of numbers");
  for (std::size_t i = 0; i < sum.size(); ++i) partials.push_back(r.Number(sum[i], key + ".sum[" + std::to_string(i) + "]"));
  try {
    return MetricSummary::FromState(r.Field<int64_t>(j, "count", key + ".count"),
                                    r.Number(r.At(j, "min", key + ".min"), key + ".min"),
                                    r.Number(r.At(j, "max", key + ".max"), key + ".max"),
                                    r.Field<uint64_t>(j, "max_run", key + ".max_run"), ExactSum::FromPartials(partials),
                                    r.Field<uint64_t>(j, "zeros", key + ".zeros"), ReadBins(r, j, "positive", key),
                                    ReadBins(r, j, "negative", key));
  } catch (const std::invalid_argument& e) {
    r.Fail(key, e.what());
  }
}

// The summary of one controller over the block's `runs` runs from `first_run`: every
// count at most the runs, every run index inside the block.
ControllerSummary ReadControllerSummary(const Reader& r, const json& j, const std::string& key, uint64_t first_run,
                                        int runs) {
  const uint64_t end = first_run + static_cast<uint64_t>(runs);
  const std::string block = "the block's runs " + std::to_string(first_run) + " to " + std::to_string(end) + " (exclusive)";
  ControllerSummary s;
  const auto count = [&](const char* name) {
    const int n = r.Field<int>(j, name, key + "." + name);
    if (n < 0 || n > runs) r.Fail(key + "." + name, "must be between 0 and the shard's runs (" + std::to_string(runs) + ")");
    return n;
  };
  s.successes = count("successes");
  s.settled = count("settled");
  s.crashes = count("crashes");
  const auto list = [&](const char* name) {
    std::vector<uint64_t> l = r.Field<std::vector<uint64_t>>(j, name, key + "." + name);
    if (l.size() > kMaxListedRuns || !std::is_sorted(l.begin(), l.end()) ||
        std::adjacent_find(l.begin(), l.end()) != l.end() || (!l.empty() && (l.front() < first_run || l.back() >= end))) {
      r.Fail(key + "." + name, "must list at most " + std::to_string(kMaxListedRuns) +
                                   " run indices of " + block + ", ascending, once each");
    }
    return l;
  };
  s.crash_runs = list("crash_runs");
  s.unrecovered_runs = list("unrecovered_runs");
  const json& metrics = r.At(j, "metrics", key + ".metrics");
  if (!metrics.is_object()) r.Fail(key + ".metrics", "must be an object of outputs");
  for (const auto& [output, per_metric] : metrics.items()) {
    if (!per_metric.is_object()) r.Fail(key + ".metrics." + output, "must be an object of metrics");
    for (const auto& [metric, summary] : per_metric.items()) {
      const std::string at = key + ".metrics." + output + "." + metric;
      const MetricSummary& m = s.metrics[output][metric] = ReadSummary(r, summary, at);
      if (m.count() > runs) r.Fail(at + ".count", "exceeds the shard's runs");
      if (m.count() > 0 && (m.max_run() < first_run || m.max_run() >= end)) r.Fail(at + ".max_run", "must be one of " + block);
    }
  }
  return s;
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

// The summaries of one scenario's block (runs first_run, first_run + 1, ...).
MonteCarloResult ReadMonteCarlo(const Reader& r, const json& j, const std::string& key, uint64_t seed) {
  MonteCarloResult mc;
  mc.seed = seed;
  mc.controllers = r.Field<std::vector<std::string>>(j, "controllers", key + ".controllers");
  mc.threads = r.Field<int>(j, "threads", key + ".threads");
  mc.wall_time_s = r.Field<double>(j, "wall_time_s", key + ".wall_time_s");
  mc.first_run = r.Field<uint64_t>(j, "first_run", key + ".first_run");
  ReadSpreads(r, r.At(j, "spreads", key + ".spreads"), key + ".spreads", mc.spread);
  mc.runs = r.Field<int>(j, "runs", key + ".runs");
  if (mc.runs < 1) r.Fail(key + ".runs", "must be at least 1");
  mc.stiff_runs = r.Field<int>(j, "stiff_runs", key + ".stiff_runs");
  if (mc.stiff_runs < 0 || mc.stiff_runs > mc.runs) r.Fail(key + ".stiff_runs", "must be between 0 and runs");
  const json& summaries = r.At(j, "summaries", key + ".summaries");
  if (!summaries.is_array() || summaries.size() != mc.controllers.size()) {
    r.Fail(key + ".summaries", "needs one object per controller (" + std::to_string(mc.controllers.size()) + ")");
  }
  for (std::size_t c = 0; c < summaries.size(); ++c) {
    mc.per_controller.push_back(
        ReadControllerSummary(r, summaries[c], key + ".summaries[" + std::to_string(c) + "]", mc.first_run, mc.runs));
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
    json summaries = json::array();
    for (const ControllerSummary& c : mc.per_controller) summaries.push_back(ControllerSummaryJson(c));
    mcs[mc.scenario] = {{"controllers", mc.controllers}, {"threads", mc.threads}, {"wall_time_s", mc.wall_time_s},
                        {"first_run", mc.first_run}, {"spreads", SpreadsJson(mc.spread)}, {"runs", mc.runs},
                        {"stiff_runs", mc.stiff_runs}, {"summaries", summaries}};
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
  } catch (const json::out_of_range& e) {  // a number beyond double's range (1e999)
    r.Fail("", std::string("a number out of range: ") + e.what());
  }
  const json* format = root.is_object() && root.contains("format") ? &root["format"] : nullptr;
  if (format && format->is_string() && *format != kPartialFormat &&
      format->get<std::string>().rfind(kPartialFormatPrefix, 0) == 0) {
    // An older (or newer) partial: format 2 carried every run, this one carries summaries.
    r.Fail("format", "is " + format->get<std::string>() + ", a partial format this hoverlab does not read (it reads " +
                         kPartialFormat + "); fly the shard again with this hoverlab");
  }
  if (!format || *format != kPartialFormat) {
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
    if (mc.first_run != block.first || mc.runs != block.count) {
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
    mc.per_controller.resize(mc.controllers.size());
    for (const Partial* p : by_shard) {
      const MonteCarloResult& part = p->monte_carlo[s];
      mc.threads = std::max(mc.threads, part.threads);
      mc.wall_time_s += part.wall_time_s;
      MergeRuns(mc, part);
    }
    merged.push_back(std::move(mc));
  }
  return merged;
}

}  // namespace hoverlab::validate
