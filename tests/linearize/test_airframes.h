// Airframes built in code for the linearize/ and dynamics tests, so they do
// not depend on the TOML loader. Chosen so a wrong sign or a swapped index
// cannot pass by accident: the asymmetric vehicle has an off-centre centre of
// mass, a non-diagonal inertia, unequal rotors at unequal arms, linear drag,
// a three-point throttle table, and net rotor angular momentum at hover.
#pragma once

#include <cmath>
#include <string>

#include "model/airframe.h"

namespace hoverlab::testing {

inline model::Rotor MakeRotor(const std::string& name, double x, double y, int spin) {
  model::Rotor rotor;
  rotor.name = name;
  rotor.position_m = Eigen::Vector3d(x, y, 0.0);
  rotor.spin = spin;
  rotor.thrust_coefficient = 1.5e-5;
  rotor.drag_coefficient = 4.02e-6;
  rotor.inertia_kg_m2 = 3e-5;
  rotor.time_constant_s = 0.03;
  rotor.speed_min_rad_s = 50;
  rotor.speed_max_rad_s = 1000;
  return rotor;
}

// "Altitude Controller Design": m = 0.8 kg, b = 1.5e-5 N/(rad/s)^2, d = 4.02e-6 N*m/(rad/s)^2,
// Ix = Iy = 0.0398, Iz = 0.0421 kg*m^2 (Table 3), g = 9.81 m/s^2 as the
// paper uses (not the project default 9.80665). Arm 0.2 m, x layout, is our
// assumption (the paper gives none). Throttle map: linear, 0..1 -> 0..1000.
inline model::Airframe PlusQuad() {
  model::Airframe airframe;
  airframe.name = "plus-quad";
  airframe.mass.mass_kg = 0.8;
  airframe.mass.inertia_kg_m2 = Eigen::Vector3d(0.0398, 0.0398, 0.0421).asDiagonal();
  airframe.gravity_m_s2 = 9.81;
  const double a = 0.2 / std::sqrt(2.0);
  // Front-right CCW, rear-right CW, rear-left CCW, front-left CW ("My Quadcopter").
  airframe.rotors = {MakeRotor("m1", a, -a, 1), MakeRotor("m2", -a, -a, -1),
                     MakeRotor("m3", -a, a, 1), MakeRotor("m4", a, a, -1)};
  airframe.throttle_map.command = {0.0, 1.0};
  airframe.throttle_map.speed_rad_s = {0.0, 1000.0};
  return airframe;
}

// "Altitude Controller Design"'s quad with a non-diagonal (symmetric positive definite) inertia.
inline model::Airframe NonDiagonalInertiaQuad() {
  model::Airframe airframe = PlusQuad();
  airframe.mass.inertia_kg_m2 << 0.0398, 0.0021, -0.0013,  //
      0.0021, 0.0412, 0.0017,                              //
      -0.0013, 0.0017, 0.0421;
  return airframe;
}

inline model::Airframe AsymmetricQuad() {
  model::Airframe airframe;
  airframe.name = "asymmetric";
  airframe.mass.mass_kg = 1.13;
  airframe.mass.center_of_mass_m = Eigen::Vector3d(0.012, -0.007, 0.021);
  airframe.mass.inertia_kg_m2 << 0.0123, 0.0008, -0.0005,  //
      0.0008, 0.0147, 0.0006,                              //
      -0.0005, 0.0006, 0.0231;
  airframe.gravity_m_s2 = 9.80665;
  airframe.linear_drag_n_s_m = Eigen::Vector3d(0.11, 0.17, 0.29);
  model::Rotor r1 = MakeRotor("m1", 0.18, -0.15, 1);
  model::Rotor r2 = MakeRotor("m2", -0.16, -0.19, -1);
  model::Rotor r3 = MakeRotor("m3", -0.17, 0.14, 1);
  model::Rotor r4 = MakeRotor("m4", 0.15, 0.2, -1);
  r1.thrust_coefficient = 1.6e-5;
  r2.thrust_coefficient = 1.4e-5;
  r3.thrust_coefficient = 1.55e-5;
  r4.thrust_coefficient = 1.45e-5;
  r1.drag_coefficient = 2.1e-7;
  r2.drag_coefficient = 2.6e-7;
  r3.drag_coefficient = 2.3e-7;
  r4.drag_coefficient = 1.9e-7;
  r1.inertia_kg_m2 = 3.1e-5;
  r2.inertia_kg_m2 = 2.2e-5;
  r3.inertia_kg_m2 = 4.0e-5;
  r4.inertia_kg_m2 = 2.7e-5;
  r1.time_constant_s = 0.021;
  r2.time_constant_s = 0.034;
  r3.time_constant_s = 0.027;
  r4.time_constant_s = 0.040;
  r3.position_m.z() = 0.015;
  airframe.rotors = {r1, r2, r3, r4};
  airframe.throttle_map.command = {0.05, 0.4, 1.0};
  airframe.throttle_map.speed_rad_s = {80.0, 500.0, 1000.0};
  airframe.throttle_map.dead_band = 0.05;
  return airframe;
}

// A hexarotor (N = 6, least-norm trim) with an off-centre centre of mass.
inline model::Airframe OffCentreHexa() {
  model::Airframe airframe;
  airframe.name = "hexa";
  airframe.mass.mass_kg = 2.1;
  airframe.mass.center_of_mass_m = Eigen::Vector3d(0.02, 0.015, 0.0);
  airframe.mass.inertia_kg_m2 = Eigen::Vector3d(0.031, 0.033, 0.058).asDiagonal();
  for (int i = 0; i < 6; ++i) {
    const double angle = M_PI / 6 + i * M_PI / 3;
    model::Rotor rotor = MakeRotor("h" + std::to_string(i + 1), 0.3 * std::cos(angle),
                                   0.3 * std::sin(angle), i % 2 == 0 ? 1 : -1);
    rotor.thrust_coefficient = 1.5e-5 * (1.0 + 0.03 * i);
    airframe.rotors.push_back(rotor);
  }
  airframe.throttle_map.command = {0.0, 1.0};
  airframe.throttle_map.speed_rad_s = {0.0, 1000.0};
  return airframe;
}

}  // namespace hoverlab::testing
