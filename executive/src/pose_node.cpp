#include "aldmp/executive/pose_node.hpp"

#include <algorithm>

#include "aldmp/error.hpp"

namespace aldmp {

std::vector<std::string> pose_value_names() { return {"x", "y", "z", "qw", "qx", "qy", "qz"}; }

LcmPoseSetpointPublisher::LcmPoseSetpointPublisher(lcm::LCM& lcm, std::string channel,
                                                   std::vector<std::string> primitives,
                                                   const std::string& robot_id, const PoseFrames& frames)
    : lcm_(lcm.getUnderlyingLCM()), channel_(std::move(channel)), primitives_(std::move(primitives)) {
  if (lcm_ == nullptr) throw Error("pose setpoint publisher: the LCM instance is not initialized");
  if (primitives_.empty()) throw Error("pose setpoint publisher: no primitives");
  std::size_t longest = 0;
  for (const std::string& name : primitives_) longest = std::max(longest, name.size());
  // Fixed for the run: encoding them in the tick copies bytes, it allocates nothing.
  message_.robot_id = robot_id;
  message_.frame_id = frames.frame_id;
  message_.child_frame_id = frames.child_frame_id;
  message_.primitive.assign(longest, 'x');
  buffer_.resize(static_cast<std::size_t>(message_.getEncodedSize()));
  message_.primitive.clear();
  // The first encode initializes the type's static hash; do it here, not in the tick.
  message_.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
}

void LcmPoseSetpointPublisher::publish(const PoseSetpoint& setpoint, const SetpointInfo& info) noexcept {
  lcmt_pose_setpoint& m = message_;
  m.utime = info.utime;
  m.tick = info.tick;
  m.state = static_cast<std::int8_t>(setpoint.state);
  const std::string& name = primitives_[static_cast<std::size_t>(info.primitive)];
  m.primitive.assign(name.data(), name.size());  // within the reserved capacity
  m.sequence = info.sequence;
  m.phase = setpoint.phase;
  m.arc_length = setpoint.arc_length;
  m.arc_speed = setpoint.arc_speed;
  m.speed_scale = setpoint.speed_scale;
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
  const int size = m.encode(buffer_.data(), 0, static_cast<int>(buffer_.size()));
  if (size < 0 || lcm_publish(lcm_, channel_.c_str(), buffer_.data(), static_cast<unsigned>(size)) != 0) {
    failures_.store(failures_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
}

}  // namespace aldmp
