#pragma once
// What the joint and pose setpoint publishers share (executive_node.cpp, pose_node.cpp): the
// buffer preallocated for the longest primitive name, the header fields filled in the tick,
// and the encode into that buffer and publish (no typed publish: it allocates).
#include <lcm/lcm.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "aldmp/executive/executive.hpp"

namespace aldmp::detail {

// Sizes `buffer` for `m` with the longest of `primitives` as its name, keeps that capacity in
// m.primitive, and encodes once (the type's static hash is initialized here, not in the tick).
template <class Message>
void preallocate_setpoint(Message& m, std::vector<std::uint8_t>& buffer, const std::vector<std::string>& primitives) {
  std::size_t longest = 0;
  for (const std::string& name : primitives) longest = std::max(longest, name.size());
  m.primitive.assign(longest, 'x');
  buffer.resize(static_cast<std::size_t>(m.getEncodedSize()));
  m.primitive.clear();
  m.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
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

// Encodes `m` into `buffer` and publishes it on `channel`; a failure is counted, never thrown.
template <class Message>
void publish_encoded(lcm_t* lcm, const std::string& channel, const Message& m, std::vector<std::uint8_t>& buffer,
                     std::atomic<std::int64_t>& failures) noexcept {
  const int size = m.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
  if (size < 0 || lcm_publish(lcm, channel.c_str(), buffer.data(), static_cast<unsigned>(size)) != 0) {
    failures.store(failures.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
}

}  // namespace aldmp::detail
