#pragma once
// What the fuzz targets of Drake's driver statuses (fuzz_iiwa_status.cpp, fuzz_panda_status.cpp)
// check alike: a refusal says why; an accepted array agrees bit for bit with lcm-gen's decoding
// of the same bytes; the fields aldmp uses are finite and bounded.
#include <cmath>
#include <cstring>
#include <vector>

#include "aldmp/executive/drake_driver.hpp"
#include "fuzz_target.hpp"

namespace aldmp::fuzz {

inline void require_reason(const drake_driver::Refusal& why) {
  char text[160];
  require(why.error != drake_driver::DecodeError::kNone, "a refusal without a reason");
  require(drake_driver::describe(why, text, sizeof text) > 0, "a refusal that describes nothing");
}

// Bit for bit (NaN equal to the same NaN).
inline bool same(const std::vector<double>& expected, const drake_driver::JointArray& actual) {
  return expected.size() <= actual.size() &&
         std::memcmp(expected.data(), actual.data(), expected.size() * sizeof(double)) == 0;
}

inline bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

inline bool bounded(const drake_driver::JointArray& values, int count) {
  for (int j = 0; j < count; ++j) {
    if (!(std::abs(values[static_cast<std::size_t>(j)]) <= drake_driver::kMaxDriverValue)) {
      return false;
    }
  }
  return true;
}

// One input: decoded as Status; refused with a reason, or accepted with num_joints within the
// bound, the robot state's stamp 0 exactly when the driver's is not > 0, lcm-gen's decoder
// (Reference, safe once the counts are checked) taking the same bytes, and
// `check(status, reference)` (the per-type fields) holding.
template <class Status, class Reference, class Check>
int fuzz_status(const std::uint8_t* data, std::size_t size, Check check) {
  Status status;
  drake_driver::Refusal why;
  if (!drake_driver::decode(data, size, status, why)) {
    require_reason(why);
    return 0;
  }
  require(status.num_joints >= 1 && status.num_joints <= kMaxCommandDofs,
          "num_joints outside the bound");
  const RobotState state = drake_driver::to_robot_state(status, 0);
  require(state.utime >= 0 && (state.utime == 0) == !status.stamped(),
          "a stamp <= 0 reached the robot state, or a valid one was lost");
  Reference reference;
  require(reference.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size),
          "lcm-gen's decoder disagrees on the size");
  require(reference.utime == status.utime && reference.num_joints == status.num_joints,
          "utime or num_joints differs from lcm-gen's decoding");
  check(status, reference);
  return 0;
}

}  // namespace aldmp::fuzz
