// report.md: the report model (report_model.h) as Markdown, the figures
// linked by their paths relative to the report directory.
#include <sstream>
#include <string>

#include "validate/report_model.h"

namespace hoverlab::validate::report {
namespace {

void WriteHead(const ReportModel::Header& h, std::ostringstream& md) {
  md << "# Validation report — " << h.airframe_name << "\n\n"
     << "Closed-loop nonlinear simulation with the firmware core in the loop (" << h.numeric << ", " << h.loop_rate_hz
     << " Hz). hoverlab " << h.version << ", airframe sha256 `" << h.airframe_sha256 << "`, gains sha256 `"
     << h.gains_sha256 << "`.\n\n";
}

void WriteRanking(const ReportModel::RankingTable& ranking, std::ostringstream& md) {
  md << "**" << ranking.sentence << "**\n\n";
  md << "|";
  for (const std::string& h : ranking.head) md << " " << h << " |";
  md << "\n|";
  for (std::size_t i = 0; i < ranking.head.size(); ++i) md << (i < 2 ? "---|" : "---:|");
  md << "\n";
  for (const std::vector<std::string>& row : ranking.rows) {
    md << "|";
    for (const std::string& cell : row) md << " " << cell << " |";
    md << "\n";
  }
  md << "\n" << ranking.how << "\n\n";
}

void WriteVerdict(const ReportModel::VerdictSection& verdict, std::ostringstream& md) {
  md << "## Verdict\n\n";
  WriteRanking(verdict.ranking, md);
  for (const ReportModel::Card& c : verdict.cards) {
    md << "- **" << c.controller << "** (" << c.badge << "): " << c.text << "\n";
  }
  if (!verdict.claim.empty()) md << "\n> " << verdict.claim << "\n";
  if (!verdict.winners.empty()) {
    md << "\n### Best value per metric\n\nA count of table rows, not the verdict.\n\n";
    for (const ReportModel::Winner& w : verdict.winners) md << "- " << w.metric << ": " << w.counts << "\n";
  }
  for (const std::string& note : verdict.notes) md << "\nNote: " << note << "\n";
  md << "\n";
}

void WriteAirframe(const ReportModel::AirframeSection& section, std::ostringstream& md) {
  md << "## Airframe\n\n";
  if (const auto& af = section.airframe) {
    md << "| quantity | value |\n|---|---|\n| name | " << af->name << " |\n| mass | " << af->mass_kg
       << " kg |\n| inertia Ixx, Iyy, Izz | " << af->inertia_kg_m2[0] << ", " << af->inertia_kg_m2[1] << ", "
       << af->inertia_kg_m2[2] << " kg·m² |\n| rotors | " << af->rotors << " |\n";
    if (af->trim) {
      md << "| hover speed | " << af->trim->speed_rad_s << " rad/s |\n| hover throttle | " << af->trim->throttle_pct
         << " % |\n| thrust / weight | " << af->trim->thrust_to_weight << " |\n";
    }
    if (!af->warnings.empty()) {
      md << "\nWarnings:\n\n";
      for (const model::Warning& w : af->warnings) md << "- `" << w.key << "`: " << w.message << "\n";
    }
  }
  md << "\n### Linear model poles\n\n" << section.poles_note << ":\n\n";
  if (!section.poles.empty()) {
    for (std::size_t i = 0; i < section.poles.size(); ++i) md << (i ? ", " : "") << "`" << section.poles[i] << "`";
    md << "\n";
  }
  md << "\n";
}

void WriteGainMatrix(const ReportModel::GainMatrix& m, std::ostringstream& md) {
  md << "### " << m.controller << " " << m.field << "\n\n| input |";
  for (const std::string& c : m.columns) md << " " << c << " |";
  md << "\n|---|";
  for (std::size_t j = 0; j < m.columns.size(); ++j) md << "---:|";
  md << "\n";
  for (std::size_t i = 0; i < m.cells.size(); ++i) {
    md << "| " << m.row_labels[i] << " |";
    for (const std::string& text : m.cells[i]) md << " " << text << " |";
    md << "\n";
  }
  md << "\n";
}

void WriteControllers(const ReportModel::ControllersSection& section, std::ostringstream& md) {
  md << "## Controllers side by side\n\nFrom `" << section.gains_path << "`.\n\n";
  for (const ReportModel::GainMatrix& m : section.matrices) WriteGainMatrix(m, md);
  for (const ReportModel::SideBySideTable& t : section.tables) {
    md << "### " << t.title << "\n\n| entry |";
    for (const ControllerHeading& c : section.controllers) md << " " << c.name << " |";
    md << "\n|---|";
    for (std::size_t c = 0; c < section.controllers.size(); ++c) md << "---|";
    md << "\n";
    for (std::size_t k = 0; k < t.keys.size(); ++k) {
      md << "| " << t.keys[k] << " |";
      for (const std::string& cell : t.cells[k]) md << " " << cell << " |";
      md << "\n";
    }
    md << "\n";
  }
}

void WriteMetricTable(const ReportModel::ScenarioSection& s, std::ostringstream& md) {
  md << "| output | metric | unit |";
  for (const ControllerHeading& c : s.controllers) md << " " << c.name << " |";
  md << "\n|---|---|---|";
  for (std::size_t c = 0; c < s.controllers.size(); ++c) md << "---:|";
  md << "\n";
  for (const ReportModel::MetricTableRow& row : s.rows) {
    md << "| " << row.output << " | " << row.metric << " | " << row.unit << " |";
    for (const ReportModel::MetricCell& cell : row.cells) {
      md << " " << (cell.best ? "**" + cell.text + "** ★" : cell.text) << " |";
    }
    md << "\n";
  }
  md << "\n★ best value in the row; — not applicable or not reached.\n\n";
}

void WriteScenario(const ReportModel::ScenarioSection& s, std::ostringstream& md) {
  md << "## Scenario " << s.name << "\n\n" << s.description << "\n\n";
  if (!s.wiring.empty()) md << s.wiring << "\n\n";
  if (s.fault_demonstration) {
    md << "> A fault demonstration: every controller is expected to crash; verdicts do not count it.\n\n";
  }
  for (const ReportModel::RunNote& note : s.run_notes) {
    md << "- **" << note.controller << (note.crashed ? " crashed" : " survived") << "**: " << note.text << "\n";
  }
  md << "\n![" << s.figure.alt << "](" << s.figure.file << ")\n\n";
  if (!s.stride_note.empty()) md << s.stride_note << "\n\n";
  WriteMetricTable(s, md);
}

void WriteMonteCarlo(const ReportModel::MonteCarloSection& mc, std::ostringstream& md) {
  md << "## Monte Carlo — " << mc.scenario << "\n\n" << mc.runs << " runs, seed " << mc.seed << ".\n\n";
  md << "| controller | crashed | crash rate [95 % CI] | recovered (success, " << mc.band_pct
     << " % band) [95 % CI] | runs | settled (2 % band) [95 % CI] | runs |\n"
     << "|---|---:|---:|---:|---:|---:|---:|\n";
  for (const ReportModel::MonteCarloRow& row : mc.rows) {
    md << "| " << row.controller.name << " | " << row.crashes << " / " << mc.runs << " | " << row.crash_pct
       << " % " << row.crash_ci << " % | " << row.recovered_pct << " % " << row.recovered_ci << " % | "
       << row.recovered << " / " << mc.runs << " | " << row.settled_pct << " % " << row.settled_ci << " % | "
       << row.settled << " / " << mc.runs << " |\n";
  }
  md << "\nIn brackets: the 95 % Wilson score interval of each rate (Wilson 1927), from its count over the "
        "runs.\n";
  md << "\nDrawn from (normal, clipped at 3 sigma, per rotor for the rotor parameters; extra output delay "
        "uniform in [0, " << mc.delay_max_ms << " ms]):\n\n| parameter | relative std | from |\n|---|---:|---|\n";
  for (const ReportModel::SpreadRow& row : mc.spreads) {
    std::string source;
    for (char ch : row.source) {  // one table cell: no line breaks, pipes escaped
      source += ch == '|' ? std::string("\\|") : (ch == '\n' || ch == '\r') ? std::string(" ") : std::string(1, ch);
    }
    md << "| " << row.parameter << " | " << row.rel_std_pct << " % | " << source << " |\n";
  }
  if (mc.figure) {
    md << "\n![" << mc.figure->alt << "](" << mc.figure->file << ")\n\n"
       << "Boxes: quartiles and median; whiskers: 5th to 95th percentile; dots: minimum and maximum (quantiles "
          "within 0.1 %). n under each box: the runs where the metric is defined.\n\n";
  }
}

void WritePil(const ReportModel::PilSection& pil, std::ostringstream& md) {
  md << "## Processor in the loop\n\n" << pil.sentence << "\n\n|";
  for (const std::string& h : pil.head) md << " " << h << " |";
  md << "\n|---|---|";
  for (std::size_t i = 2; i < pil.head.size(); ++i) md << "---:|";
  md << "\n";
  for (const std::vector<std::string>& row : pil.rows) {
    md << "|";
    for (const std::string& cell : row) md << " " << cell << " |";
    md << "\n";
  }
  md << "\n" << pil.note << "\n\n";
}

}  // namespace

std::string ReportMarkdown(const ReportModel& model) {
  std::ostringstream md;
  WriteHead(model.header, md);
  WriteVerdict(model.verdict, md);
  WriteAirframe(model.airframe, md);
  WriteControllers(model.controllers, md);
  for (const ReportModel::ScenarioSection& s : model.scenarios) WriteScenario(s, md);
  for (const ReportModel::MonteCarloSection& mc : model.monte_carlo) WriteMonteCarlo(mc, md);
  if (model.pil) WritePil(*model.pil, md);
  return md.str();
}

}  // namespace hoverlab::validate::report
