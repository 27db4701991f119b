#include "aldmp/envelope.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "aldmp/error.hpp"
#include "aldmp/rollout.hpp"

// Why these bounds (include/aldmp/envelope.hpp has the constants). A fitted primitive
// reproduces its demonstration, which moved between its start and goal along a path of length
// L in about T; what no demonstration does is leave the neighbourhood of its own path or move
// orders of magnitude faster than L / T. Measured on every fit of the bundled data (AL-DMP
// and DMP, N = 30, fit defaults; tests/core/test_envelope.cpp "BundledDataHasWideMargins"
// prints and bounds them) the largest ratios were
//   excursion beyond the start/goal box / L_j:  0.42  (viapoint3d DMP; AL-DMP 0.37, viapoint3d)
//   peak |v_j| T / L_j:                         2.3   (fig1_fast AL-DMP; DMP 2.0, viapoint3d)
//   peak |a_j| T^2 / L_j:                       66    (viapoint3d AL-DMP; DMP 20, arm7)
// (the AL-DMP's peak acceleration is the Stepper's 10 ms start ramp: 41, pause2d, with the
// Stepper being reworked for issue 9), so the factors 10, 100 and 1e4 leave margins of at
// least 24, 44 and 150 on the bundled data while a
// weight of 1e6 (excursions of ~1e3 L) or of 1e308 is refused. kMaxPositionMagnitude is
// independent of the model: no robot setpoint is 1000 km or 1e6 rad away (MKS units), and it
// catches what a relative bound cannot (a stored L of 1e300, or a DMP, whose reference length
// grows with its weights). The duration bounds keep the rollout short (it takes
// kEnvelopeStepsPerDuration steps per T) and refuse motions no 1 kHz loop can follow
// (T < 1 ms) or that last more than a day.
namespace aldmp {

namespace {

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

template <typename Derived>
bool all_finite(const Eigen::DenseBase<Derived>& values) {
  return values.derived().array().isFinite().all();
}

void check_start_and_goal(const Primitive& primitive, const std::string& where) {
  const PrimitiveData& d = primitive.data();
  for (int j = 0; j < primitive.dofs(); ++j) {
    for (const auto& [field, values] : {std::pair{"start", &d.start}, std::pair{"goal", &d.goal}}) {
      if (std::abs((*values)[j]) > kMaxPositionMagnitude) {
        throw Error(where + ": primitive '" + primitive.name() + "': " + field + "[" +
                    std::to_string(j) + "] = " + number((*values)[j]) + " is beyond +-" +
                    number(kMaxPositionMagnitude));
      }
    }
  }
}

}  // namespace

Eigen::VectorXd reference_lengths(const Primitive& primitive) {
  const PrimitiveData& d = primitive.data();
  const int dofs = primitive.dofs();
  Eigen::VectorXd lengths(dofs);
  for (int j = 0; j < dofs; ++j) {
    double length = 0.0;
    if (d.kind == Kind::kAlDmp) {
      length = d.length / std::sqrt(d.metric[j]);
    } else {
      // |phi_i| sums to at most x <= 1 (basis.hpp), so |F_j| <= max_i |w_ji| s_j.
      const double chord = std::abs(d.goal[j] - d.start[j]);
      const double scale = d.scaling == ForcingScaling::kGoalOffset ? chord : 1.0;
      const double forcing = d.weights.row(j).cwiseAbs().maxCoeff() * scale;
      length = chord + forcing / (d.gains.alpha_z * d.gains.beta_z);
    }
    lengths[j] = std::isfinite(length) ? std::max(length, kMinReferenceLength) : length;
  }
  return lengths;
}

namespace {

// The AL-DMP's factor sdot / L (Eq. 35): its largest executed speed over the path and a
// little past it. The bound on it is the velocity bound of check_plausible in arc length
// (|v_j| <= sdot / sqrt(m_j)); checked here, before an integration it would make long.
double arc_rate(const Primitive& primitive, const std::string& what) {
  const double duration = primitive.duration();
  const double end = primitive.end_phase();
  double speed = 0.0;
  for (int k = 0; k <= kEnvelopeSpeedSamples; ++k) {
    const double x = 1.0 + (0.5 * end - 1.0) * k / kEnvelopeSpeedSamples;
    const double value = primitive.executed_speed_at(x);
    if (!std::isfinite(value)) {
      throw Error(what + "the arc-length speed is " + number(value) + " at phase " + number(x));
    }
    speed = std::max(speed, value);
  }
  const double bound = kVelocityFactor * primitive.length() / duration;
  if (speed > bound) {
    throw Error(what + "peak arc-length speed " + number(speed) + " is above " +
                number(kVelocityFactor) + " L / T = " + number(bound) +
                " (L = " + number(primitive.length()) + ", T = " + number(duration) + " s)");
  }
  return speed / primitive.length();
}

// The rollout's settings: a period within RK4's stability for `rate`, an AL-DMP stopped once
// converged.
RolloutOptions envelope_rollout(const Primitive& primitive, double rate, const std::string& what) {
  const double duration = primitive.duration();
  const Gains& gains = primitive.gains();
  const double stiffness =
      rate * std::max({gains.alpha_z, std::sqrt(gains.alpha_z * gains.beta_z), gains.alpha_x});
  RolloutOptions options;
  // At most T / kEnvelopeStepsPerDuration, and small enough that stiffness x period <= 0.5:
  // well inside RK4's stability limit (2.8) and accurate to ~1e-3 per step.
  options.stepper.period = std::min(duration / kEnvelopeStepsPerDuration, 0.5 / stiffness);
  options.max_time = kEnvelopeDurations * duration + options.stepper.start_ramp_time;
  const double steps = *options.max_time / options.stepper.period;
  if (!(steps <= kMaxEnvelopeSteps)) {
    throw Error(what + "too stiff to integrate: gains alpha_z = " + number(gains.alpha_z) +
                ", beta_z = " + number(gains.beta_z) + ", alpha_x = " + number(gains.alpha_x) +
                " at a rate of " + number(rate) + " /s need " + number(steps) +
                " steps of at most " + number(0.5 / stiffness) + " s, more than " +
                std::to_string(kMaxEnvelopeSteps));
  }
  if (primitive.kind() == Kind::kAlDmp) {
    // Past its path an AL-DMP converges monotonically to g (rollout.cpp, assess): the rest of
    // the rollout adds no extreme.
    options.stop_within = 1e-4 * primitive.length();
  }
  return options;
}

// The first non-finite value in time, with the largest finite magnitude before it (what grew).
void require_finite_run(const Trajectory& run, const std::string& what) {
  double largest = 0.0;
  for (Eigen::Index k = 0; k < run.time.size(); ++k) {
    const auto require_finite = [&](double value, const char* field, Eigen::Index dof) {
      if (!std::isfinite(value)) {
        throw Error(what + "the rollout's " + field +
                    (dof >= 0 ? " of DOF " + std::to_string(dof) : std::string()) + " is " +
                    number(value) + " at t = " + number(run.time[k]) +
                    " s (largest value before: " + number(largest) + ")");
      }
      largest = std::max(largest, std::abs(value));
    };
    for (Eigen::Index j = 0; j < run.position.cols(); ++j) {
      require_finite(run.position(k, j), "position", j);
      require_finite(run.velocity(k, j), "velocity", j);
      require_finite(run.acceleration(k, j), "acceleration", j);
    }
    require_finite(run.phase[k], "phase", -1);
    require_finite(run.arc_length[k], "arc length", -1);
    require_finite(run.arc_speed[k], "arc speed", -1);
  }
}

}  // namespace

MotionEnvelope motion_envelope(const Primitive& primitive) {
  const std::string what = "motion envelope of '" + primitive.name() + "': ";
  const double duration = primitive.duration();
  if (!(duration >= kMinDuration && duration <= kMaxDuration)) {
    throw Error(what + "duration " + number(duration) + " s is outside [" + number(kMinDuration) +
                ", " + number(kMaxDuration) + "] s");
  }
  // The fastest rate of the transformation system, per unit of its time factor (L zdot =
  // sdot (alpha_z (beta_z (g - y) - z) + F), Eq. 35; tau zdot = ..., Eq. 1): the eigenvalues
  // are at most max(alpha_z, sqrt(alpha_z beta_z)) and the phase's rate is alpha_x.
  double rate = 1.0 / duration;  // the DMP's factor 1 / tau
  if (primitive.kind() == Kind::kAlDmp) rate = arc_rate(primitive, what);
  const RolloutOptions options = envelope_rollout(primitive, rate, what);
  Trajectory run;
  try {
    run = rollout(primitive, options);
  } catch (const Error& e) {
    throw Error(what + e.what());
  }
  require_finite_run(run, what);
  MotionEnvelope envelope;
  envelope.position_min = run.position.colwise().minCoeff().transpose();
  envelope.position_max = run.position.colwise().maxCoeff().transpose();
  envelope.velocity_peak = run.velocity.cwiseAbs().colwise().maxCoeff().transpose();
  envelope.acceleration_peak = run.acceleration.cwiseAbs().colwise().maxCoeff().transpose();
  // The jerk between samples (a standard DMP's step at t = 0, from rest, is not in the rollout).
  envelope.jerk_peak = Eigen::VectorXd::Zero(run.acceleration.cols());
  for (Eigen::Index k = 1; k < run.time.size(); ++k) {
    const double h = run.time[k] - run.time[k - 1];
    if (!(h > 0.0)) continue;
    envelope.jerk_peak = envelope.jerk_peak.cwiseMax(
        ((run.acceleration.row(k) - run.acceleration.row(k - 1)).cwiseAbs() / h).transpose());
  }
  envelope.duration = run.path_end_time;
  return envelope;
}

void check_plausible(const Primitive& primitive, const std::string& where) {
  check_start_and_goal(primitive, where);  // before the rollout: no integration needed
  MotionEnvelope envelope;
  try {
    envelope = motion_envelope(primitive);
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
  check_plausible(primitive, envelope, where);
}

void check_plausible(const Primitive& primitive, const MotionEnvelope& envelope,
                     const std::string& where) {
  check_start_and_goal(primitive, where);
  const PrimitiveData& d = primitive.data();
  const std::string what = where + ": primitive '" + primitive.name() + "': ";
  const Eigen::VectorXd lengths = reference_lengths(primitive);
  const double duration = primitive.duration();
  for (int j = 0; j < primitive.dofs(); ++j) {
    const std::string dof = " of DOF " + std::to_string(j);
    const double low = envelope.position_min[j];
    const double high = envelope.position_max[j];
    if (!all_finite(lengths) || !std::isfinite(low) || !std::isfinite(high)) {
      throw Error(what + "position or reference length" + dof + " is not finite");
    }
    const double magnitude = std::max(std::abs(low), std::abs(high));
    if (magnitude > kMaxPositionMagnitude) {
      throw Error(what + "position" + dof + " reaches " +
                  number(std::abs(low) > std::abs(high) ? low : high) + ", beyond +-" +
                  number(kMaxPositionMagnitude));
    }
    const double margin = kBoxFactor * lengths[j];
    const double box_min = std::min(d.start[j], d.goal[j]) - margin;
    const double box_max = std::max(d.start[j], d.goal[j]) + margin;
    if (low < box_min || high > box_max) {
      throw Error(what + "position" + dof + " reaches " + number(low < box_min ? low : high) +
                  ", outside [" + number(box_min) + ", " + number(box_max) +
                  "] (start and goal widened by " + number(kBoxFactor) +
                  " L_j, L_j = " + number(lengths[j]) + ")");
    }
    const double velocity_bound = kVelocityFactor * lengths[j] / duration;
    if (!(envelope.velocity_peak[j] <= velocity_bound)) {
      throw Error(what + "peak |velocity|" + dof + " is " + number(envelope.velocity_peak[j]) +
                  ", above " + number(kVelocityFactor) + " L_j / T = " + number(velocity_bound) +
                  " (L_j = " + number(lengths[j]) + ", T = " + number(duration) + " s)");
    }
    const double acceleration_bound = kAccelerationFactor * lengths[j] / (duration * duration);
    if (!(envelope.acceleration_peak[j] <= acceleration_bound)) {
      throw Error(what + "peak |acceleration|" + dof + " is " +
                  number(envelope.acceleration_peak[j]) + ", above " + number(kAccelerationFactor) +
                  " L_j / T^2 = " + number(acceleration_bound) + " (L_j = " + number(lengths[j]) +
                  ", T = " + number(duration) + " s)");
    }
  }
}

}  // namespace aldmp
