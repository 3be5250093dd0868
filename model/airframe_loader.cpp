// Airframe TOML loader (model/airframe_loader.h, docs/airframe-format.md).
//
// Every table is read through a TableReader that records which keys the
// loader asked for; whatever is left over is a typo and an error. Every
// number goes through ReadNumber, which accepts a bare number (already SI)
// or { value = x, unit = "..." } and converts once. Every error carries the
// file, the line of the offending node (toml++ source regions) and the
// dotted key path, e.g. "rotors[2].thrust_coefficient".
#include "model/airframe_loader.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numbers>
#include <optional>
#include <set>
#include <string_view>
#include <utility>
#include <vector>

#include "common/errors.h"
#include "common/file_io.h"
#include "model/mass_properties.h"
#include "model/mixer.h"
#include "model/rotor_authority.h"
#include "common/toml_text.h"
#include "model/units.h"

namespace hoverlab::model {
namespace {

constexpr double kRpmPerRadS = 60.0 / (2.0 * std::numbers::pi);
// HL_MAX_ROTORS of firmware/hl_controller.h, which model/ does not include
// (tests/codegen/input_checks_test.cpp checks that the two agree): more
// rotors load, linearise and design, but codegen, validate and run refuse them.
constexpr int kFlightCoreMaxRotors = 8;

std::string Num(double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

// Where a value came from: dotted key and line (> 0 whenever known).
struct Source {
  std::string key;
  int line = 0;
};

template <typename T>
struct Sourced {
  T value{};
  Source source;
};

int LineOf(const toml::node& node, int fallback) {
  const int line = static_cast<int>(node.source().begin.line);
  return line > 0 ? line : std::max(fallback, 1);
}

std::string TypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

class Loader;

// Reads one TOML table and remembers which keys were asked for.
class TableReader {
 public:
  TableReader(const Loader& loader, const toml::table& table, std::string path, int fallback_line)
      : loader_(loader), table_(table), path_(std::move(path)),
        line_(LineOf(table, fallback_line)) {}

  std::string KeyPath(std::string_view key) const {
    return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
  }
  int line() const { return line_; }
  const std::string& path() const { return path_; }
  Source Here() const { return {path_, line_}; }

  // The node under `key`, or nullptr; either way `key` becomes known.
  const toml::node* Get(std::string_view key) {
    known_.insert(std::string(key));
    return table_.get(key);
  }
  Source SourceOf(std::string_view key, const toml::node& node) const {
    return {KeyPath(key), LineOf(node, line_)};
  }
  const toml::node& Require(std::string_view key, const std::string& hint = "");
  // Throws for the first key that was never asked for (a typo).
  void Finish() const;

 private:
  const Loader& loader_;
  const toml::table& table_;
  std::string path_;
  int line_;
  std::set<std::string> known_;
};

class Loader {
 public:
  Loader(std::string file, const LoaderOptions& options)
      : file_(std::move(file)), options_(options) {}

  [[noreturn]] void Fail(const Source& where, const std::string& message) const {
    throw InputError(file_, std::max(where.line, 1), where.key, message);
  }

  Airframe Parse(const std::string& text);

  // --- value readers -------------------------------------------------------
  std::string ReadString(const toml::node& node, const Source& where) const {
    const auto* value = node.as_string();
    if (value == nullptr) Fail(where, "expected a string, found " + TypeName(node));
    return value->get();
  }

  const toml::table& ReadTable(const toml::node& node, const Source& where) const {
    const auto* table = node.as_table();
    if (table == nullptr) Fail(where, "expected a table, found " + TypeName(node));
    return *table;
  }

  double PlainNumber(const toml::node& node, const Source& where) const {
    double value = 0;
    if (const auto* integer = node.as_integer()) {
      value = static_cast<double>(integer->get());
    } else if (const auto* floating = node.as_floating_point()) {
      value = floating->get();
    } else {
      Fail(where, "expected a number, found " + TypeName(node));
    }
    if (!std::isfinite(value)) Fail(where, "must be a finite number, is " + Num(value));
    return value;
  }

  // A quantity: bare value (SI) or { value = ..., unit = "..." }. Returns
  // the value node and the factor to SI.
  std::pair<const toml::node*, double> Quantified(const toml::node& node, const Source& where,
                                                  Quantity quantity) const;

  double ReadNumber(const toml::node& node, const Source& where, Quantity quantity) const {
    const auto [value_node, factor] = Quantified(node, where, quantity);
    const double value = factor * PlainNumber(*value_node, where);
    if (!std::isfinite(value)) Fail(where, "must be a finite number");
    return value;
  }

  std::vector<double> ReadNumbers(const toml::node& node, const Source& where, Quantity quantity,
                                  size_t expected_size) const {
    const auto [value_node, factor] = Quantified(node, where, quantity);
    const auto* array = value_node->as_array();
    if (array == nullptr) {
      Fail(where, "expected an array of numbers, found " + TypeName(*value_node));
    }
    if (expected_size > 0 && array->size() != expected_size) {
      Fail(where, "expected " + std::to_string(expected_size) + " numbers, found " +
                      std::to_string(array->size()));
    }
    std::vector<double> out;
    for (size_t k = 0; k < array->size(); ++k) {
      const toml::node& element = *array->get(k);
      const Source element_where{where.key + "[" + std::to_string(k) + "]",
                                 LineOf(element, where.line)};
      out.push_back(factor * PlainNumber(element, element_where));
      if (!std::isfinite(out.back())) Fail(element_where, "must be a finite number");
    }
    return out;
  }

  Eigen::Vector3d ReadVector3(const toml::node& node, const Source& where,
                              Quantity quantity) const {
    const std::vector<double> values = ReadNumbers(node, where, quantity, 3);
    return {values[0], values[1], values[2]};
  }

  // A 3 x 3 tensor (array of 3 rows) or its diagonal (3 numbers).
  Eigen::Matrix3d ReadTensor(const toml::node& node, const Source& where) const;

  // How a value must sit in its Range (AcceptedRanges): kPositive in
  // [smallest, largest]; kZeroOrPositive 0 or that; kNonNegative in
  // [0, largest]; kSigned in [-largest, largest].
  enum class Sign { kPositive, kZeroOrPositive, kNonNegative, kSigned };

  double InRange(double value, const Source& where, const Range& range, Sign sign,
                 Quantity quantity) const {
    const std::string unit = " " + SiUnitName(quantity);
    const double magnitude = std::abs(value);
    bool inside = magnitude <= range.largest;
    std::string accepted;
    switch (sign) {
      case Sign::kPositive:
        inside = inside && value >= range.smallest;
        accepted = "from " + Num(range.smallest) + " to " + Num(range.largest) + unit;
        break;
      case Sign::kZeroOrPositive:
        inside = inside && (value == 0 || value >= range.smallest);
        accepted = "0 or from " + Num(range.smallest) + " to " + Num(range.largest) + unit;
        break;
      case Sign::kNonNegative:
        inside = inside && value >= 0;
        accepted = "from 0 to " + Num(range.largest) + unit;
        break;
      case Sign::kSigned:
        accepted = "from " + Num(-range.largest) + " to " + Num(range.largest) + unit;
        break;
    }
    if (!inside) Fail(where, "must be " + accepted + ", is " + Num(value) + unit);
    return value;
  }

  double ReadInRange(const toml::node& node, const Source& where, Quantity quantity,
                     const Range& range, Sign sign) const {
    return InRange(ReadNumber(node, where, quantity), where, range, sign, quantity);
  }

  Eigen::Vector3d ReadVector3InRange(const toml::node& node, const Source& where, Quantity quantity,
                                     const Range& range, Sign sign) const {
    const Eigen::Vector3d v = ReadVector3(node, where, quantity);
    for (int k = 0; k < 3; ++k) {
      InRange(v(k), {where.key + "[" + std::to_string(k) + "]", where.line}, range, sign, quantity);
    }
    return v;
  }

  double ReadPositive(TableReader& table, std::string_view key, Quantity quantity,
                      const Range& range) const {
    const toml::node& node = table.Require(key);
    return ReadInRange(node, table.SourceOf(key, node), quantity, range, Sign::kPositive);
  }

  Eigen::Vector3d ReadAxis(const toml::node& node, const Source& where) const {
    if (const auto* name = node.as_string()) {
      if (name->get() == "x") return Eigen::Vector3d::UnitX();
      if (name->get() == "y") return Eigen::Vector3d::UnitY();
      if (name->get() == "z") return Eigen::Vector3d::UnitZ();
      Fail(where, "axis must be \"x\", \"y\", \"z\" or a 3-vector, is \"" + name->get() + "\"");
    }
    const Eigen::Vector3d axis = ReadVector3(node, where, Quantity::kDimensionless);
    if (!(axis.norm() > 0) || !std::isfinite(axis.norm())) {
      Fail(where, "axis vector must be non-zero and finite");
    }
    return axis.normalized();
  }

  const std::string& file() const { return file_; }
  const PlausibilityLimits& limits() const { return options_.limits; }
  const AcceptedRanges& ranges() const { return options_.ranges; }

 private:
  std::string file_;
  LoaderOptions options_;
};

const toml::node& TableReader::Require(std::string_view key, const std::string& hint) {
  const toml::node* node = Get(key);
  if (node == nullptr) {
    loader_.Fail({KeyPath(key), line_},
                 "missing key '" + std::string(key) + "'" +
                     (path_.empty() ? std::string() : " in [" + path_ + "]") +
                     (hint.empty() ? std::string() : " (" + hint + ")"));
  }
  return *node;
}

void TableReader::Finish() const {
  for (const auto& [key, node] : table_) {
    const std::string name(key.str());
    if (known_.count(name) == 0) {
      std::string accepted;
      for (const std::string& k : known_) accepted += (accepted.empty() ? "" : ", ") + k;
      loader_.Fail({KeyPath(name), LineOf(node, line_)},
                   "unknown key '" + name + "'" +
                       (path_.empty() ? std::string() : " in [" + path_ + "]") +
                       "; accepted here: " + accepted);
    }
  }
}

std::pair<const toml::node*, double> Loader::Quantified(const toml::node& node,
                                                        const Source& where,
                                                        Quantity quantity) const {
  const auto* table = node.as_table();
  if (table == nullptr) return {&node, 1.0};
  TableReader reader(*this, *table, where.key, where.line);
  const toml::node& value = reader.Require("value", "a quantity is { value = ..., unit = \"...\" }");
  const toml::node& unit_node = reader.Require("unit", "SI is " + SiUnitName(quantity));
  reader.Finish();
  const Source unit_where = reader.SourceOf("unit", unit_node);
  const std::string unit = ReadString(unit_node, unit_where);
  const UnitLookup lookup = LookUpUnit(quantity, unit);
  if (!lookup.ok) Fail(unit_where, lookup.error);
  return {&value, lookup.factor_to_si};
}

Eigen::Matrix3d Loader::ReadTensor(const toml::node& node, const Source& where) const {
  const auto [value_node, factor] = Quantified(node, where, Quantity::kInertia);
  const auto* rows = value_node->as_array();
  if (rows == nullptr || rows->size() != 3) {
    Fail(where, "inertia must be 3 numbers (the diagonal) or 3 rows of 3 numbers");
  }
  Eigen::Matrix3d tensor = Eigen::Matrix3d::Zero();
  if (rows->get(0)->is_array()) {
    for (int r = 0; r < 3; ++r) {
      const toml::node& row = *rows->get(static_cast<size_t>(r));
      const Source row_where{where.key + "[" + std::to_string(r) + "]", LineOf(row, where.line)};
      const std::vector<double> values = ReadNumbers(row, row_where, Quantity::kDimensionless, 3);
      for (int c = 0; c < 3; ++c) tensor(r, c) = factor * values[static_cast<size_t>(c)];
    }
  } else {
    const std::vector<double> values = ReadNumbers(*value_node, where, Quantity::kDimensionless, 3);
    for (int k = 0; k < 3; ++k) tensor(k, k) = factor * values[static_cast<size_t>(k)];
  }
  if (!tensor.allFinite()) Fail(where, "inertia must be finite");
  return tensor;
}

// Symmetric, positive definite and physical (triangle inequality on the
// diagonal, which holds in any body axes: Ixx + Iyy - Izz = 2 int z^2 dm).
void CheckInertia(const Loader& loader, const Eigen::Matrix3d& inertia, const Source& where) {
  constexpr double kRelativeTolerance = 1e-9;
  const double scale = inertia.cwiseAbs().maxCoeff();
  if (!(scale > 0)) loader.Fail(where, "inertia is zero");
  if (!((inertia - inertia.transpose()).cwiseAbs().maxCoeff() <= kRelativeTolerance * scale)) {
    loader.Fail(where, "inertia tensor is not symmetric");
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(inertia);
  const Eigen::Vector3d principal = eigen.eigenvalues();
  const std::string moments =
      Num(principal(0)) + ", " + Num(principal(1)) + ", " + Num(principal(2)) + " kg*m^2";
  if (!(principal.minCoeff() > kRelativeTolerance * scale)) {
    loader.Fail(where, "inertia tensor is not positive definite (principal moments " + moments + ")");
  }
  const Range& range = loader.ranges().inertia_kg_m2;
  if (!(principal.minCoeff() >= range.smallest && principal.maxCoeff() <= range.largest)) {
    loader.Fail(where, "principal moments of inertia must be from " + Num(range.smallest) + " to " +
                           Num(range.largest) + " kg*m^2, are " + moments);
  }
  const Eigen::Vector3d d = inertia.diagonal();
  const char* names[3] = {"Ixx", "Iyy", "Izz"};
  for (int k = 0; k < 3; ++k) {
    const int a = (k + 1) % 3;
    const int b = (k + 2) % 3;
    if (d(a) + d(b) < d(k) * (1.0 - kRelativeTolerance)) {
      loader.Fail(where, std::string("inertia violates the triangle inequality: ") + names[a] +
                             " + " + names[b] + " = " + Num(d(a) + d(b)) + " < " + names[k] +
                             " = " + Num(d(k)) + " kg*m^2, no rigid body has that");
    }
  }
}

// Per-rotor values that may come from [rotor_defaults] or the rotor itself.
struct RotorFields {
  std::optional<Sourced<double>> thrust_coefficient;
  std::optional<Sourced<double>> drag_coefficient;
  std::optional<Sourced<double>> drag_to_thrust;
  std::optional<Sourced<double>> inertia;
  std::optional<Sourced<double>> time_constant;
  std::optional<Sourced<double>> speed_min;
  std::optional<Sourced<double>> speed_max;
};

RotorFields ReadRotorFields(const Loader& loader, TableReader& table) {
  RotorFields fields;
  using Sign = Loader::Sign;
  const AcceptedRanges& r = loader.ranges();
  auto read = [&](std::string_view key, Quantity quantity, const Range& range,
                  Sign sign) -> std::optional<Sourced<double>> {
    const toml::node* node = table.Get(key);
    if (node == nullptr) return std::nullopt;
    const Source where = table.SourceOf(key, *node);
    return Sourced<double>{loader.ReadInRange(*node, where, quantity, range, sign), where};
  };
  fields.thrust_coefficient =
      read("thrust_coefficient", Quantity::kThrustCoefficient, r.thrust_coefficient, Sign::kPositive);
  fields.drag_coefficient =
      read("drag_coefficient", Quantity::kDragCoefficient, r.drag_coefficient, Sign::kPositive);
  fields.drag_to_thrust = read("drag_to_thrust", Quantity::kLength, r.drag_to_thrust_m, Sign::kPositive);
  fields.inertia = read("inertia", Quantity::kInertia, r.rotor_inertia_kg_m2, Sign::kZeroOrPositive);
  fields.time_constant = read("time_constant", Quantity::kTime, r.time_constant_s, Sign::kZeroOrPositive);
  fields.speed_min = read("speed_min", Quantity::kAngularSpeed, r.speed_rad_s, Sign::kNonNegative);
  fields.speed_max = read("speed_max", Quantity::kAngularSpeed, r.speed_rad_s, Sign::kPositive);
  if (fields.drag_coefficient && fields.drag_to_thrust) {
    loader.Fail(fields.drag_to_thrust->source,
                "give drag_coefficient or drag_to_thrust, not both in one table");
  }
  return fields;
}

// Where each resolved rotor value came from (for messages and warnings).
struct RotorSources {
  Source rotor;
  Source thrust_coefficient;
  Source drag;
  Source speed_min;
  Source speed_max;
};

struct BodyResult {
  MassProperties mass;
  Eigen::Vector3d linear_drag = Eigen::Vector3d::Zero();
  std::vector<Warning> warnings;
};

void AddWarning(std::vector<Warning>& warnings, const std::string& key, const std::string& message) {
  for (const Warning& w : warnings) {
    if (w.key == key && w.message == message) return;
  }
  warnings.push_back({key, message});
}

// Largest relative difference of the diagonals, |a - b| / |b|.
double DiagonalDisagreement(const Eigen::Matrix3d& stated, const Eigen::Matrix3d& used) {
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    worst = std::max(worst, std::abs(stated(k, k) - used(k, k)) / std::abs(used(k, k)));
  }
  return worst;
}

std::string DiagonalText(const Eigen::Matrix3d& m) {
  return "[" + Num(m(0, 0)) + ", " + Num(m(1, 1)) + ", " + Num(m(2, 2)) + "] kg*m^2";
}

std::vector<MassElement> ReadComponents(const Loader& loader, const toml::node& node,
                                        const Source& where) {
  const auto* array = node.as_array();
  if (array == nullptr || array->empty()) {
    loader.Fail(where, "components must be a non-empty array of tables ([[body.components]])");
  }
  std::vector<MassElement> parts;
  for (size_t k = 0; k < array->size(); ++k) {
    const toml::node& element = *array->get(k);
    const Source element_where{where.key + "[" + std::to_string(k) + "]",
                               LineOf(element, where.line)};
    TableReader part(loader, loader.ReadTable(element, element_where), element_where.key,
                     element_where.line);
    if (const toml::node* name = part.Get("name")) loader.ReadString(*name, part.SourceOf("name", *name));
    const toml::node& shape_node = part.Require("shape", "point, cylinder, box or rod");
    const std::string shape = loader.ReadString(shape_node, part.SourceOf("shape", shape_node));
    const AcceptedRanges& ranges = loader.ranges();
    const double mass = loader.ReadPositive(part, "mass", Quantity::kMass, ranges.part_mass_kg);
    const toml::node& position_node = part.Require("position");
    const Eigen::Vector3d position =
        loader.ReadVector3InRange(position_node, part.SourceOf("position", position_node),
                                  Quantity::kLength, ranges.position_m, Loader::Sign::kSigned);
    if (shape == "point") {
      parts.push_back(PointMass(mass, position));
    } else if (shape == "cylinder") {
      const double radius = loader.ReadPositive(part, "radius", Quantity::kLength, ranges.size_m);
      const double length = loader.ReadPositive(part, "length", Quantity::kLength, ranges.size_m);
      const toml::node& axis_node = part.Require("axis", "\"x\", \"y\", \"z\" or a 3-vector");
      const Eigen::Vector3d axis = loader.ReadAxis(axis_node, part.SourceOf("axis", axis_node));
      parts.push_back(SolidCylinder(mass, radius, length, axis, position));
    } else if (shape == "box") {
      const toml::node& size_node = part.Require("size", "[lx, ly, lz]");
      const Source size_where = part.SourceOf("size", size_node);
      const Eigen::Vector3d size = loader.ReadVector3InRange(size_node, size_where, Quantity::kLength,
                                                             ranges.size_m, Loader::Sign::kNonNegative);
      double yaw = 0;
      if (const toml::node* yaw_node = part.Get("yaw")) {
        yaw = loader.ReadInRange(*yaw_node, part.SourceOf("yaw", *yaw_node), Quantity::kAngle,
                                 ranges.angle_rad, Loader::Sign::kSigned);
      }
      parts.push_back(Box(mass, size, yaw, position));
    } else if (shape == "rod") {
      const double length = loader.ReadPositive(part, "length", Quantity::kLength, ranges.size_m);
      const toml::node& axis_node = part.Require("axis", "\"x\", \"y\", \"z\" or a 3-vector");
      const Eigen::Vector3d axis = loader.ReadAxis(axis_node, part.SourceOf("axis", axis_node));
      parts.push_back(ThinRod(mass, length, axis, position));
    } else {
      loader.Fail(part.SourceOf("shape", shape_node),
                  "unknown shape \"" + shape + "\"; use point, cylinder, box or rod");
    }
    part.Finish();
  }
  return parts;
}

// Diagonal inertia from pendulum swings about x, y and z.
struct Measurement {
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  Source source;
  std::string method;  // "bifilar" or "compound_pendulum"
};

Measurement ReadMeasurement(const Loader& loader, const toml::node& node, const Source& where,
                            double body_mass, double gravity) {
  TableReader table(loader, loader.ReadTable(node, where), where.key, where.line);
  const toml::node& method_node = table.Require("method", "\"bifilar\" or \"compound_pendulum\"");
  const Source method_where = table.SourceOf("method", method_node);
  const std::string method = loader.ReadString(method_node, method_where);
  if (method != "bifilar" && method != "compound_pendulum") {
    loader.Fail(method_where,
                "unknown method \"" + method + "\"; use \"bifilar\" or \"compound_pendulum\"");
  }
  const bool bifilar = method == "bifilar";
  const AcceptedRanges& ranges = loader.ranges();
  double mass = body_mass;
  if (table.Get("mass") != nullptr) mass = loader.ReadPositive(table, "mass", Quantity::kMass, ranges.vehicle_mass_kg);
  double g = gravity;
  if (table.Get("gravity") != nullptr) {
    g = loader.ReadPositive(table, "gravity", Quantity::kAcceleration, ranges.gravity_m_s2);
  }

  const std::vector<std::string> shared_keys =
      bifilar ? std::vector<std::string>{"wire_radius", "wire_length"}
              : std::vector<std::string>{"pivot_to_com"};
  std::vector<std::optional<double>> shared(shared_keys.size());
  for (size_t k = 0; k < shared_keys.size(); ++k) {
    if (table.Get(shared_keys[k]) != nullptr) {
      shared[k] = loader.ReadPositive(table, shared_keys[k], Quantity::kLength, ranges.size_m);
    }
  }
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
  const char* axes[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    const toml::node& axis_node = table.Require(axes[a], "a table with the period about this axis");
    const Source axis_where = table.SourceOf(axes[a], axis_node);
    TableReader axis(loader, loader.ReadTable(axis_node, axis_where), axis_where.key,
                     axis_where.line);
    const double period = loader.ReadPositive(axis, "period", Quantity::kTime, ranges.period_s);
    std::vector<double> lengths;
    for (size_t k = 0; k < shared_keys.size(); ++k) {
      if (axis.Get(shared_keys[k]) != nullptr) {
        lengths.push_back(loader.ReadPositive(axis, shared_keys[k], Quantity::kLength, ranges.size_m));
      } else if (shared[k]) {
        lengths.push_back(*shared[k]);
      } else {
        axis.Require(shared_keys[k], "here or in [" + where.key + "]");
      }
    }
    axis.Finish();
    const double value = bifilar ? BifilarInertia(mass, g, period, lengths[0], lengths[1])
                                 : CompoundPendulumInertia(mass, g, period, lengths[0]);
    if (!(value > 0) || !std::isfinite(value)) {
      loader.Fail(axis_where, "the measurement gives a non-positive inertia (" + Num(value) +
                                  " kg*m^2): the period is too short for this pivot distance");
    }
    inertia(a, a) = value;
  }
  table.Finish();
  return {inertia, where, method};
}

BodyResult ReadBody(const Loader& loader, TableReader& root, double gravity) {
  const toml::node& body_node = root.Require("body");
  const Source body_where = root.SourceOf("body", body_node);
  TableReader body(loader, loader.ReadTable(body_node, body_where), "body", body_where.line);
  BodyResult result;
  const PlausibilityLimits& limits = loader.limits();

  std::optional<CombinedMass> from_components;
  Source components_where;
  if (const toml::node* node = body.Get("components")) {
    components_where = body.SourceOf("components", *node);
    from_components = CombineMasses(ReadComponents(loader, *node, components_where));
  }

  // Mass: stated, else the sum of the components.
  const toml::node* mass_node = body.Get("mass");
  if (mass_node != nullptr) {
    const Source where = body.SourceOf("mass", *mass_node);
    result.mass.mass_kg = loader.ReadInRange(*mass_node, where, Quantity::kMass,
                                             loader.ranges().vehicle_mass_kg, Loader::Sign::kPositive);
    if (from_components &&
        std::abs(from_components->mass_kg - result.mass.mass_kg) >
            limits.mass_disagreement * result.mass.mass_kg) {
      AddWarning(result.warnings, "body.mass",
                 "stated mass " + Num(result.mass.mass_kg) + " kg differs from the components' " +
                     Num(from_components->mass_kg) + " kg by more than " +
                     Num(100 * limits.mass_disagreement) + " %; using the stated mass");
    }
  } else if (from_components) {
    result.mass.mass_kg = loader.InRange(from_components->mass_kg, components_where,
                                         loader.ranges().vehicle_mass_kg, Loader::Sign::kPositive,
                                         Quantity::kMass);
  } else {
    loader.Fail({"body.mass", body.line()}, "missing key 'mass' in [body] (give body.mass or "
                                            "body.components)");
  }

  // Centre of mass: stated, else from the components, else the reference point.
  if (const toml::node* node = body.Get("center_of_mass")) {
    result.mass.center_of_mass_m =
        loader.ReadVector3InRange(*node, body.SourceOf("center_of_mass", *node), Quantity::kLength,
                                  loader.ranges().position_m, Loader::Sign::kSigned);
  } else if (from_components) {
    result.mass.center_of_mass_m = from_components->center_of_mass_m;
  }

  std::optional<Sourced<Eigen::Matrix3d>> tensor;
  if (const toml::node* node = body.Get("inertia")) {
    const Source where = body.SourceOf("inertia", *node);
    tensor = Sourced<Eigen::Matrix3d>{loader.ReadTensor(*node, where), where};
    CheckInertia(loader, tensor->value, where);
  }
  std::optional<Measurement> measured;
  if (const toml::node* node = body.Get("inertia_measurement")) {
    measured = ReadMeasurement(loader, *node, body.SourceOf("inertia_measurement", *node),
                               result.mass.mass_kg, gravity);
    CheckInertia(loader, measured->inertia, measured->source);
  }
  if (const toml::node* node = body.Get("linear_drag")) {
    const Source where = body.SourceOf("linear_drag", *node);
    result.linear_drag = loader.ReadVector3InRange(*node, where, Quantity::kLinearDrag,
                                                   loader.ranges().linear_drag_n_s_m, Loader::Sign::kNonNegative);
  }
  body.Finish();

  // Inertia: a measurement beats a stated tensor beats the components.
  if (measured) {
    result.mass.inertia_kg_m2 = measured->inertia;
    result.mass.inertia_source = measured->method;
  } else if (tensor) {
    result.mass.inertia_kg_m2 = tensor->value;
    result.mass.inertia_source = "tensor";
  } else if (from_components) {
    result.mass.inertia_kg_m2 = from_components->inertia_kg_m2;
    result.mass.inertia_source = "components";
    CheckInertia(loader, result.mass.inertia_kg_m2, components_where);
  } else {
    loader.Fail({"body.inertia", body.line()},
                "missing key 'inertia' in [body] (give body.inertia, body.inertia_measurement "
                "or body.components)");
  }
  if (measured && tensor) {
    const double disagreement = DiagonalDisagreement(tensor->value, measured->inertia);
    if (disagreement > limits.inertia_disagreement) {
      AddWarning(result.warnings, "body.inertia",
                 "stated inertia " + DiagonalText(tensor->value) + " disagrees with the " +
                     measured->method + " measurement " + DiagonalText(measured->inertia) + " by up to " +
                     Num(100 * disagreement) + " %; using the measurement");
    }
  }
  if (from_components && result.mass.inertia_source != "components") {
    const double disagreement =
        DiagonalDisagreement(from_components->inertia_kg_m2, result.mass.inertia_kg_m2);
    if (disagreement > limits.inertia_disagreement) {
      AddWarning(result.warnings, "body.components",
                 "inertia from the components " + DiagonalText(from_components->inertia_kg_m2) +
                     " disagrees with the " + result.mass.inertia_source + " " +
                     DiagonalText(result.mass.inertia_kg_m2) + " by up to " +
                     Num(100 * disagreement) + " %");
    }
  }
  return result;
}

int ReadSpin(const Loader& loader, const toml::node& node, const Source& where) {
  if (const auto* text = node.as_string()) {
    std::string lower = text->get();
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (lower == "ccw") return 1;
    if (lower == "cw") return -1;
    loader.Fail(where, "spin must be \"ccw\" or \"cw\" (seen from above), is \"" + text->get() + "\"");
  }
  if (const auto* integer = node.as_integer()) {
    if (integer->get() == 1) return 1;
    if (integer->get() == -1) return -1;
  }
  loader.Fail(where, "spin must be \"ccw\" (+1) or \"cw\" (-1), found " + TypeName(node));
}

ThrottleMap ReadThrottleMap(const Loader& loader, const toml::node& node, const Source& where) {
  TableReader table(loader, loader.ReadTable(node, where), "throttle_map", where.line);
  ThrottleMap map;
  const toml::node& type_node = table.Require("type", "\"linear\" or \"table\"");
  const Source type_where = table.SourceOf("type", type_node);
  const std::string type = loader.ReadString(type_node, type_where);
  if (const toml::node* dead_band = table.Get("dead_band")) {
    const Source band_where = table.SourceOf("dead_band", *dead_band);
    map.dead_band = loader.ReadNumber(*dead_band, band_where, Quantity::kFraction);
    if (!(map.dead_band >= 0 && map.dead_band < 1)) {
      loader.Fail(band_where, "dead band must be in [0, 1) (or [0, 100) %), is " + Num(map.dead_band));
    }
  }
  if (type == "linear") {
    // speed = slope * command + intercept over command in [0, 1] (eq. 15 of
    // "Modelling and PID control system integration for quadcopter DJIF450 attitude stabilization",
    // with the slope C_r per percent); clipped where it is negative.
    const toml::node& slope_node = table.Require("slope", "C_r, e.g. { value = 46.48, unit = \"rpm/%\" }");
    const Source slope_where = table.SourceOf("slope", slope_node);
    const double slope = loader.ReadInRange(slope_node, slope_where, Quantity::kSpeedPerCommand,
                                            loader.ranges().map_slope_rad_s, Loader::Sign::kPositive);
    double intercept = 0;
    Source intercept_where = slope_where;
    if (const toml::node* intercept_node = table.Get("intercept")) {
      intercept_where = table.SourceOf("intercept", *intercept_node);
      intercept = loader.ReadInRange(*intercept_node, intercept_where, Quantity::kAngularSpeed,
                                     loader.ranges().speed_rad_s, Loader::Sign::kSigned);
    }
    const double top = slope + intercept;
    if (!(top > 0) || !std::isfinite(top)) {
      loader.Fail(intercept_where, "the map gives no positive, finite speed at full command");
    }
    const double start = intercept >= 0 ? 0.0 : -intercept / slope;
    if (!(start < 1.0)) loader.Fail(intercept_where, "the map gives no positive speed below full command");
    map.command = {start, 1.0};
    map.speed_rad_s = {std::max(intercept, 0.0), top};
  } else if (type == "table") {
    const toml::node& command_node = table.Require("command", "normalised commands or %");
    const Source command_where = table.SourceOf("command", command_node);
    map.command = loader.ReadNumbers(command_node, command_where, Quantity::kFraction, 0);
    const toml::node& speed_node = table.Require("speed", "rotor speeds, rad/s or rpm");
    const Source speed_where = table.SourceOf("speed", speed_node);
    map.speed_rad_s = loader.ReadNumbers(speed_node, speed_where, Quantity::kAngularSpeed, 0);
    if (map.command.size() < 2) loader.Fail(command_where, "need at least 2 points");
    if (map.speed_rad_s.size() != map.command.size()) {
      loader.Fail(speed_where, "speed has " + std::to_string(map.speed_rad_s.size()) +
                                   " entries, command has " + std::to_string(map.command.size()));
    }
    for (size_t k = 0; k < map.command.size(); ++k) {
      if (map.command[k] < 0 || map.command[k] > 1) {
        loader.Fail(command_where, "commands must lie in [0, 1] (or [0, 100] %)");
      }
      loader.InRange(map.speed_rad_s[k], {speed_where.key + "[" + std::to_string(k) + "]", speed_where.line},
                     loader.ranges().speed_rad_s, Loader::Sign::kNonNegative, Quantity::kAngularSpeed);
      if (k > 0 && !(map.command[k] > map.command[k - 1])) {
        loader.Fail(command_where, "commands must be strictly increasing");
      }
      if (k > 0 && !(map.speed_rad_s[k] > map.speed_rad_s[k - 1])) {
        loader.Fail(speed_where, "speeds must be strictly increasing");
      }
    }
  } else {
    loader.Fail(type_where, "unknown throttle map type \"" + type + "\"; use \"linear\" or \"table\"");
  }
  if (!(map.dead_band < map.command.back())) {
    loader.Fail({"throttle_map.dead_band", where.line}, "dead band covers the whole map");
  }
  table.Finish();
  return map;
}

toml::table ParseToml(const std::string& text, const std::string& file) {
  CheckTomlText(text, file, "airframe");  // toml++ 3.3 has undefined behaviour on some text
  try {
    return toml::parse(text, file);
  } catch (const toml::parse_error& error) {
    throw InputError(file, std::max(1, static_cast<int>(error.source().begin.line)), "",
                     "TOML syntax error: " + std::string(error.description()));
  }
}

// The coefficients and speed range of one rotor: its own value of each field,
// else the one of [rotor_defaults] (the two drag fields count as one).
void ResolveRotorFields(const Loader& loader, const RotorFields& own, const RotorFields& defaults,
                        Rotor& rotor, RotorSources& where) {
  const Source& rotor_where = where.rotor;
  auto pick = [&](const std::optional<Sourced<double>>& mine,
                  const std::optional<Sourced<double>>& shared) {
    return mine ? mine : shared;
  };
  const auto thrust = pick(own.thrust_coefficient, defaults.thrust_coefficient);
  if (!thrust) {
    loader.Fail({rotor_where.key + ".thrust_coefficient", rotor_where.line},
                "missing key 'thrust_coefficient' (here or in [rotor_defaults])");
  }
  if (!(thrust->value > 0)) {
    loader.Fail(thrust->source, "thrust coefficient must be positive, is " + Num(thrust->value));
  }
  rotor.thrust_coefficient = thrust->value;
  where.thrust_coefficient = thrust->source;

  const bool own_drag = own.drag_coefficient || own.drag_to_thrust;
  const RotorFields& drag_fields = own_drag ? own : defaults;
  if (drag_fields.drag_coefficient) {
    rotor.drag_coefficient = drag_fields.drag_coefficient->value;
    where.drag = drag_fields.drag_coefficient->source;
  } else if (drag_fields.drag_to_thrust) {
    rotor.drag_coefficient = drag_fields.drag_to_thrust->value * rotor.thrust_coefficient;
    where.drag = drag_fields.drag_to_thrust->source;
  } else {
    loader.Fail({rotor_where.key + ".drag_coefficient", rotor_where.line},
                "missing key 'drag_coefficient' or 'drag_to_thrust' (here or in [rotor_defaults])");
  }
  if (!(rotor.drag_coefficient > 0) || !std::isfinite(rotor.drag_coefficient)) {
    loader.Fail(where.drag, "drag coefficient must be positive, is " + Num(rotor.drag_coefficient));
  }

  auto optional_non_negative = [&](const std::optional<Sourced<double>>& value, const char* what) {
    if (!value) return 0.0;
    if (!(value->value >= 0)) {
      loader.Fail(value->source, std::string(what) + " must not be negative, is " + Num(value->value));
    }
    return value->value;
  };
  rotor.inertia_kg_m2 = optional_non_negative(pick(own.inertia, defaults.inertia), "rotor inertia");
  rotor.time_constant_s = optional_non_negative(pick(own.time_constant, defaults.time_constant), "time constant");
  const auto speed_min = pick(own.speed_min, defaults.speed_min);
  rotor.speed_min_rad_s = optional_non_negative(speed_min, "speed_min");
  where.speed_min = speed_min ? speed_min->source : Source{rotor_where.key + ".speed_min", rotor_where.line};
  const auto speed_max = pick(own.speed_max, defaults.speed_max);
  if (!speed_max) {
    loader.Fail({rotor_where.key + ".speed_max", rotor_where.line},
                "missing key 'speed_max' (here or in [rotor_defaults])");
  }
  if (!(speed_max->value > rotor.speed_min_rad_s)) {
    loader.Fail(speed_max->source, "speed_max (" + Num(speed_max->value) +
                                       " rad/s) must exceed speed_min (" + Num(rotor.speed_min_rad_s) +
                                       " rad/s)");
  }
  rotor.speed_max_rad_s = speed_max->value;
  where.speed_max = speed_max->source;
}

// Element `index` of [[rotors]]; `earlier` are the rotors before it (their
// names must differ from this one's).
std::pair<Rotor, RotorSources> ReadRotor(const Loader& loader, const toml::node& element, size_t index,
                                         int rotors_line, const RotorFields& defaults,
                                         const std::vector<Rotor>& earlier) {
  const Source rotor_where{"rotors[" + std::to_string(index) + "]", LineOf(element, rotors_line)};
  TableReader table(loader, loader.ReadTable(element, rotor_where), rotor_where.key, rotor_where.line);
  Rotor rotor;
  rotor.name = "m" + std::to_string(index + 1);
  if (const toml::node* name = table.Get("name")) {
    rotor.name = loader.ReadString(*name, table.SourceOf("name", *name));
    for (const Rotor& other : earlier) {
      if (other.name == rotor.name) {
        loader.Fail(table.SourceOf("name", *name), "duplicate rotor name \"" + rotor.name + "\"");
      }
    }
  }
  const toml::node& position = table.Require("position", "[x, y, z] in the FLU body frame");
  rotor.position_m = loader.ReadVector3InRange(position, table.SourceOf("position", position),
                                               Quantity::kLength, loader.ranges().position_m,
                                               Loader::Sign::kSigned);
  const toml::node& spin = table.Require("spin", "\"ccw\" or \"cw\" seen from above");
  rotor.spin = ReadSpin(loader, spin, table.SourceOf("spin", spin));
  const RotorFields own = ReadRotorFields(loader, table);
  table.Finish();

  RotorSources where{rotor_where, {}, {}, {}, {}};
  ResolveRotorFields(loader, own, defaults, rotor, where);
  return {rotor, where};
}

// [rotor_defaults] and [[rotors]], and where each value came from.
struct RotorsRead {
  std::vector<Rotor> rotors;
  std::vector<RotorSources> sources;
  Source where;  // of the rotors array
};

RotorsRead ReadRotors(const Loader& loader, TableReader& root) {
  RotorFields defaults;
  if (const toml::node* node = root.Get("rotor_defaults")) {
    const Source where = root.SourceOf("rotor_defaults", *node);
    TableReader table(loader, loader.ReadTable(*node, where), "rotor_defaults", where.line);
    defaults = ReadRotorFields(loader, table);
    table.Finish();
  }

  RotorsRead read;
  const toml::node& rotors_node = root.Require("rotors", "one [[rotors]] table per rotor");
  read.where = root.SourceOf("rotors", rotors_node);
  const auto* rotor_array = rotors_node.as_array();
  if (rotor_array == nullptr || rotor_array->empty()) {
    loader.Fail(read.where, "rotors must be a non-empty array of tables ([[rotors]])");
  }
  const int max_rotors = loader.ranges().max_rotors;
  if (rotor_array->size() > static_cast<size_t>(max_rotors)) {
    loader.Fail(read.where, "at most " + std::to_string(max_rotors) + " rotors, found " +
                                std::to_string(rotor_array->size()));
  }
  for (size_t i = 0; i < rotor_array->size(); ++i) {
    auto [rotor, where] = ReadRotor(loader, *rotor_array->get(i), i, read.where.line, defaults, read.rotors);
    read.rotors.push_back(std::move(rotor));
    read.sources.push_back(std::move(where));
  }
  return read;
}

struct ThrottleMapRead {
  ThrottleMap map;
  Source where;
};

// The throttle map; without one, command 0..1 maps linearly onto 0..speed_max
// of the slowest rotor.
ThrottleMapRead ReadAirframeThrottleMap(const Loader& loader, TableReader& root,
                                        const std::vector<Rotor>& rotors, int rotors_line) {
  ThrottleMapRead read{{}, {"throttle_map", rotors_line}};
  if (const toml::node* node = root.Get("throttle_map")) {
    read.where = root.SourceOf("throttle_map", *node);
    read.map = ReadThrottleMap(loader, *node, read.where);
  } else {
    double slowest_top = rotors.front().speed_max_rad_s;
    for (const Rotor& rotor : rotors) slowest_top = std::min(slowest_top, rotor.speed_max_rad_s);
    read.map.command = {0.0, 1.0};
    read.map.speed_rad_s = {0.0, slowest_top};
  }
  return read;
}

// The mixer, with a geometry error reported at the rotors array.
Mixer MixerOfRotors(const Loader& loader, const Airframe& airframe, const Source& rotors_where) {
  try {
    return MixerFromGeometry(airframe);
  } catch (const InputError& error) {
    const std::string what = error.what();
    const std::string prefix = "<input>: key 'rotors': ";
    loader.Fail(rotors_where, what.rfind(prefix, 0) == 0 ? what.substr(prefix.size()) : what);
  }
}

// Lowest and highest hover command over the rotors.
struct HoverCommandRange {
  double low = 1.0;
  double high = 0.0;
};

// Hover estimate T = A [m g, 0, 0, 0] (least-norm thrusts for N > 4), each
// thrust turned into a speed w = sqrt(T / k_T). Fails where a rotor cannot
// give its hover speed (outside its speed range or the throttle map).
HoverCommandRange CheckHoverSpeeds(const Loader& loader, const Airframe& airframe, const Mixer& mixer,
                                   const std::vector<RotorSources>& sources, const Source& map_where) {
  const double weight = airframe.mass.mass_kg * airframe.gravity_m_s2;
  const Eigen::VectorXd hover_thrust = mixer.allocation * Eigen::Vector4d(weight, 0, 0, 0);
  const double map_top = airframe.throttle_map.speed_rad_s.back();
  HoverCommandRange commands;
  for (int i = 0; i < airframe.rotor_count(); ++i) {
    const Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    const RotorSources& where = sources[static_cast<size_t>(i)];
    if (!(hover_thrust(i) > 0)) {
      loader.Fail(where.rotor, "hover needs a thrust of " + Num(hover_thrust(i)) + " N from rotor \"" +
                                   rotor.name + "\", which no speed gives: the centre of mass (" +
                                   Num(airframe.mass.center_of_mass_m.x()) + ", " +
                                   Num(airframe.mass.center_of_mass_m.y()) +
                                   " m) lies outside what the rotors can balance");
    }
    const double speed = std::sqrt(hover_thrust(i) / rotor.thrust_coefficient);
    if (speed > rotor.speed_max_rad_s) {
      loader.Fail(where.speed_max, "hover needs " + Num(speed) + " rad/s (" + Num(speed * kRpmPerRadS) +
                                       " rpm) from rotor \"" + rotor.name + "\", above its speed_max of " +
                                       Num(rotor.speed_max_rad_s) + " rad/s");
    }
    if (speed > map_top) {
      loader.Fail(map_where, "hover needs " + Num(speed) + " rad/s (" + Num(speed * kRpmPerRadS) +
                                 " rpm) from rotor \"" + rotor.name +
                                 "\", above the throttle map's top speed of " + Num(map_top) + " rad/s (" +
                                 Num(map_top * kRpmPerRadS) + " rpm)");
    }
    if (speed < rotor.speed_min_rad_s) {
      loader.Fail(where.speed_min, "hover needs " + Num(speed) + " rad/s from rotor \"" + rotor.name +
                                       "\", below its speed_min of " + Num(rotor.speed_min_rad_s) +
                                       " rad/s: the vehicle cannot idle down to hover");
    }
    if (speed < airframe.throttle_map.speed_rad_s.front()) {
      loader.Fail(map_where, "hover needs " + Num(speed) + " rad/s from rotor \"" + rotor.name +
                                 "\", below the throttle map's lowest speed of " +
                                 Num(airframe.throttle_map.speed_rad_s.front()) + " rad/s");
    }
    const double command = airframe.throttle_map.CommandFor(speed);
    commands.low = std::min(commands.low, command);
    commands.high = std::max(commands.high, command);
  }
  return commands;
}

// Per rotor: a drag-to-thrust ratio unlike real propellers', a throttle map
// whose top is far below the motor's speed_max.
void WarnAboutRotors(const Loader& loader, const std::vector<RotorSources>& sources, Airframe& airframe) {
  const PlausibilityLimits& limits = loader.limits();
  const double map_top = airframe.throttle_map.speed_rad_s.back();
  for (int i = 0; i < airframe.rotor_count(); ++i) {
    const Rotor& rotor = airframe.rotors[static_cast<size_t>(i)];
    const RotorSources& where = sources[static_cast<size_t>(i)];
    const double ratio = rotor.drag_coefficient / rotor.thrust_coefficient;
    if (ratio < limits.drag_to_thrust_min_m || ratio > limits.drag_to_thrust_max_m) {
      AddWarning(airframe.warnings, where.drag.key,
                 "drag-to-thrust ratio k_Q/k_T = " + Num(ratio) + " m is outside the plausible " +
                     Num(limits.drag_to_thrust_min_m) + "-" + Num(limits.drag_to_thrust_max_m) +
                     " m of real propellers");
    }
    if (map_top < limits.map_top_vs_speed_max * rotor.speed_max_rad_s) {
      AddWarning(airframe.warnings, "throttle_map",
                 "full command gives " + Num(map_top) + " rad/s (" + Num(map_top * kRpmPerRadS) +
                     " rpm), far below speed_max " + Num(rotor.speed_max_rad_s) + " rad/s (" +
                     Num(rotor.speed_max_rad_s * kRpmPerRadS) +
                     " rpm): the map and the motor disagree");
    }
  }
}

// The vehicle as a whole: hover throttle, more rotors than the flight core
// runs, thrust-to-weight (model/rotor_authority.h).
void WarnAboutVehicle(const Loader& loader, const HoverCommandRange& hover, Airframe& airframe) {
  const PlausibilityLimits& limits = loader.limits();
  if (hover.low < limits.hover_throttle_min || hover.high > limits.hover_throttle_max) {
    AddWarning(airframe.warnings, "throttle_map",
               "hover throttle " + Num(100 * hover.low) + "-" + Num(100 * hover.high) +
                   " % is outside the plausible " + Num(100 * limits.hover_throttle_min) + "-" +
                   Num(100 * limits.hover_throttle_max) + " %");
  }
  if (airframe.rotor_count() > kFlightCoreMaxRotors) {
    AddWarning(airframe.warnings, "rotors",
               std::to_string(airframe.rotor_count()) + " rotors: the flight-control core runs at most " +
                   std::to_string(kFlightCoreMaxRotors) +
                   " (HL_MAX_ROTORS), so codegen, validate and run will refuse the gains");
  }
  const double thrust_to_weight = ThrustToWeight(airframe);
  if (thrust_to_weight < limits.thrust_to_weight_min) {
    AddWarning(airframe.warnings, "rotors",
               "thrust-to-weight " + Num(thrust_to_weight) + " is below " +
                   Num(limits.thrust_to_weight_min) + ": little authority left at hover");
  } else if (thrust_to_weight > limits.thrust_to_weight_max) {
    AddWarning(airframe.warnings, "rotors",
               "thrust-to-weight " + Num(thrust_to_weight) + " is above " +
                   Num(limits.thrust_to_weight_max) +
                   ": the thrust coefficient or the speed range is probably wrong");
  }
}

// What a parsed airframe must satisfy to fly: a mixer, a hover every rotor
// can give (errors), and plausible numbers (warnings).
void CheckPlausibility(const Loader& loader, const std::vector<RotorSources>& sources,
                       const Source& rotors_where, const Source& map_where, Airframe& airframe) {
  const Mixer mixer = MixerOfRotors(loader, airframe, rotors_where);
  const HoverCommandRange hover = CheckHoverSpeeds(loader, airframe, mixer, sources, map_where);
  WarnAboutRotors(loader, sources, airframe);
  WarnAboutVehicle(loader, hover, airframe);
}

// One [uncertainty] entry: a bare relative standard deviation, or
// { rel_std = ..., source = "..." } (an inline table or [uncertainty.KEY]).
StatedUncertainty ReadStatedUncertainty(const Loader& loader, const toml::node& node, const Source& where) {
  StatedUncertainty stated;
  stated.line = where.line;
  const toml::node* value = &node;
  Source value_where = where;
  if (const auto* table = node.as_table()) {
    TableReader entry(loader, *table, where.key, where.line);
    value = &entry.Require("rel_std", "the relative standard deviation, e.g. 0.02 for 2 %");
    value_where = entry.SourceOf("rel_std", *value);
    if (const toml::node* text = entry.Get("source")) {
      stated.source = loader.ReadString(*text, entry.SourceOf("source", *text));
    }
    entry.Finish();
  }
  stated.rel_std = loader.PlainNumber(*value, value_where);
  if (!(stated.rel_std >= 0 && stated.rel_std <= kMaxRelativeStd)) {
    loader.Fail(value_where, "a relative standard deviation must be from 0 to " + Num(kMaxRelativeStd) +
                                 " (a fraction: 0.02 is 2 %), is " + Num(stated.rel_std));
  }
  return stated;
}

// [uncertainty]: what the Monte Carlo of validate draws from
// (docs/monte-carlo.md); "inertia" stands for all three axes.
ParameterUncertainty ReadUncertainty(const Loader& loader, TableReader& root) {
  ParameterUncertainty out;
  const toml::node* node = root.Get("uncertainty");
  if (node == nullptr) return out;
  const Source where = root.SourceOf("uncertainty", *node);
  TableReader table(loader, loader.ReadTable(*node, where), "uncertainty", where.line);
  for (int p = 0; p < kUncertainParameterCount; ++p) {
    if (const toml::node* entry = table.Get(kUncertaintyKeys[p])) {
      out[p] = ReadStatedUncertainty(loader, *entry, table.SourceOf(kUncertaintyKeys[p], *entry));
    }
  }
  if (const toml::node* entry = table.Get("inertia")) {
    const Source all_where = table.SourceOf("inertia", *entry);
    const StatedUncertainty all = ReadStatedUncertainty(loader, *entry, all_where);
    for (auto axis : {UncertainParameter::kInertiaX, UncertainParameter::kInertiaY, UncertainParameter::kInertiaZ}) {
      const int p = static_cast<int>(axis);
      if (out[p]) {
        loader.Fail(all_where, std::string("is given with uncertainty.") + kUncertaintyKeys[p] +
                                   " (line " + std::to_string(out[p]->line) +
                                   "): give inertia for all three axes or inertia_x, inertia_y, inertia_z");
      }
      out[p] = all;
    }
  }
  table.Finish();
  return out;
}

}  // namespace

// Parse first (every key read, typed and range-checked), then check what the
// values imply together (CheckPlausibility).
Airframe Loader::Parse(const std::string& text) {
  const toml::table document = ParseToml(text, file_);
  Airframe airframe;
  airframe.sha256 = Sha256Hex(text);
  TableReader root(*this, document, "", 1);

  const toml::node& name_node = root.Require("name");
  airframe.name = ReadString(name_node, root.SourceOf("name", name_node));
  if (const toml::node* description = root.Get("description")) {
    ReadString(*description, root.SourceOf("description", *description));
  }
  if (root.Get("gravity") != nullptr) {
    airframe.gravity_m_s2 = ReadPositive(root, "gravity", Quantity::kAcceleration, options_.ranges.gravity_m_s2);
  }

  BodyResult body = ReadBody(*this, root, airframe.gravity_m_s2);
  airframe.mass = body.mass;
  airframe.linear_drag_n_s_m = body.linear_drag;
  airframe.warnings = body.warnings;

  RotorsRead rotors = ReadRotors(*this, root);
  airframe.rotors = std::move(rotors.rotors);
  ThrottleMapRead map = ReadAirframeThrottleMap(*this, root, airframe.rotors, rotors.where.line);
  airframe.throttle_map = std::move(map.map);
  airframe.uncertainty = ReadUncertainty(*this, root);
  root.Finish();

  CheckPlausibility(*this, rotors.sources, rotors.where, map.where, airframe);
  return airframe;
}

Airframe ParseAirframe(const std::string& text, const std::string& name_for_messages,
                       const LoaderOptions& options) {
  Loader loader(name_for_messages, options);
  return loader.Parse(text);
}

Airframe ParseAirframe(const std::string& text, const std::string& name_for_messages) {
  return ParseAirframe(text, name_for_messages, LoaderOptions{});
}

Airframe LoadAirframe(const std::string& path, const LoaderOptions& options) {
  // A directory opens and reads as empty on Linux, which would then be
  // reported as a file without 'name'.
  std::error_code error;
  if (std::filesystem::is_directory(path, error)) {
    throw InputError(path, 0, "", "is a directory, not an airframe file");
  }
  const std::string text = ReadFile(path);
  Airframe airframe = ParseAirframe(text, path, options);
  airframe.source_path = path;
  return airframe;
}

Airframe LoadAirframe(const std::string& path) { return LoadAirframe(path, LoaderOptions{}); }

}  // namespace hoverlab::model
