#pragma once
// Unit-quaternion helpers for orientations (Ude, Nemec, Petric, Morimoto, ICRA 2014).
// Quaternions are Eigen::Quaterniond, written and read as (w, x, y, z). All functions are
// allocation-free and noexcept, so the real-time PoseStepper uses them.
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aldmp {

// log(q) of a unit quaternion: the 3-vector u theta / 2 with q = (cos(theta/2), u sin(theta/2)),
// theta / 2 in [0, pi] (the principal branch on the double cover: q and -q have different
// logarithms, |log| = pi only at q = -1). The rotation vector is 2 log(q). Accurate to round-off
// near the identity (series) and continuous except at q = -1.
Eigen::Vector3d quaternion_log(const Eigen::Quaterniond& q) noexcept;

// exp(v) = (cos|v|, v sin|v| / |v|): the inverse of quaternion_log for |v| < pi. Unit norm to
// round-off for every finite v.
Eigen::Quaterniond quaternion_exp(const Eigen::Vector3d& v) noexcept;

// The rotation angle in [0, pi] from q1 to q2 (sign-blind: q and -q are the same rotation).
double angle_between(const Eigen::Quaterniond& q1, const Eigen::Quaterniond& q2) noexcept;

// Orientation error to a goal, e = 2 log(goal * conj(q)) taken the shortest way (q's sign is
// flipped first where dot(goal, q) < 0), so |e| <= pi: Ude et al. 2014's error.
Eigen::Vector3d orientation_error(const Eigen::Quaterniond& goal,
                                  const Eigen::Quaterniond& q) noexcept;

// Flips q_k -> -q_k wherever dot(q_k, q_{k-1}) < 0 (after the flips before it), so a recording
// is continuous on the double cover; the first sample is kept.
void make_sign_continuous(std::vector<Eigen::Quaterniond>& orientations);

// The left Jacobian of SO(3) at a rotation vector r: for q(t) = exp(r(t) / 2) * q_ref with q_ref
// fixed, the angular velocity (world frame, q_dot = 1/2 omega * q) is omega = J(r) r_dot.
// Its singular values are 1 (along r) and |sin(|r|/2) / (|r|/2)| <= 1 across r.
Eigen::Matrix3d so3_left_jacobian(const Eigen::Vector3d& r) noexcept;
// J(r)^-1 (singular at |r| = 2 pi k, k >= 1).
Eigen::Matrix3d so3_left_jacobian_inverse(const Eigen::Vector3d& r) noexcept;
// d/dt J(r(t)) for a given r_dot; the angular acceleration is J r_ddot + (dJ/dt) r_dot.
Eigen::Matrix3d so3_left_jacobian_rate(const Eigen::Vector3d& r,
                                       const Eigen::Vector3d& r_dot) noexcept;

}  // namespace aldmp
