// A mergeable summary of one metric over Monte Carlo runs, filled as the runs
// arrive, so that a Monte Carlo keeps no per-run result (monte_carlo.h,
// docs/monte-carlo.md, "How exact the statistics are").
//
// Exact: the count, the minimum, the maximum and the lowest run index that
// reaches the maximum (the worst case, to fly again with
// --monte-carlo-case), and the mean: the sum is kept exactly (ExactSum) and
// rounded once, so it is the correctly rounded sum whatever the order the
// runs were added or summaries merged in.
//
// Approximate: the quantiles. Values go into a fixed log-spaced histogram
// (a bin for each sign and each k, |v| in (gamma^(k-1), gamma^k],
// gamma = (1 + a) / (1 - a), a = kRelativeError = 1e-3, values with
// |v| < kZeroBelow = 1e-12 counted as 0). The bin of the r-th smallest value
// reports 2 gamma^k / (gamma + 1), within a relative error a of it (the bin
// edges of DDSketch, Masson, Rim & Lee 2019, "DDSketch: a fast and
// fully-mergeable quantile sketch with relative-error guarantees", VLDB 12);
// the first and last order statistics are the exact minimum and maximum, and
// every estimate is clamped to [min, max]. Quantile(p) interpolates the
// estimates of the order statistics at floor(p (n - 1)) and the next one as
// Summarise does, so it differs from the exact quantile by at most
// a * max(|x_lo|, |x_hi|) (+ kZeroBelow, and the rounding of the bin edges,
// ~1e-16 relative): within 0.1 % of the exact value when the two neighbours
// have the same sign.
//
// Merge adds bin counts, so the histogram of a split stream is that of the
// whole stream: one process, mpirun and merged shards report the same bits.
// Memory: one bin per populated (sign, k), at most a few thousand (2300
// for values spread over a factor of 100); it does not grow with the runs.
#pragma once

#include <cstdint>
#include <map>
#include <vector>

namespace hoverlab::validate {

// The exact sum of doubles: non-overlapping partial sums (Shewchuk 1997,
// "Adaptive precision floating-point arithmetic and fast robust geometric
// predicates", Discrete Comput. Geom. 18; the algorithm of Python's
// math.fsum), rounded to the nearest double only in Value(). The partials
// depend on the order of the additions, Value() does not. Finite values
// whose sum stays finite.
class ExactSum {
 public:
  void Add(double x);
  void Merge(const ExactSum& other);
  double Value() const;  // the exact sum, correctly rounded
  const std::vector<double>& partials() const { return partials_; }
  // Read back from partials() (a shard's summary); each must be finite.
  static ExactSum FromPartials(const std::vector<double>& partials);

 private:
  std::vector<double> partials_;  // increasing magnitude, non-overlapping
};

// Distribution of one metric over the runs where it is defined.
struct Distribution {
  int count = 0;  // runs where the metric is defined
  double mean = 0, min = 0, p05 = 0, q1 = 0, median = 0, q3 = 0, p95 = 0, max = 0;
};

// The exact distribution of a sample (sorted, linear interpolation between
// order statistics at p (n - 1)); the reference MetricSummary approximates.
Distribution Summarise(std::vector<double> values);

class MetricSummary {
 public:
  static constexpr double kRelativeError = 1e-3;
  static constexpr double kZeroBelow = 1e-12;

  // A finite value of run `run` (non-finite values are not counted: the
  // caller skips them). -0 counts as 0.
  void Add(double value, uint64_t run);
  void Merge(const MetricSummary& other);

  int64_t count() const { return count_; }
  double min() const { return min_; }
  double max() const { return max_; }
  uint64_t max_run() const { return max_run_; }  // lowest run index with the maximum
  double Mean() const;
  // p in [0, 1]; 0 with count() == 0.
  double Quantile(double p) const;
  Distribution Summary() const;

  // The state, for a shard's partial file (monte_carlo_partial.h).
  const ExactSum& sum() const { return sum_; }
  uint64_t zeros() const { return zeros_; }
  const std::map<int, uint64_t>& positive() const { return positive_; }  // bin k -> count
  const std::map<int, uint64_t>& negative() const { return negative_; }  // bin k of -v -> count
  // Rebuilt from that state; std::invalid_argument naming what does not add up.
  static MetricSummary FromState(int64_t count, double min, double max, uint64_t max_run, const ExactSum& sum,
                                 uint64_t zeros, std::map<int, uint64_t> positive, std::map<int, uint64_t> negative);

  // The bin of |v| >= kZeroBelow and the value it reports.
  static int BinOf(double magnitude);
  static double BinValue(int bin);

 private:
  double OrderStatistic(int64_t rank) const;  // estimate of the rank-th smallest, rank in [0, count)

  int64_t count_ = 0;
  double min_ = 0, max_ = 0;
  uint64_t max_run_ = 0;
  ExactSum sum_;
  uint64_t zeros_ = 0;
  std::map<int, uint64_t> positive_, negative_;
};

}  // namespace hoverlab::validate
