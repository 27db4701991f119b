#include "aldmp/executive/pose_node.hpp"

#include <algorithm>

#include "aldmp/error.hpp"
#include "setpoint_message.hpp"

namespace aldmp {

std::vector<std::string> pose_value_names() { return {"x", "y", "z", "qw", "qx", "qy", "qz"}; }

LcmPoseSetpointPublisher::LcmPoseSetpointPublisher(lcm::LCM& lcm, std::string channel,
                                                   std::vector<std::string> primitives,
                                                   const std::string& robot_id,
                                                   const PoseFrames& frames)
    : primitives_(std::move(primitives)) {
  if (lcm.getUnderlyingLCM() == nullptr)
    throw Error("pose setpoint publisher: the LCM instance is not initialized");
  if (primitives_.empty()) throw Error("pose setpoint publisher: no primitives");
  // Fixed for the run: encoding them in the tick copies bytes, it allocates nothing.
  message_.robot_id = robot_id;
  message_.frame_id = frames.frame_id;
  message_.child_frame_id = frames.child_frame_id;
  sender_ = std::make_unique<SetpointSender>(lcm.getUnderlyingLCM(), std::move(channel),
                                             detail::preallocate_setpoint(message_, primitives_));
}

void LcmPoseSetpointPublisher::publish(const PoseSetpoint& setpoint,
                                       const SetpointInfo& info) noexcept {
  lcmt_pose_setpoint& m = message_;
  detail::fill_setpoint_header(m, setpoint, info, primitives_);
  for (int i = 0; i < 3; ++i) {
    m.position[i] = setpoint.position[i];
    m.linear_velocity[i] = setpoint.linear_velocity[i];
    m.angular_velocity[i] = setpoint.angular_velocity[i];
    m.linear_acceleration[i] = setpoint.linear_acceleration[i];
    m.angular_acceleration[i] = setpoint.angular_acceleration[i];
  }
  m.orientation[0] = setpoint.orientation.w();
  m.orientation[1] = setpoint.orientation.x();
  m.orientation[2] = setpoint.orientation.y();
  m.orientation[3] = setpoint.orientation.z();
  sender_->send(m);
}

}  // namespace aldmp
