#pragma once
// What the joint and pose setpoint publishers share (executive_node.cpp, pose_node.cpp): the
// encoded size for the longest primitive name (the sender's slot size) and the header fields
// filled in the tick (the SetpointSender encodes and publishes: no typed publish, it allocates).
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "aldmp/executive/executive.hpp"

namespace aldmp::detail {

// The encoded size of `m` with the longest of `primitives` as its name; keeps that capacity in
// m.primitive, and encodes once (the type's static hash is initialized here, not in the tick).
template <class Message>
std::size_t preallocate_setpoint(Message& m, const std::vector<std::string>& primitives) {
  std::size_t longest = 0;
  for (const std::string& name : primitives) longest = std::max(longest, name.size());
  m.primitive.assign(longest, 'x');
  std::vector<std::uint8_t> buffer(static_cast<std::size_t>(m.getEncodedSize()));
  m.primitive.clear();
  m.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
  return buffer.size();
}

// The fields both setpoint types carry, from a Setpoint or a PoseSetpoint (allocation-free:
// the name fits the capacity reserved above).
template <class Message, class Point>
void fill_setpoint_header(Message& m, const Point& setpoint, const SetpointInfo& info,
                          const std::vector<std::string>& primitives) noexcept {
  m.utime = info.utime;
  m.tick = info.tick;
  m.state = static_cast<std::int8_t>(setpoint.state);
  const std::string& name = primitives[static_cast<std::size_t>(info.primitive)];
  m.primitive.assign(name.data(), name.size());
  m.sequence = info.sequence;
  m.phase = setpoint.phase;
  m.arc_length = setpoint.arc_length;
  m.arc_speed = setpoint.arc_speed;
  m.speed_scale = setpoint.speed_scale;
}

}  // namespace aldmp::detail
