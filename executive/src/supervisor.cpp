#include "aldmp/executive/supervisor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace aldmp {

const char* to_string(SupervisorFault fault) noexcept {
  switch (fault) {
    case SupervisorFault::kNone: return "";
    case SupervisorFault::kNonFinite: return "a non-finite setpoint";
    case SupervisorFault::kPositionLimit: return "a position limit ahead";
    case SupervisorFault::kVelocityLimit: return "the velocity limit";
    case SupervisorFault::kAccelerationLimit: return "the acceleration limit";
    case SupervisorFault::kJump: return "a position jump";
    case SupervisorFault::kStepFailure: return "an integrator failure";
    case SupervisorFault::kTrackingStop: return "the tracking error";
    case SupervisorFault::kRobotOutliers: return "outliers in the robot state";
    case SupervisorFault::kRobotStale: return "a stale robot state";
    case SupervisorFault::kBrakeRequested: return "a brake request (shutdown)";
  }
  return "unknown";
}

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Relative slack on every bound (round-off of the generators), and an absolute floor.
constexpr double kSlack = 1.0 + 1e-9;
constexpr double kFloor = 1e-12;
// An acceleration, or a velocity change per tick, up to this factor above its limit is
// bounded to the limit (a transition's excess over a tick or a few: a restart's entry, a
// cap's step), the position following the bounded velocity; a generator that then moves
// further from the published position than the continuity bound is a fault (check()), and so
// is anything beyond this factor.
constexpr double kAccelerationTolerance = 2.0;
// How far the position may move from what the velocities say, in a_max dt^2: a generator
// followed through a bounded excess leads the published position by 0.5 (excess) dt^2 a tick
// (at most 0.25 v_max dt: a step in position is never taken for motion).
constexpr double kContinuityTicks = 10.0;

double limit_or_inf(double value) noexcept { return value > 0.0 && std::isfinite(value) ? value : kInf; }

double norm(const double* x, int size) noexcept {
  double sum = 0.0;
  for (int i = 0; i < size; ++i) sum += x[i] * x[i];
  return std::sqrt(sum);
}
}  // namespace

int Supervisor::add_group(int size, double velocity_limit, double acceleration_limit,
                          bool positional) noexcept {
  if (groups_ >= kMaxGroups || components_ + size > kMaxComponents || size < 1) return -1;
  Group& g = group_[static_cast<std::size_t>(groups_++)];
  g.first = components_;
  g.size = size;
  g.velocity = limit_or_inf(velocity_limit);
  g.acceleration = limit_or_inf(acceleration_limit);
  g.positional = positional;
  for (int i = components_; i < components_ + size; ++i) {
    low_[static_cast<std::size_t>(i)] = -kInf;
    high_[static_cast<std::size_t>(i)] = kInf;
  }
  components_ += size;
  return g.first;
}

void Supervisor::set_position_limits(int component, double low, double high) noexcept {
  if (component < 0 || component >= components_) return;
  low_[static_cast<std::size_t>(component)] = low;
  high_[static_cast<std::size_t>(component)] = high;
}

void Supervisor::reset(const double* position) noexcept {
  for (int i = 0; i < components_; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    position_[k] = position[i];
    velocity_[k] = 0.0;
    acceleration_[k] = 0.0;
  }
  fault_ = SupervisorFault::kNone;
  at_rest_ = true;
}

double Supervisor::continuity(const Group& g) const noexcept {
  return std::min(kContinuityTicks * g.acceleration * dt_ * dt_, 0.25 * g.velocity * dt_);
}

SupervisorFault Supervisor::check(const double* p, const double* v, const double* a) const noexcept {
  for (int i = 0; i < components_; ++i) {
    if (!std::isfinite(p[i]) || !std::isfinite(v[i]) || !std::isfinite(a[i])) return SupervisorFault::kNonFinite;
  }
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    const double* vg = v + g.first;
    const double speed = norm(vg, g.size);
    if (speed > g.velocity * kSlack + kFloor) return SupervisorFault::kVelocityLimit;
    const double magnitude = norm(a + g.first, g.size);
    if (magnitude > g.acceleration * kAccelerationTolerance) return SupervisorFault::kAccelerationLimit;
    double change = 0.0;
    for (int i = 0; i < g.size; ++i) {
      const double d = vg[i] - velocity_[static_cast<std::size_t>(g.first + i)];
      change += d * d;
    }
    if (std::sqrt(change) > g.acceleration * dt_ * kAccelerationTolerance) return SupervisorFault::kAccelerationLimit;
    if (!g.positional) continue;
    for (int i = g.first; i < g.first + g.size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (std::abs(p[i] - position_[k]) > g.velocity * dt_ * kSlack + kFloor) return SupervisorFault::kJump;
      // The position moves as the velocities say (the trapezoid; a generator's own error is
      // O(jerk dt^3)): a position step with no velocity is a jump too.
      // Without an acceleration limit there is no scale for it: not checked.
      const double moved = p[i] - position_[k] - 0.5 * (v[i] + velocity_[k]) * dt_;
      if (std::isfinite(g.acceleration) && std::abs(moved) > continuity(g) * kSlack + kFloor) {
        return SupervisorFault::kJump;
      }
      if (!(p[i] >= low_[k] && p[i] <= high_[k])) return SupervisorFault::kPositionLimit;
      // The braking reserve towards the limit the component moves to.
      const double room = v[i] > 0.0 ? high_[k] - p[i] : p[i] - low_[k];
      // Without an acceleration limit the brake stops within one tick (half a tick's travel).
      const double brake = std::isfinite(g.acceleration)
                               ? std::abs(v[i]) * speed / (2.0 * g.acceleration) + g.acceleration * dt_ * dt_ / 8.0
                               : 0.5 * std::abs(v[i]) * dt_;
      if (std::isfinite(room) && v[i] != 0.0 && brake > room + kFloor) return SupervisorFault::kPositionLimit;
    }
  }
  return SupervisorFault::kNone;
}

