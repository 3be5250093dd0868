// hoverlab identify rotor STAND.csv... [--steps STEP.csv...] [-o FILE.toml]
//                        [--json] [--pwm-range MIN MAX] [--settle S]
//
// Fits a rotor and its throttle map from thrust-stand logs (identify/,
// docs/identify.md) and prints a summary, or with --json one object:
//   {"hoverlab_version", "command", "inputs": [{path, sha256, role, format, rows}],
//    "thrust_coefficient", "drag_coefficient", "time_constant_up_s",
//    "time_constant_down_s", "dead_time_s": {"value", "unit", "ci95", ...} or null,
//    "throttle_map": {"linear", "table", "written"}, "residuals", "settled_points",
//    "steps", "speed_max_measured_rad_s", "notes"}
// -o writes [rotor_defaults], [throttle_map] and [uncertainty.*] as an airframe fragment whose
// comments say where each number came from (files, sha256, residuals), whole
// or not at all; it replaces only a fragment this command wrote. Bad logs
// throw InputError (exit 2 via main.cpp) before anything is written.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "cli/option_range.h"
#include "cli/uncertainty_fragment.h"
#include "common/errors.h"
#include "common/file_io.h"
#include "identify/stand_log.h"
#include "identify/step_fit.h"
#include "identify/sweep_fit.h"

