#pragma once
// Joint mode's own transitions (private to executive/src): the approach move to an explicit
// start position, and the goal shaper. Plain values; the tick uses them noexcept.
#include <algorithm>
#include <array>
#include <cmath>

#include "aldmp/executive/command.hpp"

namespace aldmp {

// Cubic ramp of a time scale from (k0, slope0) to (k1, 0): C1, like the stepper's speed ramps.
struct ScaleRamp {
  double t0 = 0.0, duration = 0.0, k0 = 1.0, slope0 = 0.0, k1 = 1.0;
  void at(double t, double& k, double& slope) const noexcept {
    if (duration <= 0.0 || t >= t0 + duration) {
      k = k1;
      slope = 0.0;
      return;
    }
    const double u = std::max(0.0, (t - t0) / duration);
    k = (2 * u * u * u - 3 * u * u + 1) * k0 + (u * u * u - 2 * u * u + u) * duration * slope0 +
        (3 * u * u - 2 * u * u * u) * k1;
    slope = (6 * u * u - 6 * u) * (k0 - k1) / duration + (3 * u * u - 4 * u + 1) * slope0;
    if (k < 0.0) {
      k = 0.0;
      slope = 0.0;
    }
  }
};

// A straight, minimum-jerk move from rest to rest (the approach to an explicit start position)
// whose progress runs at a time scale k that pause, resume and stop ramp like a path's speed.
struct Approach {
  bool active = false;
  bool stopping = false;  // ends where it is once k reaches 0
  bool paused = false;
  double duration = 0.0;  // at k = 1 [s]
  double u = 0.0;         // progress 0 .. 1
  double time = 0.0;      // [s] since the approach began
  double k = 1.0;         // time scale at `time`
  ScaleRamp ramp;
  Command start;  // the start to make at the end (has_start: its position)
  std::array<double, kMaxCommandDofs> from{};

  static double sigma(double u, double& d1, double& d2) noexcept {
    const double u2 = u * u;
    const double u3 = u2 * u;
    d1 = 30 * u2 - 60 * u3 + 30 * u3 * u;
    d2 = 60 * u - 180 * u2 + 120 * u3;
    return 10 * u3 - 15 * u3 * u + 6 * u3 * u2;
  }
  // Time of a minimum-jerk move over `distance` with peak velocity 1.875 d / T <= v and peak
  // acceleration 5.774 d / T^2 <= a.
  static double duration_for(double distance, double v, double a) noexcept {
    return std::max(1.875 * distance / v, std::sqrt(5.7736 * distance / a));
  }
  // A move that only goes somewhere and holds (the recovery after a tracking fault).
  bool recovery() const noexcept { return active && start.primitive < 0; }
};

// Moves the goal toward its target per DOF with bounded velocity and acceleration (a
// time-optimal double integrator with a braking curve), so that a far goal does not become an
// acceleration step through the attractor.
struct GoalShaper {
  bool active = false;
  std::array<double, kMaxCommandDofs> goal{}, rate{}, target{};
  // Returns true while moving.
  bool advance(int dofs, const double* vmax, const double* amax, double dt) noexcept {
    bool moving = false;
    for (int j = 0; j < dofs; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      const double error = target[i] - goal[i];
      const double a = amax[j];
      if (std::abs(error) <= 0.5 * a * dt * dt && std::abs(rate[i]) <= a * dt) {
        goal[i] = target[i];
        rate[i] = 0.0;
        continue;
      }
      moving = true;
      const double brake = std::sqrt(2.0 * a * std::max(0.0, std::abs(error) - 0.5 * a * dt * dt));
      const double wanted = std::copysign(std::min(vmax[j], brake), error);
      const double change = std::clamp(wanted - rate[i], -a * dt, a * dt);
      const double next = rate[i] + change;
      goal[i] += 0.5 * (rate[i] + next) * dt;
      rate[i] = next;
    }
    return moving;
  }
};

}  // namespace aldmp
