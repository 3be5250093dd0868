#include "validate/stack_controller.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "codegen/ardupilot_export.h"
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

// The rotation vector (angle times axis, body frame of q) of q^-1 q_d: ArduPilot's attitude error
// (its thrust vector and heading rotations together; the heading correction's reduction for
// thrust errors above 30 degrees is not modelled).
Eigen::Vector3d RotationVectorError(const Eigen::Quaterniond& q, const Eigen::Quaterniond& qd) {
  const Eigen::Quaterniond e = Canonical(q.inverse() * qd);
  const double n = e.vec().norm();
  if (n < 1e-12) return 2.0 * e.vec();
  return e.vec() * (2.0 * std::atan2(n, e.w()) / n);
}

// ArduPilot's sqrt_controller: linear (gain p) within limit / p^2 of zero, then
// sqrt(2 limit (|error| - limit / (2 p^2))), never more than |error| / dt.
double SqrtController(double error, double p, double limit, double dt) {
  double out = 0;
  if (limit <= 0) {
    out = error * p;
  } else if (p == 0) {
    out = std::copysign(std::sqrt(2.0 * limit * std::abs(error)), error);
  } else {
    const double linear = limit / (p * p);
    out = std::abs(error) > linear ? std::copysign(std::sqrt(2.0 * limit * (std::abs(error) - 0.5 * linear)), error)
                                   : error * p;
  }
  return dt > 0 ? std::clamp(out, -std::abs(error) / dt, std::abs(error) / dt) : out;
}

// ArduPilot's calc_lowpass_alpha_dt: dt / (dt + 1 / (2 pi f)); 1 (no filter) at f <= 0.
double LowpassAlpha(double dt, double hz) { return hz <= 0 ? 1.0 : dt / (dt + 1.0 / (2.0 * M_PI * hz)); }

// AP_Motors_Thrust_Linearization: thrust level t in [0, 1] -> actuator output, with
// e r^2 + (1 - e) r = t on MOT_SPIN_MIN..MOT_SPIN_MAX.
double ArduPilotActuator(double t, double expo, double spin_min, double spin_max) {
  t = std::clamp(t, 0.0, 1.0);
  double r = t;
  if (expo != 0) r = ((expo - 1.0) + std::sqrt((1.0 - expo) * (1.0 - expo) + 4.0 * expo * t)) / (2.0 * expo);
  return spin_min + (spin_max - spin_min) * std::clamp(r, 0.0, 1.0);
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
  if (name == "ardupilot") return Stack::kArduPilot;
  throw InputError("", 0, "--stack", "must be px4 or ardupilot, got \"" + name + "\"");
}

const char* StackName(Stack stack) {
  switch (stack) {
    case Stack::kPx4: return "px4";
    case Stack::kArduPilot: return "ardupilot";
  }
  return "?";
}

