#include "safety_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "aldmp/quaternion.hpp"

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

const char* step_violation(const Values& moved, const Values& v0, const Values& a0,
                           const Values& v1, const Values& a1, const NormLimits& limits, double dt,
                           double agreement) {
  if (!moved.allFinite()) return "non-finite";
  if (moved.norm() > limits.velocity * dt * kSlack) return "position step";
  if ((v1 - v0).norm() > limits.acceleration * dt * kSlack) return "velocity step";
  if ((a1 - a0).norm() > limits.jerk * dt * kSlack + 1e-9) return "|jerk| above the limit";
  const double continuity =
      std::min(10.0 * limits.acceleration * dt * dt, 0.25 * limits.velocity * dt);
  for (Eigen::Index i = 0; i < moved.size(); ++i) {
    const double off = moved[i] - 0.5 * dt * (v0[i] + v1[i]);
    if (std::abs(off) > continuity * kSlack + 1e-12) return "position and velocity disagree";
    const double sped = v1[i] - v0[i] - 0.5 * dt * (a0[i] + a1[i]);
    if (std::abs(sped) > agreement * limits.acceleration * dt * kSlack + 1e-12)
      return "velocity and acceleration disagree";
  }
  return nullptr;
}

std::string after_stop(const Trace& trace, std::size_t stopped_at, std::size_t deadline) {
  const std::string after = " after the STOP at setpoint " + std::to_string(stopped_at);
  for (std::size_t i = stopped_at; i < trace.size; ++i) {
    const MotionState s = trace.state(i);
    if (s == MotionState::kRunning || s == MotionState::kSettling ||
        s == MotionState::kApproaching) {
      return std::string(to_string(s)) + " at setpoint " + std::to_string(i) + after;
    }
  }
  std::size_t rest = stopped_at;
  while (rest < trace.size && !trace.at_rest(rest)) ++rest;
  if (rest > deadline) {
    return "not at rest by setpoint " + std::to_string(deadline) +
           (rest < trace.size ? " (at rest at " + std::to_string(rest) + ")"
                              : std::string(" (still moving)")) +
           after;
  }
  for (std::size_t i = rest; i < trace.size; ++i) {
    if (!trace.same(i, rest)) return "moves at setpoint " + std::to_string(i) + after;
  }
  return "";
}

namespace {

std::string values(const Values& v) {
  std::string out = "(";
  char number[32];
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    std::snprintf(number, sizeof number, "%s%.9g", i ? ", " : "", v[i]);
    out += number;
  }
  return out + ")";
}

// The parts of group `g` of a point: joint, DOF g; pose, 0 linear, 1 angular.
struct Group {
  Eigen::VectorXd v, a;
};
Group group(const StreamLimits& limits, const StreamPoint& p, std::size_t g) {
  if (!limits.pose) {
    const auto j = static_cast<Eigen::Index>(g);
    return {p.velocity.segment(j, 1), p.acceleration.segment(j, 1)};
  }
  if (g == 0) return {p.velocity, p.acceleration};
  return {p.angular_velocity, p.angular_acceleration};
}
// What group g moved from `q` to `p`: the position's change, or the rotation vector.
Eigen::VectorXd moved(const StreamLimits& limits, const StreamPoint& q, const StreamPoint& p,
                      std::size_t g) {
  if (!limits.pose) {
    const auto j = static_cast<Eigen::Index>(g);
    return p.position.segment(j, 1) - q.position.segment(j, 1);
  }
  if (g == 0) return p.position - q.position;
  return orientation_error(p.orientation, q.orientation);
}
std::string name(const StreamLimits& limits, std::size_t g) {
  if (limits.pose) return g == 0 ? "linear" : "angular";
  return "dof " + std::to_string(g);
}

}  // namespace

