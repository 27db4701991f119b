// Pose primitive files (pose_io.hpp): the primitive format with `space: pose`.
#include "aldmp/pose_io.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "aldmp/error.hpp"
#include "aldmp/primitive_io.hpp"
#include "primitive_yaml.hpp"
#include "profile_fields.hpp"
#include "yaml_values.hpp"

namespace aldmp {
namespace {

using detail::flow_list;
using detail::number;
using detail::quoted;

std::string pose_yaml(const Pose& pose) {
  const Eigen::Quaterniond& q = pose.orientation;
  return "{position: " + flow_list(pose.position) +
         ", orientation: " + flow_list(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z())) + "}";
}

Pose read_pose(const detail::YamlValues& r, const YAML::Node& node, const std::string& key) {
  Pose pose;
  pose.position = r.reals(r.required(node, "position", key), key + ".position", 3);
  const Eigen::VectorXd q = r.reals(r.required(node, "orientation", key), key + ".orientation", 4);
  pose.orientation = Eigen::Quaterniond(q[0], q[1], q[2], q[3]);
  const double norm = pose.orientation.norm();
  if (!(std::abs(norm - 1.0) <= 1e-9)) {
    r.fail(node["orientation"], key + ".orientation",
           "norm " + number(norm) + " is not 1 (w, x, y, z)");
  }
  return pose;
}

std::string read_text(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw Error(path + ": cannot open (" + std::string(std::strerror(errno)) + ")");
  std::stringstream buffer;
  buffer << file.rdbuf();
  return buffer.str();
}

PrimitiveSpace space_of(const YAML::Node& root, const detail::YamlValues& r) {
  if (!root["space"].IsDefined()) return PrimitiveSpace::kJoint;
  const std::string space = r.text(root["space"], "space");
  if (space == "joint") return PrimitiveSpace::kJoint;
  if (space == "pose") return PrimitiveSpace::kPose;
  r.fail(root["space"], "space", "'" + space + "' is not joint or pose");
}

}  // namespace

std::string to_yaml(const PosePrimitive& primitive) {
  const PosePrimitiveData& d = primitive.data();
  const PrimitiveData& chart = primitive.chart_primitive().data();
  std::ostringstream out;
  out << "# aldmp movement primitive of a pose; schema: docs/primitive-format.md\n";
  out << "format: " << kPrimitiveFormat << "\n";
  out << "space: pose\n";
  out << "name: " << quoted(d.name) << "\n";
  out << "kind: " << to_string(d.kind) << "\n";
  // Only when not fixed: pose files written before (and fixed ones) stay byte for byte.
  if (d.scaling != ForcingScaling::kFixed) out << "scaling: " << to_string(d.scaling) << "\n";
  detail::write_basis_and_gains(out, chart);
  out << "start: " << pose_yaml(d.start) << "\n";
  out << "goal: " << pose_yaml(d.goal) << "\n";
  out << "duration: " << number(d.duration) << "\n";
  detail::write_weights(out, d.weights, "x, y, z, then the orientation's chart rx, ry, rz");
  if (d.kind == Kind::kAlDmp) {
    out << "length: " << number(d.length) << "\n";
    out << "angular_scale: " << number(d.angular_scale) << "\n";
    out << "timing: " << to_string(d.timing) << "\n";
    out << "start_tangent: " << flow_list(d.start_tangent) << "\n";
    detail::write_speed_profile(out, chart);
  }
  return out.str();
}

PosePrimitive pose_primitive_from_yaml(const std::string& text, const std::string& source) {
  const detail::YamlValues r(source);
  const YAML::Node root = detail::parse_mapping(text, source);
  const std::string format = r.text(r.required(root, "format", ""), "format");
  if (format != kPrimitiveFormat) {
    r.fail(root["format"], "format",
           "'" + format + "' is not supported for poses (expected '" + kPrimitiveFormat + "')");
  }
  if (space_of(root, r) != PrimitiveSpace::kPose) {
    r.fail(root, "space",
           "missing or joint: a joint-space primitive (load it with load_primitive())");
  }
  static const std::set<std::string> known = {
      "format",        "space",           "name",          "kind",
      "scaling",       "basis",           "gains",         "start",
      "goal",          "duration",        "weights",       "length",
      "angular_scale", "timing",          "start_tangent", "speed_reference",
      "speed_weights", "accel_reference", "accel_weights", "fit"};
  for (const auto& entry : root) {
    if (known.count(entry.first.Scalar()) == 0)
      r.fail(entry.first, entry.first.Scalar(), "unknown key");
  }
  PrimitiveData common;  // the fields both formats share
  const int count = detail::read_basis_and_gains(r, root, common);
  PosePrimitiveData d;
  if (root["name"].IsDefined() && !root["name"].IsNull()) d.name = r.text(root["name"], "name");
  d.kind = detail::read_kind(r, root);
  if (root["scaling"].IsDefined()) {
    const std::string scaling = r.text(root["scaling"], "scaling");
    const auto parsed = parse_scaling(scaling);
    if (!parsed || *parsed == ForcingScaling::kGoalOffset) {
      r.fail(root["scaling"], "scaling", "'" + scaling + "' is not fixed or similarity");
    }
    d.scaling = *parsed;
  }
  d.gains = common.gains;
  d.centers = common.centers;
  d.widths = common.widths;
  d.start = read_pose(r, r.required(root, "start", ""), "start");
  d.goal = read_pose(r, r.required(root, "goal", ""), "goal");
  d.duration = detail::read_duration(r, root);
  d.weights = detail::read_weights(r, root, 6, count, "x, y, z, rx, ry, rz");
  if (d.kind == Kind::kAlDmp) {
    d.timing = detail::read_timing(r, root);
    d.length = r.real(r.required(root, "length", ""), "length");
    d.angular_scale = r.real(r.required(root, "angular_scale", ""), "angular_scale");
    d.start_tangent = r.reals(r.required(root, "start_tangent", ""), "start_tangent", 6);
    detail::read_speed_profile(r, root, count, d.timing, common);
    detail::copy_speed_profile(common, d);
  }
  try {
    return PosePrimitive(std::move(d));
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
}

void save_pose_primitive(const PosePrimitive& primitive, const std::string& path) {
  write_file_atomically(path, to_yaml(primitive));
}

PosePrimitive load_pose_primitive(const std::string& path) {
  return pose_primitive_from_yaml(read_text(path), path);
}

PrimitiveSpace primitive_space_of(const std::string& text, const std::string& source) {
  return space_of(detail::parse_mapping(text, source), detail::YamlValues(source));
}

AnyPrimitive load_any_primitive(const std::string& path) {
  const std::string text = read_text(path);
  if (primitive_space_of(text, path) == PrimitiveSpace::kPose)
    return pose_primitive_from_yaml(text, path);
  return primitive_from_yaml(text, path);
}

}  // namespace aldmp
