// The report: files, metrics.json layout, whole-or-nothing replacement, and
// the browser test: headless Chromium opens report.html, takes a screenshot,
// logs no console error, and the plots are in the page as data: images.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "model/airframe_loader.h"
#include "tests/validate/monte_carlo_runs.h"
#include "tests/validate/test_gains.h"
#include "validate/binomial_interval.h"
#include "validate/report.h"
#include "validate/validation.h"
#include "tests/test_support.h"

namespace hoverlab::validate {
namespace {

namespace fs = std::filesystem;

using hoverlab::testing::Slurp;

struct Fixture {
  model::Airframe airframe = model::LoadAirframe("airframes/dji-f450.toml");
  nlohmann::json gains_json = testing::MakeTestGains(airframe);
  codegen::GainsFile gains = codegen::ParseGains("test-gains.json", gains_json.dump());
  fs::path dir = fs::temp_directory_path() / ("hoverlab-report-test-" + std::to_string(::getpid()));

  // With `runs`: the runs of the recovery-45deg Monte Carlo, which the result keeps as summaries only.
  Validation Run(std::vector<MonteCarloRun>* runs = nullptr) const {
    ValidationOptions options;
    options.scenarios = {"recovery-45deg", "hover-noise", "fault-motor-order"};
    options.monte_carlo_runs = 16;
    options.seed = 5;
    if (runs) {
      runs->assign(16, {});
      options.monte_carlo_observer = [runs](const std::string& scenario, uint64_t index, const MonteCarloRun& run) {
        if (scenario == "recovery-45deg") (*runs)[index] = run;
      };
    }
    return RunValidation(airframe, gains, options);
  }
  ReportInputs Inputs() const {
    ReportInputs inputs;
    inputs.airframe = &airframe;
    inputs.gains = gains_json;
    inputs.open_loop_poles = OpenLoopPoles(airframe, inputs.open_loop_note);
    return inputs;
  }
  ~Fixture() { fs::remove_all(dir); }
};

TEST(Report, WritesEveryFileAndTheMetricsLayout) {
  const Fixture f;
  const Validation v = f.Run();
  WriteReport(f.Inputs(), v, (f.dir / "report").string());
  const fs::path r = f.dir / "report";
  for (const char* file : {"report.html", "report.md", "metrics.json", "plots/recovery-45deg_time.png",
                           "plots/mc_recovery-45deg.png", "traces/recovery-45deg_lqr.csv"}) {
    EXPECT_TRUE(fs::exists(r / file)) << file;
  }
  const nlohmann::json m = nlohmann::json::parse(Slurp(r / "metrics.json"));
  for (const char* key : {"hoverlab_version", "airframe_sha256", "gains_sha256", "scenarios", "monte_carlo"}) {
    EXPECT_TRUE(m.contains(key)) << key;
  }
  EXPECT_EQ(m["airframe_sha256"], f.airframe.sha256);
  const auto& roll = m["scenarios"]["recovery-45deg"]["lqr"]["roll"];
  for (const std::string& metric : MetricNames()) EXPECT_TRUE(roll.contains(metric)) << metric;
  EXPECT_TRUE(roll["settling_time_s"].is_number());
  EXPECT_EQ(roll["diverged"], false);
  EXPECT_EQ(m["scenarios"]["fault-motor-order"]["pd"]["roll"]["diverged"], true);
  EXPECT_TRUE(m["scenarios"]["hover-noise"]["pid"]["z"]["rise_time_s"].is_null());  // no step there
  EXPECT_EQ(m["monte_carlo"]["recovery-45deg"]["runs"], 16);
  EXPECT_TRUE(m["monte_carlo"]["recovery-45deg"]["lqr"]["success_rate"].is_number());
  // report.md links its images; the files exist.
  const std::string md = Slurp(r / "report.md");
  const std::regex image(R"(\]\((plots/[^)]+\.png)\))");
  int images = 0;
  for (auto it = std::sregex_iterator(md.begin(), md.end(), image); it != std::sregex_iterator(); ++it) {
    EXPECT_TRUE(fs::exists(r / (*it)[1].str())) << (*it)[1].str();
    ++images;
  }
  EXPECT_EQ(images, 5);  // three scenarios, Monte Carlo of the two that are not fault demonstrations
  // A second report replaces the first whole; no temporary directory remains.
  WriteReport(f.Inputs(), v, r.string());
  for (const auto& entry : fs::directory_iterator(f.dir)) {
    EXPECT_EQ(entry.path().filename(), "report") << entry.path();
  }
}

// Crashes counted from the divergence flag: three Monte Carlo runs of pd
// marked diverged (the 1000-vehicle F450 run has 55 such pd vehicles and 2
// pid ones) make its card, the summary, report.md and metrics.json say so;
// the old cards said "no crash" whenever the nominal scenarios flew.
TEST(Report, AControllerWithACrashedMonteCarloRunNeverShowsNoCrash) {
  const Fixture f;
  std::vector<MonteCarloRun> runs;
  Validation v = f.Run(&runs);
  ASSERT_EQ(v.monte_carlo.size(), 2u);
  MonteCarloResult& mc = v.monte_carlo.front();
  ASSERT_EQ(mc.controllers.front(), "pd");
  for (MonteCarloRun& run : runs) ASSERT_FALSE(run.diverged.front()) << "the fixture flies every draw";
  for (int k : {2, 7, 11}) runs[static_cast<std::size_t>(k)].diverged[0] = true;
  mc = testing::Reduce(mc, runs);

  const std::vector<ControllerVerdict> counts = ControllerVerdicts(v);
  ASSERT_EQ(counts.size(), 3u);
  const ControllerVerdict& pd = counts[0];
  EXPECT_TRUE(pd.crashed());
  EXPECT_EQ(pd.scenario_crashes, 0);
  EXPECT_EQ(pd.scenario_runs, 2);  // recovery-45deg, hover-noise
  EXPECT_EQ(pd.fault_runs, 1);
  EXPECT_EQ(pd.fault_crashes, 1);  // fault-motor-order, expected
  ASSERT_EQ(pd.monte_carlo.size(), 2u);
  EXPECT_EQ(pd.monte_carlo[0].crashes, 3);
  EXPECT_EQ(pd.monte_carlo[0].runs, 16);
  EXPECT_EQ(pd.Badge(), "crashed: 3 of 16 Monte Carlo runs");
  // pid and lqr crashed only in the fault demonstration: still not "no crash".
  EXPECT_FALSE(counts[2].crashed());
  EXPECT_EQ(counts[2].Badge(), "crashed only in the fault demonstration");
  const auto verdicts = Verdicts(v);
  EXPECT_NE(verdicts[0].second.find("Monte Carlo recovery-45deg: 3 of 16 perturbed vehicles crashed"),
            std::string::npos) << verdicts[0].second;
  EXPECT_NE(verdicts[2].second.find("0 of 16 perturbed vehicles crashed"), std::string::npos) << verdicts[2].second;

  WriteReport(f.Inputs(), v, (f.dir / "report").string());
  const std::string html = Slurp(f.dir / "report" / "report.html");
  EXPECT_EQ(html.find(">no crash<"), std::string::npos);
  EXPECT_NE(html.find("<span class=\"badge fail\">crashed: 3 of 16 Monte Carlo runs</span>"), std::string::npos);
  const std::string md = Slurp(f.dir / "report" / "report.md");
  EXPECT_NE(md.find("**pd** (crashed: 3 of 16 Monte Carlo runs)"), std::string::npos);
  EXPECT_NE(md.find("| pd | 3 / 16 |"), std::string::npos);  // the Monte Carlo table's crash column
  const nlohmann::json m = nlohmann::json::parse(Slurp(f.dir / "report" / "metrics.json"));
  EXPECT_EQ(m["crashes"]["pd"]["monte_carlo"]["recovery-45deg"]["crashes"], 3);
  EXPECT_EQ(m["crashes"]["pd"]["crashed"], true);
  EXPECT_EQ(m["crashes"]["lqr"]["crashed"], false);
  EXPECT_EQ(m["crashes"]["lqr"]["fault_demonstration_crashes"], 1);
  EXPECT_EQ(m["monte_carlo"]["recovery-45deg"]["pd"]["crashes"], 3);
  // Which runs crashed, to fly again with --monte-carlo-case.
  EXPECT_EQ(m["monte_carlo"]["recovery-45deg"]["pd"]["crash_runs"], nlohmann::json::array({2, 7, 11}));
  EXPECT_EQ(m["monte_carlo"]["recovery-45deg"]["lqr"]["crash_runs"], nlohmann::json::array());
  EXPECT_DOUBLE_EQ(m["monte_carlo"]["recovery-45deg"]["pd"]["crash_rate"].get<double>(), 3.0 / 16);
  // The crash rate's interval is that of the crash count, 3 of 16: Wilson
  // [0.06591599071428142, 0.4300888096197414] by SciPy 1.10.1
  // (binomtest(3, 16).proportion_ci(method="wilson")); shown beside the rate
  // in report.md (and report.html) in percent.
  const nlohmann::json& ci = m["monte_carlo"]["recovery-45deg"]["pd"]["ci95"];
  EXPECT_NEAR(ci["crash_rate"][0].get<double>(), 0.06591599071428142, 1e-15);
  EXPECT_NEAR(ci["crash_rate"][1].get<double>(), 0.4300888096197414, 1e-15);
  EXPECT_NE(md.find("| pd | 3 / 16 | 18.75 % [6.592, 43.01] % |"), std::string::npos);
  EXPECT_NE(html.find("18.75 % [6.592, 43.01] %"), std::string::npos);
  // Box plots state n per controller, from the runs where the metric is defined.
  const std::string script = Slurp(f.dir / "report" / "plots" / "mc_recovery-45deg.gp");
  EXPECT_NE(script.find("\"pd\\nn = 16\" 1"), std::string::npos) << script.substr(0, 2000);
}

// Every rate of metrics.json carries the 95 % Wilson interval of the count
// it is made of (validate/binomial_interval.h): success, settled and crash
// rates of each Monte Carlo block, and the recovered rate of the verdict.
TEST(Report, EveryMonteCarloRateCarriesTheIntervalOfItsOwnCount) {
  const Fixture f;
  std::vector<MonteCarloRun> runs;
  Validation v = f.Run(&runs);
  MonteCarloResult& mc = v.monte_carlo.front();
  // Distinct counts per verdict, so a rate paired with another's count shows.
  ASSERT_EQ(runs.size(), 16u);
  for (int k = 0; k < 16; ++k) {
    MonteCarloRun& run = runs[static_cast<std::size_t>(k)];
    run.diverged[1] = k == 1 || k == 4;
    run.success[1] = !(run.diverged[1] || k == 0 || k == 9 || k == 12);
    run.settled[1] = k % 2 == 0 && k != 4 && k != 0;
  }
  mc = testing::Reduce(mc, runs);
  const nlohmann::json m = MetricsJson(v, f.gains_json);
  const auto expect_interval = [](const nlohmann::json& pair, int events, int runs, const std::string& what) {
    const RateInterval ci = WilsonInterval(events, runs);
    ASSERT_TRUE(pair.is_array() && pair.size() == 2) << what << ": " << pair;
    EXPECT_EQ(pair[0].get<double>(), ci.lo) << what;
    EXPECT_EQ(pair[1].get<double>(), ci.hi) << what;
  };
  for (const auto& [name, block] : m["monte_carlo"].items()) {
    const int runs = block["runs"];
    for (const char* controller : {"pd", "pid", "lqr"}) {
      const nlohmann::json& c = block[controller];
      const std::string where = name + " " + controller;
      expect_interval(c["ci95"]["success_rate"], c["successes"], runs, where + " success");
      expect_interval(c["ci95"]["settled_rate"], c["settled"], runs, where + " settled");
      expect_interval(c["ci95"]["crash_rate"], c["crashes"], runs, where + " crash");
    }
  }
  const nlohmann::json& pid = m["monte_carlo"]["recovery-45deg"]["pid"];
  EXPECT_EQ(pid["crashes"], 2);
  EXPECT_EQ(pid["successes"], 11);
  EXPECT_EQ(pid["settled"], 6);
  EXPECT_EQ(pid["unrecovered_runs"], nlohmann::json::array({0, 1, 4, 9, 12}));
  for (const nlohmann::json& row : m["verdict"]["ranking"]) {
    const nlohmann::json& r = row["monte_carlo"];
    expect_interval(r["ci95"]["recovered_rate"], r["recovered"], r["runs"], row["controller"].get<std::string>());
  }
}

// The verdict ranks safety before performance: the LQR of the test gains
// holds most of the best values, but with its hover-noise run marked as a
// crash the report must name another controller, in the HTML, report.md and
// metrics.json alike. The expected one is worked out here from the Monte
// Carlo counts and the margins written into the gains (pd below the floor).
TEST(Report, TheVerdictNamesASafeControllerNeverOneThatCrashed) {
  const Fixture f;
  Validation v = f.Run();
  bool marked = false;
  for (ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.name != "hover-noise") continue;
    for (ControllerRun& r : s.runs) {
      if (r.controller != "lqr") continue;
      r.run.diverged = true;
      r.run.divergence_reason = "marked as a crash by the test";
      for (auto& [output, m] : r.metrics) m.diverged = true;
      marked = true;
    }
  }
  ASSERT_TRUE(marked);
  ReportInputs inputs = f.Inputs();
  const auto margins = [](double loop, double simultaneous) {
    nlohmann::json m;
    for (const char* input : {"thrust", "tau_x", "tau_y", "tau_z"}) m[input] = {{"disk_margin", loop + 0.1}};
    m["tau_y"]["disk_margin"] = loop;
    m["simultaneous"] = {{"disk_margin", simultaneous}};
    return m;
  };
  inputs.gains["controllers"]["pd"]["margins"] = margins(0.5, 0.45);
  inputs.gains["controllers"]["pid"]["margins"] = margins(0.7, 0.65);
  inputs.gains["controllers"]["lqr"]["margins"] = margins(0.95, 0.9);

