// The streaming summary of a Monte Carlo metric (validate/metric_summary.h):
// its quantiles against the exact ones (Summarise) within the stated bound on
// random data, exact count, min, max and mean, and a split stream merged
// equal to the unsplit stream bit for bit, whatever the split and order.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "validate/metric_summary.h"

namespace hoverlab::validate {
namespace {

bool Same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Samples of the kinds a Monte Carlo metric has: positive and spread over
// decades (settling times, IAE), signed around zero (steady errors), with
// many exact zeros (overshoot, saturation fraction).
std::vector<double> Sample(int kind, int n, uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::lognormal_distribution<double> lognormal(-1.0, 1.5);
  std::normal_distribution<double> normal(0.0, 2e-3);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<double> v;
  for (int i = 0; i < n; ++i) {
    switch (kind) {
      case 0: v.push_back(lognormal(rng)); break;
      case 1: v.push_back(normal(rng)); break;
      default: v.push_back(uniform(rng) < 0.4 ? 0.0 : 30 * uniform(rng)); break;
    }
  }
  return v;
}

// The exact quantile Summarise interpolates, and the bound metric_summary.h
// states for it: a * max(|x_lo|, |x_hi|) + kZeroBelow.
double ExactQuantile(std::vector<double> sorted, double p, double* bound) {
  const double position = p * static_cast<double>(sorted.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(position);
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  *bound = MetricSummary::kRelativeError * std::max(std::abs(sorted[lo]), std::abs(sorted[hi])) * (1 + 1e-9) +
           MetricSummary::kZeroBelow;
  return sorted[lo] + (position - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

TEST(MetricSummary, QuantilesAreWithinTheStatedBoundOfTheExactOnes) {
  for (int kind : {0, 1, 2}) {
    for (int n : {1, 2, 5, 100, 20000}) {
      std::vector<double> values = Sample(kind, n, 17u + static_cast<uint32_t>(n));
      MetricSummary s;
      for (std::size_t i = 0; i < values.size(); ++i) s.Add(values[i], i);
      std::vector<double> sorted = values;
      std::sort(sorted.begin(), sorted.end());
      const Distribution exact = Summarise(values);
      const Distribution d = s.Summary();
      const std::string where = "kind " + std::to_string(kind) + ", n " + std::to_string(n);
      EXPECT_EQ(d.count, n) << where;
      EXPECT_TRUE(Same(d.min, exact.min)) << where;
      EXPECT_TRUE(Same(d.max, exact.max)) << where;
      EXPECT_TRUE(Same(d.mean, exact.mean)) << where;
      for (double p : {0.0, 0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99, 1.0}) {
        double bound = 0;
        const double q = ExactQuantile(sorted, p, &bound);
        EXPECT_LE(std::abs(s.Quantile(p) - q), bound) << where << ", p " << p << ": " << s.Quantile(p) << " vs " << q;
      }
      double bound = 0;
      const double median = ExactQuantile(sorted, 0.5, &bound);
      EXPECT_NEAR(d.median, median, bound) << where;
      const double p95 = ExactQuantile(sorted, 0.95, &bound);
      EXPECT_NEAR(d.p95, p95, bound) << where;
    }
  }
}

// The bins are those stated: bin k holds (gamma^(k-1), gamma^k] and reports
// gamma^k (1 - a), a relative error of at most a; and the bound is not loose
// by orders of magnitude (the median of spread data is off by more than 1e-5).
TEST(MetricSummary, TheBoundIsTheRelativeErrorOfTheBins) {
  for (int bin : {-5000, -1, 0, 1, 7, 4000}) {
    const double lower = MetricSummary::BinValue(bin) / (1 + MetricSummary::kRelativeError);
    const double upper = MetricSummary::BinValue(bin) / (1 - MetricSummary::kRelativeError);
    EXPECT_NEAR(lower, std::pow((1 + MetricSummary::kRelativeError) / (1 - MetricSummary::kRelativeError), bin - 1),
                1e-9 * lower) << bin;
    EXPECT_EQ(MetricSummary::BinOf(std::sqrt(lower * upper)), bin) << bin;
  }
  std::vector<double> values = Sample(0, 5001, 3);
  MetricSummary s;
  for (std::size_t i = 0; i < values.size(); ++i) s.Add(values[i], i);
  std::sort(values.begin(), values.end());
  EXPECT_GT(std::abs(s.Quantile(0.5) - values[2500]), 1e-5 * values[2500]);
  EXPECT_LE(std::abs(s.Quantile(0.5) - values[2500]), MetricSummary::kRelativeError * values[2500]);
}

void ExpectSame(const MetricSummary& a, const MetricSummary& b, const std::string& where) {
  EXPECT_EQ(a.count(), b.count()) << where;
  EXPECT_TRUE(Same(a.min(), b.min())) << where;
  EXPECT_TRUE(Same(a.max(), b.max())) << where;
  EXPECT_EQ(a.max_run(), b.max_run()) << where;
  EXPECT_TRUE(Same(a.Mean(), b.Mean())) << where;
  EXPECT_EQ(a.zeros(), b.zeros()) << where;
  EXPECT_EQ(a.positive(), b.positive()) << where;
  EXPECT_EQ(a.negative(), b.negative()) << where;
  for (double p : {0.05, 0.25, 0.5, 0.75, 0.95}) EXPECT_TRUE(Same(a.Quantile(p), b.Quantile(p))) << where << " " << p;
}

TEST(MetricSummary, AMergedSplitStreamIsTheUnsplitStreamBitForBit) {
  for (int kind : {0, 1, 2}) {
    const std::vector<double> values = Sample(kind, 3001, 99u + static_cast<uint32_t>(kind));
    MetricSummary whole;
    for (std::size_t i = 0; i < values.size(); ++i) whole.Add(values[i], i);
    std::mt19937 rng(5);
    for (int parts : {2, 3, 7, 64}) {
      // Contiguous blocks (shards), merged in any order, each block added in shuffled order (threads).
      std::vector<MetricSummary> blocks(static_cast<std::size_t>(parts));
      for (int k = 0; k < parts; ++k) {
        const std::size_t first = values.size() * static_cast<std::size_t>(k) / static_cast<std::size_t>(parts);
        const std::size_t last = values.size() * static_cast<std::size_t>(k + 1) / static_cast<std::size_t>(parts);
        std::vector<std::size_t> order;
        for (std::size_t i = first; i < last; ++i) order.push_back(i);
        std::shuffle(order.begin(), order.end(), rng);
        for (std::size_t i : order) blocks[static_cast<std::size_t>(k)].Add(values[i], i);
      }
      std::shuffle(blocks.begin(), blocks.end(), rng);
      MetricSummary merged;
      for (const MetricSummary& b : blocks) merged.Merge(b);
      ExpectSame(whole, merged, "kind " + std::to_string(kind) + ", " + std::to_string(parts) + " parts");
    }
  }
}

// The mean is the correctly rounded sum over the count whatever the order:
// a naive sum of these values depends on it.
TEST(ExactSum, DoesNotDependOnTheOrderOfTheAdditions) {
  std::vector<double> values = {1e16, 1.0, -1e16, 3.0, 0.1, 0.2, 0.3, 1e-10, -0.6, 2.5e15};
  ExactSum forward, backward;
  for (double v : values) forward.Add(v);
  for (auto it = values.rbegin(); it != values.rend(); ++it) backward.Add(*it);
  EXPECT_TRUE(Same(forward.Value(), backward.Value()));
  EXPECT_EQ(forward.Value(), 2.5e15 + 4.0000000001);  // the exact sum 2500000000000004.0000000001, rounded
  ExactSum split;
  ExactSum a, b;
  for (std::size_t i = 0; i < values.size(); ++i) (i % 3 ? a : b).Add(values[i]);
  split.Merge(b);
  split.Merge(a);
  EXPECT_TRUE(Same(split.Value(), forward.Value()));
  EXPECT_TRUE(Same(ExactSum::FromPartials(forward.partials()).Value(), forward.Value()));
}

TEST(MetricSummary, TiesOfTheMaximumNameTheLowestRunAndZeroHasOneSign) {
  MetricSummary a, b;
  a.Add(2.0, 9);
  a.Add(-0.0, 1);
  b.Add(2.0, 4);
  b.Add(0.0, 2);
  MetricSummary ab = a, ba = b;
  ab.Merge(b);
  ba.Merge(a);
  EXPECT_EQ(ab.max_run(), 4u);
  EXPECT_EQ(ba.max_run(), 4u);
  EXPECT_TRUE(Same(ab.min(), 0.0));
  EXPECT_TRUE(Same(ba.min(), 0.0));
  EXPECT_EQ(ab.zeros(), 2u);
}

}  // namespace
}  // namespace hoverlab::validate
