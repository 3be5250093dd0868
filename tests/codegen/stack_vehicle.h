// A gains file for the flight-stack export tests (px4, ardupilot, betaflight): rotors at given
// FLU positions and spins, thrust T = ct (f u^2 + (1 - f) u) on 16 knots from u = 0.1 to 1.0, a
// yaw torque ratio km, and a PD (or a PID when ki > 0) on roll, pitch and yaw, beside an lqr that
// no stack takes.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/stack_export.h"

namespace hoverlab::testing {

struct StackRotor {
  double x, y;  // FLU position, m
  bool ccw;     // seen from above
};

inline codegen::GainsFile StackVehicle(const std::vector<StackRotor>& rotors, double ct, double f, double km,
                                       double ki = 0) {
  codegen::GainsFile g;
  g.path = "test-gains.json";
  g.airframe_name = "test";
  g.rotor_count = static_cast<int>(rotors.size());
  g.mass_kg = 1.0;
  g.gravity_m_s2 = 9.81;
  g.hover_thrust_n = 9.81;
  g.effectiveness.assign(4, std::vector<double>(rotors.size()));
  for (size_t i = 0; i < rotors.size(); ++i) {
    g.effectiveness[0][i] = 1.0;
    g.effectiveness[1][i] = rotors[i].y;
    g.effectiveness[2][i] = -rotors[i].x;
    g.effectiveness[3][i] = rotors[i].ccw ? -km : km;  // a CCW rotor gives a negative yaw torque (FLU)
    std::vector<double> u, t;
    for (int k = 0; k <= 15; ++k) {
      const double c = 0.1 + 0.06 * k;
      u.push_back(c);
      t.push_back(ct * (f * c * c + (1 - f) * c));
    }
    g.curve_command.push_back(u);
    g.curve_thrust_n.push_back(t);
  }
  codegen::ControllerGains pd;
  pd.name = ki > 0 ? "pid" : "pd";
  pd.type = "pid_axes";
  const auto axis = [ki](const char* name, double kp, double kd) {
    codegen::PidAxisGains a;
    a.name = name;
    a.kp = kp;
    a.kd = kd;
    a.ki = ki;
    a.integrator_limit = ki > 0 ? 0.2 : 0;
    a.derivative_filter_rad_s = 60;
    return a;
  };
  pd.axes = {axis("roll", 0.3, 0.08), axis("pitch", 0.35, 0.09), axis("yaw", 0.2, 0.05)};
  g.controllers.push_back(pd);
  codegen::ControllerGains lqr;
  lqr.name = "lqr";
  lqr.type = "state_feedback";
  g.controllers.push_back(lqr);
  return g;
}

inline std::map<std::string, double> ByName(const std::vector<codegen::StackParameter>& parameters) {
  std::map<std::string, double> out;
  for (const codegen::StackParameter& p : parameters) out[p.name] = p.value;
  return out;
}

// An X quad (front right CW, rear right CCW, rear left CW, front left CCW) and a + quad (front
// CCW, right CW, rear CCW, left CW), numbered as hoverlab's airframes number them.
inline const std::vector<StackRotor> kStackX = {
    {0.2, -0.2, false}, {-0.2, -0.2, true}, {-0.2, 0.2, false}, {0.2, 0.2, true}};
inline const std::vector<StackRotor> kStackPlus = {
    {0.25, 0, true}, {0, -0.25, false}, {-0.25, 0, true}, {0, 0.25, false}};

}  // namespace hoverlab::testing
