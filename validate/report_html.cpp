// report.html: the report model (report_model.h) as one self-contained page.
#include <cmath>
#include <sstream>
#include <string>

#include "validate/report_model.h"
#include "validate/report_text.h"

namespace hoverlab::validate::report {
namespace {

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

// An <img> of a figure, its PNG read from the report root and embedded.
std::string EmbeddedFigure(const Figure& figure, const std::filesystem::path& root) {
  return "<img class=\"plot\" alt=\"" + Escape(figure.alt) + "\" src=\"data:image/png;base64," +
         Base64(ReadBytes(root / figure.file)) + "\">";
}

// A table header cell naming a controller, with its colour swatch.
std::string ControllerHeadCell(const ControllerHeading& c) {
  return "<th><span class=\"swatch\" style=\"background:" + c.colour + "\"></span>" + Escape(c.name) + "</th>";
}

void WriteHead(const ReportModel::Header& h, std::ostringstream& html) {
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
       << "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
       << "<link rel=\"icon\" href=\"data:,\">"
       << "<title>hoverlab validation: " << Escape(h.airframe_name) << "</title><style>" << kCss
       << "</style></head><body>\n";
  html << "<header><h1>Validation report — " << Escape(h.airframe_name) << "</h1><div class=\"sub\">"
       << "Closed-loop nonlinear simulation, firmware core in the loop (" << h.numeric << ", " << h.loop_rate_hz
       << " Hz) · hoverlab " << h.version << " · airframe sha256 " << Escape(h.airframe_sha256.substr(0, 16))
       << "… · gains sha256 " << Escape(h.gains_sha256.substr(0, 16)) << "…</div></header><main>\n";
}

void WriteRanking(const ReportModel::RankingTable& ranking, std::ostringstream& html) {
  html << "<div class=\"claim\"><strong>" << Escape(ranking.sentence) << "</strong></div>";
  html << "<table><thead><tr>";
  for (const std::string& h : ranking.head) html << "<th>" << Escape(h) << "</th>";
  html << "</tr></thead><tbody>";
  for (const std::vector<std::string>& row : ranking.rows) {
    html << "<tr>";
    for (const std::string& cell : row) html << "<td>" << Escape(cell) << "</td>";
    html << "</tr>";
  }
  html << "</tbody></table>";
  html << "<p class=\"muted\">" << Escape(ranking.how) << "</p>";
}

void WriteVerdict(const ReportModel::VerdictSection& verdict, std::ostringstream& html) {
  html << "<section><h2>Verdict</h2>";
  WriteRanking(verdict.ranking, html);
  html << "<div class=\"cards\">";
  for (const ReportModel::Card& c : verdict.cards) {
    html << "<div class=\"card\" style=\"border-left-color:" << c.colour << "\"><h3>" << Escape(c.controller)
         << "<span class=\"badge " << c.kind << "\">" << Escape(c.badge) << "</span></h3><p>" << Escape(c.text)
         << "</p></div>";
  }
  html << "</div>";
  if (!verdict.claim.empty()) html << "<div class=\"claim\">" << Escape(verdict.claim) << "</div>";
  if (!verdict.winners.empty()) {
    html << "<h3>Best value per metric</h3><p class=\"muted\">A count of table rows, not the verdict: a controller "
            "that crashed can hold the best value of a row.</p><table><thead><tr><th>metric</th><th "
            "class=\"l\">best-value count per controller</th></tr></thead><tbody>";
    for (const ReportModel::Winner& w : verdict.winners) {
      html << "<tr><td>" << Escape(w.metric) << "</td><td class=\"l\">" << Escape(w.counts) << "</td></tr>";
    }
    html << "</tbody></table>";
  }
  for (const std::string& note : verdict.notes) html << "<p class=\"muted\">Note: " << Escape(note) << "</p>";
  html << "</section>\n";
}

void WriteAirframeFacts(const ReportModel::AirframeFacts& af, std::ostringstream& html) {
  html << "<div class=\"grid2\"><table><tbody>"
       << "<tr><td>name</td><td>" << Escape(af.name) << "</td></tr>"
       << "<tr><td>mass</td><td>" << af.mass_kg << " kg</td></tr>"
       << "<tr><td>inertia Ixx, Iyy, Izz</td><td>" << af.inertia_kg_m2[0] << ", " << af.inertia_kg_m2[1] << ", "
       << af.inertia_kg_m2[2] << " kg·m² (" << Escape(af.inertia_source) << ")</td></tr>"
       << "<tr><td>rotors</td><td>" << af.rotors << "</td></tr>";
  if (af.trim) {
    html << "<tr><td>hover speed</td><td>" << af.trim->speed_rad_s << " rad/s (" << af.trim->speed_rpm
         << " rpm)</td></tr>"
         << "<tr><td>hover throttle</td><td>" << af.trim->throttle_pct << " %</td></tr>"
         << "<tr><td>thrust / weight</td><td>" << af.trim->thrust_to_weight << "</td></tr>";
  } else {
    html << "<tr><td>hover trim</td><td>" << Escape(af.trim_error) << "</td></tr>";
  }
  html << "</tbody></table><div>";
  if (!af.warnings.empty()) {
    html << "<h3>Warnings</h3><ul class=\"warn\">";
    for (const model::Warning& w : af.warnings) {
      html << "<li><code>" << Escape(w.key) << "</code> " << Escape(w.message) << "</li>";
    }
    html << "</ul>";
  } else {
    html << "<p class=\"muted\">The airframe loader raised no warnings.</p>";
  }
  html << "</div></div>";
}

void WriteAirframe(const ReportModel::AirframeSection& section, std::ostringstream& html) {
  html << "<section><h2>Airframe</h2>";
  if (section.airframe) WriteAirframeFacts(*section.airframe, html);
  html << "<h3>Linear model poles</h3><p class=\"muted\">" << Escape(section.poles_note) << "</p>";
  if (!section.poles.empty()) {
    html << "<p>";
    for (std::size_t i = 0; i < section.poles.size(); ++i) {
      html << (i ? " · " : "") << "<code>" << Escape(section.poles[i]) << "</code>";
    }
    html << "</p>";
  }
  html << "</section>\n";
}

void WriteGainMatrix(const ReportModel::GainMatrix& m, std::ostringstream& html) {
  html << "<h3>" << Escape(m.controller) << " " << m.field << "</h3><table><thead><tr><th>input</th>";
  for (const std::string& c : m.columns) html << "<th>" << Escape(c) << "</th>";
  html << "</tr></thead><tbody>";
  for (std::size_t i = 0; i < m.cells.size(); ++i) {
    html << "<tr><td>" << m.row_labels[i] << "</td>";
    for (const std::string& text : m.cells[i]) html << "<td>" << text << "</td>";
    html << "</tr>";
  }
  html << "</tbody></table>";
}

void WriteControllers(const ReportModel::ControllersSection& section, std::ostringstream& html) {
  html << "<section><h2>Controllers side by side</h2><p class=\"muted\">From " << Escape(section.gains_path)
       << ". Gains in SI units (docs/gains-format.md).</p>";
  for (const ReportModel::GainMatrix& m : section.matrices) WriteGainMatrix(m, html);
  for (const ReportModel::SideBySideTable& t : section.tables) {
    html << "<h3>" << Escape(t.title) << "</h3><table><thead><tr><th>entry</th>";
    for (const ControllerHeading& c : section.controllers) html << ControllerHeadCell(c);
    html << "</tr></thead><tbody>";
    for (std::size_t k = 0; k < t.keys.size(); ++k) {
      html << "<tr><td>" << Escape(t.keys[k]) << "</td>";
      for (const std::string& cell : t.cells[k]) html << "<td>" << Escape(cell) << "</td>";
      html << "</tr>";
    }
    html << "</tbody></table>";
  }
  html << "</section>\n";
}

void WriteMetricTable(const ReportModel::ScenarioSection& s, std::ostringstream& html) {
  html << "<table><thead><tr><th>output</th><th class=\"l\">metric</th><th class=\"l\">unit</th>";
  for (const ControllerHeading& c : s.controllers) html << ControllerHeadCell(c);
  html << "</tr></thead><tbody>";
  for (const ReportModel::MetricTableRow& row : s.rows) {
    html << "<tr><td>" << Escape(row.output) << "</td><td class=\"l\">" << Escape(row.metric)
         << "</td><td class=\"l\">" << Escape(row.unit) << "</td>";
    for (const ReportModel::MetricCell& cell : row.cells) {
      html << "<td" << (cell.best ? " class=\"win\"" : cell.crash ? " class=\"crash\"" : "") << ">"
           << Escape(cell.text) << "</td>";
    }
    html << "</tr>";
  }
  html << "</tbody></table><p class=\"muted\">★ best value in the row (smaller is better for every metric); "
          "— not applicable or not reached (no step on that output, or the step never reached 90 % / never settled).</p>";
}

void WriteScenario(const ReportModel::ScenarioSection& s, const std::filesystem::path& root,
                   std::ostringstream& html) {
  html << "<section><h2>Scenario " << Escape(s.name) << "</h2><p>" << Escape(s.description) << "</p>";
  if (!s.wiring.empty()) html << "<p>" << Escape(s.wiring) << "</p>";
  if (s.fault_demonstration) {
    html << "<p class=\"claim\">A fault demonstration: every controller is expected to crash, and the verdicts do not count it.</p>";
  }
  if (s.step) {
    html << "<p class=\"muted\">RK4 step " << s.step->rk4_step_ms << " ms (" << s.step->substeps
         << " per loop period), commands applied " << s.step->delay_ticks << " loop period(s) after sampling.</p>";
  }
  for (const ReportModel::RunNote& note : s.run_notes) {
    if (note.crashed) {
      html << "<p><span class=\"badge fail\">" << Escape(note.controller) << " crashed</span> " << Escape(note.text)
           << "</p>";
    } else {
      html << "<p><span class=\"badge\">" << Escape(note.controller) << " survived</span> " << Escape(note.text)
           << "</p>";
    }
  }
  html << EmbeddedFigure(s.figure, root);
  if (!s.stride_note.empty()) html << "<p class=\"muted\">" << s.stride_note << "</p>";
  WriteMetricTable(s, html);
  html << "</section>\n";
}

// What the vehicles were drawn from: one row per parameter, with its source.
void WriteSpreads(const ReportModel::MonteCarloSection& mc, std::ostringstream& html) {
  html << "<p>Drawn from (normal, clipped at 3 sigma, per rotor for the rotor parameters; extra output delay "
          "uniform in [0, " << mc.delay_max_ms << " ms]):</p><table><thead><tr><th>parameter</th>"
          "<th>relative std</th><th>from</th></tr></thead><tbody>";
  for (const ReportModel::SpreadRow& row : mc.spreads) {
    html << "<tr><td>" << Escape(row.parameter) << "</td><td>" << row.rel_std_pct << " %</td><td>"
         << Escape(row.source) << "</td></tr>";
  }
  html << "</tbody></table>";
}

void WriteMonteCarlo(const ReportModel::MonteCarloSection& mc, const std::filesystem::path& root,
                     std::ostringstream& html) {
  html << "<section><h2>Monte Carlo — " << Escape(mc.scenario) << "</h2><p>" << mc.runs
       << " vehicles drawn around the design model (seed " << mc.seed << ", " << mc.threads << " threads, "
       << (mc.shards > 1 ? std::to_string(mc.shards) + " shards merged, " : std::string()) << mc.wall_time_s
       << " s), each flown by every controller.</p>";
  html << "<table><thead><tr><th>controller</th><th>crashed</th><th>crash rate [95 % CI]</th><th>recovered "
          "(success, " << mc.band_pct << " % band) [95 % CI]</th><th>runs</th><th>settled (2 % band) [95 % CI]"
          "</th><th>runs</th></tr></thead><tbody>";
  for (const ReportModel::MonteCarloRow& row : mc.rows) {
    html << "<tr><td><span class=\"swatch\" style=\"background:" << row.controller.colour << "\"></span>"
         << Escape(row.controller.name) << "</td><td" << (row.crashes > 0 ? " class=\"crash\"" : "") << ">"
         << row.crashes << " / " << mc.runs << "</td><td>" << row.crash_pct << " % " << row.crash_ci
         << " %</td><td>" << row.recovered_pct << " % " << row.recovered_ci << " %</td><td>" << row.recovered
         << " / " << mc.runs << "</td><td>" << row.settled_pct << " % " << row.settled_ci << " %</td><td>"
         << row.settled << " / " << mc.runs << "</td></tr>";
  }
  html << "</tbody></table>";
  WriteSpreads(mc, html);
  if (mc.figure) html << EmbeddedFigure(*mc.figure, root);
  html << "<p class=\"muted\">Boxes: quartiles and median; whiskers: 5th to 95th percentile; dots: minimum and "
          "maximum (quantiles from the streaming summaries, within 0.1 %: metrics.json \"quantiles\"); n under each "
          "box: the runs where the metric is defined (a run that crashed or never reached the band has no "
          "settling time). A run recovers (succeeds) when it "
          "does not diverge and every stepped output ends inside the success band of its step and stays there; "
          "it settles when that holds for the 2 % band, which leaves no room for a steady offset (a controller "
          "without integral action on an axis keeps one when the rotors differ). In brackets: the 95 % "
          "Wilson score interval of each rate (Wilson 1927), from its count over the runs. Full distributions "
          "in metrics.json.</p></section>\n";
}

void WritePil(const ReportModel::PilSection& pil, std::ostringstream& html) {
  html << "<section><h2>Processor in the loop</h2><p>" << Escape(pil.sentence) << "</p><table><thead><tr>";
  for (const std::string& h : pil.head) html << "<th>" << Escape(h) << "</th>";
  html << "</tr></thead><tbody>";
  for (const std::vector<std::string>& row : pil.rows) {
    html << "<tr>";
    for (const std::string& cell : row) html << "<td>" << Escape(cell) << "</td>";
    html << "</tr>";
  }
  html << "</tbody></table><p class=\"muted\">" << Escape(pil.note) << "</p></section>\n";
}

}  // namespace

std::string ReportHtml(const ReportModel& model, const std::filesystem::path& root) {
  std::ostringstream html;
  WriteHead(model.header, html);
  WriteVerdict(model.verdict, html);
  WriteAirframe(model.airframe, html);
  WriteControllers(model.controllers, html);
  for (const ReportModel::ScenarioSection& s : model.scenarios) WriteScenario(s, root, html);
  for (const ReportModel::MonteCarloSection& mc : model.monte_carlo) WriteMonteCarlo(mc, root, html);
  if (model.pil) WritePil(*model.pil, html);
  html << "<p class=\"muted\">Traces: traces/*.csv (SI units, one row per loop period). Metrics: metrics.json. "
          "Plot scripts: plots/*.gp.</p></main></body></html>\n";
  return WrapForNarrowScreens(html.str());
}

}  // namespace hoverlab::validate::report
