#include "safety_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace aldmp::test {

SeedRange safety_seeds(unsigned fallback, unsigned sanitized) {
#if defined(__SANITIZE_ADDRESS__)
  fallback = sanitized;
#else
  (void)sanitized;
#endif
  SeedRange range;
  if (const char* one = std::getenv("ALDMP_SAFETY_SEED")) {
    range.first = range.last = static_cast<unsigned>(std::atoi(one));
    return range;
  }
  const char* configured = std::getenv("ALDMP_SAFETY_SEEDS");
  range.last = configured != nullptr ? static_cast<unsigned>(std::atoi(configured)) : fallback;
  return range;
}

namespace {
constexpr double kSlack = 1.0 + 1e-9;
}  // namespace

const char* value_violation(const Values& v, const Values& a, const NormLimits& limits) {
  if (!v.allFinite() || !a.allFinite()) return "non-finite";
  if (v.norm() > limits.velocity * kSlack) return "|v| above the limit";
  if (a.norm() > limits.acceleration * kSlack) return "|a| above the limit";
  return nullptr;
}

const char* step_violation(const Values& moved, const Values& v0, const Values& a0, const Values& v1,
                           const Values& a1, const NormLimits& limits, double dt, double agreement) {
  if (!moved.allFinite()) return "non-finite";
  if (moved.norm() > limits.velocity * dt * kSlack) return "position step";
  if ((v1 - v0).norm() > limits.acceleration * dt * kSlack) return "velocity step";
  if ((a1 - a0).norm() > limits.jerk * dt * kSlack + 1e-9) return "|jerk| above the limit";
  const double continuity = std::min(10.0 * limits.acceleration * dt * dt, 0.25 * limits.velocity * dt);
  for (Eigen::Index i = 0; i < moved.size(); ++i) {
    const double off = moved[i] - 0.5 * dt * (v0[i] + v1[i]);
    if (std::abs(off) > continuity * kSlack + 1e-12) return "position and velocity disagree";
    const double sped = v1[i] - v0[i] - 0.5 * dt * (a0[i] + a1[i]);
    if (std::abs(sped) > agreement * limits.acceleration * dt * kSlack + 1e-12) return "velocity and acceleration disagree";
  }
  return nullptr;
}

std::string after_stop(const Trace& trace, std::size_t stopped_at, std::size_t deadline) {
  const std::string after = " after the STOP at setpoint " + std::to_string(stopped_at);
  for (std::size_t i = stopped_at; i < trace.size; ++i) {
    const MotionState s = trace.state(i);
    if (s == MotionState::kRunning || s == MotionState::kSettling || s == MotionState::kApproaching) {
      return std::string(to_string(s)) + " at setpoint " + std::to_string(i) + after;
    }
  }
  std::size_t rest = stopped_at;
  while (rest < trace.size && !trace.at_rest(rest)) ++rest;
  if (rest > deadline) {
    return "not at rest by setpoint " + std::to_string(deadline) +
           (rest < trace.size ? " (at rest at " + std::to_string(rest) + ")" : std::string(" (still moving)")) + after;
  }
  for (std::size_t i = rest; i < trace.size; ++i) {
    if (!trace.same(i, rest)) return "moves at setpoint " + std::to_string(i) + after;
  }
  return "";
}

}  // namespace aldmp::test
