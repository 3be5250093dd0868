// The [uncertainty.KEY] tables `hoverlab identify` writes for an airframe
// file (docs/airframe-format.md, "[uncertainty]"), from a fitted 95 %
// interval. validate --monte-carlo draws from them (docs/monte-carlo.md).
#pragma once

#include <string>

namespace hoverlab::cli {

// Relative standard deviation of an estimate from its 95 % interval [lo, hi]:
// (hi - lo) / 2 / 1.96 / |value|. For a Student-t interval on few degrees of
// freedom this is larger than standard_error / |value|: the wider tails are
// kept, since the Monte Carlo draws normal deviates. InternalError unless
// value is non-zero and lo <= hi, all finite.
double RelativeStdOf95(double value, double lo, double hi);

// "[uncertainty.KEY]\nrel_std = R\nsource = \"SOURCE\"\n": SOURCE made ASCII
// and escaped as a TOML basic string. When R exceeds the airframe loader's
// bound (model::kMaxRelativeStd) the table is written as comments with a note
// instead (the loader would refuse it), so that the fragment still loads.
std::string UncertaintyTable(const std::string& key, double rel_std, const std::string& source);

}  // namespace hoverlab::cli