namespace hoverlab::cli {
namespace {

namespace fs = std::filesystem;
using identify::Estimate;

// The first line of every fragment this command writes: what -o may replace.
constexpr const char* kFragmentMarker = "# hoverlab identify rotor";
constexpr double kRpmPerRadS = 60.0 / (2.0 * std::numbers::pi);

struct RotorRequest {
  std::vector<std::string> sweeps, steps;
  std::string output;
  bool json = false;
  std::vector<double> pwm_range{1000.0, 2000.0};
  double settle_s = 0.5;
};

struct RotorResult {
  std::vector<identify::StandLog> sweep_logs, step_logs;
  identify::SweepFit sweep;
  std::optional<identify::StepFit> steps;
  bool write_table = false;  // which throttle-map form the fragment carries
};

std::string Num(double x) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  std::string s = buffer;
  if (s.find_first_of(".en") == std::string::npos) s += ".0";  // a TOML float, not an integer
  return s;
}

// Comment text: ASCII printable only (the airframe loader refuses other bytes).
std::string Ascii(const std::string& s) {
  std::string out;
  for (char c : s) out += (c >= 0x20 && c < 0x7F) ? c : '?';
  return out;
}

// -o may name a new file in an existing directory, or a fragment this command
// wrote (its first line is kFragmentMarker); never an input, a directory, a
// link or a user's file.
void CheckFragmentTarget(const RotorRequest& r) {
  const std::string& path = r.output;
  if (path.back() == '/') throw InputError(path, 0, "-o", "ends with '/': give a file name (for example rotor.toml)");
  const fs::path p = fs::absolute(fs::path(path)).lexically_normal();
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(p, ec);
  if (status.type() == fs::file_type::not_found) {
    if (!fs::is_directory(p.parent_path(), ec)) {
      throw InputError(path, 0, "-o", "the directory " + p.parent_path().string() + " does not exist");
    }
    return;
  }
  if (status.type() == fs::file_type::directory) throw InputError(path, 0, "-o", "is a directory: give a file path");
  if (status.type() == fs::file_type::symlink) throw InputError(path, 0, "-o", "is a symbolic link; not replaced");
  if (status.type() != fs::file_type::regular) throw InputError(path, 0, "-o", "is not a regular file; not replaced");
  for (const auto* list : {&r.sweeps, &r.steps}) {
    for (const std::string& input : *list) {
      if (fs::equivalent(p, input, ec)) throw InputError(path, 0, "-o", "is one of the input logs; not replaced");
    }
  }
  if (ReadFile(p.string()).rfind(kFragmentMarker, 0) != 0) {
    throw InputError(path, 0, "-o",
                     "exists and is not a fragment hoverlab identify wrote: refusing to overwrite it (it is left as "
                     "it was); choose another path or remove it yourself");
  }
}

nlohmann::json EstimateJson(const Estimate& e, const std::string& method) {
  return {{"value", e.value}, {"unit", e.unit}, {"ci95", {e.lo, e.hi}}, {"standard_error", e.standard_error},
          {"dof", e.dof}, {"method", method}};
}

nlohmann::json OptionalJson(const std::optional<Estimate>& e, const std::string& method) {
  return e ? EstimateJson(*e, method) : nlohmann::json(nullptr);
}

nlohmann::json ThrottleJson(const RotorResult& r) {
  const identify::ThrottleMapFit& m = r.sweep.throttle_map;
  const std::string ls = "least squares speed = slope * command + intercept; t interval on the HC3 standard error";
  return {{"linear",
           {{"slope", EstimateJson(m.slope, ls)}, {"intercept", EstimateJson(m.intercept, ls)},
            {"dead_band", m.dead_band}, {"rms_residual_rad_s", m.rms_residual_rad_s},
            {"max_residual_rad_s", m.max_residual_rad_s}}},
          {"table", {{"command", m.table_command}, {"speed_rad_s", m.table_speed_rad_s},
                     {"increasing", m.table_increasing}}},
          {"written", r.write_table ? "table" : "linear"}};
}

nlohmann::json StepsJson(const RotorResult& r) {
  nlohmann::json steps = nlohmann::json::array();
  if (!r.steps) return steps;
  for (const identify::StepResponse& s : r.steps->steps) {
    steps.push_back({{"file", s.file}, {"line", s.line}, {"direction", s.up ? "up" : "down"},
                     {"from_rad_s", s.from_rad_s}, {"to_rad_s", s.to_rad_s},
                     {"time_constant_s", s.time_constant.value},
                     {"time_constant_ci95", {s.time_constant.lo, s.time_constant.hi}},
                     {"dead_time_s", s.dead_time.value}, {"rms_residual_rad_s", s.rms_residual_rad_s},
                     {"samples", s.samples}});
  }
  return steps;
}

nlohmann::json ResultJson(const RotorResult& r) {
  const identify::SweepFit& f = r.sweep;
  nlohmann::json out;
  out["hoverlab_version"] = Version();
  out["command"] = "identify rotor";
  nlohmann::json inputs = nlohmann::json::array();
  for (const auto* logs : {&r.sweep_logs, &r.step_logs}) {
    for (const identify::StandLog& log : *logs) {
      inputs.push_back({{"path", log.path}, {"sha256", log.sha256}, {"role", logs == &r.sweep_logs ? "sweep" : "steps"},
                        {"format", log.format}, {"rows", log.rows()}});
    }
  }
  out["inputs"] = inputs;
  const std::string through_zero =
      f.weighted ? "weighted least squares through zero on the settled points (each weighted by its own variance, "
                   "Birge-inflated); t interval (n-1 dof), tare uncertainty added"
                 : "least squares through zero on the settled points; t interval (n-1 dof) on the HC3 standard "
                   "error, tare uncertainty added";
  out["thrust_coefficient"] = EstimateJson(f.thrust_coefficient, through_zero);
  out["drag_coefficient"] = EstimateJson(f.drag_coefficient, through_zero);
  const std::string step = "first-order step response (Levenberg-Marquardt), steps combined by inverse variance";
  out["time_constant_up_s"] = r.steps ? OptionalJson(r.steps->time_constant_up, step) : nlohmann::json(nullptr);
  out["time_constant_down_s"] = r.steps ? OptionalJson(r.steps->time_constant_down, step) : nlohmann::json(nullptr);
  out["dead_time_s"] = r.steps ? OptionalJson(r.steps->dead_time, step) : nlohmann::json(nullptr);
  if (r.steps && r.steps->dead_time) out["dead_time_s"]["present"] = r.steps->dead_time_present;
  out["throttle_map"] = ThrottleJson(r);
  out["residuals"] = {{"thrust_rms_n", f.thrust_rms_residual_n}, {"thrust_max_n", f.thrust_max_residual_n},
                      {"torque_rms_n_m", f.torque_rms_residual_n_m}, {"torque_max_n_m", f.torque_max_residual_n_m},
                      {"largest_thrust_n", f.max_thrust_n}, {"largest_torque_n_m", f.max_torque_n_m},
                      {"throttle_map_rms_rad_s", f.throttle_map.rms_residual_rad_s}};
  nlohmann::json points = nlohmann::json::array();
  for (const identify::SettledPoint& p : f.points) {
    points.push_back({{"file", p.file}, {"lines", {p.first_line, p.last_line}}, {"samples", p.samples},
                      {"command", p.command}, {"speed_rad_s", p.speed_rad_s}, {"thrust_n", p.thrust_n},
                      {"torque_n_m", p.torque_n_m}, {"stopped", p.stopped}});
  }
  out["settled_points"] = points;
  out["steps"] = StepsJson(r);
  out["speed_max_measured_rad_s"] = f.speed_max_measured_rad_s;
  nlohmann::json notes = f.notes;
  if (r.steps) {
    for (const std::string& n : r.steps->notes) notes.push_back(n);
  }
  out["notes"] = notes;
  return out;
}

std::string Interval(const Estimate& e) { return "95 % [" + Num(e.lo) + ", " + Num(e.hi) + "]"; }

std::string Percent(double part, double whole) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.2g %%", whole > 0 ? 100.0 * part / whole : 0.0);
  return buffer;
}

