// Fuzz target: the intake of lcmt_pose_target (channel ALDMP_POSE_TARGET, pose mode), raw bytes
// as LCM delivers them to CommandIntake::on_pose_target, over a PoseExecutive of one pose
// primitive fitted in memory ("reach"). Seeds: tests/fuzz/corpus/pose_target and those
// make_lcm_seeds writes from the generated types. Whatever the intake queues must name the
// primitive (or none, for SET_GOAL) and carry finite poses with unit quaternions.
#include <cmath>
#include <cstdint>
#include <vector>

#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/quaternion.hpp"
#include "fuzz_target.hpp"

namespace {

class NullPoseSink final : public aldmp::PoseSetpointSink {
 public:
  void publish(const aldmp::PoseSetpoint&, const aldmp::SetpointInfo&) noexcept override {}
};

// (0.4, 0, 0.3) at the identity -> (0.6, 0.1, 0.4) turned 90 degrees about z, in 1 s.
aldmp::PosePrimitive reach() {
  aldmp::PoseDemonstration demo;
  const int samples = 101;
  demo.time = Eigen::VectorXd::LinSpaced(samples, 0.0, 1.0);
  for (int k = 0; k < samples; ++k) {
    const double u = static_cast<double>(k) / (samples - 1);
    const double s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
    aldmp::Pose pose;
    pose.position = Eigen::Vector3d(0.4, 0.0, 0.3) + s * Eigen::Vector3d(0.2, 0.1, 0.1);
    pose.orientation =
        aldmp::quaternion_exp(Eigen::Vector3d(0.0, 0.0, 0.25 * 3.141592653589793 * s));
    demo.poses.push_back(pose);
  }
  aldmp::PoseFitOptions options;
  options.basis_count = 10;
  options.name = "reach";
  return aldmp::fit_pose(demo, options);
}

aldmp::PoseExecutive& executive() {
  static NullPoseSink sink;
  static aldmp::PoseExecutive instance(std::vector<aldmp::PosePrimitive>{reach()},
                                       aldmp::PoseExecutiveOptions{}, sink);
  return instance;
}

void check_pose(const std::array<double, aldmp::kMaxCommandDofs>& values, const char* what) {
  double norm = 0.0;
  for (int j = 0; j < aldmp::kPoseValues; ++j) {
    aldmp::fuzz::require(std::isfinite(values[static_cast<std::size_t>(j)]), what);
    if (j >= 3) norm += values[static_cast<std::size_t>(j)] * values[static_cast<std::size_t>(j)];
  }
  aldmp::fuzz::require(std::abs(std::sqrt(norm) - 1.0) <= 1e-12, what);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  aldmp::PoseExecutive& pose = executive();
  aldmp::CommandIntake intake(pose);
  intake.on_pose_target(data, size);
  (void)intake.take_rejections();
  aldmp::Command command;
  while (pose.inbox().pop(command)) {
    aldmp::fuzz::require(command.primitive >= -1 && command.primitive < pose.primitive_count(),
                         "a pose command names no loaded primitive");
    aldmp::fuzz::require(
        command.kind == aldmp::CommandKind::kStart ? command.primitive >= 0 : command.has_goal,
        "a start without a primitive or a goal change without a goal was queued");
    if (command.has_goal) check_pose(command.goal, "a queued goal pose is not finite and unit");
    if (command.has_start)
      check_pose(command.start_position, "a queued start pose is not finite and unit");
  }
  return 0;
}
