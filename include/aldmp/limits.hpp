#pragma once
// Per-DOF joint (or Cartesian) limits of the executive, and the speed-scale cap that keeps the
// setpoints inside them by slowing the motion along its path instead of clipping it.
#include <limits>
#include <string>

#include <Eigen/Core>

#include "aldmp/stepper.hpp"

namespace aldmp {

// Each vector is empty (no limit of that kind) or has one value per degree of freedom.
struct Limits {
  Eigen::VectorXd position_min;  // [m or rad]
  Eigen::VectorXd position_max;
  Eigen::VectorXd velocity;      // |ydot| <= velocity [/s], > 0
  Eigen::VectorXd acceleration;  // |yddot| <= acceleration [/s^2], > 0
  // Fraction of the velocity and acceleration limits the cap aims at: the cap is computed from
  // the last setpoint and applies one tick later, so it needs a little room.
  double margin = 0.98;

  bool has_position() const { return position_min.size() != 0; }
  bool has_dynamics() const { return velocity.size() != 0 || acceleration.size() != 0; }
};

// Throws aldmp::Error naming `where` and the field unless every vector is empty or has `dofs`
// finite values, min < max, velocity and acceleration > 0 and margin in (0, 1].
void validate(const Limits& limits, int dofs, const std::string& where);

// The first index j with values[j] outside [position_min_j, position_max_j], or -1 (also
// when there are no position limits).
int position_violation(const Limits& limits, const double* values) noexcept;

// The cap on the speed scale k for the next period, from the last setpoint, that keeps the
// motion inside the velocity and acceleration limits by slowing it along its path. Along a
// fixed path the velocity scales with k and the path-following acceleration with k^2, so with
// the setpoint's k, velocity v and acceleration a:
//   cap = min_j( k margin v_max_j / |v_j| , k sqrt(margin a_max_j / |a_j|) ),
// and the cap rises no faster than the acceleration left over allows,
//   k_next <= k + dt (margin a_max_j - |a_j|) / |v_j / k|,
// so that k stays continuous when a limit stops binding (a rising k adds k' v / k to the
// acceleration). Decelerating ramps of the stepper (pause, stop, a lower speed) are not
// slowed: their k' is set by speed_ramp_time.
// Returns `previous` when the setpoint carries no information (k = 0 or at rest), Inf when
// nothing binds.
double speed_cap(const Limits& limits, const Setpoint& setpoint, double period,
                 double previous) noexcept;

}  // namespace aldmp
