// A 95 % interval for a proportion counted over Monte Carlo runs (a
// success, settled or crash rate): the Wilson score interval, from
// Wilson 1927, "Probable inference, the law of succession, and statistical
// inference", J. Amer. Statist. Assoc. 22.
//
// For k events in n runs, p = k / n and z the 0.975 quantile of the normal:
//   centre    = (p + z^2 / (2n)) / (1 + z^2 / n)
//   half      = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))
//   [lo, hi]  = [centre - half, centre + half]
// the p0 for which |p - p0| <= z sqrt(p0 (1 - p0) / n): the set of true
// rates the normal score test at 5 % does not reject.
//
// Why Wilson and not Clopper & Pearson 1934, "The use of confidence or
// fiducial limits illustrated in the case of the binomial", Biometrika 26:
// the exact (Clopper-Pearson) interval guarantees at least 95 % coverage for
// every true rate, and pays for it by being wider than it needs to be
// almost everywhere (coverage mostly 97-99 %); Wilson's coverage stays close
// to 95 % on average over the rate (Brown, Cai & DasGupta 2001, "Interval
// estimation for a binomial proportion", Statistical Science 16), it has a
// closed form (no inverse incomplete beta function to trust), it stays inside
// [0, 1], and it is defined for 0 and for n events: 0 crashes in 1000 runs
// gives [0, 0.00383] (Clopper-Pearson: [0, 0.00368]). Who needs guaranteed
// coverage for a certification argument can compute Clopper-Pearson from the
// counts, which metrics.json carries beside every rate.
#pragma once

namespace hoverlab::validate {

struct RateInterval {
  double lo = 0, hi = 1;
};

// z of the two-sided 95 % interval: the 0.975 quantile of the standard normal.
inline constexpr double kZ95 = 1.959963984540054;

// Wilson score interval for `events` of `runs` (0 <= events <= runs, runs >= 1;
// HOVERLAB_CHECK otherwise). lo is exactly 0 for 0 events and hi exactly 1
// for `runs` events.
RateInterval WilsonInterval(long long events, long long runs, double z = kZ95);

}  // namespace hoverlab::validate
