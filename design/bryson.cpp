#include "design/bryson.h"

#include <cmath>
#include <sstream>

#include "common/errors.h"

namespace hoverlab::design {

BrysonWeights BrysonRule(const std::vector<double>& max_deviation,
                         const std::vector<std::string>& names, const std::string& source) {
  HOVERLAB_CHECK(max_deviation.size() == names.size(), "one name per maximum deviation");
  const int n = static_cast<int>(max_deviation.size());
  BrysonWeights out;
  out.weight = Eigen::MatrixXd::Zero(n, n);
  out.max_deviation = max_deviation;
  for (int i = 0; i < n; ++i) {
    const double v = max_deviation[i];
    if (!(v > 0) || !std::isfinite(v)) {
      std::ostringstream os;
      os << "maximum deviation must be a positive finite number, got " << v;
      throw InputError(source, 0, names[i], os.str());
    }
    out.weight(i, i) = 1 / (v * v);
  }
  return out;
}

}  // namespace hoverlab::design
