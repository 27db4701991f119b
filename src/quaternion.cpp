// Unit-quaternion helpers (quaternion.hpp). Series near the identity keep round-off at 1e-16.
#include "aldmp/quaternion.hpp"

#include <cmath>

namespace aldmp {
namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}

// Coefficients of J(r) = I + a [r]x + b [r]x^2 (theta = |r|): a = (1 - cos theta) / theta^2,
// b = (theta - sin theta) / theta^3, and their derivatives divided by theta (a'/theta, b'/theta),
// by series below theta = 1e-2 (truncation < 1e-14).
struct JacobianCoefficients {
  double a, b, da_over_theta, db_over_theta;
};

JacobianCoefficients jacobian_coefficients(double theta) {
  const double t2 = theta * theta;
  if (theta < 1e-2) {
    return {0.5 - t2 / 24.0 + t2 * t2 / 720.0, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
            -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0,
            -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0};
  }
  const double s = std::sin(theta), c = std::cos(theta);
  const double a = (1.0 - c) / t2, b = (theta - s) / (t2 * theta);
  const double da = (theta * s - 2.0 * (1.0 - c)) / (t2 * theta);
  const double db = ((1.0 - c) * theta - 3.0 * (theta - s)) / (t2 * t2);
  return {a, b, da / theta, db / theta};
}

}  // namespace

Eigen::Vector3d quaternion_log(const Eigen::Quaterniond& q) noexcept {
  const Eigen::Vector3d v = q.vec();
  const double sine = v.norm();
  const double half_angle = std::atan2(sine, q.w());  // [0, pi]
  // half_angle / sin(half_angle) times v / |q|-free: v * half_angle / sine, series for small sine.
  if (sine < 1e-8) {
    // q ~ +-1: near +1, log ~ v / w (w > 0); near -1 the branch is at pi (direction undefined).
    if (q.w() > 0.0) return v / q.w();
    return Eigen::Vector3d(M_PI, 0.0, 0.0);
  }
  return v * (half_angle / sine);
}

Eigen::Quaterniond quaternion_exp(const Eigen::Vector3d& v) noexcept {
  const double angle = v.norm();
  const double c = std::cos(angle);
  // sin(angle) / angle, series below 1e-4 (error < 1e-17).
  const double sinc = angle < 1e-4 ? 1.0 - angle * angle / 6.0 : std::sin(angle) / angle;
  Eigen::Quaterniond q(c, v.x() * sinc, v.y() * sinc, v.z() * sinc);
  return q;
}

double angle_between(const Eigen::Quaterniond& q1, const Eigen::Quaterniond& q2) noexcept {
  const Eigen::Quaterniond d = q2 * q1.conjugate();
  return 2.0 * std::atan2(d.vec().norm(), std::abs(d.w()));
}

Eigen::Vector3d orientation_error(const Eigen::Quaterniond& goal,
                                  const Eigen::Quaterniond& q) noexcept {
  const Eigen::Quaterniond near = goal.dot(q) < 0.0 ? Eigen::Quaterniond(-q.coeffs()) : q;
  return 2.0 * quaternion_log(goal * near.conjugate());
}

void make_sign_continuous(std::vector<Eigen::Quaterniond>& orientations) {
  for (std::size_t k = 1; k < orientations.size(); ++k) {
    if (orientations[k].dot(orientations[k - 1]) < 0.0) orientations[k].coeffs() *= -1.0;
  }
}

Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& r) noexcept {
  const JacobianCoefficients k = jacobian_coefficients(r.norm());
  const Eigen::Matrix3d s = skew(r);
  return Eigen::Matrix3d::Identity() + k.a * s + k.b * s * s;
}

Eigen::Matrix3d so3_left_jacobian_inverse(const Eigen::Vector3d& r) noexcept {
  const double theta = r.norm();
  const Eigen::Matrix3d s = skew(r);
  // J^-1 = I - [r]x / 2 + (1 / theta^2 - (1 + cos theta) / (2 theta sin theta)) [r]x^2.
  double c;
  if (theta < 1e-2) {
    const double t2 = theta * theta;
    c = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
  } else {
    c = 1.0 / (theta * theta) - (1.0 + std::cos(theta)) / (2.0 * theta * std::sin(theta));
  }
  return Eigen::Matrix3d::Identity() - 0.5 * s + c * s * s;
}

Eigen::Matrix3d so3_left_jacobian_rate(const Eigen::Vector3d& r,
                                       const Eigen::Vector3d& r_dot) noexcept {
  const JacobianCoefficients k = jacobian_coefficients(r.norm());
  const Eigen::Matrix3d s = skew(r), sd = skew(r_dot);
  const double radial = r.dot(r_dot);  // theta theta_dot
  return (k.da_over_theta * radial) * s + k.a * sd + (k.db_over_theta * radial) * s * s +
         k.b * (sd * s + s * sd);
}

}  // namespace aldmp
