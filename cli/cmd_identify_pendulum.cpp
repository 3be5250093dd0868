// hoverlab identify pendulum GYRO.csv (--bifilar --wire-radius M --wire-length M
//                                     | --compound --pivot-to-com M) --mass KG
//                                     [--gravity G] [--axis x|y|z] [--from S] [--to S] [--json]
//
// The period of a swing from a gyro log (identify/pendulum_fit.h), then the
// moment of inertia by the formulas the airframe loader uses
// (model/mass_properties.h: BifilarInertia, CompoundPendulumInertia). Both
// formulas increase with the period, so the period's 95 % interval maps to
// the inertia's; the mass, lengths and gravity are taken as exact (their own
// uncertainty is not in the interval, and the output says so). Prints a
// summary and the line for [body.inertia_measurement], or with --json one
// object: {"hoverlab_version", "command", "input": {path, sha256, rows},
// "axis", "method", "period_s", "inertia_kg_m2": {"value", "unit", "ci95", ...},
// "damped_period_s", "damping_ratio", "fit": {...}, "assumptions"}.
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli/commands.h"
#include "cli/option_range.h"
#include "cli/uncertainty_fragment.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "identify/gyro_log.h"
#include "identify/pendulum_fit.h"
#include "model/mass_properties.h"

namespace hoverlab::cli {
namespace {

struct PendulumRequest {
  std::string file;
  bool bifilar = false, compound = false, json = false;
  double mass_kg = 0, gravity_m_s2 = 9.80665, wire_radius_m = 0, wire_length_m = 0, pivot_to_com_m = 0;
  std::string axis;  // "", "x", "y", "z"
  double from_s = -1e300, to_s = 1e300;
};

std::string Num(double x) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

double Inertia(const PendulumRequest& r, double period_s) {
  return r.bifilar ? model::BifilarInertia(r.mass_kg, r.gravity_m_s2, period_s, r.wire_radius_m, r.wire_length_m)
                   : model::CompoundPendulumInertia(r.mass_kg, r.gravity_m_s2, period_s, r.pivot_to_com_m);
}

void CheckRequest(const PendulumRequest& r) {
  if (r.bifilar == r.compound) throw InputError("", 0, "--bifilar/--compound", "give exactly one of the two");
  if (r.bifilar && (r.wire_radius_m <= 0 || r.wire_length_m <= 0)) {
    throw InputError("", 0, "--wire-radius/--wire-length", "a bifilar pendulum needs both");
  }
  if (r.compound && r.pivot_to_com_m <= 0) throw InputError("", 0, "--pivot-to-com", "a compound pendulum needs it");
  if (r.bifilar && r.pivot_to_com_m > 0) throw InputError("", 0, "--pivot-to-com", "belongs to --compound");
  if (r.compound && (r.wire_radius_m > 0 || r.wire_length_m > 0)) {
    throw InputError("", 0, "--wire-radius/--wire-length", "belong to --bifilar");
  }
}

nlohmann::json ResultJson(const PendulumRequest& r, const identify::GyroLog& log, const identify::PendulumFit& fit,
                          double inertia, double lo, double hi) {
  const identify::Estimate& T = fit.period_s;
  nlohmann::json out;
  out["hoverlab_version"] = Version();
  out["command"] = "identify pendulum";
  out["input"] = {{"path", log.path}, {"sha256", log.sha256}, {"rows", log.rows()}};
  out["axis"] = std::string(1, "xyz"[fit.axis]);
  out["method"] = r.bifilar ? "bifilar" : "compound_pendulum";
  out["period_s"] = {{"value", T.value}, {"unit", "s"}, {"ci95", {T.lo, T.hi}}, {"standard_error", T.standard_error},
                     {"dof", T.dof},
                     {"method", "undamped period of a damped-sine fit (Levenberg-Marquardt); t interval on the "
                                "delta-method standard error, inflated for residual autocorrelation"}};
  out["inertia_kg_m2"] = {{"value", inertia}, {"unit", "kg*m^2"}, {"ci95", {lo, hi}},
                          {"rel_std", RelativeStdOf95(inertia, lo, hi)},
                          {"method", r.bifilar ? "I = m g T^2 b^2 / (4 pi^2 L) (model::BifilarInertia)"
                                               : "I = m g l T^2 / (4 pi^2) - m l^2 (model::CompoundPendulumInertia)"}};
  out["damped_period_s"] = fit.damped_period_s;
  out["damping_ratio"] = fit.damping_ratio;
  out["fit"] = {{"lines", {fit.first_line, fit.last_line}}, {"samples", fit.samples}, {"cycles", fit.cycles},
                {"amplitude_rad_s", fit.amplitude_rad_s}, {"bias_rad_s", fit.bias_rad_s},
                {"rms_residual_rad_s", fit.rms_residual_rad_s},
                {"residual_lag1_correlation", fit.residual_lag1_correlation},
                {"standard_error_inflation", fit.standard_error_inflation}};
  out["assumptions"] = "mass, lengths and gravity as given, exact: the interval is the period's alone";
  return out;
}

std::string Summary(const PendulumRequest& r, const identify::GyroLog& log, const identify::PendulumFit& fit,
                    double inertia, double lo, double hi) {
  const identify::Estimate& T = fit.period_s;
  const char axis = "xyz"[fit.axis];
  std::ostringstream out;
  out << "identify pendulum: " << log.path << "  (" << log.rows() << " rows, sha256 " << log.sha256.substr(0, 16)
      << "...)\n";
  out << "swing about " << axis << ": lines " << fit.first_line << "-" << fit.last_line << ", " << Num(fit.cycles)
      << " cycles, amplitude " << Num(fit.amplitude_rad_s) << " rad/s, damping ratio " << Num(fit.damping_ratio)
      << ", rms residual " << Num(fit.rms_residual_rad_s) << " rad/s\n";
  out << "period (undamped)   " << Num(T.value) << " s  95 % [" << Num(T.lo) << ", " << Num(T.hi)
      << "]  (damped " << Num(fit.damped_period_s) << " s)\n";
  out << "inertia I_" << axis << axis << "        " << Num(inertia) << " kg*m^2  95 % [" << Num(lo) << ", " << Num(hi)
      << "]  (" << (r.bifilar ? "bifilar" : "compound pendulum")
      << "; mass, lengths and gravity taken as exact)\n";
  out << "airframe: in [body.inertia_measurement] (method = \"" << (r.bifilar ? "bifilar" : "compound_pendulum")
      << "\"): " << axis << " = { period = " << Num(T.value) << " }\n";
  out << "and for validate --monte-carlo ((95 % half-width) / 1.96 / value; docs/monte-carlo.md):\n"
      << UncertaintyTable(std::string("inertia_") + axis, RelativeStdOf95(inertia, lo, hi),
                          std::string("hoverlab identify pendulum ") + Version() + ": I_" + axis + axis + " 95 % [" + Num(lo) +
                              ", " + Num(hi) + "] from " + log.path + " (sha256 " + log.sha256.substr(0, 16) +
                              "...); mass and lengths taken as exact");
  return out.str();
}

}  // namespace

void RegisterIdentifyPendulumCommand(CLI::App& identify, int& status) {
  auto* command = identify.add_subcommand(
      "pendulum", "The period of a pendulum swing from a gyro log, then the inertia (bifilar or compound)");
  auto r = std::make_shared<PendulumRequest>();
  command->add_option("GYRO", r->file, "gyro log (CSV, docs/identify.md)")->required();
  command->add_flag("--bifilar", r->bifilar, "two-wire pendulum: needs --wire-radius and --wire-length");
  command->add_flag("--compound", r->compound, "compound pendulum: needs --pivot-to-com");
  command->add_option("--mass", r->mass_kg, "mass that swung (kg)")->required()->check(NumberIn(0.001, 10000, "kg"));
  command->add_option("--gravity", r->gravity_m_s2, "local gravity")->capture_default_str()
      ->check(NumberIn(0.1, 100, "m/s^2"));
  command->add_option("--wire-radius", r->wire_radius_m, "bifilar: rotation axis to each wire (m)")
      ->check(NumberIn(1e-4, 10, "m"));
  command->add_option("--wire-length", r->wire_length_m, "bifilar: wire length (m)")->check(NumberIn(1e-4, 10, "m"));
  command->add_option("--pivot-to-com", r->pivot_to_com_m, "compound: pivot to centre of mass (m)")
      ->check(NumberIn(1e-4, 10, "m"));
  command->add_option("--axis", r->axis, "gyro axis of the swing (default: the one that swings most)")
      ->check(CLI::IsMember({"x", "y", "z"}));
  command->add_option("--from", r->from_s, "start of the fit window (s, the log's time)");
  command->add_option("--to", r->to_s, "end of the fit window (s)");
  command->add_flag("--json", r->json, "print the result as one JSON object");
  command->callback([r, &status] {
    CheckRequest(*r);
    const identify::GyroLog log = identify::ReadGyroLog(r->file);
    identify::PendulumOptions options;
    options.axis = r->axis.empty() ? -1 : r->axis[0] - 'x';
    options.from_s = r->from_s;
    options.to_s = r->to_s;
    const identify::PendulumFit fit = identify::FitPendulum(log, options);
    const double inertia = Inertia(*r, fit.period_s.value);
    if (!(inertia > 0)) {
      throw InputError(r->file, 0, "--pivot-to-com",
                       "the compound-pendulum formula gives " + Num(inertia) + " kg*m^2 for the period " +
                           Num(fit.period_s.value) + " s: the pivot distance and the period disagree");
    }
    // Both formulas increase with T (T > 0), so the period's interval maps onto the inertia's.
    const double lo = Inertia(*r, std::max(fit.period_s.lo, 1e-9)), hi = Inertia(*r, fit.period_s.hi);
    std::cout << (r->json ? ResultJson(*r, log, fit, inertia, lo, hi).dump(2) + "\n"
                          : Summary(*r, log, fit, inertia, lo, hi));
    std::cout.flush();
    status = std::cout ? 0 : 1;
  });
}

}  // namespace hoverlab::cli
