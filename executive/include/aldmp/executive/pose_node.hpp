#pragma once
// The pose-mode setpoint publisher the tick calls: fills a preallocated lcmt_pose_setpoint,
// encodes it into a preallocated buffer and publishes the bytes with lcm_publish (the typed
// publish allocates). The rest of the LCM side (intake, acknowledgements, status) is
// ExecutiveNode's, as in joint mode.
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/lcmt_pose_setpoint.hpp"

namespace aldmp {

// Who the pose setpoints are for, and in which frames (config robot_id, frame_id,
// child_frame_id).
struct PoseFrames {
  std::string frame_id = "world";      // the parent frame
  std::string child_frame_id = "tool";  // the commanded frame
};

// The names the status gives the 7 values of a pose (lcmt_status.joint_names in pose mode).
std::vector<std::string> pose_value_names();

class LcmPoseSetpointPublisher final : public PoseSetpointSink {
 public:
  LcmPoseSetpointPublisher(lcm::LCM& lcm, std::string channel, std::vector<std::string> primitives,
                           const std::string& robot_id, const PoseFrames& frames);
  void publish(const PoseSetpoint& setpoint, const SetpointInfo& info) noexcept override;
  std::int64_t failures() const noexcept { return failures_.load(std::memory_order_relaxed); }
  const std::atomic<std::int64_t>& failure_counter() const noexcept { return failures_; }

 private:
  lcm_t* lcm_;
  std::string channel_;
  std::vector<std::string> primitives_;
  lcmt_pose_setpoint message_;
  std::vector<std::uint8_t> buffer_;
  std::atomic<std::int64_t> failures_{0};
};

}  // namespace aldmp
