// Full-command speed and thrust-to-weight (model/rotor_authority.h).
#include "model/rotor_authority.h"

#include <algorithm>

namespace hoverlab::model {

double FullCommandSpeed(const Airframe& airframe, const Rotor& rotor) {
  double available = rotor.speed_max_rad_s;
  if (!airframe.throttle_map.speed_rad_s.empty()) {
    available = std::min(available, airframe.throttle_map.speed_rad_s.back());
  }
  return available;
}

double ThrustToWeight(const Airframe& airframe) {
  double full_thrust = 0;
  for (const Rotor& rotor : airframe.rotors) {
    const double available = FullCommandSpeed(airframe, rotor);
    full_thrust += rotor.thrust_coefficient * available * available;
  }
  return full_thrust / (airframe.mass.mass_kg * airframe.gravity_m_s2);
}

}  // namespace hoverlab::model