// The lag the fragment writes: the slower of up and down (none without steps).
std::optional<Estimate> WrittenTimeConstant(const RotorResult& r) {
  if (!r.steps) return std::nullopt;
  const std::optional<Estimate>& up = r.steps->time_constant_up;
  const std::optional<Estimate>& down = r.steps->time_constant_down;
  if (up && down) return up->value >= down->value ? up : down;
  return up ? up : down;
}

// The [rotor_defaults] table of the fragment, each number after a comment
// that says where it came from.
void WriteRotorDefaults(const RotorResult& r, std::ostringstream& out) {
  const identify::SweepFit& f = r.sweep;
  out << "[rotor_defaults]\n";
  out << "# thrust = k_T w^2, " << (f.weighted ? "weighted " : "") << "least squares through zero over "
      << f.spinning_points << " settled points; "
      << Interval(f.thrust_coefficient) << "; rms residual " << Num(f.thrust_rms_residual_n) << " N ("
      << Percent(f.thrust_rms_residual_n, f.max_thrust_n) << " of the largest thrust)\n";
  out << "thrust_coefficient = " << Num(f.thrust_coefficient.value) << "  # N/(rad/s)^2\n";
  out << "# |torque| = k_Q w^2, the same points; " << Interval(f.drag_coefficient) << "; rms residual "
      << Num(f.torque_rms_residual_n_m) << " N*m (" << Percent(f.torque_rms_residual_n_m, f.max_torque_n_m)
      << " of the largest torque)\n";
  out << "drag_coefficient = " << Num(f.drag_coefficient.value) << "  # N*m/(rad/s)^2\n";
  if (r.steps) {
    const auto& up = r.steps->time_constant_up;
    const auto& down = r.steps->time_constant_down;
    out << "# first-order lag from " << r.steps->steps.size() << " step(s): up "
        << (up ? Num(up->value) + " s " + Interval(*up) : std::string("not measured")) << ", down "
        << (down ? Num(down->value) + " s " + Interval(*down) : std::string("not measured")) << "\n";
    if (r.steps->dead_time && r.steps->dead_time_present) {
      out << "# dead time " << Num(r.steps->dead_time->value) << " s " << Interval(*r.steps->dead_time)
          << " (the airframe has no key for it; the scenarios' output delay is where it belongs)\n";
    }
    const std::optional<Estimate> slower = WrittenTimeConstant(r);
    out << "# the airframe takes one lag: the slower of the two (the conservative choice for margins)\n";
    out << "time_constant = " << Num(slower ? slower->value : 0.0) << "  # s\n";
  }
  out << "# fastest settled speed of the sweep (" << Num(f.speed_max_measured_rad_s * kRpmPerRadS)
      << " rpm): faster was not measured\n";
  out << "speed_max = " << Num(f.speed_max_measured_rad_s) << "  # rad/s\n";
}

void WriteThrottleMap(const RotorResult& r, std::ostringstream& out) {
  const identify::ThrottleMapFit& m = r.sweep.throttle_map;
  out << "\n[throttle_map]\n";
  out << "# linear fit speed = slope * command + intercept: slope " << Interval(m.slope) << " rad/s, intercept "
      << Interval(m.intercept) << " rad/s; rms residual " << Num(m.rms_residual_rad_s) << " rad/s, largest "
      << Num(m.max_residual_rad_s) << " rad/s\n";
  std::string commands, speeds;
  for (size_t i = 0; i < m.table_command.size(); ++i) {
    commands += (i ? ", " : "") + Num(m.table_command[i]);
    speeds += (i ? ", " : "") + Num(m.table_speed_rad_s[i]);
  }
  const std::string table = "type = \"table\"\ncommand = [" + commands + "]\nspeed = [" + speeds + "]  # rad/s\n";
  const std::string linear = "type = \"linear\"\nslope = " + Num(m.slope.value) +
                             "  # rad/s per unit command\nintercept = " + Num(m.intercept.value) + "  # rad/s\n" +
                             (m.dead_band > 0 ? "dead_band = " + Num(m.dead_band) + "\n" : std::string());
  const std::string& written = r.write_table ? table : linear;
  const std::string& other = r.write_table ? linear : table;
  out << (r.write_table ? "# the linear map misses a point by more than 2 % of the top speed: the settled points as "
                          "a table instead\n"
                        : "# within 2 % of the top speed at every settled point: the linear form\n");
  out << written;
  out << "# the other form, from the same points:\n";
  std::istringstream lines(other);
  for (std::string line; std::getline(lines, line);) out << "# " << line << "\n";
}

