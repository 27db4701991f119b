#pragma once
// Pose primitive files: the primitive format (docs/primitive-format.md) with `space: pose`
// (joint-space files have no `space` key, or `space: joint`), and a loader for either kind.
#include <cstdint>
#include <string>
#include <variant>

#include "aldmp/pose.hpp"
#include "aldmp/primitive.hpp"

namespace aldmp {

// Doubles with 17 significant digits: pose_primitive_from_yaml(to_yaml(p)) == p exactly.
std::string to_yaml(const PosePrimitive& primitive);
// Throws aldmp::Error naming `source`, the line and the key (also for a joint-space file).
PosePrimitive pose_primitive_from_yaml(const std::string& text,
                                       const std::string& source = "<string>");

// Atomic like save_primitive(): nothing half written, an existing file untouched on error.
void save_pose_primitive(const PosePrimitive& primitive, const std::string& path);
PosePrimitive load_pose_primitive(const std::string& path);

enum class PrimitiveSpace : std::uint8_t { kJoint, kPose };
// What a primitive file's text holds (its `space` key; throws aldmp::Error naming source, line
// and value for text that is not YAML, not a mapping or an unknown space).
PrimitiveSpace primitive_space_of(const std::string& text, const std::string& source = "<string>");

// Either kind of primitive, loaded from a file (for aldmpd and the shell tool).
using AnyPrimitive = std::variant<Primitive, PosePrimitive>;
AnyPrimitive load_any_primitive(const std::string& path);

}  // namespace aldmp
