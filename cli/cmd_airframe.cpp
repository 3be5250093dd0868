// hoverlab airframe FILE [--json]: load, validate and summarise an airframe.
//
// Prints mass, centre of mass, inertia (and where it came from), rotors,
// the hover trim (linearize::SolveHoverTrim), the mixer and the loader's
// plausibility warnings; warnings also go to stderr. Bad input throws
// InputError (exit 2, via main.cpp) before anything is written to stdout.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>

#include "cli/commands.h"
#include "linearize/trim.h"
#include "model/airframe_loader.h"
#include "common/file_io.h"
#include "model/mixer.h"

#include "cli/json_matrix.h"

namespace hoverlab::cli {
namespace {

constexpr double kRpmPerRadS = 60.0 / (2.0 * std::numbers::pi);

nlohmann::json AirframeJson(const model::Airframe& airframe, const linearize::HoverTrim& trim,
                            const model::Mixer& mixer) {
  nlohmann::json out;
  out["hoverlab_version"] = Version();
  out["airframe_sha256"] = airframe.sha256;
  out["name"] = airframe.name;
  out["mass_kg"] = airframe.mass.mass_kg;
  out["center_of_mass_m"] = Vector(airframe.mass.center_of_mass_m);
  out["inertia_kg_m2"] = Rows(airframe.mass.inertia_kg_m2);
  out["inertia_source"] = airframe.mass.inertia_source;
  out["gravity_m_s2"] = airframe.gravity_m_s2;
  nlohmann::json rotors = nlohmann::json::array();
  for (const model::Rotor& rotor : airframe.rotors) {
    rotors.push_back({{"name", rotor.name},
                      {"position_m", Vector(rotor.position_m)},
                      {"spin", rotor.spin > 0 ? "ccw" : "cw"},
                      {"thrust_coefficient_n_s2", rotor.thrust_coefficient},
                      {"drag_coefficient_n_m_s2", rotor.drag_coefficient},
                      {"inertia_kg_m2", rotor.inertia_kg_m2},
                      {"time_constant_s", rotor.time_constant_s},
                      {"speed_min_rad_s", rotor.speed_min_rad_s},
                      {"speed_max_rad_s", rotor.speed_max_rad_s}});
  }
  out["rotors"] = rotors;
  out["throttle_map"] = {{"command", airframe.throttle_map.command},
                         {"speed_rad_s", airframe.throttle_map.speed_rad_s},
                         {"dead_band", airframe.throttle_map.dead_band}};
  out["hover"] = {{"rotor_speed_rad_s", Vector(trim.rotor_speed_rad_s)},
                  {"rotor_thrust_n", Vector(trim.rotor_thrust_n)},
                  {"throttle", Vector(trim.throttle)},
                  {"thrust_to_weight", trim.thrust_to_weight}};
  out["mixer"] = {{"effectiveness", Rows(mixer.effectiveness)},
                  {"allocation", Rows(mixer.allocation)},
                  {"normalized", Rows(mixer.normalized)},
                  {"condition_number", mixer.condition_number}};
  nlohmann::json warnings = nlohmann::json::array();
  for (const model::Warning& w : airframe.warnings) {
    warnings.push_back({{"key", w.key}, {"message", w.message}});
  }
  out["warnings"] = warnings;
  nlohmann::json uncertainty = nlohmann::json::object();  // the [uncertainty] entries the file states
  for (std::size_t p = 0; p < airframe.uncertainty.size(); ++p) {
    if (const auto& u = airframe.uncertainty[p]) {
      uncertainty[model::kUncertaintyKeys[p]] = {{"rel_std", u->rel_std}, {"source", u->source}, {"line", u->line}};
    }
  }
  out["uncertainty"] = uncertainty;
  return out;
}

std::string Fixed(double value, const char* format = "%.6g") {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

// The [uncertainty] entries the file states (validate --monte-carlo draws from them).
std::string UncertaintyLines(const model::Airframe& airframe) {
  std::ostringstream out;
  for (std::size_t p = 0; p < airframe.uncertainty.size(); ++p) {
    const auto& u = airframe.uncertainty[p];
    if (!u) continue;
    if (out.tellp() == 0) out << "\nuncertainty (relative std, for validate --monte-carlo)\n";
    char line[96];
    std::snprintf(line, sizeof line, "  %-20s %8.3g %%  ", model::kUncertaintyKeys[p], 100 * u->rel_std);
    out << line << (u->source.empty() ? "(no source given)" : u->source) << "\n";
  }
  return out.str();
}

std::string Summary(const model::Airframe& airframe, const linearize::HoverTrim& trim,
                    const model::Mixer& mixer) {
  std::ostringstream out;
  const model::MassProperties& m = airframe.mass;
  out << "airframe  " << airframe.name << "  (" << airframe.source_path << ")\n";
  out << "sha256    " << airframe.sha256 << "\n";
  out << "frame     body FLU (x forward, y left, z up), SI units\n\n";
  out << "mass             " << Fixed(m.mass_kg) << " kg   (g = " << Fixed(airframe.gravity_m_s2)
      << " m/s^2)\n";
  out << "centre of mass   [" << Fixed(m.center_of_mass_m.x()) << ", " << Fixed(m.center_of_mass_m.y())
      << ", " << Fixed(m.center_of_mass_m.z()) << "] m\n";
  out << "inertia (kg*m^2, about the CoM, from " << m.inertia_source << ")\n";
  for (int r = 0; r < 3; ++r) {
    out << "  [" << Fixed(m.inertia_kg_m2(r, 0), "%12.5e") << " " << Fixed(m.inertia_kg_m2(r, 1), "%12.5e")
        << " " << Fixed(m.inertia_kg_m2(r, 2), "%12.5e") << " ]\n";
  }
  out << "\nrotors  position (m)                    spin  k_T (N/(rad/s)^2)  k_Q/k_T (m)  speed (rad/s)\n";
  for (const model::Rotor& rotor : airframe.rotors) {
    char line[256];
    std::snprintf(line, sizeof(line), "  %-5s [%8.4f %8.4f %8.4f]   %-4s  %-17.5g  %-11.5g  %g..%g\n",
                  rotor.name.c_str(), rotor.position_m.x(), rotor.position_m.y(), rotor.position_m.z(),
                  rotor.spin > 0 ? "ccw" : "cw", rotor.thrust_coefficient,
                  rotor.drag_coefficient / rotor.thrust_coefficient, rotor.speed_min_rad_s,
                  rotor.speed_max_rad_s);
    out << line;
  }
  out << "\nhover (level, at rest)\n";
  for (int i = 0; i < airframe.rotor_count(); ++i) {
    char line[200];
    const double throttle = trim.throttle.size() > i ? trim.throttle(i) : 0.0;
    std::snprintf(line, sizeof(line), "  %-5s %9.3f rad/s  %8.1f rpm  %7.4f N  throttle %5.1f %%\n",
                  airframe.rotors[static_cast<size_t>(i)].name.c_str(), trim.rotor_speed_rad_s(i),
                  trim.rotor_speed_rad_s(i) * kRpmPerRadS, trim.rotor_thrust_n(i), 100 * throttle);
    out << line;
  }
  out << "  thrust-to-weight " << Fixed(trim.thrust_to_weight, "%.3f") << "\n";
  out << "\nmixer: rotor thrust (N) = allocation * [thrust N, tau_x N*m, tau_y N*m, tau_z N*m]\n";
  out << "  normalised (columns thrust, roll, pitch, yaw)      allocation\n";
  for (Eigen::Index r = 0; r < mixer.normalized.rows(); ++r) {
    char line[256];
    std::snprintf(line, sizeof(line), "  %-5s [%6.3f %6.3f %6.3f %6.3f]          [%9.4g %9.4g %9.4g %9.4g]\n",
                  airframe.rotors[static_cast<size_t>(r)].name.c_str(), mixer.normalized(r, 0),
                  mixer.normalized(r, 1), mixer.normalized(r, 2), mixer.normalized(r, 3),
                  mixer.allocation(r, 0), mixer.allocation(r, 1), mixer.allocation(r, 2),
                  mixer.allocation(r, 3));
    out << line;
  }
  out << "  condition number of the effectiveness matrix " << Fixed(mixer.condition_number, "%.4g") << "\n";
  out << UncertaintyLines(airframe);
  out << "\nwarnings: " << airframe.warnings.size() << "\n";
  for (const model::Warning& w : airframe.warnings) out << "  " << w.key << ": " << w.message << "\n";
  return out.str();
}

}  // namespace

void RegisterAirframeCommand(CLI::App& app, int& status) {
  auto* command = app.add_subcommand(
      "airframe", "Load and check an airframe file: mass, inertia, hover, mixer, warnings");
  auto file = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  command->add_option("FILE", *file, "airframe TOML file (docs/airframe-format.md)")->required();
  command->add_flag("--json", *json, "print the summary as JSON");
  command->callback([file, json, &status] {
    const model::Airframe airframe = model::LoadAirframe(*file);
    const model::Mixer mixer = model::MixerFromGeometry(airframe);
    const linearize::HoverTrim trim = linearize::SolveHoverTrim(airframe);
    for (const model::Warning& w : airframe.warnings) {
      std::cerr << "hoverlab: warning: " << *file << ": key '" << w.key << "': " << w.message << "\n";
    }
    if (*json) {
      std::cout << AirframeJson(airframe, trim, mixer).dump(2) << "\n";
    } else {
      std::cout << Summary(airframe, trim, mixer);
    }
    std::cout.flush();
    status = std::cout ? 0 : 1;
  });
}

}  // namespace hoverlab::cli