// The [uncertainty.*] tables: how well k_T, k_Q and the lag were measured,
// for validate --monte-carlo to draw from.
void WriteUncertainty(const RotorResult& r, std::ostringstream& out) {
  const auto files = [](const std::vector<identify::StandLog>& logs) {
    std::string text;
    for (const identify::StandLog& log : logs) {
      text += (text.empty() ? "" : ", ") + Ascii(log.path) + " (sha256 " + log.sha256.substr(0, 16) + "...)";
    }
    return text;
  };
  out << "\n# Relative standard deviations for validate --monte-carlo (docs/monte-carlo.md): (95 % half-width)\n"
      << "# / 1.96 / value of each interval above. They say how well this rotor was measured, not how much\n"
      << "# the vehicle's rotors differ from one another: measure each rotor, or widen them, for that.\n";
  const auto table = [&](const char* key, const Estimate& e, const std::string& what, const std::string& from) {
    out << "\n" << UncertaintyTable(key, RelativeStdOf95(e.value, e.lo, e.hi),
                            std::string("hoverlab identify rotor ") + Version() + ": " + what + " " + Interval(e) + " from " + from);
  };
  table("thrust_coefficient", r.sweep.thrust_coefficient, "k_T", files(r.sweep_logs));
  table("drag_coefficient", r.sweep.drag_coefficient, "k_Q", files(r.sweep_logs));
  if (const std::optional<Estimate> lag = WrittenTimeConstant(r)) {
    table("motor_time_constant", *lag, "time_constant", files(r.step_logs));
  }
}

std::string Fragment(const RotorResult& r) {
  std::ostringstream out;
  out << kFragmentMarker << " " << Version() << ": [rotor_defaults] and [throttle_map] fitted from thrust-stand logs\n";
  out << "# (docs/identify.md), and their [uncertainty]. Paste the tables into an airframe file\n"
      << "# (docs/airframe-format.md); SI units.\n";
  for (const auto* logs : {&r.sweep_logs, &r.step_logs}) {
    for (const identify::StandLog& log : *logs) {
      out << "# " << (logs == &r.sweep_logs ? "sweep " : "steps ") << Ascii(log.path) << "  sha256 " << log.sha256
          << "\n";
    }
  }
  for (const std::string& n : r.sweep.notes) out << "# note: " << Ascii(n) << "\n";
  out << "\n";
  WriteRotorDefaults(r, out);
  WriteThrottleMap(r, out);
  WriteUncertainty(r, out);
  return out.str();
}

std::string Summary(const RotorResult& r) {
  const identify::SweepFit& f = r.sweep;
  std::ostringstream out;
  out << "identify rotor: " << r.sweep_logs.size() << " sweep log(s), " << r.step_logs.size() << " step log(s)\n";
  for (const auto* logs : {&r.sweep_logs, &r.step_logs}) {
    for (const identify::StandLog& log : *logs) {
      out << "  " << (logs == &r.sweep_logs ? "sweep " : "steps ") << log.path << "  (" << log.rows() << " rows, "
          << log.format << ", sha256 " << log.sha256.substr(0, 16) << "...)\n";
    }
  }
  out << "settled points: " << f.spinning_points << " spinning, " << f.points.size() - f.spinning_points
      << " stopped (the tare)\n\n";
  out << "thrust coefficient k_T  " << Num(f.thrust_coefficient.value) << " N/(rad/s)^2  "
      << Interval(f.thrust_coefficient) << "  (through zero; rms residual " << Num(f.thrust_rms_residual_n)
      << " N, " << Percent(f.thrust_rms_residual_n, f.max_thrust_n) << " of the largest)\n";
  out << "drag coefficient   k_Q  " << Num(f.drag_coefficient.value) << " N*m/(rad/s)^2  "
      << Interval(f.drag_coefficient) << "  (through zero; rms residual " << Num(f.torque_rms_residual_n_m)
      << " N*m, " << Percent(f.torque_rms_residual_n_m, f.max_torque_n_m) << " of the largest)\n";
  out << "k_Q / k_T               " << Num(f.drag_coefficient.value / f.thrust_coefficient.value) << " m\n";
  const identify::ThrottleMapFit& m = f.throttle_map;
  out << "throttle map            speed = " << Num(m.slope.value) << " rad/s * command + " << Num(m.intercept.value)
      << " rad/s  (slope " << Interval(m.slope) << ", intercept " << Interval(m.intercept) << "; rms residual "
      << Num(m.rms_residual_rad_s) << " rad/s; dead band " << Num(m.dead_band) << ")\n";
  if (r.steps) {
    const auto line = [&](const char* name, const std::optional<Estimate>& e) {
      out << name << (e ? Num(e->value) + " s  " + Interval(*e) : std::string("not measured")) << "\n";
    };
    line("time constant up        ", r.steps->time_constant_up);
    line("time constant down      ", r.steps->time_constant_down);
    line("dead time               ", r.steps->dead_time);
    if (r.steps->dead_time) {
      out << "                        " << (r.steps->dead_time_present ? "present" : "not distinguishable from 0")
          << " (" << r.steps->steps.size() << " step(s) fitted)\n";
    }
  }
  out << "fastest settled speed   " << Num(f.speed_max_measured_rad_s) << " rad/s ("
      << Num(f.speed_max_measured_rad_s * kRpmPerRadS) << " rpm)\n";
  std::vector<std::string> notes = f.notes;
  if (r.steps) notes.insert(notes.end(), r.steps->notes.begin(), r.steps->notes.end());
  for (const std::string& n : notes) out << "note: " << n << "\n";
  return out.str();
}