  // Worst recovered count over the two Monte Carlos (same run counts).
  const auto worst_recovered = [&v](const std::string& name) {
    int worst = 1 << 30;
    for (const MonteCarloResult& mc : v.monte_carlo) {
      const std::size_t c = static_cast<std::size_t>(
          std::find(mc.controllers.begin(), mc.controllers.end(), name) - mc.controllers.begin());
      worst = std::min(worst, mc.per_controller[c].successes);
    }
    return worst;
  };
  ASSERT_EQ(v.monte_carlo.size(), 2u);
  ASSERT_EQ(v.monte_carlo[0].runs, v.monte_carlo[1].runs);
  const std::string expected = worst_recovered("pd") > worst_recovered("pid") ? "pd" : "pid";

  WriteReport(inputs, v, (f.dir / "report").string());
  const nlohmann::json m = nlohmann::json::parse(Slurp(f.dir / "report" / "metrics.json"));
  const nlohmann::json& verdict = m["verdict"];
  EXPECT_EQ(verdict["fly"], expected) << verdict.dump(1);
  const std::string sentence = verdict["sentence"].get<std::string>();
  EXPECT_EQ(sentence.rfind("Fly " + expected + ": no crash in 2 scenarios, ", 0), 0u) << sentence;
  EXPECT_EQ(sentence.find("Fly lqr"), std::string::npos) << sentence;
  ASSERT_EQ(verdict["ranking"].size(), 3u);
  EXPECT_EQ(verdict["ranking"][2]["controller"], "lqr");
  EXPECT_EQ(verdict["ranking"][2]["eligible"], false);
  EXPECT_EQ(verdict["ranking"][2]["crashed_scenarios"], nlohmann::json::array({"hover-noise"}));
  // Against the runner-up (pd or pid): their Monte Carlo, or pd's margin when that ties.
  EXPECT_EQ(verdict["deciding_key"], worst_recovered("pd") == worst_recovered("pid") ? "disk_margin"
                                                                                     : "monte_carlo_recovered_rate");
  // The ranking's counts are the crash counts of the report.
  for (const nlohmann::json& row : verdict["ranking"]) {
    const std::string name = row["controller"];
    EXPECT_EQ(row["scenario_crashes"], m["crashes"][name]["scenario_crashes"]) << name;
    EXPECT_EQ(row["monte_carlo"]["recovered"], worst_recovered(name)) << name;
  }
  EXPECT_DOUBLE_EQ(verdict["ranking"][0]["loop_disk_margin"].get<double>(), expected == "pd" ? 0.5 : 0.7);

