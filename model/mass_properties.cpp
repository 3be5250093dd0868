#include "model/mass_properties.h"

#include <cmath>
#include <numbers>
#include <utility>

#include "common/errors.h"

namespace hoverlab::model {
namespace {

// I = axial a a^T + transverse (E - a a^T) for the unit vector along `axis`.
Eigen::Matrix3d AxisymmetricInertia(double axial, double transverse, const Eigen::Vector3d& axis) {
  HOVERLAB_CHECK(axis.norm() > 0, "an axisymmetric part has a nonzero axis");
  const Eigen::Vector3d a = axis.normalized();
  const Eigen::Matrix3d along = a * a.transpose();
  return axial * along + transverse * (Eigen::Matrix3d::Identity() - along);
}

// Exactly compensated sum (Shewchuk's exact partials, as Python's math.fsum):
// mirrored parts (+x and -x) cancel exactly, so a symmetric layout gets a
// centre of mass of exactly zero and an exactly symmetric mixer.
double ExactSum(const std::vector<double>& terms) {
  std::vector<double> partials;
  for (double x : terms) {
    size_t kept = 0;
    for (double y : partials) {
      if (std::abs(x) < std::abs(y)) std::swap(x, y);
      const double high = x + y;
      const double low = y - (high - x);
      if (low != 0.0) partials[kept++] = low;
      x = high;
    }
    partials.resize(kept);
    partials.push_back(x);
  }
  double sum = 0;
  for (double p : partials) sum += p;  // non-overlapping partials, smallest first
  return sum;
}

}  // namespace

MassElement PointMass(double mass_kg, const Eigen::Vector3d& position_m) {
  return {mass_kg, position_m, Eigen::Matrix3d::Zero()};
}

MassElement SolidCylinder(double mass_kg, double radius_m, double length_m,
                          const Eigen::Vector3d& axis, const Eigen::Vector3d& position_m) {
  const double r2 = radius_m * radius_m;
  const double axial = mass_kg * r2 / 2.0;
  const double transverse = mass_kg * (3.0 * r2 + length_m * length_m) / 12.0;
  return {mass_kg, position_m, AxisymmetricInertia(axial, transverse, axis)};
}

MassElement Box(double mass_kg, const Eigen::Vector3d& size_m, double yaw_rad,
                const Eigen::Vector3d& position_m) {
  const Eigen::Vector3d s2 = size_m.cwiseAbs2();
  const Eigen::Vector3d local = mass_kg / 12.0 * Eigen::Vector3d(s2.y() + s2.z(), s2.x() + s2.z(),
                                                                 s2.x() + s2.y());
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Matrix3d inertia = rotation * local.asDiagonal() * rotation.transpose();
  inertia = 0.5 * (inertia + inertia.transpose());  // exact symmetry after rounding
  return {mass_kg, position_m, inertia};
}

MassElement ThinRod(double mass_kg, double length_m, const Eigen::Vector3d& axis,
                    const Eigen::Vector3d& position_m) {
  return {mass_kg, position_m,
          AxisymmetricInertia(0.0, mass_kg * length_m * length_m / 12.0, axis)};
}

CombinedMass CombineMasses(const std::vector<MassElement>& parts) {
  CombinedMass out;
  std::vector<double> masses;
  std::vector<double> moments[3];
  for (const MassElement& part : parts) {
    masses.push_back(part.mass_kg);
    for (int a = 0; a < 3; ++a) moments[a].push_back(part.mass_kg * part.position_m(a));
  }
  out.mass_kg = ExactSum(masses);
  HOVERLAB_CHECK(out.mass_kg > 0, "the parts have a positive total mass (the loader rejects the rest)");
  for (int a = 0; a < 3; ++a) out.center_of_mass_m(a) = ExactSum(moments[a]) / out.mass_kg;
  for (const MassElement& part : parts) {
    const Eigen::Vector3d d = part.position_m - out.center_of_mass_m;
    out.inertia_kg_m2 += part.inertia_kg_m2 +
                         part.mass_kg * (d.squaredNorm() * Eigen::Matrix3d::Identity() -
                                         d * d.transpose());
  }
  return out;
}

double BifilarInertia(double mass_kg, double gravity_m_s2, double period_s, double wire_radius_m,
                      double wire_length_m) {
  HOVERLAB_CHECK(mass_kg > 0 && gravity_m_s2 > 0 && period_s > 0 && wire_radius_m > 0 &&
                     wire_length_m > 0,
                 "the pendulum measurements are positive (the loader rejects the rest)");
  constexpr double kFourPiSquared = 4.0 * std::numbers::pi * std::numbers::pi;
  return mass_kg * gravity_m_s2 * period_s * period_s * wire_radius_m * wire_radius_m /
         (kFourPiSquared * wire_length_m);
}

double CompoundPendulumInertia(double mass_kg, double gravity_m_s2, double period_s,
                               double pivot_to_com_m) {
  constexpr double kFourPiSquared = 4.0 * std::numbers::pi * std::numbers::pi;
  return mass_kg * gravity_m_s2 * pivot_to_com_m * period_s * period_s / kFourPiSquared -
         mass_kg * pivot_to_com_m * pivot_to_com_m;
}

}  // namespace hoverlab::model
