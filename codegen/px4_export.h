// gains.json -> a PX4 parameter file (QGroundControl's format), `hoverlab export px4`.
//
// What is exported and how each number is converted is in docs/flight-stacks.md. In short:
// the rotor geometry from vehicle.effectiveness (FLU) to PX4's CA_ROTORi_* (FRD), the thrust
// curve to CA_ROTORi_CT and THR_MDL_FAC, the hover thrust to MPC_THR_HOVER, and a per-axis PD or
// PID (pid_axes) to PX4's attitude P -> rate PID cascade through the torque normalisation of
// PX4's control allocator, which this file reproduces (Px4Allocation).
#pragma once

#include <Eigen/Dense>
#include <string>
#include <vector>

#include "codegen/gains_file.h"
#include "codegen/stack_export.h"

namespace hoverlab::codegen {

// One rotor as PX4 describes it: position in the FRD body frame (m), thrust coefficient CT
// (N at full actuator output) and moment ratio KM (m; positive for a rotor turning CCW seen from
// above, PX4's sign).
struct Px4Rotor {
  double px = 0, py = 0, pz = 0;
  double ct = 0, km = 0;
};

// PX4's allocation for upward rotors: the effectiveness (rows Mx My Mz Fx Fy Fz, FRD, one
// column per rotor: thrust = CT axis, moment = CT (p x axis) - CT KM axis with axis = (0, 0, -1)),
// its pseudo-inverse, and the normalisation scales of the control allocator with roll, pitch and
// yaw normalised (multirotors): roll = pitch = sqrt(max(|mix col 0|^2, |mix col 1|^2) / (N / 2)),
// yaw = the largest entry of mix column 2, thrust = the mean over rotors of |mix row i, cols 3..5|.
// A normalised setpoint c_j is the physical torque (N*m) or force (N) tau_j = c_j / scale_j.
struct Px4Allocation {
  Eigen::MatrixXd effectiveness;  // 6 x N
  Eigen::MatrixXd mix;            // N x 6, before normalisation
  Eigen::Matrix<double, 6, 1> scale;
};
Px4Allocation Px4AllocationOf(const std::vector<Px4Rotor>& rotors);

// One line of the parameter file: integer = MAV_PARAM_TYPE 6 (int32), else 9 (real32).
using Px4Parameter = StackParameter;

struct Px4Export {
  std::vector<Px4Rotor> rotors;
  Px4Allocation allocation;
  std::vector<Px4Parameter> parameters;   // in file order
  std::vector<std::string> notes;         // written as # comments: approximations, what is not set
  double thrust_model_residual = 0;       // max |fit - curve| / CT of THR_MDL_FAC's fit
};

// Converts `controller` (a pid_axes controller of `gains`: "pd" or "pid") to PX4's parameters.
// Throws InputError naming the gains file and key when the vehicle or the controller cannot be
// expressed in PX4 (a tilted rotor, more than 8 rotors, no effectiveness, a controller of another
// type, a value outside PX4's documented range).
Px4Export ExportPx4(const GainsFile& gains, const std::string& controller);

// The QGroundControl parameter file: '#' header lines, then one
// "1<TAB>1<TAB>NAME<TAB>VALUE<TAB>TYPE" line per parameter.
std::string Px4ParameterFile(const GainsFile& gains, const std::string& controller, const Px4Export& out);

// The parameters of a parameter file as written above (name -> value), for the round-trip test
// and for reading an exported file back. Throws InputError (file, line) on a malformed line.
std::vector<Px4Parameter> ParsePx4ParameterFile(const std::string& path, const std::string& text);

}  // namespace hoverlab::codegen
