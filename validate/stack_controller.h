// A flight stack's controller in the loop (`hoverlab validate --stack px4`): the structure of the
// stack's attitude, rate and allocation code, written from its documentation
// (docs/flight-stacks.md, "In the loop"), fed with the parameters of the file
// `hoverlab export STACK` writes. BuildStackController runs the export into a string, parses
// that text with the export's own parser and builds the law from the parsed values only: no
// number of the gains file reaches the law around the exported file, apart from the loop rate
// (the stack runs at its IMU rate; the simulation at the gains' loop rate).
//
// PX4 (the structure of PX4/PX4-Autopilot's sources, docs/flight-stacks.md):
//   attitude: q_e = q^-1 q_d with the reduced-attitude yaw weighting of MC_YAW_WEIGHT,
//     rate_sp = P (.) 2 imag(canonical(q_e)), P = (MC_ROLL_P, MC_PITCH_P, MC_YAW_P / w), clamped
//     to MC_*RATE_MAX;
//   rate: gyro through IMU_GYRO_CUTOFF (2nd-order Butterworth), per axis
//     c = K (P e + I_int - D d(omega)/dt) + FF rate_sp, e = rate_sp - omega, I_int += K I e dt
//     (i_factor 1 - (e / 400 deg/s)^2, no growth into an allocator saturation of the previous
//     step), |I_int| <= MC_*_INT_LIM; yaw torque through MC_YAW_TQ_CUTOFF;
//   vertical: MPC_Z_P -> MPC_Z_VEL_*_ACC with MPC_THR_HOVER (PositionControl), collective
//     thrust over the setpoint's tilt, limited to [MPC_THR_MIN, MPC_THR_MAX];
//   allocation: the normalised pseudo-inverse of the CA_ROTOR geometry (codegen::Px4AllocationOf),
//     sequential desaturation with airmode off (thrust only reduced, roll and pitch scaled, yaw
//     last with 15 % headroom), clip to [0, 1], then THR_MDL_FAC's inverse to the output.
// ArduPilot (the structure of ArduPilot/ardupilot's ArduCopter sources, docs/flight-stacks.md):
//   attitude: the rotation vector of q^-1 q_d (thrust vector and heading together), per axis
//     through sqrt_controller(error, ATC_ANG_*_P, ATC_ACCEL_*_MAX / 2) to the rate target;
//   rate: gyro through INS_GYRO_FILTER (2nd order), AC_PID per axis: target through FLTT, error
//     through FLTE, P + I + D (derivative of the filtered error through FLTD) + FF target,
//     I_int += I e dt within +-IMAX, frozen while the mixer limited the axis and e pushes further;
//   vertical: position P (PSC_POSZ_P) -> velocity P (PSC_VELZ_P) -> acceleration target ->
//     throttle MOT_THST_HOVER (1 + a / g) + PSC_ACCZ_I on the acceleration error (there is no
//     accelerometer in the loop: the error is integrated as the target's integral minus the
//     change of the velocity estimate), angle boost, the motors' 2 Hz throttle filter;
//   mixer: AP_MotorsMatrix::output_armed_stabilizing for the frame of FRAME_TYPE and
//     SERVOi_FUNCTION (roll and pitch first, yaw within the room left and MOT_YAW_HEADROOM, one
//     scale when roll, pitch and yaw do not fit, throttle adjusted within the range), then
//     MOT_THST_EXPO's linearisation onto MOT_SPIN_MIN..MOT_SPIN_MAX.
// Parameters the export leaves to the vehicle (filters, rate limits, the position controller)
// are flown at the stack's defaults unless the parameter list sets them.
#pragma once

#include <Eigen/Dense>
#include <memory>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/stack_export.h"

