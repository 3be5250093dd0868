#include "validate/stack_controller.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "codegen/px4_export.h"
#include "common/errors.h"
#include "firmware/hl_controller.h"

namespace hoverlab::validate {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// The parameters of an exported file by name; a later line of a name replaces an earlier one.
class ParameterMap {
 public:
  ParameterMap(std::string path, const std::vector<codegen::StackParameter>& parameters) : path_(std::move(path)) {
    for (const codegen::StackParameter& p : parameters) values_[p.name] = p.value;
  }
  // An exported parameter: its absence means the file is not what the export writes.
  double Get(const std::string& name) const {
    const auto it = values_.find(name);
    if (it == values_.end()) {
      throw InputError(path_, 0, name, "missing from the exported parameter file the in-loop controller reads");
    }
    return it->second;
  }
  // A parameter the export leaves to the vehicle: the stack's default unless the list sets it.
  double GetOr(const std::string& name, double stack_default) const {
    const auto it = values_.find(name);
    return it == values_.end() ? stack_default : it->second;
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::map<std::string, double> values_;
};

void RequireNonNegative(const ParameterMap& m, const std::string& name, double value) {
  if (!(value >= 0) || !std::isfinite(value)) {
    throw InputError(m.path(), 0, name, "must be a finite number >= 0 for the in-loop controller");
  }
}

// ZYX Euler angles (hoverlab's convention: roll about x, pitch about y, yaw about z, FLU/ENU)
// to the body-to-world quaternion.
Eigen::Quaterniond QuaternionOfEuler(double roll, double pitch, double yaw) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
}

Eigen::Quaterniond Canonical(const Eigen::Quaterniond& q) {
  return q.w() < 0 ? Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z()) : q;
}

// PX4's attitude error (AttitudeControl::update, no reference model): the tilt first, the yaw
// error scaled by the yaw weight, then the rotation vector 2 imag(canonical(q^-1 q_d)). The
// result is in the body frame of `q` (FLU here; the caller flips y and z to FRD).
Eigen::Vector3d Px4AttitudeError(const Eigen::Quaterniond& q, const Eigen::Quaterniond& qd, double yaw_weight) {
  const Eigen::Vector3d e_z = q * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d e_z_d = qd * Eigen::Vector3d::UnitZ();
  Eigen::Quaterniond qd_red = Eigen::Quaterniond::FromTwoVectors(e_z, e_z_d);
  if (std::abs(qd_red.x()) > 1.0 - 1e-5 || std::abs(qd_red.y()) > 1.0 - 1e-5) {
    qd_red = qd;  // thrust axes opposite: full attitude control
  } else {
    qd_red = qd_red * q;
  }
  Eigen::Quaterniond dyaw = Canonical(qd_red.inverse() * qd);
  const double w0 = std::clamp(dyaw.w(), -1.0, 1.0), z3 = std::clamp(dyaw.z(), -1.0, 1.0);
  const Eigen::Quaterniond mixed =
      qd_red * Eigen::Quaterniond(std::cos(yaw_weight * std::acos(w0)), 0, 0, std::sin(yaw_weight * std::asin(z3)));
  return 2.0 * Canonical(q.inverse() * mixed).vec();
}

// PX4's computeDesaturationGain: the sum of the most negative and the most positive step along
// `v` that brings each saturated actuator back to [0, high]; actuators with |v_i| < 0.2 (weak
// effectiveness in the normalised mix) are not used.
double DesaturationGain(const Eigen::VectorXd& v, const Eigen::VectorXd& a, double high) {
  double k_min = 0, k_max = 0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (std::abs(v(i)) < 0.2) continue;
    double k = 0;
    if (a(i) < 0.0) {
      k = (0.0 - a(i)) / v(i);
    } else if (a(i) > high) {
      k = (high - a(i)) / v(i);
    } else {
      continue;
    }
    k_min = std::min(k_min, k);
    k_max = std::max(k_max, k);
  }
  return k_min + k_max;
}

