#pragma once
// What a primitive's own motion spans, and refusing primitives whose motion is absurd (issue 9,
// item 3): a file can hold finite weights of 1e308 that the field checks of Primitive accept
// and that a started motion turns into setpoints of 3e302. Non-real-time; run once at load.
#include <string>

#include <Eigen/Core>

#include "aldmp/plausibility.hpp"
#include "aldmp/primitive.hpp"

namespace aldmp {

// Per-DOF extremes of the primitive's rollout from its start to its goal at speed scale 1
// (aldmp::rollout, the Stepper the daemon runs, with a period of T / kEnvelopeStepsPerDuration
// or shorter for a stiffer primitive).
struct MotionEnvelope {
  Eigen::VectorXd position_min, position_max;  // [m or rad]
  Eigen::VectorXd velocity_peak;               // max |ydot| [/s]
  Eigen::VectorXd acceleration_peak;           // max |yddot| [/s^2]
  Eigen::VectorXd jerk_peak;                   // max |dyddot/dt| between samples [/s^3]
  double duration = 0.0;  // [s] until the path was completed (or the rollout's end)
};

// Rollout resolution and length: steps per primitive duration T, and the rollout covers
// kEnvelopeDurations T (a completed AL-DMP stops earlier, once settled at its goal).
inline constexpr int kEnvelopeStepsPerDuration = 400;
inline constexpr double kEnvelopeDurations = 2.5;
// A stiffer primitive (large gains or a fast speed profile) needs a shorter period; more steps
// than this are refused (such a motion is far beyond the velocity bound or a 1 kHz loop).
inline constexpr int kMaxEnvelopeSteps = 50000;
// Phases at which the AL-DMP's speed profile is sampled for its peak (before the rollout).
inline constexpr int kEnvelopeSpeedSamples = 400;

// The bounds of check_plausible are in plausibility.hpp (shared with the fit).

// Per-DOF reference length L_j of a primitive, the scale its bounds are relative to:
//   AL-DMP: L / sqrt(m_j), the most DOF j can travel along a path of length L in the metric m;
//   DMP (no stored length): |g_j - y0_j| + max_i |w_ji| s_j / (alpha_z beta_z), s_j = 1 or
//   |g_j - y0_j| (goal-offset scaling): the chord plus the offset from g that the largest
//   forcing term holds against the spring of Eq. (1);
// at least kMinReferenceLength.
Eigen::VectorXd reference_lengths(const Primitive& primitive);

// Rolls the primitive out and takes the per-DOF extremes. Throws aldmp::Error (naming the
// primitive) for a duration outside [kMinDuration, kMaxDuration], an AL-DMP speed profile
// above kVelocityFactor L / T, more than kMaxEnvelopeSteps steps, a failed step or a
// non-finite value.
MotionEnvelope motion_envelope(const Primitive& primitive);

// Throws aldmp::Error "<where>: primitive '<name>': <what> ..." (or "<where>: motion envelope
// of '<name>': ..." for the errors of motion_envelope) with the offending value unless the
// start and goal and every position of the rollout are within kMaxPositionMagnitude, the
// rollout succeeds and stays finite, keeps every position inside the box of start and goal
// widened by kBoxFactor L_j per DOF, and keeps peak |v_j| <= kVelocityFactor L_j / T and
// peak |a_j| <= kAccelerationFactor L_j / T^2.
void check_plausible(const Primitive& primitive, const std::string& where);
// The same checks on an envelope computed before (from motion_envelope(primitive)).
void check_plausible(const Primitive& primitive, const MotionEnvelope& envelope,
                     const std::string& where);

}  // namespace aldmp