namespace hoverlab::validate {

enum class Stack { kPx4, kArduPilot };

// "px4", "ardupilot"; throws InputError(key "--stack") naming the stacks that exist otherwise.
Stack ParseStack(const std::string& name);
const char* StackName(Stack stack);
// One line for the report: the structure flown and the defaults it assumes.
std::string StackDescription(Stack stack);

// PX4's law, every number from a parameter list (PX4 names, PX4 units).
struct Px4Law {
  int rotor_count = 0;
  double dt = 0;
  Eigen::MatrixXd mix;            // N x 6, normalised: actuator = mix * [torque; force] (normalised)
  Eigen::MatrixXd effectiveness;  // 6 x N, normalised: setpoint achieved = effectiveness * actuator
  double thrust_model_factor = 0; // THR_MDL_FAC
  Eigen::Vector3d attitude_p = Eigen::Vector3d::Zero();  // MC_ROLL_P, MC_PITCH_P, MC_YAW_P
  double yaw_weight = 0.4;        // MC_YAW_WEIGHT
  Eigen::Vector3d rate_max = Eigen::Vector3d::Zero();    // rad/s
  Eigen::Vector3d rate_p, rate_i, rate_d, rate_ff, int_limit;  // K already applied to P, I, D
  double gyro_cutoff_hz = 30;     // IMU_GYRO_CUTOFF, 0 = off
  double yaw_torque_cutoff_hz = 2;  // MC_YAW_TQ_CUTOFF, 0 = off
  double hover_thrust = 0;        // MPC_THR_HOVER
  double z_p = 1, z_vel_p = 4, z_vel_i = 2, z_vel_max_up = 3, z_vel_max_down = 1.5;
  double thrust_min = 0.12, thrust_max = 1;
  double gravity = 9.80665;       // PX4's CONSTANTS_ONE_G
};

// ArduPilot's law, every number from a parameter list (ArduPilot names and units).
struct ArduPilotLaw {
  int rotor_count = 0;
  double dt = 0;
  Eigen::MatrixXd factors;        // N x 3: roll, pitch, yaw factor of each hoverlab rotor (normalised)
  double spin_min = 0, spin_max = 1, expo = 0, thrust_hover = 0;
  Eigen::Vector3d angle_p = Eigen::Vector3d::Zero();     // ATC_ANG_*_P
  Eigen::Vector3d accel_limit = Eigen::Vector3d::Zero(); // rad/s^2, the sqrt_controller's limit
  Eigen::Vector3d rate_p, rate_i, rate_d, rate_ff, rate_imax, flt_t, flt_e, flt_d;  // ATC_RAT_*
  double gyro_filter_hz = 20;     // INS_GYRO_FILTER
  double yaw_headroom = 0.2;      // MOT_YAW_HEADROOM / 1000
  double throttle_rpy_mix = 0.5;  // ATC_THR_MIX_MAX
  double pos_z_p = 1, vel_z_p = 5, accel_z_i = 1, accel_z_imax = 800;  // PSC_POSZ_P, PSC_VELZ_P, PSC_ACCZ_I/IMAX
  double speed_up = 2.5, speed_down = 1.5, accel_z_max = 2.5;  // m/s, m/s, m/s^2
  double throttle_filter_hz = 2;  // the motors' throttle filter (AC_PosControl's cutoff)
  double gravity = 9.80665;
};

// The law from an ArduPilot parameter list (ParseArduPilotParameterFile's output). Throws
// InputError (file `path`, key the parameter) when an exported parameter is missing, the frame
// is not one of the export's quad frames, or a value is out of the law's domain.
ArduPilotLaw ArduPilotLawOf(const std::string& path, const std::vector<codegen::StackParameter>& parameters,
                            double loop_rate_hz);

// The law from a PX4 parameter list (ParsePx4ParameterFile's output; a later entry of a name
// replaces an earlier one). Throws InputError (file `path`, key the parameter) when an exported
// parameter is missing or out of the law's domain.
Px4Law Px4LawOf(const std::string& path, const std::vector<codegen::StackParameter>& parameters,
                double loop_rate_hz);

// One stack controller with its state; cheap to copy (the law is shared).
class StackController {
 public:
  StackController(std::string name, std::shared_ptr<const Px4Law> law);
  StackController(std::string name, std::shared_ptr<const ArduPilotLaw> law);

  const std::string& name() const { return name_; }
  int rotor_count() const { return px4_ ? px4_->rotor_count : ardupilot_->rotor_count; }
  const Px4Law& law() const { return *px4_; }            // PX4 controllers only
  const ArduPilotLaw& ardupilot_law() const { return *ardupilot_; }  // ArduPilot controllers only

  void Reset();
  // One control period: the 12-state estimate and the 6 setpoints (SI, hoverlab's frames) ->
  // motor commands in [0, 1]. Returns HL_FLAG_LIMIT_* bits when the allocator desaturated.
  uint32_t Step(const double* state12, const double* setpoint6, double* motor_out);

 private:
  struct Biquad {
    double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
    double d1 = 0, d2 = 0;
    bool primed = false;
    double Apply(double x);
  };
  // One AC_PID axis's state.
  struct AcPid {
    double target = 0, error = 0, derivative = 0, integrator = 0;
    bool reset = true;
  };
  uint32_t StepPx4(const double* state12, const double* setpoint6, double* motor_out);
  uint32_t StepArduPilot(const double* state12, const double* setpoint6, double* motor_out);
  double ArduPilotThrottle(const double* state12, const double* setpoint6);
  void SetGyroFilter(double cutoff_hz, double dt);

  std::string name_;
  std::shared_ptr<const Px4Law> px4_;
  std::shared_ptr<const ArduPilotLaw> ardupilot_;
  Biquad gyro_[3];
  AcPid pid_[3];
  bool limit_[3] = {false, false, false};  // ArduPilot's limit.roll/pitch/yaw of the last output
  double throttle_filtered_ = 0;
  bool throttle_primed_ = false;
  double accel_integrator_ = 0;  // throttle units
  double previous_vz_ = 0;
  bool have_previous_vz_ = false;
  Eigen::Vector3d rate_int_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d previous_rate_ = Eigen::Vector3d::Zero();
  bool have_previous_rate_ = false;
  double yaw_torque_ = 0;
  bool yaw_primed_ = false;
  double vel_int_z_ = 0;  // NED, m/s^2
  Eigen::Vector3d saturation_ = Eigen::Vector3d::Zero();  // +1 / -1 / 0 per torque axis, last step
};

// Runs `hoverlab export STACK --controller CONTROLLER` on `gains` into text, parses the text with
// the export's parser, appends `extra` (parameters the export leaves to the vehicle; tests turn
// filters off with it) and builds the law. Throws the export's InputError when the stack refuses
// the vehicle or the controller.
StackController BuildStackController(const codegen::GainsFile& gains, Stack stack, const std::string& controller,
                                     const std::vector<codegen::StackParameter>& extra = {});

}  // namespace hoverlab::validate
