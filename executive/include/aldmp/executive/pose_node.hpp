#pragma once
// The pose-mode setpoint publisher the tick calls: fills a preallocated lcmt_pose_setpoint and
// encodes it into a slot of its SetpointSender, whose thread publishes it. The rest of the LCM
// side (intake, acknowledgements, status) is ExecutiveNode's, as in joint mode.
#include <atomic>
#include <cstdint>
#include <memory>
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
  std::string frame_id = "world";       // the parent frame
  std::string child_frame_id = "tool";  // the commanded frame
};

// The names the status gives the 7 values of a pose (lcmt_status.joint_names in pose mode).
std::vector<std::string> pose_value_names();

class LcmPoseSetpointPublisher final : public PoseSetpointSink {
 public:
  LcmPoseSetpointPublisher(lcm::LCM& lcm, std::string channel, std::vector<std::string> primitives,
                           const std::string& robot_id, const PoseFrames& frames);
  void publish(const PoseSetpoint& setpoint, const SetpointInfo& info) noexcept override;
  std::int64_t failures() const noexcept { return sender_->failures(); }
  // The sender thread behind the tick: publish failures, drops, flush().
  const SetpointSender& sender() const noexcept { return *sender_; }

 private:
  std::vector<std::string> primitives_;
  lcmt_pose_setpoint message_;
  std::unique_ptr<SetpointSender> sender_;
};

}  // namespace aldmp
