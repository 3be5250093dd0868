#include "codegen/airframe_match.h"

#include <cmath>
#include <cstdio>

#include "common/errors.h"
#include "model/mixer.h"

namespace hoverlab::codegen {
namespace {

std::string Short(const std::string& sha) { return sha.size() > 12 ? sha.substr(0, 12) + "..." : sha; }

std::string Num(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

bool Differs(double a, double b) { return std::fabs(a - b) > 1e-9 * std::max({1.0, std::fabs(a), std::fabs(b)}); }

}  // namespace

std::vector<std::string> VehicleDifferences(const GainsFile& gains, const model::Airframe& airframe) {
  std::vector<std::string> out;
  const int n = airframe.rotor_count();
  if (gains.rotor_count != n) {
    out.push_back("rotor count " + std::to_string(gains.rotor_count) + " in gains.json, " + std::to_string(n) +
                  " in the airframe");
    return out;  // nothing else is comparable rotor by rotor
  }
  if (Differs(gains.mass_kg, airframe.mass.mass_kg)) {
    out.push_back("mass " + Num(gains.mass_kg) + " kg in gains.json, " + Num(airframe.mass.mass_kg) +
                  " kg in the airframe");
  }
  if (Differs(gains.gravity_m_s2, airframe.gravity_m_s2)) {
    out.push_back("gravity " + Num(gains.gravity_m_s2) + " m/s^2 in gains.json, " + Num(airframe.gravity_m_s2) +
                  " m/s^2 in the airframe");
  }
  if (!gains.effectiveness.empty()) {
    const model::Mixer mixer = model::MixerFromGeometry(airframe);
    for (int j = 0; j < n; ++j) {
      for (int row = 0; row < 4; ++row) {
        const double g = gains.effectiveness[static_cast<std::size_t>(row)][static_cast<std::size_t>(j)];
        if (Differs(g, mixer.effectiveness(row, j))) {
          static const char* kRows[4] = {"thrust", "roll arm (y)", "pitch arm (-x)", "yaw (-spin k_Q/k_T)"};
          out.push_back("rotor " + std::to_string(j + 1) + " geometry: " + kRows[row] + " " + Num(g) +
                        " in gains.json, " + Num(mixer.effectiveness(row, j)) + " in the airframe");
          break;
        }
      }
    }
  }
  return out;
}

std::string CheckGainsMatchAirframe(const GainsFile& gains, const model::Airframe& airframe,
                                    bool allow_other_airframe, const std::string& flag) {
  if (gains.rotor_count != airframe.rotor_count()) {
    throw InputError(gains.path, 0, "vehicle.rotor_count",
                     "gains.json is for a " + std::to_string(gains.rotor_count) + "-rotor vehicle" +
                         (gains.airframe_name.empty() ? "" : " ('" + gains.airframe_name + "')") + ", but " +
                         airframe.source_path + " has " + std::to_string(airframe.rotor_count()) +
                         " rotors: its mixer cannot drive these motors (no flag allows this); design gains for "
                         "this airframe with `hoverlab design " + airframe.source_path + " -o gains.json`");
  }
  if (gains.airframe_sha256 == airframe.sha256) return "";
  const std::vector<std::string> differences = VehicleDifferences(gains, airframe);
  std::string what;
  for (const std::string& d : differences) what += (what.empty() ? "" : "; ") + d;
  if (what.empty()) {
    what = "mass, gravity, rotor count and rotor geometry agree; the files differ elsewhere (inertia, motor lag, "
           "limits, throttle map or only comments)";
  }
  const std::string designed_for = "gains.json was designed for airframe '" + gains.airframe_name + "' (" +
                                   (gains.airframe_file.empty() ? std::string("file unknown") : gains.airframe_file) +
                                   ", sha256 " + Short(gains.airframe_sha256) + "), not for " +
                                   airframe.source_path + " (sha256 " + Short(airframe.sha256) + ")";
  if (!allow_other_airframe) {
    throw InputError(gains.path, 0, "airframe_sha256",
                     designed_for + ": " + what + ". Design gains for this airframe (`hoverlab design " +
                         airframe.source_path + " -o gains.json`), or pass " + flag +
                         " to fly these gains on this vehicle deliberately (the report then says so)");
  }
  return designed_for + ", flown here deliberately (" + flag + "): " + what + ".";
}

}  // namespace hoverlab::codegen
