// The ranking that says what to fly, on hand-made evidence: safety keys
// before performance, a crash is never recommended, ties and "none" read
// honestly, and the sentence carries the numbers it decided on.
#include <gtest/gtest.h>

#include <limits>

#include "validate/verdict.h"

namespace hoverlab::validate {
namespace {

// A controller that flew six scenarios and 1000 Monte Carlo vehicles.
ControllerEvidence Flown(const std::string& name, int recovered = 1000) {
  ControllerEvidence e;
  e.controller = name;
  e.scenario_runs = 6;
  e.monte_carlo_scenario = "recovery-45deg";
  e.monte_carlo_runs = 1000;
  e.monte_carlo_recovered = recovered;
  e.monte_carlo_crashes = 0;
  e.loop_disk_margin = 0.9;
  e.loop_disk_margin_input = "tau_x";
  e.simultaneous_disk_margin = 0.8;
  e.settling_time_s = 2.0;
  e.overshoot_pct = 20;
  e.tracking_iae_ratio = 1.5;
  e.rms_motor_deviation_hf = 0.005;
  return e;
}

// Best on every performance criterion.
ControllerEvidence Fast(ControllerEvidence e) {
  e.settling_time_s = 0.5;
  e.overshoot_pct = 1;
  e.tracking_iae_ratio = 1.0;
  e.rms_motor_deviation_hf = 0.001;
  return e;
}

std::vector<std::string> Order(const Ranking& r) {
  std::vector<std::string> out;
  for (const RankedController& c : r.order) out.push_back(c.evidence.controller);
  return out;
}

bool Contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(Ranking, AControllerThatWinsEveryPerformanceCriterionButCrashedIsNotRecommended) {
  ControllerEvidence pd = Fast(Flown("pd"));
  pd.scenario_crashes = 1;
  pd.crashed_scenarios = {"hover-noise"};
  const Ranking r = RankControllers({pd, Flown("pid", 990), Flown("lqr", 995)});
  EXPECT_EQ(r.order.front().performance_places, (std::vector<int>{2, 2, 2, 2}));  // lqr, tied with pid
  EXPECT_EQ(Order(r), (std::vector<std::string>{"lqr", "pid", "pd"}));
  const RankedController& last = r.order.back();
  EXPECT_EQ(last.performance_places, (std::vector<int>{1, 1, 1, 1}));
  EXPECT_FALSE(last.eligible);
  ASSERT_TRUE(r.fly.has_value());
  EXPECT_EQ(*r.fly, "lqr");
  EXPECT_EQ(r.deciding_key, RankingKey::kMonteCarloRecovered);  // lqr against pid, the runner-up
  EXPECT_FALSE(Contains(r.sentence, "Fly pd"));
  EXPECT_TRUE(Contains(r.sentence, "Fly lqr: no crash in 6 scenarios, 99.5 % of 1000 Monte Carlo vehicles "
                                   "recovered (recovery-45deg) against 99.0 % for pid"))
      << r.sentence;
  EXPECT_TRUE(Contains(r.reason, "pid brought back 5 fewer of the same 1000 vehicles")) << r.reason;
}

TEST(Ranking, ACrashDecidesBeforeTheMonteCarloAndTheSentenceNamesIt) {
  ControllerEvidence pid = Flown("pid", 1000);
  pid.scenario_crashes = 2;
  pid.crashed_scenarios = {"takeoff-1m", "disturbance"};
  const Ranking r = RankControllers({pid, Flown("lqr", 400)});
  EXPECT_EQ(Order(r), (std::vector<std::string>{"lqr", "pid"}));
  EXPECT_EQ(r.deciding_key, RankingKey::kScenarioCrashes);
  EXPECT_EQ(r.reason, "pid crashed in 2 of 6 scenarios (takeoff-1m, disturbance)");
  EXPECT_TRUE(Contains(r.sentence, "40.0 % of 1000 Monte Carlo vehicles recovered")) << r.sentence;
}

TEST(Ranking, MonteCarloRecoveryDecidesBeforeMarginsAndPerformance) {
  ControllerEvidence pid = Fast(Flown("pid", 998));
  pid.monte_carlo_crashes = 2;
  pid.loop_disk_margin = 1.2;
  ControllerEvidence lqr = Flown("lqr", 1000);
  const Ranking r = RankControllers({pid, lqr});
  ASSERT_TRUE(r.fly.has_value());
  EXPECT_EQ(*r.fly, "lqr");
  EXPECT_EQ(r.deciding_key, RankingKey::kMonteCarloRecovered);
  EXPECT_TRUE(Contains(r.sentence, "Fly lqr: no crash in 6 scenarios, 100.0 % of 1000 Monte Carlo vehicles "
                                   "recovered (recovery-45deg) against 99.8 % for pid, disk margin 0.9 loop at "
                                   "a time (tau_x), 0.8 simultaneous; pid brought back 2 fewer"))
      << r.sentence;
  // The runner-up with its Monte Carlo crashes stated in its own row.
  EXPECT_EQ(r.order[1].evidence.monte_carlo_crashes, 2);
}

TEST(Ranking, AMarginBelowTheFloorRanksAfterOneAboveItWhateverThePerformance) {
  ControllerEvidence lqr = Fast(Flown("lqr"));
  lqr.loop_disk_margin = 0.52;  // the LQR before the flight-loop design
  const Ranking r = RankControllers({lqr, Flown("pid")});
  EXPECT_EQ(Order(r), (std::vector<std::string>{"pid", "lqr"}));
  EXPECT_EQ(r.deciding_key, RankingKey::kDiskMargin);
  EXPECT_FALSE(r.order[1].meets_margin_floor);
  EXPECT_EQ(r.reason, "lqr's disk margin 0.52 loop at a time (tau_x), 0.8 simultaneous (not both at the 0.6 floor)");
  // Both below the floor: the larger smaller margin first.
  ControllerEvidence pid = Flown("pid");
  pid.simultaneous_disk_margin = 0.45;
  const Ranking both = RankControllers({pid, lqr});
  EXPECT_EQ(Order(both), (std::vector<std::string>{"lqr", "pid"}));
  EXPECT_EQ(both.deciding_key, RankingKey::kDiskMargin);
  // A floor the options lower lets performance decide.
  RankingOptions low;
  low.disk_margin_floor = 0.4;
  const Ranking lowered = RankControllers({Flown("pid"), lqr}, low);
  EXPECT_EQ(Order(lowered), (std::vector<std::string>{"lqr", "pid"}));
  EXPECT_EQ(lowered.deciding_key, RankingKey::kPerformance);
}

TEST(Ranking, AboveTheFloorPerformanceDecidesAndTheSentenceGivesItsNumbers) {
  ControllerEvidence lqr = Flown("lqr");
  lqr.settling_time_s = 1.4;
  lqr.overshoot_pct = 12.3;
  lqr.rms_motor_deviation_hf = 0.0119;  // worse than pid's 0.005
  ControllerEvidence pid = Flown("pid");
  pid.loop_disk_margin = 0.63;  // less margin, still above the floor: not a reason
  pid.settling_time_s = 3.32;
  pid.overshoot_pct = 49;
  const Ranking r = RankControllers({pid, lqr});
  EXPECT_EQ(Order(r), (std::vector<std::string>{"lqr", "pid"}));
  EXPECT_EQ(r.deciding_key, RankingKey::kPerformance);
  EXPECT_EQ(r.order[0].performance_places, (std::vector<int>{1, 1, 1, 2}));
  EXPECT_EQ(r.order[0].performance_score, 5);
  EXPECT_EQ(r.order[1].performance_score, 6);  // 2 + 2 + 1 + 1
  EXPECT_TRUE(Contains(r.reason, "worst settling 1.4 s vs 3.32 s, worst overshoot 12.3 % vs 49 %, IAE 1.5 vs 1.5 "
                                 "times the best, high-frequency motor deviation 0.0119 vs 0.005; places summed 5 vs 6"))
      << r.reason;
}

TEST(Ranking, AStepThatNeverSettledIsTheWorstSettlingTime) {
  ControllerEvidence pd = Flown("pd");
  pd.settling_time_s = std::numeric_limits<double>::infinity();
  ControllerEvidence pid = Flown("pid");
  pid.settling_time_s = 9.5;  // slow, but it settles
  const Ranking r = RankControllers({pd, pid});
  EXPECT_EQ(Order(r), (std::vector<std::string>{"pid", "pd"}));
  EXPECT_EQ(r.order[1].performance_places, (std::vector<int>{2, 1, 1, 1}));
  EXPECT_EQ(r.deciding_key, RankingKey::kPerformance);
  EXPECT_TRUE(Contains(r.reason, "worst settling 9.5 s vs never")) << r.reason;
  EXPECT_EQ(RankingJson(r)["ranking"][1]["every_step_settled"], false);
  EXPECT_TRUE(RankingJson(r)["ranking"][1]["settling_time_s"].is_null());
}

TEST(Ranking, EqualEvidenceTiesAndTheSentenceSaysSo) {
  const Ranking r = RankControllers({Flown("pid"), Flown("lqr")});
  EXPECT_EQ(r.deciding_key, RankingKey::kTie);
  EXPECT_FALSE(r.fly.has_value());
  EXPECT_EQ(r.tied, (std::vector<std::string>{"pid", "lqr"}));
  EXPECT_EQ(r.order[0].place, 1);
  EXPECT_EQ(r.order[1].place, 1);
  EXPECT_TRUE(Contains(r.sentence, "Fly pid or lqr: they tie on every key (no crash in 6 scenarios, 100.0 % of 1000 "
                                   "Monte Carlo vehicles recovered (recovery-45deg)"))
      << r.sentence;
  EXPECT_TRUE(Contains(r.sentence, "performance places summed 4 each")) << r.sentence;
}

TEST(Ranking, WhenEveryControllerCrashedNoneIsRecommended) {
  ControllerEvidence pd = Fast(Flown("pd")), pid = Flown("pid"), lqr = Flown("lqr");
  pd.scenario_crashes = 1;
  pd.crashed_scenarios = {"recovery-45deg"};
  pid.scenario_crashes = 1;
  pid.crashed_scenarios = {"hover-noise"};
  lqr.scenario_crashes = 2;
  lqr.crashed_scenarios = {"hover-noise", "disturbance"};
  const Ranking r = RankControllers({pd, pid, lqr});
  EXPECT_FALSE(r.fly.has_value());
  EXPECT_TRUE(r.tied.empty());
  EXPECT_EQ(r.deciding_key, RankingKey::kNoneSafe);
  EXPECT_EQ(r.order.back().evidence.controller, "lqr");  // the most crashes last
  EXPECT_EQ(r.sentence,
            "Fly none: every controller crashed in a nominal scenario (pd: recovery-45deg; pid: hover-noise; "
            "lqr: hover-noise, disturbance).");
  for (const RankedController& c : r.order) EXPECT_FALSE(c.eligible) << c.evidence.controller;
}

TEST(Ranking, WithoutMonteCarloOrMarginsTheOtherKeysStillRank) {
  ControllerEvidence pd = Flown("pd"), lqr = Fast(Flown("lqr"));
  for (ControllerEvidence* e : {&pd, &lqr}) {
    e->monte_carlo_runs = e->monte_carlo_recovered = 0;
    e->monte_carlo_scenario.clear();
    e->loop_disk_margin.reset();
    e->simultaneous_disk_margin.reset();
  }
  const Ranking r = RankControllers({pd, lqr});
  EXPECT_FALSE(r.monte_carlo_compared);
  EXPECT_FALSE(r.margins_compared);
  EXPECT_EQ(*r.fly, "lqr");
  EXPECT_EQ(r.deciding_key, RankingKey::kPerformance);
  EXPECT_FALSE(Contains(r.sentence, "Monte Carlo")) << r.sentence;
  EXPECT_FALSE(Contains(r.sentence, "disk margin")) << r.sentence;
}

TEST(Ranking, ARateBelowOneHundredNeverReadsOneHundred) {
  ControllerEvidence a = Flown("lqr"), b = Flown("pid");
  a.monte_carlo_runs = b.monte_carlo_runs = 3000;
  a.monte_carlo_recovered = 3000;
  b.monte_carlo_recovered = 2999;
  const Ranking r = RankControllers({b, a});
  EXPECT_TRUE(Contains(r.sentence, "100.0 % of 3000 Monte Carlo vehicles recovered (recovery-45deg) against "
                                   "99.97 % for pid"))
      << r.sentence;
}

TEST(Ranking, OneControllerIsFlownIfSafeAndTheSentenceSaysItHadNoRival) {
  const Ranking r = RankControllers({Flown("lqr")});
  EXPECT_EQ(*r.fly, "lqr");
  EXPECT_EQ(r.deciding_key, RankingKey::kOnlyController);
  EXPECT_TRUE(Contains(r.sentence, "; the only controller flown.")) << r.sentence;
  EXPECT_EQ(RankControllers({}).sentence, "Fly none: no controller was flown.");
}

TEST(Ranking, TheJsonCarriesTheRankingAndTheReason) {
  ControllerEvidence pd = Fast(Flown("pd"));
  pd.scenario_crashes = 1;
  pd.crashed_scenarios = {"hover-noise"};
  const Ranking r = RankControllers({pd, Flown("lqr")});
  const nlohmann::json j = RankingJson(r);
  EXPECT_EQ(j["fly"], "lqr");
  EXPECT_EQ(j["deciding_key"], "scenario_crashes");
  EXPECT_EQ(j["sentence"], r.sentence);
  EXPECT_EQ(j["reason"], "pd crashed in 1 of 6 scenarios (hover-noise)");
  ASSERT_EQ(j["ranking"].size(), 2u);
  EXPECT_EQ(j["ranking"][1]["controller"], "pd");
  EXPECT_EQ(j["ranking"][1]["eligible"], false);
  EXPECT_EQ(j["ranking"][1]["place"], 2);
  EXPECT_EQ(j["ranking"][0]["monte_carlo"]["recovered"], 1000);
  EXPECT_DOUBLE_EQ(j["ranking"][0]["loop_disk_margin"].get<double>(), 0.9);
  EXPECT_EQ(j["ranking"][0]["performance_places"], (std::vector<int>{2, 2, 2, 2}));
}

}  // namespace
}  // namespace hoverlab::validate
