// The rigid-body state order every stage uses (docs/architecture.md,
// "Conventions"): position and velocity in the world frame, ZYX Euler angles,
// body rates. The firmware's HL_X .. HL_R (firmware/hl_controller.h) index
// the same order; codegen/gains_file.cpp checks that at compile time.
#pragma once

#include <string>
#include <vector>

namespace hoverlab::model {

inline constexpr int kRigidBodyStateCount = 12;

// "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r".
inline const std::vector<std::string>& RigidBodyStateNames() {
  static const std::vector<std::string> kNames = {"x",    "y",     "z",   "vx", "vy", "vz",
                                                  "roll", "pitch", "yaw", "p",  "q",  "r"};
  return kNames;
}

// The virtual inputs, in order: "thrust", "tau_x", "tau_y", "tau_z" (N, N*m).
inline const std::vector<std::string>& VirtualInputNames() {
  static const std::vector<std::string> kNames = {"thrust", "tau_x", "tau_y", "tau_z"};
  return kNames;
}

}  // namespace hoverlab::model
