#include "validate/report.h"

#include "common/output_paths.h"
#include "validate/verdict.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "linearize/linear_model.h"
#include "linearize/trim.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "common/output_paths.h"

namespace hoverlab::validate {
namespace fs = std::filesystem;
namespace {

using nlohmann::json;

// Controller colours, shared by the plots and the HTML (colour-blind safe).
std::string ColourOf(const std::string& controller, std::size_t index) {
  if (controller == "pd") return "#0072B2";
  if (controller == "pid") return "#E69F00";
  if (controller == "lqr") return "#009E73";
  static const char* kOthers[] = {"#CC79A7", "#D55E00", "#56B4E9", "#F0E442", "#000000"};
  return kOthers[index % 5];
}

std::string Fmt(double v, int digits = 4) {
  if (!std::isfinite(v)) return "—";
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

std::string Escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string Base64(const std::string& bytes) {
  static const char* kTable = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) |
                       (static_cast<unsigned char>(bytes[i + 1]) << 8) | static_cast<unsigned char>(bytes[i + 2]);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += kTable[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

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

std::string TraceFileName(const std::string& scenario, const std::string& controller) {
  return scenario + "_" + controller + ".csv";
}

void WriteTrace(const fs::path& path, const RunResult& run) {
  const Trace& t = run.trace;
  std::string out = "t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,roll_rad,pitch_rad,yaw_rad,p_rad_s,q_rad_s,r_rad_s,"
                    "sp_x_m,sp_y_m,sp_z_m,sp_roll_rad,sp_pitch_rad,sp_yaw_rad";
  for (int i = 0; i < t.rotor_count; ++i) out += ",motor" + std::to_string(i + 1);
  out += "\n";
  char buffer[64];
  for (std::size_t k = 0; k < t.t.size(); ++k) {
    std::snprintf(buffer, sizeof buffer, "%.6g", t.t[k]);
    out += buffer;
    for (double v : t.state[k]) {
      std::snprintf(buffer, sizeof buffer, ",%.9g", v);
      out += buffer;
    }
    for (double v : t.setpoint[k]) {
      std::snprintf(buffer, sizeof buffer, ",%.9g", v);
      out += buffer;
    }
    for (int i = 0; i < t.rotor_count; ++i) {
      const std::size_t j = k * static_cast<std::size_t>(t.rotor_count) + static_cast<std::size_t>(i);
      std::snprintf(buffer, sizeof buffer, ",%.6g", j < t.motor.size() ? t.motor[j] : NAN);
      out += buffer;
    }
    out += "\n";
  }
  WriteText(path, out);
}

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
// Time plots draw every k-th sample, k = ceil(samples / kMaxPlottedSamples):
// a 1100-pixel-wide plot cannot show more, and gnuplot's time grows with the
// points (attitude-altitude-steps, 15000 samples per line: 3.5x faster at k = 5). The
// CSV traces and every metric keep all samples; the report's caption says k.
constexpr std::size_t kMaxPlottedSamples = 3000;

std::size_t PlotStride(const ScenarioOutcome& outcome) {
  std::size_t samples = 0;
  for (const ControllerRun& r : outcome.runs) samples = std::max(samples, r.run.trace.t.size());
  return std::max<std::size_t>(1, (samples + kMaxPlottedSamples - 1) / kMaxPlottedSamples);
}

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

// One value per run for a Monte Carlo panel.
struct McPanel {
  std::string title, output, metric;
  double scale = 1;
};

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
    int defined = 0;
    for (const MonteCarloRun& run : mc.runs) {
      for (const auto& per_controller : run.metrics) {
        const auto it = per_controller.find(p.output);
        if (it != per_controller.end() && MetricValue(it->second, p.metric)) ++defined;
      }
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
  s += "set key off\nset style data boxplot\nset style boxplot outliers pointtype 7\nset pointsize 0.4\n"
       "set style fill solid 0.35 border -1\nset boxwidth 0.5\n";
  s += "set xrange [0.4:" + std::to_string(mc.controllers.size()) + ".6]\n";
  char layout[160];
  std::snprintf(layout, sizeof layout, "set multiplot layout 2,3 title 'Monte Carlo: %s, %zu runs per controller' font 'DejaVu Sans,13'\n",
                mc.scenario.c_str(), mc.runs.size());
  s += layout;
  for (std::size_t p = 0; p < panels.size(); ++p) {
    const McPanel& panel = panels[p];
    const fs::path data = fs::path("plots") / ("mc_" + mc.scenario + "_" + std::to_string(p) + ".csv");
    std::string text;
    for (std::size_t c = 0; c < mc.controllers.size(); ++c) text += (c ? "," : "") + mc.controllers[c];
    text += "\n";
    std::vector<int> defined(mc.controllers.size(), 0);
    for (const MonteCarloRun& run : mc.runs) {
      for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
        std::optional<double> v;
        if (c < run.metrics.size()) {
          const auto it = run.metrics[c].find(panel.output);
          if (it != run.metrics[c].end()) v = MetricValue(it->second, panel.metric);
        }
        if (v) ++defined[c];
        text += (c ? "," : "") + (v ? Fmt(*v * panel.scale, 9) : std::string("NaN"));
      }
      text += "\n";
    }
    WriteText(root / data, text);
    // gnuplot refuses a box plot of a column with no value: such a
    // controller gets no box, and the title says so.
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
      if (defined[c] == 0) continue;
      char item[600];
      std::snprintf(item, sizeof item, "%s'%s' using (%zu):%zu lc rgb '%s'", plot.empty() ? "plot " : ", ",
                    data.string().c_str(), c + 1, c + 1, ColourOf(mc.controllers[c], c).c_str());
      plot += item;
    }
    // An empty panel keeps its place in the layout.
    s += (plot.empty() ? std::string("set multiplot next") : plot) + "\n";
  }
  s += "unset multiplot\n";
  const fs::path script = fs::path("plots") / ("mc_" + mc.scenario + ".gp");
  WriteText(root / script, s);
  return {script, static_cast<double>(mc.runs.size() * mc.controllers.size() * panels.size())};
}

json Nullable(const std::optional<double>& v) { return v && std::isfinite(*v) ? json(*v) : json(nullptr); }

// Rows of a scenario's metrics table: (output or "all", metric).
struct Row {
  std::string output, metric;
  std::vector<std::optional<double>> values;  // per controller
  std::vector<bool> best;
};

const std::set<std::string> kSharedMetrics = {"peak_motor_command", "rms_motor_command", "rms_motor_deviation",
                                              "rms_motor_deviation_hf", "saturation_fraction", "max_tilt_rad",
                                              "diverged"};

std::vector<Row> MetricRows(const ScenarioOutcome& outcome) {
  std::vector<Row> rows;
  const auto add = [&](const std::string& output, const std::string& metric) {
    Row row;
    row.output = kSharedMetrics.count(metric) ? "all" : output;
    row.metric = metric;
    bool any = false;
    for (const ControllerRun& r : outcome.runs) {
      const auto it = r.metrics.find(output);
      std::optional<double> v;
      if (it != r.metrics.end()) v = MetricValue(it->second, metric);
      any = any || v.has_value();
      row.values.push_back(v);
    }
    if (!any) return;
    row.best.assign(row.values.size(), false);
    std::optional<double> best;
    for (const auto& v : row.values) {
      if (v && (!best || *v < *best)) best = v;
    }
    int defined = 0, at_best = 0;
    for (const auto& v : row.values) {
      if (v) ++defined;
      if (v && best && std::abs(*v - *best) <= 1e-9 * std::max(1.0, std::abs(*best))) ++at_best;
    }
    if (best && defined >= 2 && at_best < defined) {
      for (std::size_t i = 0; i < row.values.size(); ++i) {
        const auto& v = row.values[i];
        row.best[i] = v && std::abs(*v - *best) <= 1e-9 * std::max(1.0, std::abs(*best));
      }
    }
    rows.push_back(row);
  };
  for (const std::string& output : outcome.scenario.outputs) {
    for (const std::string& metric : MetricNames()) {
      if (!kSharedMetrics.count(metric)) add(output, metric);
    }
  }
  if (!outcome.scenario.outputs.empty()) {
    for (const std::string& metric : MetricNames()) {
      if (kSharedMetrics.count(metric)) add(outcome.scenario.outputs.front(), metric);
    }
  }
  return rows;
}

std::string UnitOf(const std::string& output, const std::string& metric) {
  const bool angle = output != "z";
  if (metric == "rise_time_s" || metric == "settling_time_s") return "s";
  if (metric == "overshoot_pct") return "%";
  if (metric == "steady_state_error") return angle ? "rad" : "m";
  if (metric == "iae") return angle ? "rad·s" : "m·s";
  if (metric == "ise") return angle ? "rad²·s" : "m²·s";
  if (metric == "max_tilt_rad") return "rad";
  if (metric == "diverged") return "0/1";
  return "0–1";
}

std::string ComplexText(const json& c) {
  if (!c.is_object() || !c.contains("re")) return c.dump();
  const double re = c.value("re", 0.0), im = c.value("im", 0.0);
  std::string out = Fmt(re, 5);
  if (std::abs(im) > 0) out += (im < 0 ? " − " : " + ") + Fmt(std::abs(im), 5) + "j";
  if (c.contains("magnitude")) out += "  (|z| " + Fmt(c.value("magnitude", 0.0), 5) + ")";
  return out;
}

void Flatten(const json& j, const std::string& prefix, std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (it.key() == "units") continue;  // unit strings: the table header says SI
      Flatten(*it, prefix.empty() ? it.key() : prefix + "." + it.key(), out);
    }
  } else if (j.is_array()) {
    if (j.size() <= 4 && std::all_of(j.begin(), j.end(), [](const json& e) { return e.is_number(); })) {
      std::string s;
      for (const json& e : j) s += (s.empty() ? "" : ", ") + Fmt(e.get<double>());
      out.emplace_back(prefix, "[" + s + "]");
    } else {
      for (std::size_t i = 0; i < j.size(); ++i) Flatten(j[i], prefix + "[" + std::to_string(i) + "]", out);
    }
  } else if (j.is_number()) {
    out.emplace_back(prefix, Fmt(j.get<double>()));
  } else if (j.is_boolean()) {
    out.emplace_back(prefix, j.get<bool>() ? "yes" : "no");
  } else if (j.is_string()) {
    out.emplace_back(prefix, j.get<std::string>());
  } else if (j.is_null()) {
    out.emplace_back(prefix, "—");
  }
}

