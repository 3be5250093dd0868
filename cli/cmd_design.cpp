// `hoverlab design AIRFRAME [--spec SPEC.toml] -o gains.json`: PD, PID and
// LQR (LQI) gains with their closed-loop poles and margins (design/hover_design.h,
// format docs/gains-format.md). `hoverlab tune` is registered here too
// (design/tune.h, TuneGainsFile; docs/tune-spec.md).
#include <atomic>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "cli/commands.h"
#include "cli/progress.h"
#include "cli/tune_command.h"
#include "design/design_spec.h"
#include "design/gains_file.h"
#include "design/hover_design.h"
#include "design/tune.h"
#include "design/tune_lqr.h"
#include "model/airframe_loader.h"
#include "common/output_paths.h"

namespace hoverlab::cli {
namespace {

std::string Format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

std::string OptionalText(const std::optional<double>& v, const char* fmt) {
  return v ? Format(fmt, *v) : std::string("inf");
}

void PrintAnalysis(std::ostream& out, const design::ClosedLoopAnalysis& a, bool discrete) {
  out << "  closed-loop eigenvalues (" << (discrete ? "z, |z|, " : "s, ") << "zeta, wn rad/s):";
  for (const auto& e : a.eigenvalues) {
    if (e.value.imag() < 0) continue;  // print one of each conjugate pair
    out << "\n    " << Format("%.6f", e.value.real());
    if (e.value.imag() != 0) out << " +/- " << Format("%.6fj", e.value.imag());
    if (discrete) out << "  |z| " << Format("%.6f", e.magnitude);
    out << "  zeta " << Format("%.3f", e.damping_ratio) << "  wn "
        << (std::isfinite(e.natural_frequency_rad_s) ? Format("%.3f", e.natural_frequency_rad_s) : "inf");
  }
  out << "\n  " << (discrete ? "spectral radius " : "spectral abscissa ")
      << Format("%.6f", a.stability_measure) << (a.stable ? " (stable)" : " (UNSTABLE)") << "\n";
  out << "  margins at the plant input, loop at a time:\n";
  for (size_t j = 0; j < a.margins.size(); ++j) {
    const auto& m = a.margins[j];
    out << "    " << a.channel_names[j] << ": GM " << OptionalText(m.gain_margin_db, "%.2f") << " dB, PM "
        << OptionalText(m.phase_margin_deg, "%.1f") << " deg at " << OptionalText(m.gain_crossover_rad_s, "%.2f")
        << " rad/s, delay margin " << OptionalText(m.delay_margin_s, "%.4f") << " s";
    if (m.delay_margin_samples) out << " (" << Format("%.1f", *m.delay_margin_samples) << " samples)";
    out << ", disk " << Format("%.3f", m.disk_margin) << " (+/-" << OptionalText(m.disk_gain_margin_db, "%.2f")
        << " dB, +/-" << Format("%.1f", m.disk_phase_margin_deg) << " deg)\n";
  }
}

void PrintSummary(std::ostream& out, const design::HoverDesign& d) {
  out << "hoverlab design: " << d.airframe_name << " at " << d.loop_rate_hz << " Hz, "
      << d.computation_delay_samples << " sample(s) delay, motor lag up to "
      << d.motor_time_constant_s.maxCoeff() << " s\n";
  for (int pid = 0; pid < 2; ++pid) {
    const auto& c = pid ? d.pid : d.pd;
    out << (pid ? "pid" : "pd") << ":\n";
    for (const auto& a : c.axes) {
      out << "  " << a.axis << ": kp " << Format("%.6g", a.design.gains.kp) << ", ki "
          << Format("%.6g", a.design.gains.ki) << ", kd " << Format("%.6g", a.design.gains.kd)
          << ", filter " << Format("%.4g", a.design.gains.derivative_filter_rad_s) << " rad/s (zeta "
          << a.targets.damping_ratio << ", wn " << Format("%.3f", a.targets.natural_frequency_rad_s);
      if (a.targets.extra_pole_rad_s) out << ", extra pole " << Format("%.3f", *a.targets.extra_pole_rad_s);
      out << " rad/s)\n";
    }
    PrintAnalysis(out, c.analysis, true);
    if (!pid) {
      const auto& p = d.pd_attitude_placement;
      out << "pd, state-feedback form of \"Four-Rotor Aerial Robot\" (u = -K x on roll pitch yaw p q r by " << p.placement.method
          << "; designed without lag or delay, analysed with them; comparison, not for the firmware):\n";
      out << "  K (N*m per rad | per rad/s):\n";
      for (Eigen::Index i = 0; i < p.placement.K.rows(); ++i) {
        out << "   ";
        for (Eigen::Index j = 0; j < p.placement.K.cols(); ++j) out << " " << Format("%10.5g", p.placement.K(i, j));
        out << "\n";
      }
      out << "  eigenvector conditioning " << Format("%.3g", p.placement.conditioning)
          << ", off-axis coupling " << Format("%.2g", p.coupling) << "; on the flight loop (altitude by the pd):\n";
      PrintAnalysis(out, p.analysis, true);
    }
  }
  out << "lqr (dlqr + lqi on " << d.lqr_loops << ", integral on";
  for (const auto& s : d.lqr.integral_outputs) out << " " << s;
  out << "):\n";
  PrintAnalysis(out, d.lqr.analysis, true);
  out << "lqr continuous (comparison, not for the firmware):\n";
  PrintAnalysis(out, d.lqr_continuous.analysis, false);
  for (const auto& w : d.warnings) out << "warning: " << w << "\n";
}

// Runs work() while a line on a terminal says how long it has run (the
// design has no intermediate steps to count, so no estimate of the time left).
template <typename Work>
auto RunWithTicker(const std::string& label, bool quiet, Work work) {
  ProgressLine line(label, quiet);
  if (!line.enabled()) return work();
  std::atomic<bool> done{false};
  std::thread ticker([&] {
    while (!done) {
      line.Note("running");
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
  });
  struct Stop {
    std::atomic<bool>& done;
    std::thread& ticker;
    ~Stop() {
      done = true;
      ticker.join();
    }
  } stop{done, ticker};
  return work();
}

}  // namespace

void RegisterDesignCommands(CLI::App& app, int& status) {
  auto* design = app.add_subcommand("design", "PD, PID and LQR gains with poles and margins -> gains.json");
  static std::string airframe_path, spec_path, output_path;
  design->add_option("AIRFRAME", airframe_path, "airframe TOML file")->required();
  design->add_option("--spec", spec_path, "design spec TOML file (docs/design-spec.md)");
  design->add_option("-o,--output", output_path, "gains.json to write")->required();
  static bool design_quiet = false;
  design->add_flag("--quiet", design_quiet, "no progress line on stderr");
  design->callback([&status] {
    CheckReplaceableFile(output_path, "--output");  // before the work: never overwrite a user's file
    const model::Airframe airframe = model::LoadAirframe(airframe_path);
    const design::DesignSpec spec = spec_path.empty() ? design::DesignSpec{} : design::LoadDesignSpec(spec_path);
    const design::HoverDesign result = RunWithTicker(
        "design (" + std::to_string(airframe.rotor_count()) + " rotors)", design_quiet,
        [&] { return design::DesignHoverControllers(airframe, spec); });
    PrintSummary(std::cout, result);  // results on stdout, warnings and progress on stderr
    design::WriteGainsFile(output_path, result, airframe);  // InputError (exit 2) when it cannot be written
    status = 0;
  });

  auto* tune = app.add_subcommand(
      "tune", "Ipopt-optimised PID gains (pid_tuned) or LQR weights (lqr_tuned) -> gains.json");
  static std::string tune_airframe_path, tune_spec_path, tune_output_path;
  tune->add_option("AIRFRAME", tune_airframe_path, "airframe TOML file")->required();
  tune->add_option("--spec", tune_spec_path, "tune spec TOML file (docs/tune-spec.md)");
  tune->add_option("-o,--output", tune_output_path, "gains.json to write")->required();
  static bool tune_quiet = false;
  tune->add_flag("--quiet", tune_quiet, "no progress line on stderr");
  static std::string tune_controller = "pid";
  tune->add_option("--controller", tune_controller,
                   "pid: per-axis PID gains (pid_tuned, the default); lqr: the LQR's Bryson weights under the "
                   "spec's margin floors (lqr_tuned)")
      ->check(CLI::IsMember({"pid", "lqr"}));
  tune->callback([&status] {
    CheckReplaceableFile(tune_output_path, "--output");
    ProgressLine line("tune", tune_quiet);
    std::chrono::steady_clock::time_point first;  // Ipopt's iteration 0
    const auto progress = [&line, &first](int iteration, int max_iterations) {
      // Ipopt stops at convergence, usually far before max_iter: the pace of
      // its iterations so far gives an upper bound on the time left, stated as such.
      const auto now = std::chrono::steady_clock::now();
      if (iteration == 0) first = now;
      const double per_iteration =
          iteration > 0 ? std::chrono::duration<double>(now - first).count() / iteration : 0.0;
      char text[160];
      std::snprintf(text, sizeof text, "Ipopt iteration %d of at most %d (at most %.0f s left)", iteration,
                    max_iterations, per_iteration * (max_iterations - iteration));
      line.Note(text);
    };
    std::ostringstream summary;  // after the progress line is gone
    if (tune_controller == "lqr") {
      TuneLqrGainsFile(tune_airframe_path, tune_spec_path, tune_output_path, summary, progress);
    } else {
      TuneGainsFile(tune_airframe_path, tune_spec_path, tune_output_path, summary, progress);
    }
    line.Clear();
    std::cout << summary.str();  // results on stdout
    status = 0;
  });
}

}  // namespace hoverlab::cli