std::string describe(const StreamPoint& p) {
  std::string out = "tick " + std::to_string(p.tick) + " " + to_string(p.state) + " p " +
                    values(p.position) + " v " + values(p.velocity) + " a " +
                    values(p.acceleration);
  if (p.orientation.coeffs() != Eigen::Quaterniond::Identity().coeffs() ||
      !p.angular_velocity.isZero(0.0)) {
    const Eigen::Vector4d q(p.orientation.w(), p.orientation.x(), p.orientation.y(),
                            p.orientation.z());
    out += " q " + values(q) + " w " + values(p.angular_velocity) + " alpha " +
           values(p.angular_acceleration);
  }
  return out;
}

void stream_ratios(const StreamLimits& limits, const StreamPoint& point, double& velocity,
                   double& acceleration) {
  velocity = acceleration = 0.0;
  for (std::size_t g = 0; g < limits.groups.size(); ++g) {
    const Group x = group(limits, point, g);
    velocity = std::max(velocity, x.v.norm() / limits.groups[g].velocity);
    acceleration = std::max(acceleration, x.a.norm() / limits.groups[g].acceleration);
  }
}

std::string stream_violation(const StreamLimits& limits, const StreamPoint* previous,
                             const StreamPoint& point) {
  const auto fail = [&](const std::string& what) {
    std::string out = what + " at " + describe(point);
    if (previous != nullptr) out += "; the setpoint before: " + describe(*previous);
    return out;
  };
  if (!point.position.allFinite() || !point.velocity.allFinite() ||
      !point.acceleration.allFinite() || !point.orientation.coeffs().allFinite() ||
      !point.angular_velocity.allFinite() || !point.angular_acceleration.allFinite()) {
    return fail("non-finite");
  }
  for (Eigen::Index j = 0; j < point.position.size(); ++j) {
    if (!(point.position[j] >= limits.position_min[j] &&
          point.position[j] <= limits.position_max[j])) {
      return fail("outside the position limits: component " + std::to_string(j) + " not in [" +
                  std::to_string(limits.position_min[j]) + ", " +
                  std::to_string(limits.position_max[j]) + "]");
    }
  }
  if (limits.pose && std::abs(point.orientation.norm() - 1.0) > 1e-9)
    return fail("not a unit quaternion");
  for (std::size_t g = 0; g < limits.groups.size(); ++g) {
    const NormLimits& l = limits.groups[g];
    const Group x = group(limits, point, g);
    if (const char* found = value_violation(x.v, x.a, l)) {
      return fail(std::string(found) + " (" + name(limits, g) + ": |v| " +
                  std::to_string(x.v.norm()) + " of " + std::to_string(l.velocity) + ", |a| " +
                  std::to_string(x.a.norm()) + " of " + std::to_string(l.acceleration) + ")");
    }
  }
  if (previous == nullptr) return "";
  const StreamPoint& q = *previous;
  if (point.tick <= q.tick) return fail("ticks not increasing");
  if (limits.pose && point.orientation.dot(q.orientation) < 0.0)
    return fail("a quaternion sign flip");
  const std::int64_t k = point.tick - q.tick;
  for (std::size_t g = 0; g < limits.groups.size(); ++g) {
    const NormLimits& l = limits.groups[g];
    const Group x0 = group(limits, q, g), x1 = group(limits, point, g);
    const Eigen::VectorXd step = moved(limits, q, point, g);
    if (k == 1) {
      if (const char* found =
              step_violation(step, x0.v, x0.a, x1.v, x1.a, l, limits.dt, limits.agreement)) {
        return fail(std::string(found) + " (" + name(limits, g) + ", moved " + values(step) +
                    " in one tick of " + std::to_string(limits.dt) + " s)");
      }
      continue;
    }
    const double span = static_cast<double>(k) * limits.dt * (1.0 + 1e-9);
    if (step.norm() > l.velocity * span)
      return fail("position step across " + std::to_string(k) + " ticks (" + name(limits, g) + ")");
    if ((x1.v - x0.v).norm() > l.acceleration * span)
      return fail("velocity step across " + std::to_string(k) + " ticks (" + name(limits, g) + ")");
    if ((x1.a - x0.a).norm() > l.jerk * span + 1e-9)
      return fail("acceleration step across " + std::to_string(k) + " ticks (" + name(limits, g) +
                  ")");
  }
  return "";
}

}  // namespace aldmp::test
