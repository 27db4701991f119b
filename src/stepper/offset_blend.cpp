#include "stepper/offset_blend.hpp"

#include <algorithm>
#include <cmath>

#include "stepper/model.hpp"

namespace aldmp::detail {

namespace {

// Quintic Hermite blend of an offset to a zero end state: o(u) = p0 H0 + v0 T H1 + a0 T^2 H2
// with u = (t - t0) / T; the peak |H0''| = 10 / sqrt(3), the peak |H1''| = 3.94, |H2''| <= 1.
constexpr double kPeakH0Acceleration = 5.7736;
constexpr double kPeakH1Acceleration = 3.95;
constexpr double kPeakH0Velocity = 1.875;

void quintic_position(double u, double& h, double& dh, double& ddh) noexcept {
  const double u2 = u * u;
  const double u3 = u2 * u;
  h = 1.0 - 10.0 * u3 + 15.0 * u3 * u - 6.0 * u3 * u2;
  dh = -30.0 * u2 + 60.0 * u3 - 30.0 * u2 * u2;
  ddh = -60.0 * u + 180.0 * u2 - 120.0 * u3;
}
void quintic_velocity(double u, double& h, double& dh, double& ddh) noexcept {
  const double u2 = u * u;
  const double u3 = u2 * u;
  h = u - 6.0 * u3 + 8.0 * u3 * u - 3.0 * u3 * u2;
  dh = 1.0 - 18.0 * u2 + 32.0 * u3 - 15.0 * u2 * u2;
  ddh = -36.0 * u + 96.0 * u2 - 60.0 * u3;
}
void quintic_acceleration(double u, double& h, double& dh, double& ddh) noexcept {
  const double u2 = u * u;
  const double u3 = u2 * u;
  h = 0.5 * (u2 - 3.0 * u3 + 3.0 * u3 * u - u3 * u2);
  dh = 0.5 * (2.0 * u - 9.0 * u2 + 12.0 * u3 - 5.0 * u2 * u2);
  ddh = 0.5 * (2.0 - 18.0 * u + 36.0 * u2 - 20.0 * u3);
}

}  // namespace

double OffsetBlend::added_acceleration(double dp, double dv, double T) noexcept {
  return kPeakH0Acceleration * std::abs(dp) / (T * T) + kPeakH1Acceleration * std::abs(dv) / T;
}

OffsetBlend::OffsetBlend(int dofs, double period, double min_time, double acceleration_time)
    : dofs_(dofs),
      period_(period),
      min_time_(min_time),
      acceleration_time_(acceleration_time),
      p0_(static_cast<std::size_t>(dofs), 0.0),
      v0_(static_cast<std::size_t>(dofs), 0.0),
      a0_(static_cast<std::size_t>(dofs), 0.0) {}

void OffsetBlend::offset_at(double t, int j, double& p, double& v, double& a) const noexcept {
  p = v = a = 0.0;
  if (mode_ == Mode::kHeld) {
    p = p0_[j];
    return;
  }
  const double elapsed = t - t0_;
  if (duration_ > 0.0 && elapsed < duration_) {
    const double T = duration_;
    const double u = std::max(0.0, elapsed / T);
    double h0, dh0, ddh0, h1, dh1, ddh1;
    quintic_position(u, h0, dh0, ddh0);
    quintic_velocity(u, h1, dh1, ddh1);
    p += p0_[j] * h0 + v0_[j] * T * h1;
    v += p0_[j] * dh0 / T + v0_[j] * dh1;
    a += p0_[j] * ddh0 / (T * T) + v0_[j] * ddh1 / T;
  }
  if (accel_duration_ > 0.0 && elapsed < accel_duration_) {
    const double T = accel_duration_;
    const double u = std::max(0.0, elapsed / T);
    double h2, dh2, ddh2;
    quintic_acceleration(u, h2, dh2, ddh2);
    p += a0_[j] * T * T * h2;
    v += a0_[j] * T * dh2;
    a += a0_[j] * ddh2;
  }
}

void OffsetBlend::set(double t, const double* p, const double* v, const double* a, const double* np,
                      const double* nv, const double* na, const Eigen::VectorXd& velocity_bound,
                      const Eigen::VectorXd& acceleration_bound, bool held) noexcept {
  double blend_time = min_time_;
  bool any = false;
  for (int j = 0; j < dofs_; ++j) {
    p0_[j] = p[j] - np[j];
    v0_[j] = held ? 0.0 : v[j] - nv[j];
    a0_[j] = held ? 0.0 : a[j] - na[j];
    const double dp = std::abs(p0_[j]);
    const double dv = std::abs(v0_[j]);
    const double bound = acceleration_bound[j];
    const double by_acceleration =
        (kPeakH1Acceleration * dv + std::sqrt(kPeakH1Acceleration * kPeakH1Acceleration * dv * dv +
                                              4.0 * bound * kPeakH0Acceleration * dp)) /
        (2.0 * bound);
    const double by_velocity = kPeakH0Velocity * dp / velocity_bound[j];
    blend_time = std::max({blend_time, by_acceleration, by_velocity});
    any = any || dp > 0.0 || dv > 0.0 || a0_[j] != 0.0;
  }
  mode_ = !any ? Mode::kNone : held ? Mode::kHeld : Mode::kBlending;
  t0_ = t;
  duration_ = round_up(blend_time, period_);
  accel_duration_ = round_up(std::min(acceleration_time_, duration_), period_);
}

}  // namespace aldmp::detail
