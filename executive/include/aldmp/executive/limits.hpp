#pragma once
// Per-DOF joint (or Cartesian) limits of the executive, and the speed-scale cap that keeps the
// setpoints inside them by slowing the motion along its path instead of clipping it.
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aldmp/envelope.hpp"
#include "aldmp/stepper.hpp"

namespace aldmp {

// Each vector is empty (no limit of that kind) or has one value per degree of freedom.
struct Limits {
  Eigen::VectorXd position_min;  // [m or rad]
  Eigen::VectorXd position_max;
  Eigen::VectorXd velocity;      // |ydot| <= velocity [/s], > 0
  Eigen::VectorXd acceleration;  // |yddot| <= acceleration [/s^2], > 0
  Eigen::VectorXd jerk;          // |dyddot/dt| <= jerk [/s^3], > 0 (kept by the supervisor)
  // Fraction of the velocity and acceleration limits the cap aims at: the cap is computed from
  // the last setpoint and applies one tick later, so it needs a little room.
  double margin = 0.98;
  // SPEED commands above this are refused (a speed override, not a way past the limits).
  double max_speed_scale = 2.0;
  // Where limits are not configured they are derived from the loaded primitives (see
  // derive_missing_limits): this factor times their peaks at max_speed_scale.
  double derived_factor = 1.5;
  // Where each kind came from, for the status ("configured", "derived: ...").
  std::string position_source = "none";
  std::string velocity_source = "none";
  std::string acceleration_source = "none";
  std::string jerk_source = "none";

  bool has_position() const { return position_min.size() != 0; }
  bool has_dynamics() const { return velocity.size() != 0 || acceleration.size() != 0; }
};

// Throws aldmp::Error naming `where` and the field unless every vector is empty or has `dofs`
// finite values, min < max, velocity and acceleration > 0 and margin in (0, 1].
void validate(const Limits& limits, int dofs, const std::string& where);

// Fills the kinds of limits that are not configured from the primitives' envelopes
// (aldmp::motion_envelope):
//   velocity_j     = f k_max   max_p peak|v_pj|      (at least 0.1 of the largest over j)
//   acceleration_j = f k_max^2 max_p peak|a_pj|      (at least 0.1 of the largest over j)
//   jerk_j         = f k_max^3 max_p peak|j_pj|      (at least 0.1 of the largest over j)
//   position       = the union of the envelopes' ranges widened by (f - 1) x its extent on
//                    each side (extent at least 0.1 of the largest extent over j), and
//                    widened further to hold `must_hold` (the initial position) if given,
// with f = derived_factor and k_max = max_speed_scale, and records the sources. A motion at
// the highest speed scale then stays inside with the margin f; a goal far outside the
// demonstrated workspace is refused.
void derive_missing_limits(Limits& limits, const std::vector<MotionEnvelope>& envelopes,
                           const Eigen::VectorXd& must_hold = {});

// The first index j with values[j] outside [position_min_j, position_max_j], or -1 (also
// when there are no position limits).
int position_violation(const Limits& limits, const double* values) noexcept;

// The cap on the speed scale k for the next period, from the last setpoint, that keeps the
// motion inside the velocity and acceleration limits by slowing it along its path. Along a
// fixed path the velocity scales with k and the path-following acceleration with k^2,
// a = k^2 a_1 + (k'/k) v, so with the setpoint's k, k' (speed_scale_rate), v and a:
//   cap = min_j( k margin v_max_j / |v_j| , k sqrt(margin a_max_j / |a_j - (k'/k) v_j|) ).
// The k' part is left out because a speed ramp's own acceleration is bounded by the Stepper
// (its acceleration_bound), and counting it would hold a start ramp back far from every
// limit. The cap also rises no faster than the acceleration left over allows (a rising k adds
// k' v / k): k_next <= k + lead (margin a_max_j - |a_j|) k / |v_j|, lead = one period (with the
// robot in the loop: one shortest speed ramp, which the Stepper takes to reach a raised cap;
// a lead of one period then makes the motion creep back to speed after phase stopping). (This holds
// a start ramp back a little: with the limits derived from curve2d the motion lags its unlimited
// rollout by up to 0.02 in position during the first 0.4 s, docs/daemon.md.) The Stepper follows a
// rising cap with a C1 re-plan of k and applies a lower one at once (docs/design.md). Returns
// `previous` when the setpoint carries no information (k = 0 or at rest), Inf when nothing binds.
double speed_cap(const Limits& limits, const Setpoint& setpoint, double lead,
                 double previous) noexcept;

}  // namespace aldmp