RotorResult IdentifyRotor(const RotorRequest& request) {
  RotorResult r;
  identify::StandLogOptions log_options;
  log_options.pwm_min_us = request.pwm_range[0];
  log_options.pwm_max_us = request.pwm_range[1];
  for (const std::string& path : request.sweeps) r.sweep_logs.push_back(identify::ReadStandLog(path, log_options));
  log_options.require_thrust = log_options.require_torque = false;
  for (const std::string& path : request.steps) r.step_logs.push_back(identify::ReadStandLog(path, log_options));
  identify::SweepOptions sweep_options;
  sweep_options.settle_s = request.settle_s;
  r.sweep = identify::FitSweep(r.sweep_logs, sweep_options);
  if (!r.step_logs.empty()) r.steps = identify::FitSteps(r.step_logs);
  const identify::ThrottleMapFit& m = r.sweep.throttle_map;
  r.write_table = m.max_residual_rad_s > 0.02 * r.sweep.speed_max_measured_rad_s && m.table_increasing;
  return r;
}

}  // namespace

void RegisterIdentifyCommands(CLI::App& app, int& status) {
  auto* identify = app.add_subcommand("identify", "Identify airframe parameters from bench data (docs/identify.md)");
  identify->require_subcommand(1);
  RegisterIdentifyPendulumCommand(*identify, status);
  auto* rotor = identify->add_subcommand(
      "rotor", "k_T, k_Q, throttle map and motor time constants from thrust-stand logs");
  auto request = std::make_shared<RotorRequest>();
  rotor->add_option("STAND", request->sweeps, "sweep logs (RCbenchmark CSV or the SI CSV of docs/identify.md)")
      ->required();
  rotor->add_option("--steps", request->steps, "step-test logs for the motor time constants");
  rotor->add_option("-o,--output", request->output,
                    "write [rotor_defaults], [throttle_map] and [uncertainty.*] as a TOML fragment (whole or not at all)");
  rotor->add_flag("--json", request->json, "print the result as one JSON object");
  rotor->add_option("--pwm-range", request->pwm_range, "ESC signal (us) of command 0 and of command 1")
      ->expected(2)->capture_default_str()->check(NumberIn(100.0, 10000.0, "us"));
  rotor->add_option("--settle", request->settle_s, "seconds after a command change before a row counts as settled")
      ->capture_default_str()->check(NumberIn(0.0, 60.0, "s"));
  rotor->callback([request, &status] {
    if (request->pwm_range[1] <= request->pwm_range[0]) {
      throw InputError("", 0, "--pwm-range", "the ESC signal of command 1 must exceed that of command 0");
    }
    if (!request->output.empty()) CheckFragmentTarget(*request);
    const RotorResult result = IdentifyRotor(*request);
    if (!request->output.empty()) {
      WriteFileAtomic(request->output, Fragment(result));
      std::cerr << "hoverlab: wrote " << request->output << "\n";
    }
    std::cout << (request->json ? ResultJson(result).dump(2) + "\n" : Summary(result));
    std::cout.flush();
    status = std::cout ? 0 : 1;
  });
}

}  // namespace hoverlab::cli
