// What the rotors can give at full command: the speed each one reaches and
// the thrust-to-weight ratio that follows.
//
// Full speed of rotor i is w_full,i = min(speed_max_i, top of the throttle
// map) (the map's top alone bounds it when the map stops short of the motor);
// thrust-to-weight is sum_i k_T,i w_full,i^2 / (m g). The airframe loader
// warns on it and the hover trim (linearize/trim.h) reports it, from this
// one definition.
#pragma once

#include "model/airframe.h"

namespace hoverlab::model {

// Fastest usable speed of `rotor` (rad/s): its speed_max, capped by the top
// of the airframe's throttle map when it has one (an airframe built in code
// without a map is capped by speed_max alone).
double FullCommandSpeed(const Airframe& airframe, const Rotor& rotor);

// All rotors at FullCommandSpeed over the weight m g (dimensionless); the
// caller makes sure the weight is positive.
double ThrustToWeight(const Airframe& airframe);

}  // namespace hoverlab::model
