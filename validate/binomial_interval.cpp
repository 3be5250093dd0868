#include "validate/binomial_interval.h"

#include <algorithm>
#include <cmath>

#include "common/errors.h"

namespace hoverlab::validate {

RateInterval WilsonInterval(long long events, long long runs, double z) {
  HOVERLAB_CHECK(runs >= 1 && events >= 0 && events <= runs, "0 <= events <= runs and at least one run");
  HOVERLAB_CHECK(z > 0, "a positive normal quantile");
  const double n = static_cast<double>(runs);
  const double p = static_cast<double>(events) / n;
  const double z2 = z * z;
  const double denominator = 1 + z2 / n;
  const double centre = (p + z2 / (2 * n)) / denominator;
  const double half = z / denominator * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n));
  RateInterval out;
  // At 0 and n events centre and half are equal in exact arithmetic; the
  // endpoint is set so that rounding cannot leave it a hair off 0 or 1.
  out.lo = events == 0 ? 0.0 : std::max(0.0, centre - half);
  out.hi = events == runs ? 1.0 : std::min(1.0, centre + half);
  return out;
}

}  // namespace hoverlab::validate
