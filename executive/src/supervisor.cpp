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
    case SupervisorFault::kStopOverrun: return "a stop along the path running past its stop time";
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

double limit_or_inf(double value) noexcept {
  // NOLINTNEXTLINE(bugprone-narrowing-conversions): clang-tidy 14 takes kInf for a narrowing
  return value > 0.0 && std::isfinite(value) ? value : kInf;
}

double norm(const double* x, int size) noexcept {
  double sum = 0.0;
  for (int i = 0; i < size; ++i) sum += x[i] * x[i];
  return std::sqrt(sum);
}

// |x - y|
double distance(const double* x, const double* y, int size) noexcept {
  double sum = 0.0;
  for (int i = 0; i < size; ++i) sum += (x[i] - y[i]) * (x[i] - y[i]);
  return std::sqrt(sum);
}

}  // namespace

int Supervisor::add_group(int size, double velocity_limit, double acceleration_limit,
                          double jerk_limit, bool positional) noexcept {
  if (groups_ >= kMaxGroups || components_ + size > kMaxComponents || size < 1) return -1;
  Group& g = group_[static_cast<std::size_t>(groups_++)];
  g.first = components_;
  g.size = size;
  g.velocity = limit_or_inf(velocity_limit);
  g.acceleration = limit_or_inf(acceleration_limit);
  g.jerk = limit_or_inf(jerk_limit);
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
  stop_time_ = 0.0;
}

double Supervisor::continuity(const Group& g) const noexcept {
  return std::min(kContinuityTicks * g.acceleration * dt_ * dt_, 0.25 * g.velocity * dt_);
}