// A side-by-side table (rows = union of flattened keys) of one field of every controller.
struct SideBySide {
  std::vector<std::string> keys;
  std::map<std::string, std::vector<std::string>> cells;  // key -> per controller
};

SideBySide FieldSideBySide(const json& gains, const std::vector<std::string>& controllers, const std::string& field) {
  SideBySide out;
  for (std::size_t c = 0; c < controllers.size(); ++c) {
    const json* node = nullptr;
    if (gains.contains("controllers") && gains["controllers"].contains(controllers[c]) &&
        gains["controllers"][controllers[c]].contains(field)) {
      node = &gains["controllers"][controllers[c]][field];
    }
    if (node == nullptr) continue;
    std::vector<std::pair<std::string, std::string>> flat;
    Flatten(*node, "", flat);
    for (const auto& [key, value] : flat) {
      if (!out.cells.count(key)) {
        out.keys.push_back(key);
        out.cells[key].assign(controllers.size(), "");
      }
      out.cells[key][c] = value;
    }
  }
  return out;
}

const ScenarioOutcome* FindOutcome(const Validation& v, const std::string& name) {
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.name == name) return &s;
  }
  return nullptr;
}

const ControllerRun* FindRun(const ScenarioOutcome& s, const std::string& controller) {
  for (const ControllerRun& r : s.runs) {
    if (r.controller == controller) return &r;
  }
  return nullptr;
}

// Worst (largest) value of a metric over the attitude outputs; nullopt if any is undefined.
std::optional<double> WorstAttitude(const ControllerRun& r, const std::string& metric) {
  std::optional<double> worst;
  for (const char* o : {"roll", "pitch", "yaw"}) {
    const auto it = r.metrics.find(o);
    if (it == r.metrics.end()) continue;
    const auto v = MetricValue(it->second, metric);
    if (!v) return std::nullopt;
    worst = worst ? std::max(*worst, *v) : *v;
  }
  return worst;
}

// Fraction of runs recovered (or, with settled, inside the 2 % band).
double SuccessRate(const MonteCarloResult& mc, std::size_t c, int* successes = nullptr, bool settled = false) {
  int ok = 0;
  for (const MonteCarloRun& run : mc.runs) {
    const std::vector<bool>& verdict = settled ? run.settled : run.success;
    if (c < verdict.size() && verdict[c]) ++ok;
  }
  if (successes) *successes = ok;
  return mc.runs.empty() ? 0 : static_cast<double>(ok) / static_cast<double>(mc.runs.size());
}