// desaturateActuators: a full step of the gain, then half of the gain computed again. With
// `increase_only` a negative first gain leaves the actuators as they are. Returns whether
// anything moved.
bool Desaturate(Eigen::VectorXd& a, const Eigen::VectorXd& v, bool increase_only, double high = 1.0) {
  const double gain = DesaturationGain(v, a, high);
  if (increase_only && gain < 0) return false;
  a += gain * v;
  const double half = 0.5 * DesaturationGain(v, a, high);
  a += half * v;
  return gain != 0 || half != 0;
}

// PX4's thrust model inverse: the output u with f u^2 + (1 - f) u = a (THR_MDL_FAC f).
double ThrustModelOutput(double a, double f) {
  a = std::clamp(a, 0.0, 1.0);
  if (f <= 0) return a;
  return (-(1.0 - f) + std::sqrt((1.0 - f) * (1.0 - f) + 4.0 * f * a)) / (2.0 * f);
}

struct RateAxisNames {
  const char* rate;     // MC_ROLLRATE
  const char* limit;    // MC_RR_INT_LIM
  const char* max;      // MC_ROLLRATE_MAX
  double max_default;   // deg/s
};

}  // namespace

Stack ParseStack(const std::string& name) {
  if (name == "px4") return Stack::kPx4;
  throw InputError("", 0, "--stack", "must be px4, got \"" + name + "\"");
}

const char* StackName(Stack stack) {
  switch (stack) {
    case Stack::kPx4: return "px4";
  }
  return "?";
}

std::string StackDescription(Stack stack) {
  HOVERLAB_CHECK(stack == Stack::kPx4, "a stack the in-loop controller knows");
  return "PX4's quaternion attitude P -> rate PID (K, integrator limits, D on the measured rate) -> "
         "normalised allocation with sequential desaturation (airmode off) -> THR_MDL_FAC; parameters the "
         "export leaves to the vehicle at PX4's defaults (IMU_GYRO_CUTOFF 30 Hz, MC_YAW_TQ_CUTOFF 2 Hz, "
         "MC_YAW_WEIGHT 0.4, MC_*RATE_MAX 220/220/200 deg/s, MPC_Z_P 1, MPC_Z_VEL_P_ACC 4, MPC_Z_VEL_I_ACC 2, "
         "MPC_THR_MIN 0.12)";
}

