// ThrottleMap (model/airframe.h): piecewise-linear command <-> speed.
//
// SpeedAt(c):  0 when c < dead_band; otherwise linear interpolation through
//              (command[k], speed_rad_s[k]), clamped to the table's ends.
// CommandFor(w): the inverse on the table, clamped to its ends; 0 for w <= 0
//              (motor stopped), and never below dead_band for w > 0, since a
//              command below the dead band gives no speed at all.
// Both assume the invariants the loader checks (strictly increasing, >= 2
// points); an empty table is a programmer error (InternalError).
// Interpolate, the table lookup underneath, is also the simulation's lookup
// of the thrust curve of gains.json (validate/simulation.cpp).
#include <algorithm>

#include "model/airframe.h"
#include "common/errors.h"

namespace hoverlab::model {

double Interpolate(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
  HOVERLAB_CHECK(xs.size() == ys.size() && xs.size() >= 2, "a table has two or more (x, y) pairs");
  if (x <= xs.front()) return ys.front();
  if (x >= xs.back()) return ys.back();
  const auto upper = std::upper_bound(xs.begin(), xs.end(), x);
  const size_t k = static_cast<size_t>(upper - xs.begin());  // xs[k-1] <= x < xs[k]
  const double t = (x - xs[k - 1]) / (xs[k] - xs[k - 1]);
  return ys[k - 1] + t * (ys[k] - ys[k - 1]);
}

double ThrottleMap::SpeedAt(double normalized_command) const {
  if (normalized_command < dead_band) return 0.0;
  return Interpolate(command, speed_rad_s, normalized_command);
}

double ThrottleMap::CommandFor(double speed) const {
  if (speed <= 0.0) return 0.0;
  return std::max(Interpolate(speed_rad_s, command, speed), dead_band);
}

}  // namespace hoverlab::model
