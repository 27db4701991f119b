#include "aldmp/executive/limits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "aldmp/error.hpp"

namespace aldmp {
namespace {

void check_size(const Eigen::VectorXd& values, int dofs, const std::string& where,
                const char* field) {
  if (values.size() != 0 && values.size() != dofs) {
    std::ostringstream message;
    message << where << ": limits." << field << " has " << values.size()
            << " values, the primitives have " << dofs << " degrees of freedom";
    throw Error(message.str());
  }
  for (Eigen::Index j = 0; j < values.size(); ++j) {
    if (!std::isfinite(values[j])) {
      std::ostringstream message;
      message << where << ": limits." << field << "[" << j << "] is not finite (" << values[j]
              << ")";
      throw Error(message.str());
    }
  }
}

void check_positive(const Eigen::VectorXd& values, const std::string& where, const char* field) {
  for (Eigen::Index j = 0; j < values.size(); ++j) {
    if (!(values[j] > 0.0)) {
      std::ostringstream message;
      message << where << ": limits." << field << "[" << j << "] must be > 0, got " << values[j];
      throw Error(message.str());
    }
  }
}

}  // namespace

void validate(const Limits& limits, int dofs, const std::string& where) {
  check_size(limits.position_min, dofs, where, "position_min");
  check_size(limits.position_max, dofs, where, "position_max");
  check_size(limits.velocity, dofs, where, "velocity");
  check_size(limits.acceleration, dofs, where, "acceleration");
  check_size(limits.jerk, dofs, where, "jerk");
  if (limits.position_min.size() != limits.position_max.size()) {
    throw Error(where + ": limits.position_min and limits.position_max go together (give both)");
  }
  for (Eigen::Index j = 0; j < limits.position_min.size(); ++j) {
    if (!(limits.position_min[j] < limits.position_max[j])) {
      std::ostringstream message;
      message << where << ": limits.position_min[" << j << "] = " << limits.position_min[j]
              << " is not below limits.position_max[" << j << "] = " << limits.position_max[j];
      throw Error(message.str());
    }
  }
  check_positive(limits.velocity, where, "velocity");
  check_positive(limits.acceleration, where, "acceleration");
  check_positive(limits.jerk, where, "jerk");
  if (!(limits.max_speed_scale > 0.0) || !std::isfinite(limits.max_speed_scale) ||
      limits.max_speed_scale > 100.0) {
    throw Error(where + ": limits.max_speed_scale must be in (0, 100], got " +
                std::to_string(limits.max_speed_scale));
  }
  if (!(limits.derived_factor >= 1.0) || !(limits.derived_factor <= 100.0)) {
    throw Error(where + ": limits.derived_factor must be in [1, 100], got " +
                std::to_string(limits.derived_factor));
  }
  if (!(limits.margin > 0.0 && limits.margin <= 1.0)) {
    throw Error(where + ": limits.margin must be in (0, 1], got " + std::to_string(limits.margin));
  }
}

namespace {

// max over the envelopes of |field_j|, then floored at `floor_fraction` of the largest j.
Eigen::VectorXd peaks(const std::vector<MotionEnvelope>& envelopes,
                      Eigen::VectorXd MotionEnvelope::*field, double floor_fraction) {
  const Eigen::Index dofs = (envelopes.front().*field).size();
  Eigen::VectorXd out = Eigen::VectorXd::Zero(dofs);
  for (const MotionEnvelope& e : envelopes) out = out.cwiseMax((e.*field).cwiseAbs());
  const double largest = out.maxCoeff();
  return out.cwiseMax(floor_fraction * largest);
}

std::string factor_text(double f) {
  std::ostringstream out;
  out << f;
  return out.str();
}

}  // namespace

void derive_missing_limits(Limits& limits, const std::vector<MotionEnvelope>& envelopes,
                           const Eigen::VectorXd& must_hold) {
  if (limits.position_min.size() != 0) limits.position_source = "configured";
  if (limits.velocity.size() != 0) limits.velocity_source = "configured";
  if (limits.acceleration.size() != 0) limits.acceleration_source = "configured";
  if (limits.jerk.size() != 0) limits.jerk_source = "configured";
  if (envelopes.empty()) return;
  const double f = limits.derived_factor;
  const double k = limits.max_speed_scale;
  const std::string scale = factor_text(f) + " x the primitives' peak";
  if (limits.velocity.size() == 0) {
    Eigen::VectorXd v = f * k * peaks(envelopes, &MotionEnvelope::velocity_peak, 0.1);
    if (v.maxCoeff() > 0.0 && v.allFinite()) {
      limits.velocity = v;
      limits.velocity_source = "derived: " + scale + " |v| at speed scale " + factor_text(k);
    }
  }
  if (limits.acceleration.size() == 0) {
    Eigen::VectorXd a = f * k * k * peaks(envelopes, &MotionEnvelope::acceleration_peak, 0.1);
    if (a.maxCoeff() > 0.0 && a.allFinite()) {
      limits.acceleration = a;
      limits.acceleration_source = "derived: " + scale + " |a| at speed scale " + factor_text(k);
    }
  }
  if (limits.jerk.size() == 0) {
    Eigen::VectorXd j = f * k * k * k * peaks(envelopes, &MotionEnvelope::jerk_peak, 0.1);
    if (j.maxCoeff() > 0.0 && j.allFinite()) {
      limits.jerk = j;
      limits.jerk_source = "derived: " + scale + " |jerk| at speed scale " + factor_text(k);
    }
  }
  if (limits.position_min.size() == 0) {
    Eigen::VectorXd low = envelopes.front().position_min;
    Eigen::VectorXd high = envelopes.front().position_max;
    for (const MotionEnvelope& e : envelopes) {
      low = low.cwiseMin(e.position_min);
      high = high.cwiseMax(e.position_max);
    }
    Eigen::VectorXd extent = high - low;
    const double largest = extent.maxCoeff();
    if (!(largest > 0.0) || !low.allFinite() || !high.allFinite()) return;
    extent = extent.cwiseMax(0.1 * largest);
    low -= (f - 1.0) * extent;
    high += (f - 1.0) * extent;
    if (must_hold.size() == low.size() && must_hold.allFinite()) {
      low = low.cwiseMin(must_hold);
      high = high.cwiseMax(must_hold);
    }
    limits.position_min = low;
    limits.position_max = high;
    limits.position_source = "derived: the primitives' range widened by " + factor_text(f - 1.0) +
                             " x its extent on each side";
  }
}

int position_violation(const Limits& limits, const double* values) noexcept {
  for (Eigen::Index j = 0; j < limits.position_min.size(); ++j) {
    if (!(values[j] >= limits.position_min[j] && values[j] <= limits.position_max[j])) {
      return static_cast<int>(j);
    }
  }
  return -1;
}

double speed_cap(const Limits& limits, const Setpoint& setpoint, double lead,
                 double previous) noexcept {
  const double k = setpoint.speed_scale;
  if (!(k > 0.0) || !std::isfinite(k)) return previous;  // nothing moves: nothing to learn
  // Below this the ratios carry only round-off.
  constexpr double kTiny = 1e-12;
  double ratio = std::numeric_limits<double>::infinity();
  double rate = std::numeric_limits<double>::infinity();
  bool informed = false;
  // The nominal path's own derivatives where the Stepper gives them (never the blended
  // offsets of a seek or a restart, which do not scale with k).
  const Eigen::Index dofs = setpoint.velocity.size();
  const bool nominal =
      setpoint.path_velocity.size() == dofs && setpoint.path_acceleration.size() == dofs;
  const Eigen::VectorXd& path_velocity = nominal ? setpoint.path_velocity : setpoint.velocity;
  const Eigen::VectorXd& path_acceleration =
      nominal ? setpoint.path_acceleration : setpoint.acceleration;
  const bool velocity_limits = limits.velocity.size() == dofs;
  const bool acceleration_limits = limits.acceleration.size() == dofs;
  for (Eigen::Index j = 0; j < dofs; ++j) {
    const double velocity = std::abs(path_velocity[j]);
    if (velocity_limits && velocity > kTiny) {
      ratio = std::min(ratio, limits.margin * limits.velocity[j] / velocity);
      informed = true;
    }
    if (!acceleration_limits) continue;
    const double budget = limits.margin * limits.acceleration[j];
    // Along the path a = k^2 a_1 + (k' / k) v: only the first part scales with k^2. In a
    // speed ramp (a start from rest above all) the second dominates, and taking it for the
    // first would hold the ramp back far from every limit; the ramps themselves are shaped
    // within the Stepper's acceleration bound. k' as the Stepper executed it.
    const double k_rate = setpoint.speed_scale_rate;
    const double path_part = std::abs(path_acceleration[j] - (k_rate / k) * path_velocity[j]);
    if (path_part > kTiny) {
      ratio = std::min(ratio, std::sqrt(budget / path_part));
      informed = true;
    }
    // The cap rises no faster than the acceleration left over allows: a rising k adds
    // k' v / k.
    const double acceleration = std::abs(path_acceleration[j]);
    if (velocity > kTiny)
      rate = std::min(rate, std::max(0.0, budget - acceleration) * k / velocity);
  }
  // Nothing moves along the path: nothing to learn (the executive releases the cap at rest,
  // by STOP and by an accepted START, so that it cannot latch).
  if (!informed) return previous;
  return std::min(k * ratio, k + rate * lead);
}

}  // namespace aldmp
