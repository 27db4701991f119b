// Fuzz target: primitive files (primitive_from_yaml, docs/primitive-format.md), and the load-time
// plausibility check the daemon and `aldmp inspect` run on what parses (check_plausible).
// Accepted primitives must be finite and survive a lossless round trip through to_yaml. The
// same text goes through the pose loader (pose_primitive_from_yaml, `space: pose`) too:
// accepted pose primitives must be finite, have unit quaternions and round-trip as well.
#include <cmath>
#include <string>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "fuzz_target.hpp"

namespace {

bool finite(const aldmp::PrimitiveData& d) {
  return d.centers.allFinite() && d.widths.allFinite() && d.start.allFinite() &&
         d.goal.allFinite() && d.weights.allFinite() && d.metric.allFinite() &&
         d.start_tangent.allFinite() && d.speed_weights.allFinite() &&
         d.accel_weights.allFinite() && std::isfinite(d.duration) && std::isfinite(d.length) &&
         std::isfinite(d.speed_reference) && std::isfinite(d.accel_reference);
}

bool finite(const aldmp::PosePrimitiveData& d) {
  const auto finite_pose = [](const aldmp::Pose& p) {
    return p.position.allFinite() && p.orientation.coeffs().allFinite() &&
           std::abs(p.orientation.norm() - 1.0) <= 1e-12;
  };
  return d.centers.allFinite() && d.widths.allFinite() && finite_pose(d.start) &&
         finite_pose(d.goal) && d.weights.allFinite() && d.start_tangent.allFinite() &&
         d.speed_weights.allFinite() && d.accel_weights.allFinite() && std::isfinite(d.duration) &&
         std::isfinite(d.length) && std::isfinite(d.angular_scale) &&
         std::isfinite(d.speed_reference) && std::isfinite(d.accel_reference);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const aldmp::Primitive primitive = aldmp::primitive_from_yaml(text, "fuzz.yaml");
    aldmp::fuzz::require(finite(primitive.data()),
                         "a primitive with a non-finite field was accepted");
    const aldmp::Primitive again =
        aldmp::primitive_from_yaml(aldmp::to_yaml(primitive), "again.yaml");
    aldmp::fuzz::require(again == primitive, "parse(to_yaml(p)) != p");
    aldmp::check_plausible(primitive, "fuzz.yaml");
  } catch (const aldmp::Error&) {
    // the expected outcome for bad input
  }
  try {
    const aldmp::PosePrimitive pose = aldmp::pose_primitive_from_yaml(text, "fuzz.yaml");
    aldmp::fuzz::require(
        finite(pose.data()),
        "a pose primitive with a non-finite field or a non-unit quaternion was accepted");
    const aldmp::PosePrimitive again =
        aldmp::pose_primitive_from_yaml(aldmp::to_yaml(pose), "again.yaml");
    aldmp::fuzz::require(again == pose, "parse(to_yaml(pose)) != pose");
    aldmp::check_plausible(pose.chart_primitive(), "fuzz.yaml");
  } catch (const aldmp::Error&) {
  }
  return 0;
}
