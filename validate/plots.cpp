#include "validate/plots.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <vector>

#include "validate/report_text.h"

namespace hoverlab::validate::report {
namespace fs = std::filesystem;
namespace {

// A gnuplot script of the report, with a rough cost (data points drawn) so
// the scripts can be shared out evenly between the two gnuplot processes.
struct PlotScript {
  fs::path path;       // relative to the report root
  double cost = 0;
};

// Runs the scripts with at most two gnuplot processes in parallel (one per
// core), each taking several scripts in one session (every script starts
// with `reset`), from the report root so the scripts' relative paths hold
// and they stay reproducible there (`cd DIR && gnuplot plots/NAME.gp`).
// With `progress`, each session appends a script's cost to
// plots/gnuplot-G.progress after the script (a gnuplot -e command between
// the files) and this thread polls those files every 0.1 s.
void RunGnuplot(const std::string& program, const fs::path& root, std::vector<PlotScript> scripts,
                const std::function<void(double)>& progress) {
  if (scripts.empty()) return;
  std::sort(scripts.begin(), scripts.end(), [](const PlotScript& a, const PlotScript& b) { return a.cost > b.cost; });
  const std::size_t groups = std::min<std::size_t>(2, scripts.size());
  std::vector<std::vector<const PlotScript*>> batch(groups);
  std::vector<double> load(groups, 0.0);
  for (const PlotScript& script : scripts) {  // largest first onto the lighter batch
    const std::size_t g = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    batch[g].push_back(&script);
    load[g] += script.cost;
  }
  std::vector<int> status(groups, 0);
  std::vector<std::string> logs(groups), marks(groups);
  std::vector<std::atomic<bool>> finished(groups);
  const auto run = [&](std::size_t g) {
    logs[g] = "plots/gnuplot-" + std::to_string(g + 1) + ".log";
    marks[g] = "plots/gnuplot-" + std::to_string(g + 1) + ".progress";
    std::string command = "cd '" + root.string() + "' && " + program;
    for (const PlotScript* script : batch[g]) {
      command += " '" + script->path.string() + "'";
      if (progress) {
        char mark[200];
        std::snprintf(mark, sizeof mark, " -e \"set print '%s' append; print %.17g; unset print\"", marks[g].c_str(),
                      script->cost);
        command += mark;
      }
    }
    command += " 2>'" + logs[g] + "'";
    status[g] = std::system(command.c_str());
    finished[g] = true;
  };
  std::vector<std::thread> workers;
  for (std::size_t g = progress ? 0 : 1; g < groups; ++g) workers.emplace_back(run, g);
  if (progress) {
    double total = 0;
    for (const PlotScript& script : scripts) total += script.cost;
    const auto done_cost = [&]() {
      double done = 0;
      for (std::size_t g = 0; g < groups; ++g) {
        std::ifstream in(root / ("plots/gnuplot-" + std::to_string(g + 1) + ".progress"));
        for (double cost; in >> cost;) done += cost;
      }
      return done;
    };
    while (!std::all_of(finished.begin(), finished.end(), [](const std::atomic<bool>& f) { return f.load(); })) {
      progress(total > 0 ? std::min(1.0, done_cost() / total) : 0.0);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    progress(1.0);
  } else {
    run(0);
  }
  for (std::thread& w : workers) w.join();
  for (std::size_t g = 0; g < groups; ++g) {
    if (!marks[g].empty()) {
      std::error_code ignored;
      fs::remove(root / marks[g], ignored);
    }
    if (status[g] == 0) continue;
    std::string log;
    try {
      log = ReadBytes(root / logs[g]);
    } catch (const std::exception&) {
    }
    throw std::runtime_error("gnuplot failed (status " + std::to_string(status[g]) + "): " + log.substr(0, 600));
  }
}

// Time plots draw every k-th sample, k = ceil(samples / kMaxPlottedSamples):
// a 1100-pixel-wide plot cannot show more, and gnuplot's time grows with the
// points (attitude-altitude-steps, 15000 samples per line: 3.5x faster at k = 5). The
// CSV traces and every metric keep all samples; the report's caption says k.
constexpr std::size_t kMaxPlottedSamples = 3000;

const char* kGnuplotPreamble =
    "set terminal pngcairo size 1100,%d font 'DejaVu Sans,10' linewidth 1.2\n"
    "set output '%s'\n"
    "set datafile separator ','\n"
    "set datafile columnheaders\n"
    "set grid lc rgb '#dddddd'\n"
    "set border lc rgb '#555555'\n"
    "set key outside right top box opaque\n"
    "set lmargin 10\n";

// Roll, pitch, yaw, altitude and motor commands of every controller, overlaid.
// Paths in the script are relative to the report root.
PlotScript PlotScenario(const fs::path& root, const ScenarioOutcome& outcome, const fs::path& png) {
  std::string s = "reset\n";
  char head[600];
  std::snprintf(head, sizeof head, kGnuplotPreamble, 1400, png.string().c_str());
  s += head;
  const std::string every = "every " + std::to_string(PlotStride(outcome)) + " ";
  s += "set multiplot layout 5,1 title '" + outcome.scenario.name + "' font 'DejaVu Sans,13'\n";
  struct Panel {
    const char* label;
    int column, sp_column;
    double scale;
  };
  const Panel panels[] = {{"roll (deg)", 8, 17, 180 / std::numbers::pi},
                          {"pitch (deg)", 9, 18, 180 / std::numbers::pi},
                          {"yaw (deg)", 10, 19, 180 / std::numbers::pi},
                          {"altitude z (m)", 4, 16, 1.0}};
  for (const Panel& p : panels) {
    s += std::string("set ylabel '") + p.label + "'\nunset xlabel\n";
    std::string plot = "plot ";
    for (std::size_t i = 0; i < outcome.runs.size(); ++i) {
      const ControllerRun& r = outcome.runs[i];
      const fs::path file = fs::path("traces") / TraceFileName(outcome.scenario.name, r.controller);
      char item[700];
      std::snprintf(item, sizeof item, "'%s' %susing 1:($%d*%.17g) with lines lw 2 lc rgb '%s' title '%s%s', ",
                    file.string().c_str(), every.c_str(), p.column, p.scale, ColourOf(r.controller, i).c_str(),
                    r.controller.c_str(), r.run.diverged ? " (crashed)" : "");
      plot += item;
    }
    if (!outcome.runs.empty()) {
      const fs::path file = fs::path("traces") / TraceFileName(outcome.scenario.name, outcome.runs.front().controller);
      char item[600];
      std::snprintf(item, sizeof item, "'%s' %susing 1:($%d*%.17g) with lines dt 2 lw 1.5 lc rgb '#333333' title 'setpoint'",
                    file.string().c_str(), every.c_str(), p.sp_column, p.scale);
      plot += item;
    }
    s += plot + "\n";
  }
  s += "set xlabel 'time (s)'\nset ylabel 'motor command (0-1)'\nset yrange [-0.02:1.02]\n";
  std::string plot = "plot ";
  for (std::size_t i = 0; i < outcome.runs.size(); ++i) {
    const ControllerRun& r = outcome.runs[i];
    const fs::path file = fs::path("traces") / TraceFileName(outcome.scenario.name, r.controller);
    for (int m = 0; m < r.run.trace.rotor_count; ++m) {
      char item[700];
      std::snprintf(item, sizeof item, "'%s' %susing 1:%d with lines lw 1 lc rgb '%s' %s, ", file.string().c_str(),
                    every.c_str(),
                    20 + m, ColourOf(r.controller, i).c_str(),
                    m == 0 ? ("title '" + r.controller + " (all motors)'").c_str() : "notitle");
      plot += item;
    }
  }
  if (plot.size() > 5) plot.resize(plot.size() - 2);
  s += plot + "\nunset multiplot\n";
  const fs::path script = fs::path("plots") / (outcome.scenario.name + "_time.gp");
  WriteText(root / script, s);
  double points = 0;
  for (const ControllerRun& r : outcome.runs) points += static_cast<double>(r.run.trace.t.size()) * (5 + r.run.trace.rotor_count);
  return {script, points};
}

// One metric of a Monte Carlo panel, drawn from its summary (metric_summary.h).
struct McPanel {
  std::string title, output, metric;
  double scale = 1;
};

// The summary of controller c's panel metric; nullptr where no run defines it.
const MetricSummary* PanelSummary(const MonteCarloResult& mc, std::size_t c, const McPanel& panel) {
  if (c >= mc.per_controller.size()) return nullptr;
  const auto& metrics = mc.per_controller[c].metrics;
  const auto o = metrics.find(panel.output);
  if (o == metrics.end()) return nullptr;
  const auto m = o->second.find(panel.metric);
  return m == o->second.end() || m->second.count() == 0 ? nullptr : &m->second;
}

std::vector<McPanel> McPanels(const MonteCarloResult& mc, const Scenario& scenario) {
  std::vector<McPanel> candidates;
  for (const std::string& o : {std::string("roll"), std::string("yaw"), std::string("z")}) {
    if (std::find(scenario.outputs.begin(), scenario.outputs.end(), o) == scenario.outputs.end()) continue;
    candidates.push_back({o + " settling time (s)", o, "settling_time_s"});
  }
  candidates.push_back({"roll overshoot (%)", "roll", "overshoot_pct"});
  candidates.push_back({"roll IAE (rad s)", "roll", "iae"});
  candidates.push_back({"peak motor command (0-1)", scenario.outputs.front(), "peak_motor_command"});
  candidates.push_back({"max tilt (deg)", scenario.outputs.front(), "max_tilt_rad", 180 / std::numbers::pi});
  candidates.push_back({"z IAE (m s)", "z", "iae"});
  std::vector<McPanel> out;
  for (const McPanel& p : candidates) {
    int64_t defined = 0;
    for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
      if (const MetricSummary* summary = PanelSummary(mc, c, p)) defined += summary->count();
    }
    if (defined > 0) out.push_back(p);
    if (out.size() == 6) break;
  }
  return out;
}

// Empty path when there is nothing to plot. Paths relative to the root.
PlotScript PlotMonteCarlo(const fs::path& root, const MonteCarloResult& mc, const Scenario& scenario,
                          const fs::path& png) {
  const std::vector<McPanel> panels = McPanels(mc, scenario);
  if (panels.empty()) return {};
  std::string s = "reset\n";
  char head[600];
  std::snprintf(head, sizeof head, kGnuplotPreamble, 700, png.string().c_str());
  s += head;
  // A box from q1 to q3 with the median, whiskers from p05 to p95 and the
  // extremes as points, per controller, from the summaries: the figure does not
  // need the runs (quantiles within metric_summary.h's bound).
  s += "set key off\nset pointsize 0.6\nset style fill solid 0.35 border -1\nset boxwidth 0.5\n";
  s += "set xrange [0.4:" + std::to_string(mc.controllers.size()) + ".6]\n";
  char layout[200];
  std::snprintf(layout, sizeof layout,
                "set multiplot layout 2,3 title 'Monte Carlo: %s, %d runs per controller (whiskers p05-p95, points min and max)' font 'DejaVu Sans,13'\n",
                mc.scenario.c_str(), mc.runs);
  s += layout;
  for (std::size_t p = 0; p < panels.size(); ++p) {
    const McPanel& panel = panels[p];
    const fs::path data = fs::path("plots") / ("mc_" + mc.scenario + "_" + std::to_string(p) + ".csv");
    std::string text = "x,min,p05,q1,median,q3,p95,max\n";
    std::vector<int64_t> defined(mc.controllers.size(), 0);
    std::vector<int> row(mc.controllers.size(), -1);  // the data row of controller c
    int rows = 0;
    for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
      const MetricSummary* summary = PanelSummary(mc, c, panel);
      if (summary == nullptr) continue;
      defined[c] = summary->count();
      row[c] = rows++;
      const Distribution d = summary->Summary();
      text += std::to_string(c + 1);
      for (double v : {d.min, d.p05, d.q1, d.median, d.q3, d.p95, d.max}) text.append(",").append(Fmt(v * panel.scale, 9));
      text += "\n";
    }
    WriteText(root / data, text);
    // A controller with no value gets no box, and the title says so.
    std::string title = panel.title, missing;
    for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
      if (defined[c] == 0) missing += (missing.empty() ? "" : ", ") + mc.controllers[c];
    }
    if (!missing.empty()) title += " (none for " + missing + ")";
    s += "set title '" + title + "'\n";
    // Each box states its n: the runs where the metric is defined.
    std::string xtics = "set xtics (";
    for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
      xtics += (c ? ", \"" : "\"") + mc.controllers[c] + "\\nn = " + std::to_string(defined[c]) + "\" " +
               std::to_string(c + 1);
    }
    s += xtics + ")\n";
    std::string plot;
    for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
      if (row[c] < 0) continue;
      char item[1200];
      const std::string every = "every ::" + std::to_string(row[c]) + "::" + std::to_string(row[c]);
      const std::string colour = ColourOf(mc.controllers[c], c);
      std::snprintf(item, sizeof item,
                    "%s'%s' %s using 1:4:3:7:6 with candlesticks whiskerbars lc rgb '%s', "
                    "'' %s using 1:5:5:5:5 with candlesticks lc rgb '#000000', "
                    "'' %s using 1:2 with points pointtype 7 lc rgb '%s', '' %s using 1:8 with points pointtype 7 lc rgb '%s'",
                    plot.empty() ? "plot " : ", ", data.string().c_str(), every.c_str(), colour.c_str(), every.c_str(),
                    every.c_str(), colour.c_str(), every.c_str(), colour.c_str());
      plot += item;
    }
    // An empty panel keeps its place in the layout.
    s += (plot.empty() ? std::string("set multiplot next") : plot) + "\n";
  }
  s += "unset multiplot\n";
  const fs::path script = fs::path("plots") / ("mc_" + mc.scenario + ".gp");
  WriteText(root / script, s);
  return {script, static_cast<double>(mc.controllers.size() * panels.size())};
}

}  // namespace