void Supervisor::publish(const double* p, const double* v, const double* a) noexcept {
  bool rest = true;
  for (int i = 0; i < components_; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    position_[k] = p[i];
    velocity_[k] = v[i];
    acceleration_[k] = a[i];
    rest = rest && v[i] == 0.0;
  }
  at_rest_ = rest;
}

void Supervisor::brake_step(double* p, double* v, double* a) noexcept {
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    const double* v0 = velocity_.data() + g.first;
    const double speed = norm(v0, g.size);
    const double step = g.acceleration * dt_;
    // Along the velocity at the acceleration limit; without one, to rest in one tick.
    const double keep = std::isfinite(step) && speed > step ? 1.0 - step / speed : 0.0;
    for (int i = g.first; i < g.first + g.size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      const double v1 = velocity_[k] * keep;
      if (g.positional) {
        p[i] = std::clamp(position_[k] + 0.5 * (velocity_[k] + v1) * dt_, low_[k], high_[k]);
      } else {
        p[i] = position_[k];
      }
      a[i] = (v1 - velocity_[k]) / dt_;
      v[i] = v1;
    }
  }
}

SupervisorFault Supervisor::admit(double* p, double* v, double* a) noexcept {
  bounded_ = false;
  if (fault_ == SupervisorFault::kNone) {
    SupervisorFault found = check(p, v, a);
    if (found == SupervisorFault::kNone && bound_excess(p, v, a)) found = check(p, v, a);
    if (found == SupervisorFault::kNone) {
      publish(p, v, a);
      return found;
    }
    trip(found);
  }
  if (at_rest_) {  // holding
    for (int i = 0; i < components_; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      p[i] = position_[k];
      v[i] = 0.0;
      a[i] = 0.0;
    }
    acceleration_.fill(0.0);
    return fault_;
  }
  brake_step(p, v, a);
  publish(p, v, a);
  return fault_;
}

bool Supervisor::bound_excess(double* p, double* v, double* a) noexcept {
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    double change = 0.0;
    for (int i = g.first; i < g.first + g.size; ++i) {
      const double d = v[i] - velocity_[static_cast<std::size_t>(i)];
      change += d * d;
    }
    change = std::sqrt(change);
    const double most = g.acceleration * dt_;
    if (change > most * kSlack + kFloor) {
      // The velocity changes by a_max dt, the position moves as it says, the acceleration is
      // the change's (the generator's position is ahead by at most 0.125 a_max dt^2 a tick,
      // which the continuity check bounds).
      for (int i = g.first; i < g.first + g.size; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        const double v1 = velocity_[k] + (v[i] - velocity_[k]) * most / change;
        if (g.positional) p[i] = position_[k] + 0.5 * (velocity_[k] + v1) * dt_;
        a[i] = (v1 - velocity_[k]) / dt_;
        v[i] = v1;
      }
      bounded_ = true;
    }
    const double magnitude = norm(a + g.first, g.size);
    if (magnitude > g.acceleration * kSlack + kFloor) {
      for (int i = g.first; i < g.first + g.size; ++i) a[i] *= g.acceleration / magnitude;
      bounded_ = true;
    }
  }
  return bounded_;
}

void Supervisor::trip(SupervisorFault fault) noexcept {
  if (fault == SupervisorFault::kNone || fault_ != SupervisorFault::kNone) return;
  fault_ = fault;
  last_fault_ = fault;
  ++faults_;
}

void Supervisor::release() noexcept {
  if (fault_ != SupervisorFault::kNone && at_rest_) fault_ = SupervisorFault::kNone;
}

double Supervisor::stop_time() const noexcept {
  double time = 0.0;
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    const double speed = norm(velocity_.data() + g.first, g.size);
    if (speed > 0.0) time = std::max(time, std::isfinite(g.acceleration) ? speed / g.acceleration + dt_ : dt_);
  }
  return time;
}

double Supervisor::group_speed(int group) const noexcept {
  if (group < 0 || group >= groups_) return 0.0;
  const Group& g = group_[static_cast<std::size_t>(group)];
  return norm(velocity_.data() + g.first, g.size);
}

double Supervisor::brake_distance(int component) const noexcept {
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    if (component < g.first || component >= g.first + g.size) continue;
    if (!g.positional) return 0.0;
    const double v = std::abs(velocity_[static_cast<std::size_t>(component)]);
    if (!std::isfinite(g.acceleration)) return 0.5 * v * dt_;
    return v * norm(velocity_.data() + g.first, g.size) / (2.0 * g.acceleration) + g.acceleration * dt_ * dt_ / 8.0;
  }
  return 0.0;
}

bool Supervisor::inside(const double* position) const noexcept {
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    if (!g.positional) continue;
    for (int i = g.first; i < g.first + g.size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (!(position[i] >= low_[k] && position[i] <= high_[k])) return false;
    }
  }
  return true;
}

}  // namespace aldmp
