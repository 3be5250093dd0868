#include "validate/metric_summary.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hoverlab::validate {
namespace {

const double kGamma = (1 + MetricSummary::kRelativeError) / (1 - MetricSummary::kRelativeError);
const double kLogGamma = std::log(kGamma);

}  // namespace

void ExactSum::Add(double x) {
  // Python's math.fsum, msum step: x is added into the partials, which stay
  // non-overlapping and in increasing magnitude.
  std::size_t i = 0;
  for (double y : partials_) {
    if (std::abs(x) < std::abs(y)) std::swap(x, y);
    const double hi = x + y;
    const double lo = y - (hi - x);
    if (lo != 0) partials_[i++] = lo;
    x = hi;
  }
  partials_.resize(i);
  partials_.push_back(x);
}

void ExactSum::Merge(const ExactSum& other) {
  for (double x : other.partials_) Add(x);
}

double ExactSum::Value() const {
  // Python's math.fsum, final rounding: the sum of the partials from the
  // largest down, then the half-way correction that makes it correctly rounded.
  std::size_t n = partials_.size();
  if (n == 0) return 0;
  double hi = partials_[--n], lo = 0;
  while (n > 0) {
    const double x = hi;
    const double y = partials_[--n];
    hi = x + y;
    const double yr = hi - x;
    lo = y - yr;
    if (lo != 0) break;
  }
  if (n > 0 && ((lo < 0 && partials_[n - 1] < 0) || (lo > 0 && partials_[n - 1] > 0))) {
    const double y = lo * 2;
    const double x = hi + y;
    const double yr = x - hi;
    if (y == yr) hi = x;
  }
  return hi;
}

ExactSum ExactSum::FromPartials(const std::vector<double>& partials) {
  ExactSum s;
  for (double x : partials) {
    if (!std::isfinite(x)) throw std::invalid_argument("a partial sum is not finite");
    s.Add(x);
  }
  return s;
}

Distribution Summarise(std::vector<double> values) {
  Distribution d;
  d.count = static_cast<int>(values.size());
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  const auto quantile = [&values](double p) {
    const double position = p * static_cast<double>(values.size() - 1);
    const std::size_t lo = static_cast<std::size_t>(position);
    const std::size_t hi = std::min(lo + 1, values.size() - 1);
    return values[lo] + (position - static_cast<double>(lo)) * (values[hi] - values[lo]);
  };
  ExactSum sum;
  for (double v : values) sum.Add(v);
  d.mean = sum.Value() / static_cast<double>(values.size());
  d.min = values.front();
  d.max = values.back();
  d.p05 = quantile(0.05);
  d.q1 = quantile(0.25);
  d.median = quantile(0.5);
  d.q3 = quantile(0.75);
  d.p95 = quantile(0.95);
  return d;
}

int MetricSummary::BinOf(double magnitude) { return static_cast<int>(std::ceil(std::log(magnitude) / kLogGamma)); }

double MetricSummary::BinValue(int bin) { return 2 * std::pow(kGamma, bin) / (kGamma + 1); }

void MetricSummary::Add(double value, uint64_t run) {
  if (value == 0) value = 0;  // -0 and +0 alike, so that min and max do not depend on the order
  if (count_ == 0 || value < min_) min_ = value;
  if (count_ == 0 || value > max_ || (value == max_ && run < max_run_)) {
    max_ = value;
    max_run_ = run;
  }
  ++count_;
  sum_.Add(value);
  const double magnitude = std::abs(value);
  if (magnitude < kZeroBelow) {
    ++zeros_;
  } else {
    ++(value > 0 ? positive_ : negative_)[BinOf(magnitude)];
  }
}

void MetricSummary::Merge(const MetricSummary& other) {
  if (other.count_ == 0) return;
  if (count_ == 0) {
    *this = other;
    return;
  }
  min_ = std::min(min_, other.min_);
  if (other.max_ > max_ || (other.max_ == max_ && other.max_run_ < max_run_)) {
    max_ = other.max_;
    max_run_ = other.max_run_;
  }
  count_ += other.count_;
  sum_.Merge(other.sum_);
  zeros_ += other.zeros_;
  for (const auto& [bin, n] : other.positive_) positive_[bin] += n;
  for (const auto& [bin, n] : other.negative_) negative_[bin] += n;
}

double MetricSummary::Mean() const { return count_ == 0 ? 0 : sum_.Value() / static_cast<double>(count_); }

double MetricSummary::OrderStatistic(int64_t rank) const {
  if (rank <= 0) return min_;
  if (rank >= count_ - 1) return max_;
  const auto clamp = [this](double v) { return std::clamp(v, min_, max_); };
  uint64_t seen = 0;
  const uint64_t r = static_cast<uint64_t>(rank);
  // Ascending: the negative bins from the largest magnitude down, the zeros, the positive bins up.
  for (auto it = negative_.rbegin(); it != negative_.rend(); ++it) {
    seen += it->second;
    if (r < seen) return clamp(-BinValue(it->first));
  }
  seen += zeros_;
  if (r < seen) return clamp(0.0);
  for (const auto& [bin, n] : positive_) {
    seen += n;
    if (r < seen) return clamp(BinValue(bin));
  }
  return max_;
}

double MetricSummary::Quantile(double p) const {
  if (count_ == 0) return 0;
  const double position = p * static_cast<double>(count_ - 1);
  const int64_t lo = static_cast<int64_t>(position);
  const int64_t hi = std::min<int64_t>(lo + 1, count_ - 1);
  const double x_lo = OrderStatistic(lo);
  const double x_hi = hi == lo ? x_lo : OrderStatistic(hi);
  return x_lo + (position - static_cast<double>(lo)) * (x_hi - x_lo);
}

Distribution MetricSummary::Summary() const {
  Distribution d;
  d.count = static_cast<int>(count_);
  if (count_ == 0) return d;
  d.mean = Mean();
  d.min = min_;
  d.max = max_;
  d.p05 = Quantile(0.05);
  d.q1 = Quantile(0.25);
  d.median = Quantile(0.5);
  d.q3 = Quantile(0.75);
  d.p95 = Quantile(0.95);
  return d;
}

MetricSummary MetricSummary::FromState(int64_t count, double min, double max, uint64_t max_run, const ExactSum& sum,
                                       uint64_t zeros, std::map<int, uint64_t> positive,
                                       std::map<int, uint64_t> negative) {
  uint64_t binned = zeros;
  for (const auto& [bin, n] : positive) binned += n;
  for (const auto& [bin, n] : negative) binned += n;
  if (count < 0 || binned != static_cast<uint64_t>(count)) {
    throw std::invalid_argument("the bin counts add up to " + std::to_string(binned) + ", not count " +
                                std::to_string(count));
  }
  if (count > 0 && !(std::isfinite(min) && std::isfinite(max) && min <= max)) {
    throw std::invalid_argument("min and max must be finite with min <= max");
  }
  MetricSummary s;
  s.count_ = count;
  s.min_ = count > 0 ? min : 0;
  s.max_ = count > 0 ? max : 0;
  s.max_run_ = count > 0 ? max_run : 0;
  s.sum_ = sum;
  s.zeros_ = zeros;
  s.positive_ = std::move(positive);
  s.negative_ = std::move(negative);
  return s;
}

}  // namespace hoverlab::validate
