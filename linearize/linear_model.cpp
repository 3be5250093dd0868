// Linearisation about hover by forward-mode AutoDiff, ZOH discretisation and
// input-delay augmentation (equations in linear_model.h).
#include "linearize/linear_model.h"

#include <algorithm>
#include <cmath>
#include <unsupported/Eigen/AutoDiff>
#include <unsupported/Eigen/MatrixFunctions>

#include "model/dynamics.h"
#include "common/errors.h"
#include "model/mixer.h"
#include "model/state_names.h"

namespace hoverlab::linearize {
namespace {

using model::AutoDiff;
using model::Vector3;
using model::VectorX;

double ValueOf(double value) { return value; }
double ValueOf(const AutoDiff& value) { return value.value(); }

// Everything the input -> rotor speed command map and the dynamics need.
struct ModelContext {
  model::VehicleParameters parameters;
  LinearizeOptions options;
  int rotor_count = 0;
  Eigen::MatrixXd allocation;        // N x 4 (virtual input only)
  Eigen::VectorXd thrust_trim;       // N
  Eigen::Vector4d virtual_trim;
  const model::ThrottleMap* throttle_map = nullptr;
  Eigen::VectorXd x_trim, u_trim;
  std::vector<std::string> state_names, input_names;
  HoverTrim trim;
};

// Slope d speed / d command of the throttle table at `command`: the segment
// holding it (to the right at a knot, the last segment at the top end).
double ThrottleSlope(const model::ThrottleMap& map, double command) {
  const std::vector<double>& c = map.command;
  const std::vector<double>& s = map.speed_rad_s;
  HOVERLAB_CHECK(c.size() == s.size() && c.size() >= 2,
                 "the throttle table has two or more (command, speed) pairs");
  size_t k = static_cast<size_t>(std::upper_bound(c.begin(), c.end(), command) - c.begin());
  k = std::clamp<size_t>(k, 1, c.size() - 1);
  return (s[k] - s[k - 1]) / (c[k] - c[k - 1]);
}

template <typename Scalar>
VectorX<Scalar> RotorSpeedCommand(const ModelContext& context, const VectorX<Scalar>& input) {
  using std::sqrt;
  const int n = context.rotor_count;
  const model::VehicleParameters& p = context.parameters;
  VectorX<Scalar> command(n);
  switch (context.options.input) {
    case InputKind::kVirtual:
      for (int i = 0; i < n; ++i) {
        Scalar thrust(context.thrust_trim(i));
        for (int j = 0; j < 4; ++j) {
          thrust += context.allocation(i, j) * (input(j) - context.virtual_trim(j));
        }
        command(i) = sqrt(thrust / p.thrust_coefficient(i));
      }
      break;
    case InputKind::kRotor:
      for (int i = 0; i < n; ++i) command(i) = sqrt(input(i) / p.thrust_coefficient(i));
      break;
    case InputKind::kCommand:
      for (int i = 0; i < n; ++i) {
        // Value from the table, derivative from the segment's slope.
        const double at = ValueOf(input(i));
        command(i) = Scalar(context.throttle_map->SpeedAt(at)) +
                     ThrottleSlope(*context.throttle_map, at) * (input(i) - at);
      }
      break;
  }
  return command;
}

template <typename Scalar>
VectorX<Scalar> ModelDerivative(const ModelContext& context, const VectorX<Scalar>& state,
                                const VectorX<Scalar>& input) {
  return model::EulerDerivative<Scalar>(context.parameters, state,
                                        RotorSpeedCommand<Scalar>(context, input),
                                        Vector3<Scalar>::Zero(), Vector3<Scalar>::Zero());
}

std::vector<std::string> Numbered(const std::string& prefix, int count) {
  std::vector<std::string> names;
  for (int i = 1; i <= count; ++i) names.push_back(prefix + std::to_string(i));
  return names;
}

ModelContext BuildContext(const model::Airframe& airframe, const LinearizeOptions& options) {
  const int n = airframe.rotor_count();
  if (options.input == InputKind::kCommand && !options.motors) {
    throw InputError(airframe.source_path, 0, "--input",
                     "the 'command' input acts through the motor dynamics; add --motors");
  }
  if (options.input == InputKind::kCommand && airframe.throttle_map.command.size() < 2) {
    throw InputError(airframe.source_path, 0, "throttle_map",
                     "the 'command' input needs a throttle map with at least two points");
  }
  if (options.motors) {
    for (int i = 0; i < n; ++i) {
      const double tau = airframe.rotors[static_cast<size_t>(i)].time_constant_s;
      if (!(tau > 0)) {
        throw InputError(airframe.source_path, 0,
                         "rotors[" + std::to_string(i) + "].time_constant_s",
                         "--motors needs a positive motor time constant, is " + std::to_string(tau));
      }
    }
  }

  ModelContext context;
  context.options = options;
  context.rotor_count = n;
  context.parameters = model::ParametersFrom(airframe);
  context.parameters.ground.enabled = false;
  context.throttle_map = &airframe.throttle_map;

  context.trim = SolveHoverTrim(airframe);
  const HoverTrim& trim = context.trim;
  context.thrust_trim = trim.rotor_thrust_n;
  context.virtual_trim = trim.virtual_input;

  const int nx = model::EulerIndex::kSizeWithoutRotors + (options.motors ? n : 0);
  context.x_trim = Eigen::VectorXd::Zero(nx);
  if (options.motors) context.x_trim.tail(n) = trim.rotor_speed_rad_s;
  static_assert(model::kRigidBodyStateCount == model::EulerIndex::kSizeWithoutRotors);
  context.state_names = model::RigidBodyStateNames();
  if (options.motors) {
    for (const std::string& name : Numbered("w", n)) context.state_names.push_back(name);
  }

  switch (options.input) {
    case InputKind::kVirtual:
      context.allocation = model::MixerFromGeometry(airframe).allocation;
      context.u_trim = trim.virtual_input;
      context.input_names = {"thrust", "tau_x", "tau_y", "tau_z"};
      break;
    case InputKind::kRotor:
      context.u_trim = trim.rotor_thrust_n;
      context.input_names = Numbered("T", n);
      break;
    case InputKind::kCommand:
      context.u_trim = trim.throttle;
      context.input_names = Numbered("cmd", n);
      break;
  }
  return context;
}

LinearModel EmptyModel(const ModelContext& context) {
  LinearModel model;
  model.state_names = context.state_names;
  model.input_names = context.input_names;
  model.x_trim = context.x_trim;
  model.u_trim = context.u_trim;
  model.trim = context.trim;
  return model;
}

}  // namespace

InputKind ParseInputKind(const std::string& name) {
  if (name == "virtual") return InputKind::kVirtual;
  if (name == "rotor") return InputKind::kRotor;
  if (name == "command") return InputKind::kCommand;
  throw InputError("", 0, "--input",
                   "unknown input kind '" + name + "' (expected virtual, rotor or command)");
}

LinearModel Linearize(const model::Airframe& airframe, const LinearizeOptions& options) {
  const ModelContext context = BuildContext(airframe, options);
  const int nx = static_cast<int>(context.x_trim.size());
  const int nu = static_cast<int>(context.u_trim.size());
  const int nz = nx + nu;

  VectorX<AutoDiff> state(nx), input(nu);
  for (int j = 0; j < nx; ++j) state(j) = AutoDiff(context.x_trim(j), nz, j);
  for (int j = 0; j < nu; ++j) input(j) = AutoDiff(context.u_trim(j), nz, nx + j);
  const VectorX<AutoDiff> derivative = ModelDerivative<AutoDiff>(context, state, input);

  LinearModel model = EmptyModel(context);
  model.A = Eigen::MatrixXd::Zero(nx, nx);
  model.B = Eigen::MatrixXd::Zero(nx, nu);
  for (int i = 0; i < nx; ++i) {
    const Eigen::VectorXd& row = derivative(i).derivatives();
    if (row.size() == 0) continue;  // a constant row: no dependence at all
    HOVERLAB_CHECK(row.size() == nz, "every non-constant row has one derivative per state and input");
    model.A.row(i) = row.head(nx).transpose();
    model.B.row(i) = row.tail(nu).transpose();
  }
  return model;
}

LinearModel LinearizeByCentralDifferences(const model::Airframe& airframe,
                                          const LinearizeOptions& options, double relative_step) {
  const ModelContext context = BuildContext(airframe, options);
  const int nx = static_cast<int>(context.x_trim.size());
  const int nu = static_cast<int>(context.u_trim.size());
  LinearModel model = EmptyModel(context);
  model.A.resize(nx, nx);
  model.B.resize(nx, nu);
  for (int j = 0; j < nx + nu; ++j) {
    Eigen::VectorXd x_plus = context.x_trim, x_minus = context.x_trim;
    Eigen::VectorXd u_plus = context.u_trim, u_minus = context.u_trim;
    const double at = j < nx ? context.x_trim(j) : context.u_trim(j - nx);
    const double h = relative_step * std::max(1.0, std::abs(at));
    if (j < nx) {
      x_plus(j) += h;
      x_minus(j) -= h;
    } else {
      u_plus(j - nx) += h;
      u_minus(j - nx) -= h;
    }
    const Eigen::VectorXd column = (ModelDerivative<double>(context, x_plus, u_plus) -
                                    ModelDerivative<double>(context, x_minus, u_minus)) /
                                   (2 * h);
    if (j < nx) {
      model.A.col(j) = column;
    } else {
      model.B.col(j - nx) = column;
    }
  }
  return model;
}

DiscreteModel DiscretizeZoh(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double dt) {
  HOVERLAB_CHECK(A.rows() == A.cols(), "A is square");
  HOVERLAB_CHECK(B.rows() == A.rows(), "B has one row per state");
  if (!(dt > 0) || !std::isfinite(dt)) {
    throw NumericalError("dt_not_positive", "dt",
                         "the sample time must be positive and finite, is " + std::to_string(dt));
  }
  if (!A.allFinite()) throw NumericalError("not_finite", "A", "the matrix has NaN or Inf entries");
  if (!B.allFinite()) throw NumericalError("not_finite", "B", "the matrix has NaN or Inf entries");
  const Eigen::Index n = A.rows(), m = B.cols();
  Eigen::MatrixXd block = Eigen::MatrixXd::Zero(n + m, n + m);
  block.topLeftCorner(n, n) = A * dt;
  block.topRightCorner(n, m) = B * dt;
  const Eigen::MatrixXd exponential = block.exp();
  DiscreteModel discrete;
  discrete.dt = dt;
  discrete.A = exponential.topLeftCorner(n, n);
  discrete.B = exponential.topRightCorner(n, m);
  return discrete;
}

DelayedDiscreteModel AugmentInputDelay(const DiscreteModel& plant, int delay_samples,
                                       const std::vector<std::string>& state_names,
                                       const std::vector<std::string>& input_names) {
  const Eigen::Index n = plant.A.rows(), m = plant.B.cols();
  HOVERLAB_CHECK(static_cast<Eigen::Index>(state_names.size()) == n, "one name per state");
  HOVERLAB_CHECK(static_cast<Eigen::Index>(input_names.size()) == m, "one name per input");
  if (delay_samples < 1) {
    throw NumericalError("delay_not_positive", "delay_samples",
                         "an input delay must be at least one sample, is " +
                             std::to_string(delay_samples));
  }
  const Eigen::Index d = delay_samples, size = n + d * m;
  DelayedDiscreteModel delayed;
  delayed.dt = plant.dt;
  delayed.delay_samples = delay_samples;
  delayed.A = Eigen::MatrixXd::Zero(size, size);
  delayed.B = Eigen::MatrixXd::Zero(size, m);
  delayed.A.topLeftCorner(n, n) = plant.A;
  delayed.A.block(0, n, n, m) = plant.B;  // the oldest input, u_{k-d}, acts now
  for (Eigen::Index j = 0; j + 1 < d; ++j) {
    delayed.A.block(n + j * m, n + (j + 1) * m, m, m).setIdentity();
  }
  delayed.B.bottomRows(m).setIdentity();

  delayed.state_names = state_names;
  for (Eigen::Index j = d; j >= 1; --j) {
    for (const std::string& name : input_names) {
      delayed.state_names.push_back(name + "[k-" + std::to_string(j) + "]");
    }
  }
  delayed.input_names = input_names;
  return delayed;
}

}  // namespace hoverlab::linearize