  // The same sentence in both report forms (HTML escapes nothing of it but '&', '<', '>', '"').
  const std::string md = Slurp(f.dir / "report" / "report.md");
  EXPECT_NE(md.find("**" + sentence + "**"), std::string::npos);
  std::string escaped;
  for (char c : sentence) escaped += c == '&' ? "&amp;" : c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '"' ? "&quot;" : std::string(1, c);
  EXPECT_NE(Slurp(f.dir / "report" / "report.html").find("<strong>" + escaped + "</strong>"), std::string::npos);
  // The old verdict's row count is gone from the cards.
  EXPECT_EQ(md.find("metric rows."), std::string::npos);

  // The new motor metrics, per run and in the Monte Carlo distributions.
  const nlohmann::json& noise = m["scenarios"]["hover-noise"]["pid"]["roll"];
  ASSERT_TRUE(noise["rms_motor_deviation"].is_number());
  EXPECT_GT(noise["rms_motor_deviation_hf"].get<double>(), 0.0);
  EXPECT_LT(noise["rms_motor_deviation_hf"].get<double>(), noise["rms_motor_deviation"].get<double>());
  EXPECT_EQ(m["monte_carlo"]["recovery-45deg"]["lqr"]["roll"]["rms_motor_deviation_hf"]["count"], 16);
  EXPECT_EQ(m["monte_carlo"]["recovery-45deg"]["lqr"]["roll"]["rms_motor_deviation"]["count"], 16);
}

TEST(Report, NoCrashOnlyWhenNothingCrashed) {
  const Fixture f;
  ValidationOptions options;
  options.scenarios = {"recovery-45deg"};
  options.monte_carlo_runs = 4;
  const Validation v = RunValidation(f.airframe, f.gains, options);
  for (const ControllerVerdict& c : ControllerVerdicts(v)) {
    EXPECT_FALSE(c.crashed()) << c.controller;
    EXPECT_EQ(c.Badge(), "no crash") << c.controller;
  }
}

TEST(Report, TheFaultScenarioSaysWhatTheWiringFaultDoes) {
  const Fixture f;
  const Validation v = f.Run();
  WriteReport(f.Inputs(), v, (f.dir / "report").string());
  const std::string md = Slurp(f.dir / "report" / "report.md");
  EXPECT_NE(md.find("Wiring fault: the commands for motors 1 and 2 are swapped."), std::string::npos);
}

TEST(Report, AFailedPlotLeavesNoPartialReport) {
  const Fixture f;
  const Validation v = f.Run();
  ReportInputs inputs = f.Inputs();
  inputs.gnuplot = "/nonexistent/gnuplot";
  EXPECT_THROW(WriteReport(inputs, v, (f.dir / "report").string()), std::runtime_error);
  EXPECT_FALSE(fs::exists(f.dir / "report"));
  if (fs::exists(f.dir)) EXPECT_TRUE(fs::is_empty(f.dir));
}

TEST(Report, OpensInHeadlessChromiumWithoutConsoleErrorsAndShowsThePlots) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) GTEST_SKIP() << "chromium not installed";
  const Fixture f;
  const Validation v = f.Run();
  const fs::path r = f.dir / "report";
  WriteReport(f.Inputs(), v, r.string());
  const std::string html = Slurp(r / "report.html");
  int data_images = 0;
  for (std::size_t p = html.find("<img"); p != std::string::npos; p = html.find("<img", p + 1)) {
    if (html.compare(html.find("src=", p) + 5, 15, "data:image/png;") == 0) ++data_images;
  }
  EXPECT_EQ(data_images, 5);
  EXPECT_EQ(html.find("src=\"plots/"), std::string::npos);  // self-contained
  EXPECT_EQ(html.find("<script"), std::string::npos);

  const fs::path profile = f.dir / "chromium-profile";
  const fs::path shot = f.dir / "screenshot.png";
  const fs::path log = f.dir / "chromium.log";
  const std::string command =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync --user-data-dir='" +
      profile.string() + "' --screenshot='" + shot.string() + "' --window-size=1280,4000 --enable-logging=stderr --v=0 'file://" +
      (r / "report.html").string() + "' >'" + log.string() + "' 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << Slurp(log);
  ASSERT_TRUE(fs::exists(shot)) << Slurp(log);
  EXPECT_GT(fs::file_size(shot), 100000u) << "a blank page compresses to a few kB";
  const std::string messages = Slurp(log);
  std::istringstream lines(messages);
  for (std::string line; std::getline(lines, line);) {
    EXPECT_EQ(line.find("CONSOLE"), std::string::npos) << line;
    EXPECT_EQ(line.find("Uncaught"), std::string::npos) << line;
    EXPECT_EQ(line.find("ERR_FILE_NOT_FOUND"), std::string::npos) << line;
  }
  if (const char* keep = std::getenv("HOVERLAB_KEEP_SCREENSHOT")) fs::copy_file(shot, keep, fs::copy_options::overwrite_existing);
}

