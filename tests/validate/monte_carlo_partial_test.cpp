// Shards of a Monte Carlo (validate/monte_carlo_partial.h): the blocks of
// k = 1..n cover the runs once; a shard's runs are the runs of one process
// bit for bit; a partial reads back to the same bits (non-finite values
// included); merging the partials gives one process's runs in order, and
// partials that do not belong together are refused naming the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "common/errors.h"
#include "model/airframe_loader.h"
#include "tests/validate/test_gains.h"
#include "validate/monte_carlo_partial.h"

namespace hoverlab::validate {
namespace {

bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool Same(const std::optional<double>& a, const std::optional<double>& b) {
  return a.has_value() == b.has_value() && (!a || Same(*a, *b));
}

void ExpectSameRun(const MonteCarloRun& a, const MonteCarloRun& b, const std::string& where) {
  EXPECT_EQ(a.success, b.success) << where;
  EXPECT_EQ(a.settled, b.settled) << where;
  EXPECT_EQ(a.diverged, b.diverged) << where;
  EXPECT_EQ(a.instantaneous_rotors, b.instantaneous_rotors) << where;
  ASSERT_EQ(a.metrics.size(), b.metrics.size()) << where;
  for (std::size_t c = 0; c < a.metrics.size(); ++c) {
    ASSERT_EQ(a.metrics[c].size(), b.metrics[c].size()) << where;
    for (const auto& [output, m] : a.metrics[c]) {
      const OutputMetrics& n = b.metrics[c].at(output);
      const std::string at = where + " " + std::to_string(c) + " " + output;
      EXPECT_TRUE(Same(m.step.rise_time_s, n.step.rise_time_s)) << at;
      EXPECT_TRUE(Same(m.step.settling_time_s, n.step.settling_time_s)) << at;
      EXPECT_TRUE(Same(m.step.overshoot_pct, n.step.overshoot_pct)) << at;
      EXPECT_TRUE(Same(m.step.steady_state_error, n.step.steady_state_error)) << at;
      EXPECT_TRUE(Same(m.step.iae, n.step.iae)) << at;
      EXPECT_TRUE(Same(m.step.ise, n.step.ise)) << at;
      EXPECT_TRUE(Same(m.motor.peak_motor_command, n.motor.peak_motor_command)) << at;
      EXPECT_TRUE(Same(m.motor.rms_motor_command, n.motor.rms_motor_command)) << at;
      EXPECT_TRUE(Same(m.motor.saturation_fraction, n.motor.saturation_fraction)) << at;
      EXPECT_TRUE(Same(m.motor.rms_motor_deviation, n.motor.rms_motor_deviation)) << at;
      EXPECT_TRUE(Same(m.motor.rms_motor_deviation_hf, n.motor.rms_motor_deviation_hf)) << at;
      EXPECT_TRUE(Same(m.max_tilt_rad, n.max_tilt_rad)) << at;
      EXPECT_EQ(m.diverged, n.diverged) << at;
      EXPECT_TRUE(Same(m.recovery_time_s, n.recovery_time_s)) << at;
    }
  }
}

TEST(ShardRuns, BlocksCoverEveryRunOnceInOrder) {
  for (int runs : {1, 2, 7, 100, 1000003}) {
    for (int n = 1; n <= std::min(runs, 9); ++n) {
      uint64_t next = 0;
      for (int k = 1; k <= n; ++k) {
        const RunBlock b = ShardRuns(runs, {k, n});
        EXPECT_EQ(b.first, next) << runs << " " << k << "/" << n;
        EXPECT_GE(b.count, runs / n);
        EXPECT_LE(b.count, runs / n + 1);
        next += static_cast<uint64_t>(b.count);
      }
      EXPECT_EQ(next, static_cast<uint64_t>(runs));
    }
  }
  EXPECT_EQ(ShardRuns(7, {3, 3}).first, 4u);
  EXPECT_EQ(ShardRuns(7, {3, 3}).count, 3);
  EXPECT_THROW(ShardRuns(7, {4, 3}), InternalError);
}

TEST(ParseShard, AcceptsKOfNAndRefusesTheRestNamingTheOption) {
  const Shard s = ParseShard("2/5", "--shard");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 5);
  for (const char* bad : {"", "2", "0/5", "6/5", "2/05", "-1/5", "2/5x", "1/1000000", "a/b", "2 / 5"}) {
    try {
      ParseShard(bad, "--shard");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_EQ(e.key(), "--shard") << bad;
    }
  }
}

struct Fixture {
  model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  codegen::GainsFile gains = testing::ParseTestGains(airframe);
  ValidationOptions Options(Shard shard) const {
    ValidationOptions options;
    options.scenarios = {"recovery-45deg"};
    options.monte_carlo_runs = 5;
    options.seed = 9;
    options.threads = 1;
    options.shard = shard;
    return options;
  }
  PartialInputs Inputs(Shard shard) const {
    PartialInputs in;
    in.airframe_path = "airframes/dji-f450.toml";
    in.airframe_text = "name = \"x\"\n";
    in.gains_path = "gains.json";
    in.gains_text = "{}\n";
    in.scenarios = {"recovery-45deg"};
    in.seed = 9;
    in.runs = 5;
    in.shard = shard;
    return in;
  }
};

TEST(MonteCarloPartial, ShardsWrittenReadAndMergedAreOneProcessBitForBit) {
  const Fixture f;
  const MonteCarloResult whole = RunValidation(f.airframe, f.gains, f.Options({1, 1})).monte_carlo.front();
  std::vector<Partial> partials;
  for (int k : {2, 1}) {  // any order
    const Validation v = RunValidation(f.airframe, f.gains, f.Options({k, 2}));
    ASSERT_EQ(v.monte_carlo.front().first_run, k == 1 ? 0u : 2u);
    const std::string text = PartialJson(f.Inputs({k, 2}), v).dump();
    partials.push_back(ParsePartial("shard" + std::to_string(k) + ".json", text));
  }
  const std::vector<MonteCarloResult> merged = MergePartials(partials);
  ASSERT_EQ(merged.size(), 1u);
  EXPECT_EQ(merged[0].scenario, "recovery-45deg");
  EXPECT_EQ(merged[0].shards, 2);
  EXPECT_EQ(merged[0].controllers, whole.controllers);
  ASSERT_EQ(merged[0].runs.size(), whole.runs.size());
  for (std::size_t i = 0; i < whole.runs.size(); ++i) ExpectSameRun(whole.runs[i], merged[0].runs[i], "run " + std::to_string(i));
}

TEST(MonteCarloPartial, NonFiniteAndUndefinedValuesReadBackExactly) {
  const Fixture f;
  Validation v = RunValidation(f.airframe, f.gains, f.Options({1, 1}));
  OutputMetrics& m = v.monte_carlo.front().runs[0].metrics[0].begin()->second;
  m.step.iae = std::numeric_limits<double>::infinity();
  m.step.ise = -std::numeric_limits<double>::infinity();
  m.max_tilt_rad = std::numeric_limits<double>::quiet_NaN();
  m.step.rise_time_s.reset();
  m.step.settling_time_s = 0x1.fffffffffffffp-3;  // every bit of the mantissa
  const Partial p = ParsePartial("p.json", PartialJson(f.Inputs({1, 1}), v).dump());
  const OutputMetrics& n = p.monte_carlo.front().runs[0].metrics[0].begin()->second;
  EXPECT_TRUE(std::isinf(n.step.iae) && n.step.iae > 0);
  EXPECT_TRUE(std::isinf(n.step.ise) && n.step.ise < 0);
  EXPECT_TRUE(std::isnan(n.max_tilt_rad));
  EXPECT_FALSE(n.step.rise_time_s.has_value());
  EXPECT_TRUE(Same(*n.step.settling_time_s, 0x1.fffffffffffffp-3));
  ExpectSameRun(v.monte_carlo.front().runs[1], p.monte_carlo.front().runs[1], "run 1");
}

TEST(MonteCarloPartial, RefusesPartialsThatDoNotBelongTogetherNamingTheFile) {
  const Fixture f;
  const auto partial = [&](Shard shard, const std::string& file, uint64_t seed = 9) {
    ValidationOptions options = f.Options(shard);
    options.seed = seed;
    PartialInputs in = f.Inputs(shard);
    in.seed = seed;
    return ParsePartial(file, PartialJson(in, RunValidation(f.airframe, f.gains, options)).dump());
  };
  const Partial a = partial({1, 2}, "a.json"), b = partial({2, 2}, "b.json"), c = partial({2, 2}, "c.json", 10);
  const auto refused = [](const std::vector<Partial>& ps, const std::string& file, const std::string& key) {
    try {
      MergePartials(ps);
      ADD_FAILURE() << "merged";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), file);
      EXPECT_EQ(e.key(), key);
    }
  };
  refused({a, c}, "c.json", "seed");
  refused({a, a}, "a.json", "shard");
  refused({b}, "b.json", "shard");
  EXPECT_NO_THROW(MergePartials({b, a}));
  // A partial whose runs are not its block, or not a partial at all.
  nlohmann::json j = nlohmann::json::parse(PartialJson(f.Inputs({1, 2}), RunValidation(f.airframe, f.gains, f.Options({2, 2}))).dump());
  EXPECT_THROW(ParsePartial("x.json", j.dump()), InputError);
  j["format"] = "something-else";
  EXPECT_THROW(ParsePartial("x.json", j.dump()), InputError);
  EXPECT_THROW(ParsePartial("x.json", "{"), InputError);
  nlohmann::json edited = nlohmann::json::parse(PartialJson(f.Inputs({1, 1}), RunValidation(f.airframe, f.gains, f.Options({1, 1}))).dump());
  edited["gains"]["text"] = "{\"edited\": 1}\n";
  try {
    ParsePartial("e.json", edited.dump());
    ADD_FAILURE() << "accepted an edited gains text";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "gains.sha256");
  }
}

}  // namespace
}  // namespace hoverlab::validate
