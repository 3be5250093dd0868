// Shards of a Monte Carlo (validate/monte_carlo_partial.h): the blocks of
// k = 1..n cover the runs once; a partial's summaries read back to the same
// bits; merging the partials gives one process's summaries bit for bit;
// partials that do not belong together, and partials of the older format
// that carried every run, are refused naming the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

#include "common/errors.h"
#include "model/airframe_loader.h"
#include "tests/validate/monte_carlo_runs.h"
#include "tests/validate/test_gains.h"
#include "validate/monte_carlo_partial.h"

namespace hoverlab::validate {
namespace {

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
  testing::ExpectSameSummaries(whole, merged[0]);
}

TEST(MonteCarloPartial, SummariesReadBackExactly) {
  const Fixture f;
  Validation v = RunValidation(f.airframe, f.gains, f.Options({1, 1}));
  MonteCarloResult& mc = v.monte_carlo.front();
  // Negative values, zeros, every bit of the mantissa, a listed run.
  MetricSummary& m = mc.per_controller[0].metrics["roll"]["steady_state_error"];
  m = MetricSummary{};  // at most one value per run of the 5
  m.Add(-0x1.fffffffffffffp-3, 3);
  m.Add(-0.0, 4);
  m.Add(1e-300, 2);
  m.Add(0x1.fffffffffffffp+40, 1);
  mc.per_controller[1].unrecovered_runs = {0, 3};
  const Partial p = ParsePartial("p.json", PartialJson(f.Inputs({1, 1}), v).dump());
  testing::ExpectSameSummaries(mc, p.monte_carlo.front());
  const MetricSummary& n = p.monte_carlo.front().per_controller[0].metrics.at("roll").at("steady_state_error");
  EXPECT_TRUE(testing::SameBits(n.max(), 0x1.fffffffffffffp+40));
  EXPECT_EQ(n.max_run(), 1u);
  EXPECT_LE(n.min(), -0x1.fffffffffffffp-3);
  // A summary whose bins do not add up to its count is refused, naming the key.
  nlohmann::json j = nlohmann::json::parse(PartialJson(f.Inputs({1, 1}), v).dump());
  j["monte_carlo"]["recovery-45deg"]["summaries"][0]["metrics"]["roll"]["steady_state_error"]["zeros"] = 1000;
  try {
    ParsePartial("bins.json", j.dump());
    ADD_FAILURE() << "accepted bins that do not add up";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "bins.json");
    EXPECT_EQ(e.key(), "monte_carlo.recovery-45deg.summaries[0].metrics.roll.steady_state_error");
  }
}

// A partial of format 2 (every run kept) is refused: the message names the
// file and the version, and what to do.
TEST(MonteCarloPartial, RefusesTheOlderFormatNamingItsVersion) {
  const Fixture f;
  nlohmann::json j =
      nlohmann::json::parse(PartialJson(f.Inputs({1, 1}), RunValidation(f.airframe, f.gains, f.Options({1, 1}))).dump());
  j["format"] = "hoverlab-monte-carlo-partial-2";
  try {
    ParsePartial("old/monte_carlo_partial.json", j.dump());
    ADD_FAILURE() << "accepted format 2";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "old/monte_carlo_partial.json");
    EXPECT_EQ(e.key(), "format");
    const std::string what = e.what();
    EXPECT_NE(what.find("old/monte_carlo_partial.json"), std::string::npos) << what;
    EXPECT_NE(what.find("hoverlab-monte-carlo-partial-2"), std::string::npos) << what;
    EXPECT_NE(what.find(kPartialFormat), std::string::npos) << what;
  }
}

// A number beyond double's range is bad input naming the file (the fuzz target found that it
// escaped as nlohmann's out_of_range, an internal error with exit 1).
TEST(MonteCarloPartial, RefusesANumberOutOfRangeNamingTheFile) {
  const Fixture f;
  std::string text = PartialJson(f.Inputs({1, 1}), RunValidation(f.airframe, f.gains, f.Options({1, 1}))).dump();
  const std::size_t seed = text.find("\"seed\":");
  ASSERT_NE(seed, std::string::npos);
  text.insert(seed + 7, "1e999,\"x\":");
  try {
    ParsePartial("big/monte_carlo_partial.json", text);
    ADD_FAILURE() << "accepted 1e999";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "big/monte_carlo_partial.json");
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  }
}

// An integer field given a float, a negative count or a value beyond its type is bad input naming
// the key (the fuzz target found a bin of -1e61, which nlohmann's get<int>() cast without a
// check: undefined behaviour, reported by UBSan).
TEST(MonteCarloPartial, RefusesIntegersThatAreNotIntegersOfTheirTypeNamingTheKey) {
  const Fixture f;
  const nlohmann::json good =
      nlohmann::json::parse(PartialJson(f.Inputs({1, 1}), RunValidation(f.airframe, f.gains, f.Options({1, 1}))).dump());
  const std::string summary = "monte_carlo.recovery-45deg.summaries[0].metrics.roll.steady_state_error";
  struct Case {
    std::string what;
    std::function<void(nlohmann::json&)> edit;
    std::string key;
  };
  const auto metric = [](nlohmann::json& j) -> nlohmann::json& {
    return j["monte_carlo"]["recovery-45deg"]["summaries"][0]["metrics"]["roll"]["steady_state_error"];
  };
  const std::vector<Case> cases = {
      {"a bin of -1e61", [&](nlohmann::json& j) { metric(j)["positive"] = {{-1e61, 1}}; }, summary + ".positive[0]"},
      {"a bin of 2.5", [&](nlohmann::json& j) { metric(j)["negative"] = {{2.5, 1}}; }, summary + ".negative[0]"},
      {"a bin beyond int", [&](nlohmann::json& j) { metric(j)["positive"] = {{int64_t{1} << 40, 1}}; },
       summary + ".positive[0]"},
      {"a count of -1", [&](nlohmann::json& j) { metric(j)["positive"] = {{3, -1}}; }, summary + ".positive[0]"},
      {"a bin of three", [&](nlohmann::json& j) { metric(j)["positive"] = {{3, 1, 1}}; }, summary + ".positive[0]"},
      {"a count of 1e300", [&](nlohmann::json& j) { metric(j)["count"] = 1e300; }, summary + ".count"},
      {"zeros of -3", [&](nlohmann::json& j) { metric(j)["zeros"] = -3; }, summary + ".zeros"},
      {"a seed of 1.5", [](nlohmann::json& j) { j["seed"] = 1.5; }, "seed"},
      {"runs beyond int", [](nlohmann::json& j) { j["monte_carlo_runs"] = int64_t{1} << 33; }, "monte_carlo_runs"},
  };
  for (const Case& c : cases) {
    nlohmann::json j = good;
    c.edit(j);
    try {
      ParsePartial("ints.json", j.dump());
      ADD_FAILURE() << "accepted " << c.what;
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), "ints.json") << c.what;
      EXPECT_EQ(e.key(), c.key) << c.what << ": " << e.what();
    }
  }
  EXPECT_NO_THROW(ParsePartial("good.json", good.dump()));  // the unedited partial still reads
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