Px4Law Px4LawOf(const std::string& path, const std::vector<codegen::StackParameter>& parameters,
                double loop_rate_hz) {
  HOVERLAB_CHECK(loop_rate_hz > 0, "a positive loop rate");
  const ParameterMap m(path, parameters);
  Px4Law law;
  law.dt = 1.0 / loop_rate_hz;
  const double count = m.Get("CA_ROTOR_COUNT");
  if (!(count >= 1 && count <= HL_MAX_ROTORS) || count != std::floor(count)) {
    throw InputError(path, 0, "CA_ROTOR_COUNT", "must be 1 to " + std::to_string(HL_MAX_ROTORS));
  }
  law.rotor_count = static_cast<int>(count);
  std::vector<codegen::Px4Rotor> rotors(static_cast<std::size_t>(law.rotor_count));
  for (int i = 0; i < law.rotor_count; ++i) {
    const std::string p = "CA_ROTOR" + std::to_string(i) + "_";
    codegen::Px4Rotor& r = rotors[static_cast<std::size_t>(i)];
    r.px = m.Get(p + "PX");
    r.py = m.Get(p + "PY");
    r.pz = m.GetOr(p + "PZ", 0.0);
    r.ct = m.Get(p + "CT");
    r.km = m.Get(p + "KM");
    if (m.GetOr(p + "AX", 0.0) != 0.0 || m.GetOr(p + "AY", 0.0) != 0.0 || m.GetOr(p + "AZ", -1.0) != -1.0) {
      throw InputError(path, 0, p + "AZ", "the in-loop PX4 allocator takes upward rotors only (axis 0, 0, -1)");
    }
    if (!(r.ct > 0)) throw InputError(path, 0, p + "CT", "must be > 0");
  }
  const codegen::Px4Allocation a = codegen::Px4AllocationOf(rotors);
  Eigen::Matrix<double, 6, 1> scale = a.scale;
  for (int j = 0; j < 6; ++j) {
    if (!(scale(j) > 0) || !std::isfinite(scale(j))) scale(j) = 1.0;  // an axis the rotors cannot move (Fx, Fy)
  }
  law.mix = a.mix * scale.cwiseInverse().asDiagonal();
  law.effectiveness = scale.asDiagonal() * a.effectiveness;
  law.thrust_model_factor = m.Get("THR_MDL_FAC");
  if (!(law.thrust_model_factor >= 0 && law.thrust_model_factor <= 1)) {
    throw InputError(path, 0, "THR_MDL_FAC", "must lie in [0, 1]");
  }
  law.hover_thrust = m.Get("MPC_THR_HOVER");
  if (!(law.hover_thrust > 0 && law.hover_thrust < 1)) throw InputError(path, 0, "MPC_THR_HOVER", "must lie in (0, 1)");
  law.attitude_p = {m.Get("MC_ROLL_P"), m.Get("MC_PITCH_P"), m.Get("MC_YAW_P")};
  law.yaw_weight = std::clamp(m.GetOr("MC_YAW_WEIGHT", 0.4), 0.0, 1.0);
  const RateAxisNames axes[3] = {{"MC_ROLLRATE", "MC_RR_INT_LIM", "MC_ROLLRATE_MAX", 220.0},
                                 {"MC_PITCHRATE", "MC_PR_INT_LIM", "MC_PITCHRATE_MAX", 220.0},
                                 {"MC_YAWRATE", "MC_YR_INT_LIM", "MC_YAWRATE_MAX", 200.0}};
  for (int j = 0; j < 3; ++j) {
    const std::string rate(axes[j].rate);
    const double k = m.Get(rate + "_K");
    law.rate_p(j) = k * m.Get(rate + "_P");
    law.rate_i(j) = k * m.Get(rate + "_I");
    law.rate_d(j) = k * m.Get(rate + "_D");
    law.rate_ff(j) = m.Get(rate + "_FF");
    law.int_limit(j) = m.Get(axes[j].limit);
    law.rate_max(j) = m.GetOr(axes[j].max, axes[j].max_default) * kDegToRad;
    RequireNonNegative(m, axes[j].limit, law.int_limit(j));
    RequireNonNegative(m, axes[j].max, law.rate_max(j));
  }
  law.gyro_cutoff_hz = m.GetOr("IMU_GYRO_CUTOFF", 30.0);
  law.yaw_torque_cutoff_hz = m.GetOr("MC_YAW_TQ_CUTOFF", 2.0);
  RequireNonNegative(m, "IMU_GYRO_CUTOFF", law.gyro_cutoff_hz);
  RequireNonNegative(m, "MC_YAW_TQ_CUTOFF", law.yaw_torque_cutoff_hz);
  law.z_p = m.GetOr("MPC_Z_P", 1.0);
  law.z_vel_p = m.GetOr("MPC_Z_VEL_P_ACC", 4.0);
  law.z_vel_i = m.GetOr("MPC_Z_VEL_I_ACC", 2.0);
  law.z_vel_max_up = m.GetOr("MPC_Z_VEL_MAX_UP", 3.0);
  law.z_vel_max_down = m.GetOr("MPC_Z_VEL_MAX_DN", 1.5);
  law.thrust_min = m.GetOr("MPC_THR_MIN", 0.12);
  law.thrust_max = m.GetOr("MPC_THR_MAX", 1.0);
  return law;
}

double StackController::Biquad::Apply(double x) {
  if (!primed) {  // start at rest on the first sample, as PX4's filter reset does
    const double dc = 1.0 + a1 + a2;
    d1 = d2 = x / dc;
    primed = true;
  }
  const double d0 = x - d1 * a1 - d2 * a2;
  const double y = d0 * b0 + d1 * b1 + d2 * b2;
  d2 = d1;
  d1 = d0;
  return y;
}