std::string TraceFileName(const std::string& scenario, const std::string& controller) {
  return scenario + "_" + controller + ".csv";
}

std::size_t PlotStride(const ScenarioOutcome& outcome) {
  std::size_t samples = 0;
  for (const ControllerRun& r : outcome.runs) samples = std::max(samples, r.run.trace.t.size());
  return std::max<std::size_t>(1, (samples + kMaxPlottedSamples - 1) / kMaxPlottedSamples);
}

ReportFigures DrawFigures(const Validation& v, const fs::path& root, const std::string& gnuplot,
                          const std::function<void(double)>& progress) {
  ReportFigures figures;
  std::vector<PlotScript> scripts;
  for (const ScenarioOutcome& s : v.scenarios) {
    const std::string rel = "plots/" + s.scenario.name + "_time.png";
    scripts.push_back(PlotScenario(root, s, rel));
    figures.scenario[s.scenario.name] = rel;
  }
  for (const MonteCarloResult& mc : v.monte_carlo) {
    const Scenario* scenario = nullptr;
    for (const ScenarioOutcome& s : v.scenarios) {
      if (s.scenario.name == mc.scenario) scenario = &s.scenario;
    }
    if (scenario == nullptr) continue;
    const std::string rel = "plots/mc_" + mc.scenario + ".png";
    const PlotScript script = PlotMonteCarlo(root, mc, *scenario, rel);
    if (script.path.empty()) continue;
    scripts.push_back(script);
    figures.monte_carlo[mc.scenario] = rel;
  }
  RunGnuplot(gnuplot, root, scripts, progress);
  for (const auto& [scenario, rel] : figures.monte_carlo) {
    if (!fs::exists(root / rel)) throw std::runtime_error("gnuplot wrote no " + rel);
  }
  return figures;
}

}  // namespace hoverlab::validate::report
