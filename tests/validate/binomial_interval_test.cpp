// The Wilson score interval (validate/binomial_interval.h) against values
// computed independently with SciPy 1.10.1:
//   scipy.stats.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
// (/usr/bin/python3 on the build machine), printed with repr() and copied
// here; plus its properties (inside [0, 1], contains k / n, symmetric under
// k -> n - k) and its preconditions.
#include <gtest/gtest.h>

#include "common/errors.h"
#include "validate/binomial_interval.h"

namespace hoverlab::validate {
namespace {

struct Known {
  long long k, n;
  double lo, hi;
};

// scipy.stats.binomtest(k, n).proportion_ci(method="wilson"), SciPy 1.10.1.
constexpr Known kScipy[] = {
    {0, 1000, 0.0, 0.0038267584855551234},
    {2, 1000, 0.0005486435881207272, 0.007262807863492176},
    {1000, 1000, 0.9961732415144449, 1.0},
    {998, 1000, 0.9927371921365078, 0.9994513564118792},
    {0, 1, 0.0, 0.7934506856227626},
    {1, 1, 0.20654931437723745, 1.0},
    {7, 24, 0.14914648196960867, 0.49167693664496637},
};

TEST(WilsonInterval, MatchesScipy) {
  for (const Known& c : kScipy) {
    const RateInterval ci = WilsonInterval(c.k, c.n);
    EXPECT_NEAR(ci.lo, c.lo, 1e-15) << c.k << " / " << c.n;
    EXPECT_NEAR(ci.hi, c.hi, 1e-15) << c.k << " / " << c.n;
  }
}

TEST(WilsonInterval, EndsAreExactAtZeroAndAllEvents) {
  EXPECT_EQ(WilsonInterval(0, 1000).lo, 0.0);
  EXPECT_EQ(WilsonInterval(1000, 1000).hi, 1.0);
  EXPECT_GT(WilsonInterval(0, 1000).hi, 0.0);  // no events is not proof of a zero rate
  EXPECT_LT(WilsonInterval(1000, 1000).lo, 1.0);
}

TEST(WilsonInterval, ContainsTheRateStaysInTheUnitIntervalAndIsSymmetric) {
  for (long long n : {1LL, 2LL, 7LL, 100LL, 100000LL, 10000000LL}) {
    for (long long k = 0; k <= n; k += std::max(1LL, n / 13)) {
      const RateInterval ci = WilsonInterval(k, n);
      const double p = static_cast<double>(k) / static_cast<double>(n);
      EXPECT_LE(0.0, ci.lo);
      EXPECT_LE(ci.lo, p);
      EXPECT_LE(p, ci.hi);
      EXPECT_LE(ci.hi, 1.0);
      const RateInterval mirror = WilsonInterval(n - k, n);
      EXPECT_NEAR(ci.lo, 1 - mirror.hi, 1e-14) << k << " / " << n;
      EXPECT_NEAR(ci.hi, 1 - mirror.lo, 1e-14) << k << " / " << n;
    }
  }
}

TEST(WilsonInterval, NarrowsAsRunsGrow) {
  double width = 1;
  for (long long n : {10LL, 100LL, 1000LL, 10000LL}) {
    const RateInterval ci = WilsonInterval(n / 10, n);
    EXPECT_LT(ci.hi - ci.lo, width);
    width = ci.hi - ci.lo;
  }
}

TEST(WilsonInterval, RejectsCountsThatAreNotAProportion) {
  EXPECT_THROW(WilsonInterval(0, 0), InternalError);
  EXPECT_THROW(WilsonInterval(-1, 10), InternalError);
  EXPECT_THROW(WilsonInterval(11, 10), InternalError);
}

}  // namespace
}  // namespace hoverlab::validate