StackController::StackController(std::string name, std::shared_ptr<const Px4Law> law)
    : name_(std::move(name)), law_(std::move(law)) {
  HOVERLAB_CHECK(law_ != nullptr, "a law");
  Reset();
}

void StackController::Reset() {
  // 2nd-order Butterworth low-pass at the gyro cutoff, bilinear with prewarping; off at 0 or at
  // or above the Nyquist frequency.
  const double fs = 1.0 / law_->dt, fc = law_->gyro_cutoff_hz;
  for (Biquad& f : gyro_) {
    f = Biquad{};
    if (fc > 0 && fc < 0.5 * fs) {
      const double ohm = std::tan(M_PI * fc / fs);
      const double c = 1.0 + 2.0 * std::cos(M_PI / 4.0) * ohm + ohm * ohm;
      f.b0 = ohm * ohm / c;
      f.b1 = 2.0 * f.b0;
      f.b2 = f.b0;
      f.a1 = 2.0 * (ohm * ohm - 1.0) / c;
      f.a2 = (1.0 - 2.0 * std::cos(M_PI / 4.0) * ohm + ohm * ohm) / c;
    }
  }
  rate_int_.setZero();
  previous_rate_.setZero();
  have_previous_rate_ = false;
  yaw_torque_ = 0;
  yaw_primed_ = false;
  vel_int_z_ = 0;
  saturation_.setZero();
}

