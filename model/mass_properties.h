// Mass properties from parts and from pendulum measurements.
//
// Body frame FLU (x forward, y left, z up); positions from the airframe's
// reference point, in metres; inertia tensors in kg*m^2 with the usual sign
// convention I = integral (|r|^2 E - r r^T) dm (products of inertia enter
// off the diagonal with a minus sign).
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace hoverlab::model {

// One rigid part: its mass, the position of its own centre of mass, and its
// inertia tensor about that centre in body axes.
struct MassElement {
  double mass_kg = 0;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_kg_m2 = Eigen::Matrix3d::Zero();  // about its own CoM
};

// A point mass: zero inertia about itself.
MassElement PointMass(double mass_kg, const Eigen::Vector3d& position_m);

// Solid cylinder of radius r and length h whose axis is the unit vector a:
//   I = m r^2 / 2 * a a^T + m (3 r^2 + h^2) / 12 * (E - a a^T).
// `axis` need not be normalised; it must be non-zero (InternalError).
MassElement SolidCylinder(double mass_kg, double radius_m, double length_m,
                          const Eigen::Vector3d& axis, const Eigen::Vector3d& position_m);

// Rectangular box with edges lx, ly, lz along its own axes, turned by `yaw_rad`
// about body z: I_local = m/12 diag(ly^2 + lz^2, lx^2 + lz^2, lx^2 + ly^2),
// I = R_z(yaw) I_local R_z(yaw)^T.
MassElement Box(double mass_kg, const Eigen::Vector3d& size_m, double yaw_rad,
                const Eigen::Vector3d& position_m);

// Thin rod of length L along the unit vector a: I = m L^2 / 12 (E - a a^T).
MassElement ThinRod(double mass_kg, double length_m, const Eigen::Vector3d& axis,
                    const Eigen::Vector3d& position_m);

struct CombinedMass {
  double mass_kg = 0;
  Eigen::Vector3d center_of_mass_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_kg_m2 = Eigen::Matrix3d::Zero();  // about center_of_mass_m
};

// Sum of parts by the parallel-axis theorem about the combined CoM c (eq. 13
// of "Modelling and PID control system integration for quadcopter DJIF450
// attitude stabilization", done generally):
//   m = sum m_k,  c = sum m_k p_k / m,
//   I = sum [ I_k + m_k (|d_k|^2 E - d_k d_k^T) ],  d_k = p_k - c.
// Requires a positive total mass (InternalError).
CombinedMass CombineMasses(const std::vector<MassElement>& parts);

// Bifilar (two-wire) pendulum ("Altitude Controller Design for Quadcopter
// UAV", eq. 17): I = m g T^2 b^2 / (4 pi^2 L),
// with m the suspended mass (kg), g (m/s^2), T the period of one swing
// cycle (s), b the distance from the rotation axis to each wire (m), L the
// wire length (m). Inputs must be positive (InternalError).
double BifilarInertia(double mass_kg, double gravity_m_s2, double period_s, double wire_radius_m,
                      double wire_length_m);

// Compound (physical) pendulum ("Investigations in the Control of a
// Four-Rotor Aerial Robot", eq. 3.14):
//   I = m g (l + d) T^2 / (2 pi)^2 - m (l + d)^2,
// the moment of inertia about the axis through the CoM parallel to the pivot
// axis, with (l + d) the distance from the pivot to the CoM (m) and T the
// period (s). May come out <= 0 for inconsistent data; the caller checks.
double CompoundPendulumInertia(double mass_kg, double gravity_m_s2, double period_s,
                               double pivot_to_com_m);

}  // namespace hoverlab::model