std::string StackDescription(Stack stack) {
  if (stack == Stack::kArduPilot) {
    return "ArduPilot's angle P (sqrt_controller) -> rate PID (AC_PID: FLTT, FLTE, FLTD, IMAX, limit flags) -> "
           "AP_MotorsMatrix mixer -> MOT_THST_EXPO on MOT_SPIN_MIN..MAX; parameters the export leaves to the "
           "vehicle at ArduCopter's defaults (INS_GYRO_FILTER 20 Hz, ATC_RAT_*_FLTT 20 Hz, ATC_ACCEL_R/P_MAX "
           "110000, ATC_ACCEL_Y_MAX 27000 cdeg/s/s, MOT_YAW_HEADROOM 200, ATC_THR_MIX_MAX 0.5, PSC_POSZ_P 1, "
           "PSC_VELZ_P 5, PSC_ACCZ_I 1; input shaping off: ATC_RATE_FF_ENAB 0); no accelerometer in the loop, "
           "so the acceleration loop's P term is replaced by MOT_THST_HOVER (1 + a/g)";
  }
  return "PX4's quaternion attitude P -> rate PID (K, integrator limits, D on the measured rate) -> "
         "normalised allocation with sequential desaturation (airmode off) -> THR_MDL_FAC; parameters the "
         "export leaves to the vehicle at PX4's defaults (IMU_GYRO_CUTOFF 30 Hz, MC_YAW_TQ_CUTOFF 2 Hz unless set, "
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

ArduPilotLaw ArduPilotLawOf(const std::string& path, const std::vector<codegen::StackParameter>& parameters,
                            double loop_rate_hz) {
  HOVERLAB_CHECK(loop_rate_hz > 0, "a positive loop rate");
  const ParameterMap m(path, parameters);
  ArduPilotLaw law;
  law.dt = 1.0 / loop_rate_hz;
  if (m.Get("FRAME_CLASS") != 1) throw InputError(path, 0, "FRAME_CLASS", "the in-loop ArduPilot mixer flies quads (1)");
  const codegen::ArduPilotFrame* frame = nullptr;
  for (const codegen::ArduPilotFrame& f : codegen::ArduPilotQuadFrames()) {
    if (f.frame_type == m.Get("FRAME_TYPE")) frame = &f;
  }
  if (frame == nullptr) throw InputError(path, 0, "FRAME_TYPE", "is not a quad frame the export writes (0, 1, 3, 6)");
  law.rotor_count = static_cast<int>(frame->motors.size());
  law.factors = Eigen::MatrixXd::Zero(law.rotor_count, 3);
  for (int i = 0; i < law.rotor_count; ++i) {
    const std::string name = "SERVO" + std::to_string(i + 1) + "_FUNCTION";
    const double motor = m.Get(name) - 33;  // 33 = Motor1
    if (!(motor >= 0 && motor < law.rotor_count) || motor != std::floor(motor)) {
      throw InputError(path, 0, name, "must be 33 to " + std::to_string(32 + law.rotor_count) + " (Motor1..)");
    }
    const codegen::ArduPilotMotor& mo = frame->motors[static_cast<std::size_t>(motor)];
    const double a = mo.angle_deg * M_PI / 180.0;
    law.factors(i, 0) = std::cos(a + M_PI / 2.0);  // add_motor: roll factor cos(angle + 90 deg)
    law.factors(i, 1) = std::cos(a);               // pitch factor cos(angle)
    law.factors(i, 2) = mo.yaw_factor;
  }
  for (int j = 0; j < 3; ++j) {  // normalise_rpy_factors: the largest magnitude of each axis 0.5
    const double largest = law.factors.col(j).cwiseAbs().maxCoeff();
    if (largest > 0) law.factors.col(j) *= 0.5 / largest;
  }
  law.spin_min = m.Get("MOT_SPIN_MIN");
  law.spin_max = m.Get("MOT_SPIN_MAX");
  law.expo = m.Get("MOT_THST_EXPO");
  law.thrust_hover = m.Get("MOT_THST_HOVER");
  if (!(law.spin_min >= 0 && law.spin_min < law.spin_max && law.spin_max <= 1)) {
    throw InputError(path, 0, "MOT_SPIN_MAX", "needs 0 <= MOT_SPIN_MIN < MOT_SPIN_MAX <= 1");
  }
  if (!(law.expo >= -1 && law.expo <= 1)) throw InputError(path, 0, "MOT_THST_EXPO", "must lie in [-1, 1]");
  if (!(law.thrust_hover > 0 && law.thrust_hover < 1)) throw InputError(path, 0, "MOT_THST_HOVER", "must lie in (0, 1)");
  const char* const axes[3] = {"RLL", "PIT", "YAW"};
  const char* const accel[3] = {"ATC_ACCEL_R_MAX", "ATC_ACCEL_P_MAX", "ATC_ACCEL_Y_MAX"};
  for (int j = 0; j < 3; ++j) {
    const std::string rate = std::string("ATC_RAT_") + axes[j];
    law.angle_p(j) = m.Get(std::string("ATC_ANG_") + axes[j] + "_P");
    law.rate_p(j) = m.Get(rate + "_P");
    law.rate_i(j) = m.Get(rate + "_I");
    law.rate_d(j) = m.Get(rate + "_D");
    law.rate_ff(j) = m.Get(rate + "_FF");
    law.rate_imax(j) = std::abs(m.Get(rate + "_IMAX"));
    law.flt_e(j) = m.Get(rate + "_FLTE");
    law.flt_d(j) = m.Get(rate + "_FLTD");
    law.flt_t(j) = m.GetOr(rate + "_FLTT", 20.0);
    // ATC_ACCEL_*_MAX (cdeg/s/s) / 2, within AC_ATTITUDE_ACCEL_*_CONTROLLER_MIN/MAX_RADSS.
    const double max_cdss = m.GetOr(accel[j], j < 2 ? 110000.0 : 27000.0);
    const double lo = (j < 2 ? 40.0 : 10.0) * kDegToRad, hi = (j < 2 ? 720.0 : 120.0) * kDegToRad;
    law.accel_limit(j) = max_cdss > 0 ? std::clamp(0.5 * max_cdss / 100.0 * kDegToRad, lo, hi) : 0.0;
  }
  law.gyro_filter_hz = m.GetOr("INS_GYRO_FILTER", 20.0);
  law.yaw_headroom = m.GetOr("MOT_YAW_HEADROOM", 200.0) * 0.001;
  law.throttle_rpy_mix = m.GetOr("ATC_THR_MIX_MAX", 0.5);
  law.pos_z_p = m.GetOr("PSC_POSZ_P", 1.0);
  law.vel_z_p = m.GetOr("PSC_VELZ_P", 5.0);
  law.accel_z_i = m.GetOr("PSC_ACCZ_I", 1.0);
  law.accel_z_imax = m.GetOr("PSC_ACCZ_IMAX", 800.0);
  RequireNonNegative(m, "INS_GYRO_FILTER", law.gyro_filter_hz);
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
    : name_(std::move(name)), px4_(std::move(law)) {
  HOVERLAB_CHECK(px4_ != nullptr, "a law");
  Reset();
}

StackController::StackController(std::string name, std::shared_ptr<const ArduPilotLaw> law)
    : name_(std::move(name)), ardupilot_(std::move(law)) {
  HOVERLAB_CHECK(ardupilot_ != nullptr, "a law");
  Reset();
}

// 2nd-order Butterworth low-pass at `cutoff_hz`, bilinear with prewarping; off at 0 or at or
// above the Nyquist frequency (PX4's and ArduPilot's LowPassFilter2p).
void StackController::SetGyroFilter(double cutoff_hz, double dt) {
  const double fs = 1.0 / dt;
  for (Biquad& f : gyro_) {
    f = Biquad{};
    if (cutoff_hz > 0 && cutoff_hz < 0.5 * fs) {
      const double ohm = std::tan(M_PI * cutoff_hz / fs);
      const double c = 1.0 + 2.0 * std::cos(M_PI / 4.0) * ohm + ohm * ohm;
      f.b0 = ohm * ohm / c;
      f.b1 = 2.0 * f.b0;
      f.b2 = f.b0;
      f.a1 = 2.0 * (ohm * ohm - 1.0) / c;
      f.a2 = (1.0 - 2.0 * std::cos(M_PI / 4.0) * ohm + ohm * ohm) / c;
    }
  }
}

void StackController::Reset() {
  if (px4_) {
    SetGyroFilter(px4_->gyro_cutoff_hz, px4_->dt);
  } else {
    SetGyroFilter(ardupilot_->gyro_filter_hz, ardupilot_->dt);
  }
  rate_int_.setZero();
  previous_rate_.setZero();
  have_previous_rate_ = false;
  yaw_torque_ = 0;
  yaw_primed_ = false;
  vel_int_z_ = 0;
  saturation_.setZero();
  for (AcPid& p : pid_) p = AcPid{};
  for (bool& l : limit_) l = false;
  throttle_filtered_ = 0;
  throttle_primed_ = false;
  accel_integrator_ = 0;
  previous_vz_ = 0;
  have_previous_vz_ = false;
}

uint32_t StackController::Step(const double* x, const double* sp, double* motor_out) {
  return px4_ ? StepPx4(x, sp, motor_out) : StepArduPilot(x, sp, motor_out);
}

uint32_t StackController::StepPx4(const double* x, const double* sp, double* motor_out) {
  const Px4Law& L = *px4_;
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

namespace {

// AP_MotorsMatrix::output_armed_stabilizing (compensation gain 1, no thrust boost): roll and
// pitch first; yaw within the room the motors leave at the best throttle for attitude control
// (at least MOT_YAW_HEADROOM); one scale on roll, pitch and yaw when they do not fit in the
// range or below throttle_avg_max; the throttle then raised towards the request within the
// range. Sets limit[axis] where the axis could not be met. Returns the thrust level per rotor.
Eigen::VectorXd ArduPilotMix(const ArduPilotLaw& L, const Eigen::Vector3d& rpy, double throttle,
                             double throttle_avg_max, bool limit[3]) {
  const int n = L.rotor_count;
  limit[0] = limit[1] = limit[2] = false;
  throttle = std::clamp(throttle, 0.0, 1.0);
  throttle_avg_max = std::clamp(throttle_avg_max, throttle, 1.0);
  double best = std::min(0.5, throttle_avg_max);
  Eigen::VectorXd out(n);
  double yaw = rpy(2), yaw_allowed = 1.0;
  for (int i = 0; i < n; ++i) {
    out(i) = rpy(0) * L.factors(i, 0) + rpy(1) * L.factors(i, 1);
    const double yf = L.factors(i, 2);
    if (yf != 0) {
      const double at_best = best + out(i);
      const double room = yaw * yf > 0 ? 1.0 - at_best : at_best;
      yaw_allowed = std::min(yaw_allowed, std::max(room, 0.0) / std::abs(yf));
    }
  }
  yaw_allowed = std::max(yaw_allowed, L.yaw_headroom);
  if (std::abs(yaw) > yaw_allowed) {
    yaw = std::clamp(yaw, -yaw_allowed, yaw_allowed);
    limit[2] = true;
  }
  double low = 1.0, high = -1.0;
  for (int i = 0; i < n; ++i) {
    out(i) += yaw * L.factors(i, 2);
    low = std::min(low, out(i));
    high = std::max(high, out(i));
  }
  double scale = 1.0;
  if (high - low > 1.0) scale = 1.0 / (high - low);
  if (throttle_avg_max + low < 0) scale = std::min(scale, -throttle_avg_max / low);
  high *= scale;
  low *= scale;
  best = -low;
  double adjust = throttle - best;
  if (scale < 1.0) {
    limit[0] = limit[1] = limit[2] = true;
    adjust = 0;
  } else if (adjust < 0) {
    adjust = 0;
  } else if (adjust > 1.0 - (best + high)) {
    adjust = 1.0 - (best + high);
  }
  for (int i = 0; i < n; ++i) out(i) = best + adjust + scale * out(i);
  return out;
}

}  // namespace

// Throttle (thrust level, before the mixer): position P -> velocity P -> acceleration target,
// through MOT_THST_HOVER with PSC_ACCZ_I on the acceleration error, angle boost, then the
// motors' throttle filter. Returns the filtered throttle.
double StackController::ArduPilotThrottle(const double* x, const double* sp) {
  const ArduPilotLaw& L = *ardupilot_;
  const double dt = L.dt;
  const double vel_target =
      std::clamp(SqrtController(sp[2] - x[2], L.pos_z_p, L.accel_z_max, dt), -L.speed_down, L.speed_up);
  const double accel_target = L.vel_z_p * (vel_target - x[5]);
  if (have_previous_vz_) {
    // PSC_ACCZ_I in throttle per (cm/s/s * s) / 1000: the integral of the acceleration error is
    // the target's integral minus the change of the measured velocity.
    const double error_integral_cm_s = 100.0 * (accel_target * dt - (x[5] - previous_vz_));
    const double limit = 0.001 * L.accel_z_imax;
    accel_integrator_ = std::clamp(accel_integrator_ + 0.001 * L.accel_z_i * error_integral_cm_s, -limit, limit);
  }
  previous_vz_ = x[5];
  have_previous_vz_ = true;
  const double throttle_in = L.thrust_hover * (1.0 + accel_target / L.gravity) + accel_integrator_;
  const double cos_tilt = std::cos(x[6]) * std::cos(x[7]);
  const double boosted = throttle_in * std::clamp(10.0 * cos_tilt, 0.0, 1.0) / std::clamp(cos_tilt, 0.1, 1.0);
  if (!throttle_primed_) {
    throttle_filtered_ = boosted;
    throttle_primed_ = true;
  } else {
    throttle_filtered_ += LowpassAlpha(dt, L.throttle_filter_hz) * (boosted - throttle_filtered_);
  }
  return throttle_filtered_;
}

uint32_t StackController::StepArduPilot(const double* x, const double* sp, double* motor_out) {
  const ArduPilotLaw& L = *ardupilot_;
  const double dt = L.dt;
  // Angle loop (FLU error, then FRD).
  const Eigen::Vector3d e_flu = RotationVectorError(QuaternionOfEuler(x[6], x[7], x[8]),
                                                    QuaternionOfEuler(sp[3], sp[4], sp[5]));
  const Eigen::Vector3d e(e_flu(0), -e_flu(1), -e_flu(2));
  const double measured[3] = {x[9], -x[10], -x[11]};
  Eigen::Vector3d rpy;
  for (int j = 0; j < 3; ++j) {
    const double target = SqrtController(e(j), L.angle_p(j), L.accel_limit(j), dt);
    const double rate = gyro_[j].Apply(measured[j]);
    AcPid& p = pid_[j];
    if (p.reset) {
      p.target = target;
      p.error = target - rate;
      p.derivative = 0;
      p.reset = false;
    } else {
      const double last = p.error;
      p.target += LowpassAlpha(dt, L.flt_t(j)) * (target - p.target);
      p.error += LowpassAlpha(dt, L.flt_e(j)) * ((p.target - rate) - p.error);
      p.derivative += LowpassAlpha(dt, L.flt_d(j)) * ((p.error - last) / dt - p.derivative);
    }
    if (L.rate_i(j) != 0) {
      if (!limit_[j] || (p.integrator > 0 && p.error < 0) || (p.integrator < 0 && p.error > 0)) {
        p.integrator = std::clamp(p.integrator + p.error * L.rate_i(j) * dt, -L.rate_imax(j), L.rate_imax(j));
      }
    } else {
      p.integrator = 0;
    }
    rpy(j) = p.error * L.rate_p(j) + p.integrator + p.derivative * L.rate_d(j) + p.target * L.rate_ff(j);
  }
  const double throttle = ArduPilotThrottle(x, sp);
  const double avg_max = std::max(throttle, throttle * (1.0 - L.throttle_rpy_mix) + L.thrust_hover * L.throttle_rpy_mix);
  const Eigen::VectorXd thrust = ArduPilotMix(L, rpy, throttle, avg_max, limit_);
  for (int i = 0; i < L.rotor_count; ++i) motor_out[i] = ArduPilotActuator(thrust(i), L.expo, L.spin_min, L.spin_max);
  uint32_t flags = 0;
  if (limit_[0] || limit_[1]) flags |= HL_FLAG_LIMIT_ROLL_PITCH;
  if (limit_[2]) flags |= HL_FLAG_LIMIT_YAW;
  return flags;
}

StackController BuildStackController(const codegen::GainsFile& gains, Stack stack, const std::string& controller,
                                     const std::vector<codegen::StackParameter>& extra) {
  if (stack == Stack::kArduPilot) {
    const codegen::ArduPilotExport exported = codegen::ExportArduPilot(gains, controller);
    const std::string label = "hoverlab export ardupilot " + gains.path + " --controller " + controller;
    const std::string text = codegen::ArduPilotParameterFile(gains, controller, exported);
    std::vector<codegen::StackParameter> parameters = codegen::ParseArduPilotParameterFile(label, text);
    parameters.insert(parameters.end(), extra.begin(), extra.end());
    return StackController(StackName(stack), std::make_shared<const ArduPilotLaw>(
                                                 ArduPilotLawOf(label, parameters, gains.loop_rate_hz)));
  }
  const codegen::Px4Export exported = codegen::ExportPx4(gains, controller);
  const std::string label = "hoverlab export px4 " + gains.path + " --controller " + controller;
  const std::string text = codegen::Px4ParameterFile(gains, controller, exported);
  std::vector<codegen::StackParameter> parameters = codegen::ParsePx4ParameterFile(label, text);
  parameters.insert(parameters.end(), extra.begin(), extra.end());
  return StackController(StackName(stack), std::make_shared<const Px4Law>(Px4LawOf(label, parameters,
                                                                                  gains.loop_rate_hz)));
}

}  // namespace hoverlab::validate