SupervisorFault Supervisor::check(const double* p, const double* v,
                                  const double* a) const noexcept {
  for (int i = 0; i < components_; ++i) {
    if (!std::isfinite(p[i]) || !std::isfinite(v[i]) || !std::isfinite(a[i]))
      return SupervisorFault::kNonFinite;
  }
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    const double* vg = v + g.first;
    const double speed = norm(vg, g.size);
    if (speed > g.velocity * kSlack + kFloor) return SupervisorFault::kVelocityLimit;
    const double magnitude = norm(a + g.first, g.size);
    if (magnitude > g.acceleration * kAccelerationTolerance)
      return SupervisorFault::kAccelerationLimit;
    // The brake's first ramp of an accelerating component adds alpha^2 / (2 j) to its speed.
    if (std::isfinite(g.jerk)) {
      double raised = 0.0;
      for (int i = g.first; i < g.first + g.size; ++i) {
        // (an excess up to the tolerance is bounded before the second check)
        const double rising = std::clamp(a[i] * (v[i] < 0.0 ? -1.0 : 1.0), 0.0, g.acceleration);
        const double r = std::abs(v[i]) + rising * rising / (2.0 * component_jerk(g));
        raised += r * r;
      }
      if (std::sqrt(raised) > g.velocity * kSlack + kFloor) return SupervisorFault::kVelocityLimit;
    }
    double change = 0.0;
    for (int i = 0; i < g.size; ++i) {
      const double d = vg[i] - velocity_[static_cast<std::size_t>(g.first + i)];
      change += d * d;
    }
    if (std::sqrt(change) > g.acceleration * dt_ * kAccelerationTolerance)
      return SupervisorFault::kAccelerationLimit;
    if (!g.positional) continue;
    for (int i = g.first; i < g.first + g.size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (std::abs(p[i] - position_[k]) > g.velocity * dt_ * kSlack + kFloor)
        return SupervisorFault::kJump;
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
      const double alpha = std::min(a[i] * (v[i] < 0.0 ? -1.0 : 1.0), g.acceleration);
      const double brake = brake_distance(g, std::abs(v[i]), alpha);
      if (std::isfinite(room) && v[i] != 0.0 && brake > room + kFloor)
        return SupervisorFault::kPositionLimit;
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
  stop_time_ = brake_time_now();
}

double Supervisor::component_acceleration(const Group& g) const noexcept {
  return g.acceleration / std::sqrt(static_cast<double>(g.size));
}

double Supervisor::component_jerk(const Group& g) const noexcept {
  return g.jerk / std::sqrt(static_cast<double>(g.size));
}

bool Supervisor::brake_acceleration(const Group& g, double v, double a,
                                    double& next) const noexcept {
  const double limit = component_acceleration(g);
  const double jerk = component_jerk(g);
  const double step = jerk * dt_;
  next = 0.0;
  if (!std::isfinite(step)) {  // no jerk limit: a step to -a_max against the velocity
    const double against = v > 0.0 || (v == 0.0 && a > 0.0) ? -1.0 : 1.0;
    next = against * limit;
    return (v + 0.5 * (a + next) * dt_) * against >= 0.0;
  }
  // A state within one tick's ramp of rest: rest now (an acceleration change of at most j dt).
  if (std::abs(a) <= step && std::abs(v) <= 0.5 * step * dt_) return true;
  // Where the velocity ends if the acceleration returns to 0 at the jerk limit from here.
  const double end = v + a * std::abs(a) / (2.0 * jerk);
  if (std::abs(end) <= 1e-9 * (std::abs(v) + std::abs(a) * dt_) && v * a < 0.0) {
    // On that curve: back to 0 at the jerk that ends at rest with the velocity (a linear
    // acceleration from v = a^2 / (2 j) keeps v = a^2 / (2 j) under the trapezoid exactly).
    next = a + (v > 0.0 ? 1.0 : -1.0) * (a * a / (2.0 * std::abs(v))) * dt_;
    if (next * a <= 0.0) {
      next = 0.0;
      return true;
    }
    return false;
  }
  // Towards -a_max (in the direction that brings `end` to 0) while the curve is not reached.
  const double sign = end > 0.0 ? 1.0 : -1.0;
  const double velocity = sign * v, acceleration = sign * a;
  // (a component may decelerate harder than a_max / sqrt(n) when the brake begins)
  const double harder = acceleration > -limit ? std::max(-limit, acceleration - step)
                                              : std::min(-limit, acceleration + step);
  const double reached = velocity + 0.5 * (acceleration + harder) * dt_;
  if (reached + harder * std::abs(harder) / (2.0 * jerk) > 0.0) {
    next = sign * harder;
    return false;
  }
  // This tick reaches the curve: the acceleration that lands on it (v1 = a1^2 / (2 j), a1 < 0),
  // within one tick's change at the jerk limit of today's.
  const double rest = std::max(0.0, velocity + 0.5 * acceleration * dt_);
  const double on = jerk * (0.5 * dt_ - std::sqrt(0.25 * dt_ * dt_ + 2.0 * rest / jerk));
  next = sign * std::clamp(on, std::min(harder, acceleration - step), acceleration + step);
  return false;
}

double Supervisor::brake_time(const Group& g, double speed, double acceleration) const noexcept {
  const double limit = component_acceleration(g);
  if (!std::isfinite(limit)) return dt_;
  const double jerk = component_jerk(g);
  if (!std::isfinite(jerk)) return speed / limit + dt_;
  // The acceleration back to 0, the speed that adds, then a stop from zero acceleration; each
  // of the three phases ends on a tick.
  const double rising = std::abs(acceleration);
  const double peak = speed + rising * rising / (2.0 * jerk);
  return rising / jerk + peak / limit + limit / jerk + 3.0 * dt_;
}

double Supervisor::brake_distance(const Group& g, double speed, double alpha) const noexcept {
  const double limit = component_acceleration(g);
  if (!std::isfinite(limit)) return 0.5 * speed * dt_;  // to rest within one tick
  const double discrete = limit * dt_ * dt_ / 8.0;
  const double jerk = component_jerk(g);
  if (!std::isfinite(jerk)) return speed * speed / (2.0 * limit) + discrete;
  // Accelerating on (alpha > 0) first ramps alpha to 0, adding alpha^2 / (2 j) to the speed; a
  // decelerating state stops sooner than one at zero acceleration.
  const double rising = std::max(alpha, 0.0);
  const double peak = speed + rising * rising / (2.0 * jerk);
  // From zero acceleration at speed `peak`: trapezoidal (reaches -a_max) or triangular.
  const double stop = peak >= limit * limit / jerk ? 0.5 * peak * (peak / limit + limit / jerk)
                                                   : peak * std::sqrt(peak / jerk);
  return peak * rising / jerk + stop + discrete;
}

void Supervisor::brake_step(double* p, double* v, double* a) noexcept {
  std::array<bool, kMaxComponents> rest{};
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    for (int i = g.first; i < g.first + g.size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      a[i] = 0.0;
      rest[k] = !std::isfinite(g.acceleration) ||
                brake_acceleration(g, velocity_[k], acceleration_[k], a[i]);
      if (!std::isfinite(g.acceleration))
        a[i] = -velocity_[k] / dt_;  // no limit: to rest in one tick
    }
    if (g.size > 1 && std::isfinite(g.acceleration)) limit_growth(g, a);
    for (int i = g.first; i < g.first + g.size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      const double v1 = rest[k] ? 0.0 : velocity_[k] + 0.5 * (acceleration_[k] + a[i]) * dt_;
      v[i] = v1;
      p[i] = g.positional
                 ? std::clamp(position_[k] + 0.5 * (velocity_[k] + v1) * dt_, low_[k], high_[k])
                 : position_[k];
    }
  }
}