const std::string kCss = R"css(
:root { --ink:#1d2530; --muted:#5b6675; --line:#e3e7ee; --bg:#f6f8fb; --card:#fff; --good:#e4f5ec; --bad:#fde8e6; }
* { box-sizing: border-box; }
body { margin:0; font: 15px/1.5 "DejaVu Sans", "Segoe UI", Helvetica, Arial, sans-serif; color:var(--ink); background:var(--bg); }
header { background: linear-gradient(120deg,#14324a,#1f5f7a); color:#fff; padding:28px 40px 22px; }
header h1 { margin:0 0 4px; font-size:28px; letter-spacing:.3px; }
header .sub { opacity:.85; font-size:14px; }
main { max-width:1180px; margin:0 auto; padding:24px 28px 60px; }
section { background:var(--card); border:1px solid var(--line); border-radius:10px; padding:18px 24px; margin:20px 0; box-shadow:0 1px 2px rgba(20,40,60,.05); }
h2 { margin:0 0 12px; font-size:21px; color:#14324a; }
h3 { margin:18px 0 8px; font-size:16px; color:#244a66; }
.cards { display:flex; gap:16px; flex-wrap:wrap; }
.card { flex:1 1 300px; border:1px solid var(--line); border-left:8px solid #888; border-radius:8px; padding:12px 16px; background:#fff; }
.card h3 { margin:0 0 6px; font-size:18px; }
.card p { margin:4px 0; font-size:14px; }
.badge { display:inline-block; padding:1px 9px; border-radius:10px; font-size:12px; font-weight:bold; margin-left:6px; vertical-align:middle; }
.ok { background:#d9f2e4; color:#11623a; } .fail { background:#fbdcd8; color:#8c1d12; } .expected { background:#eceff3; color:#33475b; } .best { background:#fff1c9; color:#7a5600; }
.claim { border-left:5px solid #1f5f7a; background:#eef5f9; padding:10px 14px; border-radius:6px; margin:10px 0; }
table { border-collapse:collapse; width:100%; font-size:13.5px; margin:8px 0 4px; }
th, td { border-bottom:1px solid var(--line); padding:5px 8px; text-align:right; white-space:nowrap; }
th:first-child, td:first-child, th.l, td.l { text-align:left; }
thead th { background:#f0f3f7; color:#33475b; position:sticky; top:0; }
tbody tr:nth-child(even) { background:#fafbfd; }
td.win { background:var(--good); font-weight:bold; }
td.win::after { content:" ★"; color:#1b8a4c; }
td.crash { background:var(--bad); }
.swatch { display:inline-block; width:12px; height:12px; border-radius:3px; margin-right:6px; vertical-align:-1px; }
.scroll { max-width:100%; overflow-x:auto; }
.plotbox { max-width:100%; overflow-x:auto; margin:8px 0; }
img.plot { display:block; width:100%; min-width:600px; height:auto; border:1px solid var(--line); border-radius:6px; background:#fff; }
.muted { color:var(--muted); font-size:13px; }
ul.warn li { color:#8a5300; }
.grid2 { display:grid; grid-template-columns: 1fr 1fr; gap: 18px; }
code { background:#eef1f5; padding:1px 5px; border-radius:4px; font-size:12.5px; }
p, li, .sub { overflow-wrap:anywhere; }
@media (max-width: 820px) { .grid2 { grid-template-columns: 1fr; } }
@media (max-width: 600px) {
  header { padding:16px 14px 12px; } header h1 { font-size:21px; }
  main { padding:10px 8px 40px; } section { padding:12px 12px; }
  .card { flex-basis:100%; }
}
)css";

struct Figure {
  std::string title, file;  // file relative to the report dir
};

// Every table and plot in a box that scrolls sideways on its own, so a
// phone-width window (400 px) scrolls the table, never the page.
std::string WrapForNarrowScreens(const std::string& html) {
  std::string out;
  out.reserve(html.size() + 4096);
  std::size_t at = 0;
  while (true) {
    const std::size_t table = html.find("<table>", at), plot = html.find("<img class=\"plot\"", at);
    const std::size_t next = std::min(table, plot);
    if (next == std::string::npos) break;
    out.append(html, at, next - at);
    const bool is_table = next == table;
    const std::size_t end = is_table ? html.find("</table>", next) + 8 : html.find('>', next) + 1;
    out += is_table ? "<div class=\"scroll\">" : "<div class=\"plotbox\">";
    out.append(html, next, end - next);
    out += "</div>";
    at = end;
  }
  out.append(html, at, std::string::npos);
  return out;
}

}  // namespace

std::vector<std::complex<double>> OpenLoopPoles(const model::Airframe& airframe, std::string& note) {
  try {
    linearize::LinearizeOptions options;
    options.motors = true;
    const linearize::LinearModel lm = linearize::Linearize(airframe, options);
    Eigen::EigenSolver<Eigen::MatrixXd> solver(lm.A, false);
    std::vector<std::complex<double>> poles;
    for (int i = 0; i < solver.eigenvalues().size(); ++i) poles.push_back(solver.eigenvalues()(i));
    std::sort(poles.begin(), poles.end(), [](const auto& a, const auto& b) {
      return a.real() != b.real() ? a.real() < b.real() : a.imag() < b.imag();
    });
    note = "eigenvalues of A of the " + std::to_string(lm.A.rows()) +
           "-state hover model with motor lag (linearize/, virtual inputs)";
    return poles;
  } catch (const InternalError&) {
    throw;  // a bug, not a property of this vehicle: not for the report to absorb
  } catch (const std::exception& e) {
    note = std::string("linear model not available: ") + e.what();
    return {};
  }
}

json MetricsJson(const Validation& v, const json& gains) {
  json out;
  out["hoverlab_version"] = Version();
  out["airframe_sha256"] = v.airframe_sha256;
  out["gains_sha256"] = v.gains_sha256;
  json crashes = json::object();
  for (const ControllerVerdict& c : ControllerVerdicts(v)) {
    json mc = json::object();
    for (const ControllerVerdict::MonteCarloCount& m : c.monte_carlo) mc[m.scenario] = {{"runs", m.runs}, {"crashes", m.crashes}};
    crashes[c.controller] = {{"scenario_runs", c.scenario_runs}, {"scenario_crashes", c.scenario_crashes},
                             {"fault_demonstration_runs", c.fault_runs},
                             {"fault_demonstration_crashes", c.fault_crashes}, {"monte_carlo", mc},
                             {"crashed", c.crashed()}};
  }
  out["crashes"] = crashes;
  json scenarios = json::object();
  for (const ScenarioOutcome& s : v.scenarios) {
    json per_controller = json::object();
    for (const ControllerRun& r : s.runs) {
      json per_output = json::object();
      for (const std::string& output : s.scenario.outputs) {
        json m = json::object();
        const OutputMetrics& om = r.metrics.at(output);
        for (const std::string& metric : MetricNames()) {
          if (metric == "diverged") m[metric] = om.diverged;
          else m[metric] = Nullable(MetricValue(om, metric));
        }
        per_output[output] = m;
      }
      per_controller[r.controller] = per_output;
    }
    scenarios[s.scenario.name] = per_controller;
  }
  out["scenarios"] = scenarios;
  if (!v.monte_carlo.empty()) {
    json mcs = json::object();
    for (const MonteCarloResult& mc : v.monte_carlo) {
      json j;
      j["runs"] = mc.runs.size();
      j["seed"] = mc.seed;
      j["threads"] = mc.threads;
      const Scenario* scenario = nullptr;
      for (const ScenarioOutcome& s : v.scenarios) {
        if (s.scenario.name == mc.scenario) scenario = &s.scenario;
      }
      for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
        json jc;
        int successes = 0;
        jc["success_rate"] = SuccessRate(mc, c, &successes);
        jc["successes"] = successes;
        int settled = 0;
        jc["settled_rate"] = SuccessRate(mc, c, &settled, true);
        jc["settled"] = settled;
        const int crashed = CrashCount(mc, c);
        jc["crashes"] = crashed;
        jc["crash_rate"] = mc.runs.empty() ? 0.0 : static_cast<double>(crashed) / static_cast<double>(mc.runs.size());
        const std::vector<std::string> outputs =
            scenario ? scenario->outputs : std::vector<std::string>{"roll", "pitch", "yaw", "z"};
        for (const std::string& output : outputs) {
          json jo;
          for (const std::string& metric : MetricNames()) {
            std::vector<double> values;
            for (const MonteCarloRun& run : mc.runs) {
              if (c >= run.metrics.size()) continue;
              const auto it = run.metrics[c].find(output);
              if (it == run.metrics[c].end()) continue;
              if (const auto val = MetricValue(it->second, metric); val && std::isfinite(*val)) values.push_back(*val);
            }
            const Distribution d = Summarise(values);
            json jd = {{"count", d.count}};
            if (d.count > 0) {
              jd["mean"] = d.mean; jd["min"] = d.min; jd["p05"] = d.p05; jd["q1"] = d.q1;
              jd["median"] = d.median; jd["q3"] = d.q3; jd["p95"] = d.p95; jd["max"] = d.max;
            }
            jo[metric] = jd;
          }
          jc[output] = jo;
        }
        j[mc.controllers[c]] = jc;
      }
      mcs[mc.scenario] = j;
    }
    out["monte_carlo"] = mcs;
  }
  out["verdict"] = RankingJson(RankControllers(GatherEvidence(v, gains)));
  return out;
}

std::string RecoveryClaim(const Validation& v) {
  const ScenarioOutcome* s = FindOutcome(v, "recovery-45deg");
  if (s == nullptr) return "";
  const ControllerRun* lqr = FindRun(*s, "lqr");
  const ControllerRun* pd = FindRun(*s, "pd");
  if (lqr == nullptr || pd == nullptr) return "";
  const auto settle = WorstAttitude(*lqr, "settling_time_s");
  const auto over_lqr = WorstAttitude(*lqr, "overshoot_pct");
  const auto over_pd = WorstAttitude(*pd, "overshoot_pct");
  std::string out = "\"Four-Rotor Aerial Robot\" claims LQR settles in under 2 s from π/4 with less overshoot than PD. Here: ";
  if (lqr->run.diverged) return out + "LQR crashed (" + lqr->run.divergence_reason + "), so the claim does not hold.";
  if (!settle) return out + "LQR did not settle within the 5 s run on every axis, so the claim does not hold.";
  out += "LQR settles (2 % band, worst of roll/pitch/yaw) in " + Fmt(*settle, 3) + " s";
  out += *settle < 2.0 ? " (under 2 s: holds)" : " (not under 2 s: does not hold)";
  if (over_lqr && over_pd) {
    out += "; worst overshoot LQR " + Fmt(*over_lqr, 3) + " % vs PD " + Fmt(*over_pd, 3) + " %";
    out += *over_lqr < *over_pd ? " (less: holds)." : " (not less: does not hold).";
  } else {
    out += ".";
  }
  return out;
}

std::vector<std::string> WinnersByMetric(const Validation& v) {
  std::map<std::string, std::map<std::string, int>> wins;  // metric -> controller -> count
  std::map<std::string, int> rows;
  for (const ScenarioOutcome& s : v.scenarios) {
    if (s.scenario.expect_crash) continue;
    for (const Row& row : MetricRows(s)) {
      bool any = false;
      for (std::size_t i = 0; i < row.best.size(); ++i) {
        if (row.best[i]) {
          wins[row.metric][s.runs[i].controller]++;
          any = true;
        }
      }
      if (any) rows[row.metric]++;
    }
  }
  std::vector<std::string> out;
  for (const std::string& metric : MetricNames()) {
    if (!rows.count(metric)) continue;
    std::string line = metric + ": ";
    std::vector<std::pair<int, std::string>> ranked;
    for (const auto& [controller, n] : wins[metric]) ranked.emplace_back(-n, controller);
    std::sort(ranked.begin(), ranked.end());
    for (std::size_t i = 0; i < ranked.size(); ++i) {
      line += (i ? ", " : "") + ranked[i].second + " " + std::to_string(-ranked[i].first);
    }
    out.push_back(line + " (best of " + std::to_string(rows[metric]) + " rows)");
  }
  return out;
}

bool ControllerVerdict::crashed() const {
  if (scenario_crashes > 0) return true;
  for (const MonteCarloCount& mc : monte_carlo) {
    if (mc.crashes > 0) return true;
  }
  return false;
}

std::string ControllerVerdict::Badge() const {
  if (crashed()) {
    std::string parts;
    if (scenario_crashes > 0) {
      parts = std::to_string(scenario_crashes) + " of " + std::to_string(scenario_runs) + " scenarios";
    }
    for (const MonteCarloCount& mc : monte_carlo) {
      if (mc.crashes == 0) continue;
      parts += (parts.empty() ? "" : ", ") + std::to_string(mc.crashes) + " of " + std::to_string(mc.runs) +
               " Monte Carlo runs";
    }
    return "crashed: " + parts;
  }
  if (fault_crashes > 0) return "crashed only in the fault demonstration";
  return "no crash";
}

std::vector<ControllerVerdict> ControllerVerdicts(const Validation& v) {
  std::vector<ControllerVerdict> out;
  for (const std::string& name : v.controllers) {
    ControllerVerdict c;
    c.controller = name;
    for (const ScenarioOutcome& s : v.scenarios) {
      const ControllerRun* r = FindRun(s, name);
      if (r == nullptr) continue;
      if (s.scenario.expect_crash) {
        ++c.fault_runs;
        if (r->run.diverged) ++c.fault_crashes;
        continue;
      }
      ++c.scenario_runs;
      if (r->run.diverged) {
        ++c.scenario_crashes;
        c.crashed_scenarios.push_back(s.scenario.name + " (" + r->run.divergence_reason + ")");
      }
    }
    for (const MonteCarloResult& mc : v.monte_carlo) {
      const auto it = std::find(mc.controllers.begin(), mc.controllers.end(), name);
      if (it == mc.controllers.end()) continue;
      const std::size_t ci = static_cast<std::size_t>(it - mc.controllers.begin());
      ControllerVerdict::MonteCarloCount count;
      count.scenario = mc.scenario;
      count.runs = static_cast<int>(mc.runs.size());
      count.crashes = CrashCount(mc, ci);
      SuccessRate(mc, ci, &count.recovered);
      SuccessRate(mc, ci, &count.settled, true);
      c.monte_carlo.push_back(count);
    }
    out.push_back(c);
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> Verdicts(const Validation& v) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const ControllerVerdict& c : ControllerVerdicts(v)) {
    const std::string& name = c.controller;
    std::string text;
    if (c.scenario_crashes == 0) {
      text = c.scenario_runs == 1 ? std::string("Flew its one scenario without a crash.")
                                  : "Flew all " + std::to_string(c.scenario_runs) + " scenarios without a crash.";
    } else {
      text = "Crashed in " + std::to_string(c.scenario_crashes) + " of " + std::to_string(c.scenario_runs) +
             " scenarios: ";
      for (std::size_t i = 0; i < c.crashed_scenarios.size(); ++i) text += (i ? "; " : "") + c.crashed_scenarios[i];
      text += ". Do not fly it as it is.";
    }
    if (c.fault_runs > 0) {
      text += " Fault demonstrations: crashed in " + std::to_string(c.fault_crashes) + " of " +
              std::to_string(c.fault_runs) + " (expected; not counted above).";
    }
    for (const ControllerVerdict::MonteCarloCount& mc : c.monte_carlo) {
      text += " Monte Carlo " + mc.scenario + ": " + std::to_string(mc.crashes) + " of " + std::to_string(mc.runs) +
              " perturbed vehicles crashed; " + std::to_string(mc.recovered) + " recovered (" +
              Fmt(100.0 * mc.recovered / std::max(1, mc.runs), 4) + " %), " + std::to_string(mc.settled) +
              " settled inside 2 % of the step.";
    }
    if (const ScenarioOutcome* s = FindOutcome(v, "recovery-45deg")) {
      if (const ControllerRun* r = FindRun(*s, name); r && !r->run.diverged) {
        const auto settle = WorstAttitude(*r, "settling_time_s");
        const auto over = WorstAttitude(*r, "overshoot_pct");
        text += " From π/4 (nominal vehicle) it ";
        text += settle ? "settles in " + Fmt(*settle, 3) + " s" : std::string("does not settle within the run");
        if (over) text += " with " + Fmt(*over, 3) + " % worst overshoot";
        text += ".";
      }
    }
    if (const ScenarioOutcome* s = FindOutcome(v, "hover-noise")) {
      if (const ControllerRun* r = FindRun(*s, name); r && !r->run.diverged) {
        const auto it = r->metrics.find("roll");
        if (it != r->metrics.end()) {
          const MotorMetrics& motor = it->second.motor;
          text += " With sensor noise (hover-noise) its motor commands deviate from trim by RMS " +
                  (motor.rms_motor_deviation ? Fmt(*motor.rms_motor_deviation, 3) : std::string("—")) + " (RMS " +
                  Fmt(motor.rms_motor_deviation_hf, 3) + " above " + Fmt(MotorMetricOptions{}.high_pass_corner_hz, 3) +
                  " Hz; the command's own RMS " + Fmt(motor.rms_motor_command, 3) + " is the hover level), saturated " +
                  Fmt(100 * motor.saturation_fraction, 3) + " % of the time.";
        }
      }
    }
    out.emplace_back(name, text);
  }
  return out;
}

namespace {

std::string OptionalText(const std::optional<double>& v, int digits = 3) {
  if (!v) return "—";
  if (std::isinf(*v)) return "never";
  return Fmt(*v, digits);
}

// The ranking as table rows: place, controller, then the keys in ranking order.
std::vector<std::vector<std::string>> RankingRows(const Ranking& ranking) {
  std::vector<std::vector<std::string>> rows;
  for (const RankedController& r : ranking.order) {
    const ControllerEvidence& e = r.evidence;
    std::string mc = "—";
    if (e.has_monte_carlo()) {
      mc = Fmt(100 * e.recovered_rate(), 4) + " % (" + std::to_string(e.monte_carlo_recovered) + " / " +
           std::to_string(e.monte_carlo_runs) + ", " + std::to_string(e.monte_carlo_crashes) + " crashed)";
    }
    rows.push_back({std::to_string(r.place), e.controller, r.eligible ? "yes" : "no",
                    std::to_string(e.scenario_crashes) + " / " + std::to_string(e.scenario_runs), mc,
                    OptionalText(e.loop_disk_margin), OptionalText(e.simultaneous_disk_margin),
                    OptionalText(e.settling_time_s), OptionalText(e.overshoot_pct),
                    OptionalText(e.tracking_iae_ratio), OptionalText(e.rms_motor_deviation_hf),
                    std::to_string(r.performance_score)});
  }
  return rows;
}

// The verdict's head: which controller to fly, the ranking behind it, and how it ranks.
void WriteRanking(const Ranking& ranking, std::ostringstream& html, std::ostringstream& md) {
  html << "<div class=\"claim\"><strong>" << Escape(ranking.sentence) << "</strong></div>";
  md << "**" << ranking.sentence << "**\n\n";
  const std::vector<std::string> head = {"place", "controller", "eligible (no scenario crash)", "scenario crashes",
                                         "Monte Carlo recovered (worst)", "disk margin, loop at a time",
                                         "disk margin, simultaneous", "worst settling (s)", "worst overshoot (%)",
                                         "IAE / best IAE", "motor deviation above " +
                                             Fmt(MotorMetricOptions{}.high_pass_corner_hz, 3) + " Hz",
                                         "performance places"};
  html << "<table><thead><tr>";
  md << "|";
  for (const std::string& h : head) {
    html << "<th>" << Escape(h) << "</th>";
    md << " " << h << " |";
  }
  html << "</tr></thead><tbody>";
  md << "\n|";
  for (std::size_t i = 0; i < head.size(); ++i) md << (i < 2 ? "---|" : "---:|");
  md << "\n";
  for (const std::vector<std::string>& row : RankingRows(ranking)) {
    html << "<tr>";
    md << "|";
    for (const std::string& cell : row) {
      html << "<td>" << Escape(cell) << "</td>";
      md << " " << cell << " |";
    }
    html << "</tr>";
    md << "\n";
  }
  html << "</tbody></table>";
  const std::string how =
      "Ranked by safety first: crashes in the nominal scenarios (a controller with any is not safe to fly), then the "
      "lowest Monte Carlo recovered rate, then the disk margins of gains.json against the " +
      Fmt(ranking.disk_margin_floor, 3) +
      " floor (above it margins do not order); then performance: the places on worst settling, worst overshoot, "
      "IAE relative to the best, and the high-frequency motor deviation, summed (smaller is better).";
  html << "<p class=\"muted\">" << Escape(how) << "</p>";
  md << "\n" << how << "\n\n";
}

}  // namespace

void WriteReportInto(const ReportInputs& inputs, const Validation& v, const std::string& dir) {
  const fs::path temp(dir);
  {
    fs::create_directories(temp / "traces");
    fs::create_directories(temp / "plots");
    std::vector<Figure> figures;
    std::map<std::string, std::string> scenario_figure, mc_figure;
    std::vector<PlotScript> scripts;
    for (const ScenarioOutcome& s : v.scenarios) {
      for (const ControllerRun& r : s.runs) WriteTrace(temp / "traces" / TraceFileName(s.scenario.name, r.controller), r.run);
      const std::string rel = "plots/" + s.scenario.name + "_time.png";
      scripts.push_back(PlotScenario(temp, s, rel));
      scenario_figure[s.scenario.name] = rel;
    }
    for (const MonteCarloResult& mc : v.monte_carlo) {
      const Scenario* scenario = nullptr;
      for (const ScenarioOutcome& s : v.scenarios) {
        if (s.scenario.name == mc.scenario) scenario = &s.scenario;
      }
      if (scenario == nullptr) continue;
      const std::string rel = "plots/mc_" + mc.scenario + ".png";
      const PlotScript script = PlotMonteCarlo(temp, mc, *scenario, rel);
      if (script.path.empty()) continue;
      scripts.push_back(script);
      mc_figure[mc.scenario] = rel;
    }
    RunGnuplot(inputs.gnuplot, temp, scripts, inputs.progress);
    for (const auto& [scenario, rel] : mc_figure) {
      if (!fs::exists(temp / rel)) throw std::runtime_error("gnuplot wrote no " + rel);
    }
    // Plot scripts and their data stay beside the images (reproducible with gnuplot).
    WriteText(temp / "metrics.json", MetricsJson(v, inputs.gains).dump(2) + "\n");

    const auto verdicts = Verdicts(v);
    const std::string claim = RecoveryClaim(v);
    const auto winners = WinnersByMetric(v);
    const model::Airframe* af = inputs.airframe;

    std::ostringstream html, md;
    html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
         << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
         << "<link rel=\"icon\" href=\"data:,\">"
         << "<title>hoverlab validation: " << Escape(v.airframe_name) << "</title><style>" << kCss
         << "</style></head><body>\n";
    html << "<header><h1>Validation report — " << Escape(v.airframe_name) << "</h1><div class=\"sub\">"
         << "Closed-loop nonlinear simulation, firmware core in the loop (" << NumericName(v.numeric) << ", "
         << Fmt(v.loop_rate_hz) << " Hz) · hoverlab " << Version() << " · airframe sha256 "
         << Escape(v.airframe_sha256.substr(0, 16)) << "… · gains sha256 " << Escape(v.gains_sha256.substr(0, 16))
         << "…</div></header><main>\n";
    md << "# Validation report — " << v.airframe_name << "\n\n"
       << "Closed-loop nonlinear simulation with the firmware core in the loop (" << NumericName(v.numeric) << ", "
       << Fmt(v.loop_rate_hz) << " Hz). hoverlab " << Version() << ", airframe sha256 `" << v.airframe_sha256
       << "`, gains sha256 `" << v.gains_sha256 << "`.\n\n";

    // Verdicts first: what a user wants to know.
    html << "<section><h2>Verdict</h2>";
    md << "## Verdict\n\n";
    WriteRanking(RankControllers(GatherEvidence(v, inputs.gains)), html, md);
    html << "<div class=\"cards\">";
    const std::vector<ControllerVerdict> counts = ControllerVerdicts(v);
    for (std::size_t i = 0; i < verdicts.size(); ++i) {
      const auto& [name, text] = verdicts[i];
      const ControllerVerdict& c = counts[i];
      const char* kind = c.crashed() ? "fail" : c.fault_crashes > 0 ? "expected" : "ok";
      html << "<div class=\"card\" style=\"border-left-color:" << ColourOf(name, i) << "\"><h3>" << Escape(name)
           << "<span class=\"badge " << kind << "\">" << Escape(c.Badge()) << "</span></h3><p>" << Escape(text)
           << "</p></div>";
      md << "- **" << name << "** (" << c.Badge() << "): " << text << "\n";
    }
    html << "</div>";
    if (!claim.empty()) {
      html << "<div class=\"claim\">" << Escape(claim) << "</div>";
      md << "\n> " << claim << "\n";
    }
    if (!winners.empty()) {
      html << "<h3>Best value per metric</h3><p class=\"muted\">A count of table rows, not the verdict: a controller "
              "that crashed can hold the best value of a row.</p><table><thead><tr><th>metric</th><th "
              "class=\"l\">best-value count per controller</th></tr></thead><tbody>";
      md << "\n### Best value per metric\n\nA count of table rows, not the verdict.\n\n";
      for (const std::string& w : winners) {
        const auto colon = w.find(':');
        html << "<tr><td>" << Escape(w.substr(0, colon)) << "</td><td class=\"l\">" << Escape(w.substr(colon + 2))
             << "</td></tr>";
        md << "- " << w << "\n";
      }
      html << "</tbody></table>";
    }
    for (const std::string& note : v.notes) {
      html << "<p class=\"muted\">Note: " << Escape(note) << "</p>";
      md << "\nNote: " << note << "\n";
    }
    html << "</section>\n";
    md << "\n";

    // Airframe and linear model.
    html << "<section><h2>Airframe</h2>";
    md << "## Airframe\n\n";
    if (af != nullptr) {
      const Eigen::Matrix3d& I = af->mass.inertia_kg_m2;
      html << "<div class=\"grid2\"><table><tbody>"
           << "<tr><td>name</td><td>" << Escape(af->name) << "</td></tr>"
           << "<tr><td>mass</td><td>" << Fmt(af->mass.mass_kg) << " kg</td></tr>"
           << "<tr><td>inertia Ixx, Iyy, Izz</td><td>" << Fmt(I(0, 0)) << ", " << Fmt(I(1, 1)) << ", " << Fmt(I(2, 2))
           << " kg·m² (" << Escape(af->mass.inertia_source) << ")</td></tr>"
           << "<tr><td>rotors</td><td>" << af->rotor_count() << "</td></tr>";
      md << "| quantity | value |\n|---|---|\n| name | " << af->name << " |\n| mass | " << Fmt(af->mass.mass_kg)
         << " kg |\n| inertia Ixx, Iyy, Izz | " << Fmt(I(0, 0)) << ", " << Fmt(I(1, 1)) << ", " << Fmt(I(2, 2))
         << " kg·m² |\n| rotors | " << af->rotor_count() << " |\n";
      try {
        const linearize::HoverTrim trim = linearize::SolveHoverTrim(*af);
        html << "<tr><td>hover speed</td><td>" << Fmt(trim.rotor_speed_rad_s.mean()) << " rad/s ("
             << Fmt(trim.rotor_speed_rad_s.mean() * 60 / (2 * std::numbers::pi)) << " rpm)</td></tr>"
             << "<tr><td>hover throttle</td><td>" << Fmt(100 * trim.throttle.mean(), 3) << " %</td></tr>"
             << "<tr><td>thrust / weight</td><td>" << Fmt(trim.thrust_to_weight, 3) << "</td></tr>";
        md << "| hover speed | " << Fmt(trim.rotor_speed_rad_s.mean()) << " rad/s |\n| hover throttle | "
           << Fmt(100 * trim.throttle.mean(), 3) << " % |\n| thrust / weight | " << Fmt(trim.thrust_to_weight, 3)
           << " |\n";
      } catch (const InternalError&) {
        throw;  // a bug, not a property of this vehicle: not for the report to absorb
      } catch (const std::exception& e) {
        html << "<tr><td>hover trim</td><td>" << Escape(e.what()) << "</td></tr>";
      }
      html << "</tbody></table><div>";
      if (!af->warnings.empty()) {
        html << "<h3>Warnings</h3><ul class=\"warn\">";
        md << "\nWarnings:\n\n";
        for (const model::Warning& w : af->warnings) {
          html << "<li><code>" << Escape(w.key) << "</code> " << Escape(w.message) << "</li>";
          md << "- `" << w.key << "`: " << w.message << "\n";
        }
        html << "</ul>";
      } else {
        html << "<p class=\"muted\">The airframe loader raised no warnings.</p>";
      }
      html << "</div></div>";
    }
    html << "<h3>Linear model poles</h3><p class=\"muted\">" << Escape(inputs.open_loop_note) << "</p>";
    md << "\n### Linear model poles\n\n" << inputs.open_loop_note << ":\n\n";
    if (!inputs.open_loop_poles.empty()) {
      html << "<p>";
      for (std::size_t i = 0; i < inputs.open_loop_poles.size(); ++i) {
        const auto& p = inputs.open_loop_poles[i];
        const std::string text = Fmt(p.real(), 4) + (std::abs(p.imag()) > 1e-9 ? (p.imag() < 0 ? " − " : " + ") + Fmt(std::abs(p.imag()), 4) + "j" : "");
        html << (i ? " · " : "") << "<code>" << Escape(text) << "</code>";
        md << (i ? ", " : "") << "`" << text << "`";
      }
      html << "</p>";
      md << "\n";
    }
    html << "</section>\n";
    md << "\n";

    // Controllers side by side.
    html << "<section><h2>Controllers side by side</h2><p class=\"muted\">From " << Escape(v.gains_path)
         << ". Gains in SI units (docs/gains-format.md).</p>";
    md << "## Controllers side by side\n\nFrom `" << v.gains_path << "`.\n\n";
    // State-feedback gains as matrices (rows: virtual inputs; columns: states).
    for (const std::string& name : v.controllers) {
      const json& g = inputs.gains;
      if (!g.contains("controllers") || !g["controllers"].contains(name)) continue;
      const json& ctl = g["controllers"][name];
      for (const char* field : {"K", "Ki"}) {
        if (!ctl.contains(field) || !ctl[field].is_array() || ctl[field].empty()) continue;
        const json& rows = ctl[field];
        std::vector<std::string> columns;
        const char* kStates[] = {"x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r"};
        const char* kInputs[] = {"thrust", "τx", "τy", "τz"};
        for (std::size_t j = 0; j < rows[0].size(); ++j) {
          if (std::string(field) == "K" && j < 12) columns.push_back(kStates[j]);
          else if (ctl.contains("integral_outputs") && j < ctl["integral_outputs"].size())
            columns.push_back("∫" + ctl["integral_outputs"][j].get<std::string>());
          else columns.push_back(std::to_string(j));
        }
        html << "<h3>" << Escape(name) << " " << field << "</h3><table><thead><tr><th>input</th>";
        md << "### " << name << " " << field << "\n\n| input |";
        for (const auto& c : columns) {
          html << "<th>" << Escape(c) << "</th>";
          md << " " << c << " |";
        }
        html << "</tr></thead><tbody>";
        md << "\n|---|";
        for (std::size_t j = 0; j < columns.size(); ++j) md << "---:|";
        md << "\n";
        for (std::size_t i = 0; i < rows.size(); ++i) {
          html << "<tr><td>" << (i < 4 ? kInputs[i] : "?") << "</td>";
          md << "| " << (i < 4 ? kInputs[i] : "?") << " |";
          for (const json& e : rows[i]) {
            const double x = e.is_number() ? e.get<double>() : NAN;
            const std::string text = std::abs(x) < 1e-9 ? "0" : Fmt(x);
            html << "<td>" << text << "</td>";
            md << " " << text << " |";
          }
          html << "</tr>";
          md << "\n";
        }
        html << "</tbody></table>";
        md << "\n";
      }
    }
    for (const char* field : {"axes", "closed_loop_eigenvalues", "margins", "design"}) {
      SideBySide table;
      if (std::string(field) == "closed_loop_eigenvalues") {
        // Eigenvalues as complex text, one row per index.
        for (std::size_t c = 0; c < v.controllers.size(); ++c) {
          const json& g = inputs.gains;
          if (!g.contains("controllers") || !g["controllers"].contains(v.controllers[c])) continue;
          const json& ctl = g["controllers"][v.controllers[c]];
          if (!ctl.contains(field) || !ctl[field].is_array()) continue;
          for (std::size_t i = 0; i < ctl[field].size(); ++i) {
            const std::string key = "λ" + std::to_string(i + 1);
            if (!table.cells.count(key)) {
              table.keys.push_back(key);
              table.cells[key].assign(v.controllers.size(), "");
            }
            table.cells[key][c] = ComplexText(ctl[field][i]);
          }
        }
      } else {
        table = FieldSideBySide(inputs.gains, v.controllers, field);
      }
      if (table.keys.empty()) continue;
      const std::string title = std::string(field) == "axes" ? "PD/PID axis gains"
                                : std::string(field) == "K" ? "LQR state feedback K (rows: thrust, τx, τy, τz; columns: x y z vx vy vz roll pitch yaw p q r)"
                                : std::string(field) == "Ki" ? "LQR integral gains Ki"
                                : std::string(field) == "closed_loop_eigenvalues" ? "Closed-loop poles"
                                : std::string(field) == "margins" ? "Stability margins" : "Design targets";
      html << "<h3>" << Escape(title) << "</h3><table><thead><tr><th>entry</th>";
      md << "### " << title << "\n\n| entry |";
      for (std::size_t c = 0; c < v.controllers.size(); ++c) {
        html << "<th><span class=\"swatch\" style=\"background:" << ColourOf(v.controllers[c], c) << "\"></span>"
             << Escape(v.controllers[c]) << "</th>";
        md << " " << v.controllers[c] << " |";
      }
      html << "</tr></thead><tbody>";
      md << "\n|---|";
      for (std::size_t c = 0; c < v.controllers.size(); ++c) md << "---|";
      md << "\n";
      for (const std::string& key : table.keys) {
        html << "<tr><td>" << Escape(key) << "</td>";
        md << "| " << key << " |";
        for (const std::string& cell : table.cells[key]) {
          html << "<td>" << Escape(cell) << "</td>";
          md << " " << cell << " |";
        }
        html << "</tr>";
        md << "\n";
      }
      html << "</tbody></table>";
      md << "\n";
    }
    html << "</section>\n";

    // Scenarios.
    for (const ScenarioOutcome& s : v.scenarios) {
      html << "<section><h2>Scenario " << Escape(s.scenario.name) << "</h2><p>" << Escape(s.scenario.description)
           << "</p>";
      md << "## Scenario " << s.scenario.name << "\n\n" << s.scenario.description << "\n\n";
      if (const std::string wiring = DescribeWiring(s.scenario.effects.motor_wiring); !wiring.empty()) {
        html << "<p>" << Escape(wiring) << "</p>";
        md << wiring << "\n\n";
      }
      if (s.scenario.expect_crash) {
        html << "<p class=\"claim\">A fault demonstration: every controller is expected to crash, and the verdicts do not count it.</p>";
        md << "> A fault demonstration: every controller is expected to crash; verdicts do not count it.\n\n";
      }
      if (!s.runs.empty()) {
        const RunResult& r0 = s.runs.front().run;
        html << "<p class=\"muted\">RK4 step " << Fmt(r0.loop_period_s / r0.substeps * 1e3) << " ms (" << r0.substeps
             << " per loop period), commands applied " << r0.delay_ticks << " loop period(s) after sampling.</p>";
      }
      for (const ControllerRun& r : s.runs) {
        if (r.run.diverged) {
          html << "<p><span class=\"badge fail\">" << Escape(r.controller) << " crashed</span> "
               << Escape(r.run.divergence_reason) << "</p>";
          md << "- **" << r.controller << " crashed**: " << r.run.divergence_reason << "\n";
        } else if (s.scenario.expect_crash) {
          // Said plainly: the fault did not bring this one down within the run
          // (e.g. a swap of adjacent arms on a + frame mixes the axes instead
          // of reversing one; docs/scenarios.md).
          const std::string text = r.controller + " did not crash within " + Fmt(s.scenario.duration_s, 3) +
                                   " s (max tilt " + Fmt(r.run.max_tilt_rad * 180 / std::numbers::pi, 3) + " deg)";
          html << "<p><span class=\"badge\">" << Escape(r.controller) << " survived</span> " << Escape(text) << "</p>";
          md << "- **" << r.controller << " survived**: " << text << "\n";
        }
      }
      const std::string& fig = scenario_figure[s.scenario.name];
      html << "<img class=\"plot\" alt=\"time histories of " << Escape(s.scenario.name)
           << "\" src=\"data:image/png;base64," << Base64(ReadBytes(temp / fig)) << "\">";
      md << "\n![time histories of " << s.scenario.name << "](" << fig << ")\n\n";
      if (const std::size_t k = PlotStride(s); k > 1) {
        const std::string note = "The plot draws every k-th sample (k = " + std::to_string(k) +
                                 "); the traces and the metrics use all of them.";
        html << "<p class=\"muted\">" << note << "</p>";
        md << note << "\n\n";
      }
      html << "<table><thead><tr><th>output</th><th class=\"l\">metric</th><th class=\"l\">unit</th>";
      md << "| output | metric | unit |";
      for (std::size_t c = 0; c < s.runs.size(); ++c) {
        html << "<th><span class=\"swatch\" style=\"background:" << ColourOf(s.runs[c].controller, c) << "\"></span>"
             << Escape(s.runs[c].controller) << "</th>";
        md << " " << s.runs[c].controller << " |";
      }
      html << "</tr></thead><tbody>";
      md << "\n|---|---|---|";
      for (std::size_t c = 0; c < s.runs.size(); ++c) md << "---:|";
      md << "\n";
      for (const Row& row : MetricRows(s)) {
        html << "<tr><td>" << Escape(row.output) << "</td><td class=\"l\">" << Escape(row.metric)
             << "</td><td class=\"l\">" << Escape(UnitOf(row.output, row.metric)) << "</td>";
        md << "| " << row.output << " | " << row.metric << " | " << UnitOf(row.output, row.metric) << " |";
        for (std::size_t c = 0; c < row.values.size(); ++c) {
          const auto& val = row.values[c];
          std::string text = val ? Fmt(*val) : "—";
          if (row.metric == "diverged" && val) text = *val > 0.5 ? "yes" : "no";
          const bool crash = row.metric == "diverged" && val && *val > 0.5;
          html << "<td" << (row.best[c] ? " class=\"win\"" : crash ? " class=\"crash\"" : "") << ">" << Escape(text)
               << "</td>";
          md << " " << (row.best[c] ? "**" + text + "** ★" : text) << " |";
        }
        html << "</tr>";
        md << "\n";
      }
      html << "</tbody></table><p class=\"muted\">★ best value in the row (smaller is better for every metric); "
              "— not applicable or not reached (no step on that output, or the step never reached 90 % / never settled).</p>";
      md << "\n★ best value in the row; — not applicable or not reached.\n\n";
      html << "</section>\n";
    }

    // Monte Carlo.
    const auto scenario_of = [&v](const MonteCarloResult& mc) -> const Scenario* {
      for (const ScenarioOutcome& s : v.scenarios) {
        if (s.scenario.name == mc.scenario) return &s.scenario;
      }
      return nullptr;
    };
    for (const MonteCarloResult& mc : v.monte_carlo) {
      html << "<section><h2>Monte Carlo — " << Escape(mc.scenario) << "</h2><p>" << mc.runs.size()
           << " vehicles drawn around the design model (seed " << mc.seed << ", " << mc.threads
           << " threads, " << Fmt(mc.wall_time_s, 3) << " s), each flown by every controller.</p>";
      md << "## Monte Carlo — " << mc.scenario << "\n\n" << mc.runs.size() << " runs, seed " << mc.seed << ".\n\n";
      const std::string band = Fmt(100 * (scenario_of(mc) ? scenario_of(mc)->monte_carlo.success_band_fraction : 0.1), 3);
      html << "<table><thead><tr><th>controller</th><th>crashed</th><th>recovered (success, " << band
           << " % band)</th><th>runs</th><th>settled (2 % band)</th><th>runs</th></tr></thead><tbody>";
      md << "| controller | crashed | recovered (success, " << band << " % band) | runs | settled (2 % band) | runs |\n"
         << "|---|---:|---:|---:|---:|---:|\n";
      for (std::size_t c = 0; c < mc.controllers.size(); ++c) {
        int ok = 0, settled = 0;
        const double rate = SuccessRate(mc, c, &ok);
        const double settled_rate = SuccessRate(mc, c, &settled, true);
        const int crashes = CrashCount(mc, c);
        html << "<tr><td><span class=\"swatch\" style=\"background:" << ColourOf(mc.controllers[c], c) << "\"></span>"
             << Escape(mc.controllers[c]) << "</td><td" << (crashes > 0 ? " class=\"crash\"" : "") << ">" << crashes
             << " / " << mc.runs.size() << "</td><td>" << Fmt(100 * rate, 4) << " %</td><td>" << ok << " / "
             << mc.runs.size() << "</td><td>" << Fmt(100 * settled_rate, 4) << " %</td><td>" << settled << " / "
             << mc.runs.size() << "</td></tr>";
        md << "| " << mc.controllers[c] << " | " << crashes << " / " << mc.runs.size() << " | " << Fmt(100 * rate, 4)
           << " % | " << ok << " / " << mc.runs.size() << " | " << Fmt(100 * settled_rate, 4) << " % | " << settled
           << " / " << mc.runs.size() << " |\n";
      }
      html << "</tbody></table>";
      if (mc_figure.count(mc.scenario)) {
        html << "<img class=\"plot\" alt=\"Monte Carlo distributions of " << Escape(mc.scenario)
             << "\" src=\"data:image/png;base64," << Base64(ReadBytes(temp / mc_figure[mc.scenario])) << "\">";
        md << "\n![Monte Carlo distributions of " << mc.scenario << "](" << mc_figure[mc.scenario] << ")\n\n"
           << "n under each box: the runs where the metric is defined.\n\n";
      }
      html << "<p class=\"muted\">Boxes: quartiles and median; whiskers 1.5 IQR; dots: outliers; n under each "
              "box: the runs where the metric is defined (a run that crashed or never reached the band has no "
              "settling time). A run recovers (succeeds) when it "
              "does not diverge and every stepped output ends inside the success band of its step and stays there; "
              "it settles when that holds for the 2 % band, which leaves no room for a steady offset (a controller "
              "without integral action on an axis keeps one when the rotors differ). Full distributions in "
              "metrics.json.</p></section>\n";
    }
    html << "<p class=\"muted\">Traces: traces/*.csv (SI units, one row per loop period). Metrics: metrics.json. "
            "Plot scripts: plots/*.gp.</p></main></body></html>\n";
    WriteText(temp / "report.html", WrapForNarrowScreens(html.str()));
    WriteText(temp / "report.md", md.str());
  }
}

void WriteReport(const ReportInputs& inputs, const Validation& v, const std::string& dir) {
  OutputDirectory out(dir, "--report", "report");
  WriteReportInto(inputs, v, out.staging().string());
  out.Commit();
}

}  // namespace hoverlab::validate