// Phone width: the report in a 400 px wide frame (headless Chromium keeps
// its window at least 500 px wide, so a frame sets the viewport). The page
// must not be wider than the frame: tables scroll inside their own box,
// plots keep at least 600 px inside theirs. The report itself carries no
// script; the probe page around it does. The old CSS (nowrap tables, a
// two-column grid, no scroll boxes) gave a page wider than 400 px.
TEST(Report, AtPhoneWidthThePageDoesNotScrollSideways) {
  if (std::system("command -v chromium >/dev/null 2>&1") != 0) GTEST_SKIP() << "chromium not installed";
  const Fixture f;
  const Validation v = f.Run();
  const fs::path r = f.dir / "report";
  WriteReport(f.Inputs(), v, r.string());
  const fs::path probe = f.dir / "probe.html";
  std::ofstream(probe) << R"(<!DOCTYPE html><html><body style="margin:0">
<iframe id="f" src="report/report.html" style="width:400px;height:900px;border:0"></iframe>
<script>
window.addEventListener('load', function () {
  var d = document.getElementById('f').contentDocument, e = d.documentElement;
  var worst = 0, boxes = d.querySelectorAll('div.scroll, div.plotbox');
  for (var i = 0; i < boxes.length; ++i) worst = Math.max(worst, boxes[i].getBoundingClientRect().right);
  var img = d.querySelector('img.plot'), r = img ? img.getBoundingClientRect() : {width: 0, height: 0};
  document.body.setAttribute('data-probe', e.scrollWidth + ' ' + e.clientWidth + ' ' + Math.round(worst) + ' ' +
      boxes.length + ' ' + Math.round(r.width) + ' ' + Math.round(r.height) + ' ' +
      (img ? img.naturalWidth + ' ' + img.naturalHeight : '0 0'));
});
</script></body></html>)";
  const fs::path log = f.dir / "chromium-narrow.log";
  const std::string command =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
      "--disable-background-networking --disable-component-update --disable-sync --allow-file-access-from-files "
      "--user-data-dir='" + (f.dir / "chromium-profile-narrow").string() + "' --window-size=1000,1000 --dump-dom 'file://" +
      probe.string() + "' >'" + (f.dir / "dom.html").string() + "' 2>'" + log.string() + "'";
  ASSERT_EQ(std::system(command.c_str()), 0) << Slurp(log);
  const std::string dom = Slurp(f.dir / "dom.html");
  std::smatch match;
  const std::regex probe_attribute(R"re(data-probe="(\d+) (\d+) (\d+) (\d+) (\d+) (\d+) (\d+) (\d+)")re");
  ASSERT_TRUE(std::regex_search(dom, match, probe_attribute)) << dom.substr(0, 2000) << Slurp(log);
  const int scroll_width = std::stoi(match[1]), client_width = std::stoi(match[2]);
  const int rightmost_box = std::stoi(match[3]), boxes = std::stoi(match[4]);
  const double plot_width = std::stod(match[5]), plot_height = std::stod(match[6]);
  const double natural_width = std::stod(match[7]), natural_height = std::stod(match[8]);
  EXPECT_GE(client_width, 370);  // 400 px less a vertical scrollbar
  EXPECT_LE(client_width, 400);
  EXPECT_LE(scroll_width, client_width) << "the page scrolls sideways at 400 px";
  EXPECT_LE(rightmost_box, client_width);
  EXPECT_GT(boxes, 10);  // every table and plot is in a box
  EXPECT_GE(plot_width, 600) << "the plot is squeezed below a legible size";
  ASSERT_GT(natural_width, 0);
  EXPECT_NEAR(plot_height / plot_width, natural_height / natural_width, 0.01) << "the plot is squashed";
}

}  // namespace
}  // namespace hoverlab::validate