void Supervisor::limit_growth(const Group& g, double* a) const noexcept {
  // Components whose braking acceleration grows towards a_max / sqrt(n) while another still
  // decays from above it could take the norm past a_max: those grow only as far as the norm
  // allows (they brake a little later; the others keep their profiles).
  double fixed = 0.0, cross = 0.0, growth = 0.0;
  for (int i = g.first; i < g.first + g.size; ++i) {
    const double a0 = acceleration_[static_cast<std::size_t>(i)];
    const bool growing = std::abs(a[i]) > std::abs(a0);
    const double base = growing ? a0 : a[i];
    const double change = growing ? a[i] - a0 : 0.0;
    fixed += base * base;
    cross += base * change;
    growth += change * change;
  }
  const double limit = g.acceleration * g.acceleration;
  if (!(growth > 0.0) || fixed + 2.0 * cross + growth <= limit) return;
  // |base + t change|^2 = a_max^2 for t in [0, 1] (base alone is within the norm: it holds
  // last tick's values or smaller ones).
  const double t = std::clamp(
      (-cross + std::sqrt(std::max(0.0, cross * cross - growth * (fixed - limit)))) / growth, 0.0,
      1.0);
  for (int i = g.first; i < g.first + g.size; ++i) {
    const double a0 = acceleration_[static_cast<std::size_t>(i)];
    if (std::abs(a[i]) > std::abs(a0)) a[i] = a0 + t * (a[i] - a0);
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
    stop_time_ = 0.0;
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
    // The acceleration changes by at most j_max dt, whatever the generator's step (a standard
    // DMP started from rest steps it, Eq. 1 at t = 0): it stays within a_max (it moves towards
    // a value within it from one within it), and the velocity and the position stay the
    // generator's, which the checks above bound.
    const double jerk = distance(a + g.first, acceleration_.data() + g.first, g.size);
    const double allowed = g.jerk * dt_;
    if (jerk > allowed * kSlack + kFloor) {
      for (int i = g.first; i < g.first + g.size; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        a[i] = acceleration_[k] + (a[i] - acceleration_[k]) * allowed / jerk;
      }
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

double Supervisor::brake_time_now() const noexcept {
  double time = 0.0;
  for (int gi = 0; gi < groups_; ++gi) {
    const Group& g = group_[static_cast<std::size_t>(gi)];
    for (int i = g.first; i < g.first + g.size; ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      if (velocity_[k] != 0.0 || acceleration_[k] != 0.0) {
        time = std::max(time, brake_time(g, std::abs(velocity_[k]), acceleration_[k]));
      }
    }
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
    const std::size_t k = static_cast<std::size_t>(component);
    const double alpha = acceleration_[k] * (velocity_[k] < 0.0 ? -1.0 : 1.0);
    return brake_distance(g, std::abs(velocity_[k]), alpha);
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
