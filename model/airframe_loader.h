// Reads an airframe TOML file into an Airframe (model/airframe.h).
//
// Units are converted once, here; every value is validated; plausibility
// findings go into Airframe::warnings. Bad input throws InputError naming
// the file, the line and the dotted key. The file format is documented in
// docs/airframe-format.md.
//
// What throws InputError (key in the error): a TOML syntax error (key ""), a
// missing or unknown key, a value of the wrong type, an unknown unit or one
// of another quantity, a non-finite number, a non-positive mass or
// coefficient, an inertia that is not symmetric positive definite or breaks
// the triangle inequality (Ixx + Iyy >= Izz and cyclic), rotors that make the
// mixer singular ("rotors"), a hover that needs a negative rotor thrust
// ("rotors[i]") or a speed above speed_max ("...speed_max") or above the
// top of the throttle map ("throttle_map").
#pragma once

#include <string>

#include "model/airframe.h"

namespace hoverlab::model {

// Limits of the plausibility warnings (never errors). Defaults follow
// docs/references.md.
struct PlausibilityLimits {
  double hover_throttle_min = 0.15;        // hover command below this: warn
  double hover_throttle_max = 0.80;        // above this: warn (little headroom)
  double thrust_to_weight_min = 1.5;       // all rotors at full speed / weight
  double thrust_to_weight_max = 15.0;      // beyond racing quads: coefficients suspect
  double drag_to_thrust_min_m = 0.005;     // k_Q / k_T of real propellers
  double drag_to_thrust_max_m = 0.05;
  double inertia_disagreement = 0.05;      // stated tensor vs measurement, relative
  double mass_disagreement = 0.05;         // stated mass vs sum of components, relative
  double map_top_vs_speed_max = 0.75;      // map's full-command speed below this * speed_max: warn
};

// Accepted ranges (SI) of the numbers in an airframe file: a value outside
// is an error naming the file, line, key and the range (never a warning).
// They span everything from a 1 g micro drone to a 10 t heavy lifter and
// are there to refuse absurd numbers (a unit slip of 10^3 and beyond, a
// missing exponent), not to judge a design: the warnings above do that.
// docs/airframe-format.md, "Accepted ranges", lists the same values.
struct Range {
  double smallest = 0;  // smallest accepted positive value
  double largest = 0;   // largest accepted magnitude
};
struct AcceptedRanges {
  Range vehicle_mass_kg{1e-3, 1e4};          // body.mass, inertia_measurement.mass
  Range part_mass_kg{1e-6, 1e4};             // body.components[].mass
  Range gravity_m_s2{0.1, 100};              // gravity, inertia_measurement.gravity
  Range position_m{0, 10};                   // every coordinate: |x| <= 10 m
  Range size_m{1e-4, 10};                    // radius, length, box edges, wires, pivot
  Range angle_rad{0, 6.283185307179586};     // box yaw: |yaw| <= 2 pi
  Range inertia_kg_m2{1e-12, 1e5};           // principal moments of every inertia
  Range linear_drag_n_s_m{0, 1e4};           // per axis, >= 0
  Range period_s{1e-3, 1e3};                 // pendulum periods
  Range thrust_coefficient{1e-12, 1};        // N/(rad/s)^2
  Range drag_coefficient{1e-15, 1};          // N*m/(rad/s)^2
  Range drag_to_thrust_m{1e-4, 1};           // k_Q / k_T
  Range rotor_inertia_kg_m2{1e-12, 1};       // 0 (not modelled) or in range
  Range time_constant_s{1e-3, 10};           // 0 (instantaneous) or in range
  Range speed_rad_s{1, 5e4};                 // speed_max, map speeds; speed_min 0 or in range
  Range map_slope_rad_s{1, 5e4};             // linear throttle map, per unit command
  int max_rotors = 64;                       // rotor tables in one file
};

struct LoaderOptions {
  PlausibilityLimits limits;
  AcceptedRanges ranges;
};

// Loads and validates `path`. Throws InputError on bad content.
Airframe LoadAirframe(const std::string& path);
Airframe LoadAirframe(const std::string& path, const LoaderOptions& options);

// Same, from text already in memory; `name_for_messages` stands in for the
// file name in errors (used by the fuzz target and tests).
Airframe ParseAirframe(const std::string& text, const std::string& name_for_messages);
Airframe ParseAirframe(const std::string& text, const std::string& name_for_messages,
                       const LoaderOptions& options);

}  // namespace hoverlab::model