uint32_t StackController::Step(const double* x, const double* sp, double* motor_out) {
  const Px4Law& L = *law_;
  const double dt = L.dt;
  // Attitude (FLU error, then FRD: y and z flip).
  const Eigen::Quaterniond q = QuaternionOfEuler(x[6], x[7], x[8]);
  const Eigen::Quaterniond qd = QuaternionOfEuler(sp[3], sp[4], sp[5]);
  const Eigen::Vector3d e_flu = Px4AttitudeError(q, qd, L.yaw_weight);
  const Eigen::Vector3d e(e_flu(0), -e_flu(1), -e_flu(2));
  Eigen::Vector3d gain = L.attitude_p;
  if (L.yaw_weight > 1e-4) gain(2) /= L.yaw_weight;
  Eigen::Vector3d rate_sp = gain.cwiseProduct(e);
  for (int j = 0; j < 3; ++j) rate_sp(j) = std::clamp(rate_sp(j), -L.rate_max(j), L.rate_max(j));

  // Rate PID (FRD), the integral of the previous steps in the output, then its update.
  const double measured[3] = {x[9], -x[10], -x[11]};
  Eigen::Vector3d rate;
  for (int j = 0; j < 3; ++j) rate(j) = gyro_[j].Apply(measured[j]);
  const Eigen::Vector3d accel = have_previous_rate_ ? Eigen::Vector3d((rate - previous_rate_) / dt)
                                                    : Eigen::Vector3d::Zero();
  previous_rate_ = rate;
  have_previous_rate_ = true;
  const Eigen::Vector3d error = rate_sp - rate;
  Eigen::Vector3d torque = L.rate_p.cwiseProduct(error) + rate_int_ - L.rate_d.cwiseProduct(accel) +
                           L.rate_ff.cwiseProduct(rate_sp);
  for (int j = 0; j < 3; ++j) {
    double ej = error(j);
    if (saturation_(j) > 0) ej = std::min(ej, 0.0);
    if (saturation_(j) < 0) ej = std::max(ej, 0.0);
    double factor = ej / (400.0 * kDegToRad);
    factor = std::max(0.0, 1.0 - factor * factor);
    const double next = rate_int_(j) + factor * L.rate_i(j) * ej * dt;
    if (std::isfinite(next)) rate_int_(j) = std::clamp(next, -L.int_limit(j), L.int_limit(j));
  }
  if (L.yaw_torque_cutoff_hz > 0) {  // first-order low-pass of the yaw torque (MC_YAW_TQ_CUTOFF)
    const double alpha = dt / (dt + 1.0 / (2.0 * M_PI * L.yaw_torque_cutoff_hz));
    yaw_torque_ = yaw_primed_ ? yaw_torque_ + alpha * (torque(2) - yaw_torque_) : torque(2);
    yaw_primed_ = true;
    torque(2) = yaw_torque_;
  }

  // Vertical: position P -> velocity PI -> collective thrust (NED), over the setpoint's tilt.
  const double z = -x[2], vz = -x[5], z_sp = -sp[2];
  const double vel_sp = std::clamp(L.z_p * (z_sp - z), -L.z_vel_max_up, L.z_vel_max_down);
  double vel_error = vel_sp - vz;
  const double acc_sp = L.z_vel_p * vel_error + vel_int_z_;
  const double cos_tilt = std::max((qd * Eigen::Vector3d::UnitZ()).z(), 1e-3);
  double thrust_z = (acc_sp * (L.hover_thrust / L.gravity) - L.hover_thrust) / cos_tilt;
  thrust_z = std::clamp(thrust_z, -L.thrust_max, -L.thrust_min);
  if ((thrust_z >= -L.thrust_min && vel_error >= 0) || (thrust_z <= -L.thrust_max && vel_error <= 0)) vel_error = 0;
  vel_int_z_ += vel_error * L.z_vel_i * dt;

  // Allocation, airmode off: roll, pitch and thrust; thrust only reduced, roll then pitch scaled;
  // yaw last, with 15 % headroom above full output, then thrust reduced again.
  Eigen::Matrix<double, 6, 1> c;
  c << torque(0), torque(1), torque(2), 0.0, 0.0, thrust_z;
  Eigen::VectorXd a = L.mix.col(0) * c(0) + L.mix.col(1) * c(1) + L.mix.col(5) * c(5);
  uint32_t flags = 0;
  if (Desaturate(a, L.mix.col(5), true)) flags |= HL_FLAG_LIMIT_THRUST_HIGH;
  bool rp = Desaturate(a, L.mix.col(0), false);
  rp = Desaturate(a, L.mix.col(1), false) || rp;
  if (rp) flags |= HL_FLAG_LIMIT_ROLL_PITCH;
  a += L.mix.col(2) * c(2);
  if (Desaturate(a, L.mix.col(2), false, 1.15)) flags |= HL_FLAG_LIMIT_YAW;
  if (Desaturate(a, L.mix.col(5), true)) flags |= HL_FLAG_LIMIT_THRUST_HIGH;
  a = a.cwiseMax(0.0).cwiseMin(1.0);
  const Eigen::VectorXd achieved = L.effectiveness * a;
  for (int j = 0; j < 3; ++j) {
    const double unallocated = c(j) - achieved(j);
    saturation_(j) = unallocated > 1e-6 ? 1.0 : unallocated < -1e-6 ? -1.0 : 0.0;
  }
  for (int i = 0; i < L.rotor_count; ++i) motor_out[i] = ThrustModelOutput(a(i), L.thrust_model_factor);
  return flags;
}

StackController BuildStackController(const codegen::GainsFile& gains, Stack stack, const std::string& controller,
                                     const std::vector<codegen::StackParameter>& extra) {
  HOVERLAB_CHECK(stack == Stack::kPx4, "a stack the in-loop controller knows");
  const codegen::Px4Export exported = codegen::ExportPx4(gains, controller);
  const std::string label = "hoverlab export px4 " + gains.path + " --controller " + controller;
  const std::string text = codegen::Px4ParameterFile(gains, controller, exported);
  std::vector<codegen::StackParameter> parameters = codegen::ParsePx4ParameterFile(label, text);
  parameters.insert(parameters.end(), extra.begin(), extra.end());
  return StackController(StackName(stack), std::make_shared<const Px4Law>(Px4LawOf(label, parameters,
                                                                                  gains.loop_rate_hz)));
}

}  // namespace hoverlab::validate
