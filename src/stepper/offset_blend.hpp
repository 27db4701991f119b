#pragma once
// The published offset of the Stepper (published - nominal), blended to zero by quintics:
// position and velocity over one duration, the acceleration mismatch over a shorter one.
#include <algorithm>
#include <vector>

#include <Eigen/Core>

namespace aldmp::detail {

class OffsetBlend {
 public:
  OffsetBlend(int dofs, double period, double min_time, double acceleration_time);

  // No offset, an offset blending out, or one held at (p0, 0, 0) while paused.
  enum class Mode : unsigned char { kNone, kBlending, kHeld };

  bool active() const noexcept { return mode_ != Mode::kNone; }
  bool held() const noexcept { return mode_ == Mode::kHeld; }
  void clear() noexcept { mode_ = Mode::kNone; }
  // A blend that has run out is no offset any more.
  void end_if_done(double t) noexcept {
    if (mode_ == Mode::kBlending && !moving(t)) mode_ = Mode::kNone;
  }
  // The most a blend of a position offset dp and a velocity offset dv over T adds to |a|.
  static double added_acceleration(double dp, double dv, double T) noexcept;
  // When a blend started now ends (its start for no offset or a held one).
  double end_time() const noexcept {
    return mode_ == Mode::kBlending ? t0_ + std::max(duration_, accel_duration_) : t0_;
  }
  bool moving(double t) const noexcept {
    return mode_ == Mode::kBlending && t < t0_ + std::max(duration_, accel_duration_) - 1e-12;
  }

  // The offset of DOF j at t: position, velocity, acceleration.
  void at(double t, int j, double& p, double& v, double& a) const noexcept {
    if (mode_ == Mode::kNone) {
      p = v = a = 0.0;
      return;
    }
    offset_at(t, j, p, v, a);
  }

  // A new offset from t on, so that published = (p, v, a) with the nominal (np, nv, na): its
  // blend time keeps the added acceleration within A_j (5.77 |dp| / T^2 + 3.95 |dv| / T <= A_j)
  // and the added velocity of the position part within V_j (1.875 |dp| / T <= V_j); the
  // acceleration mismatch decays over min(acceleration time, T). Held: (p0, 0, 0).
  void set(double t, const double* p, const double* v, const double* a, const double* np,
           const double* nv, const double* na, const Eigen::VectorXd& velocity_bound,
           const Eigen::VectorXd& acceleration_bound, bool held) noexcept;

 private:
  void offset_at(double t, int j, double& p, double& v, double& a) const noexcept;

  int dofs_;
  double period_;
  double min_time_;
  double acceleration_time_;
  Mode mode_ = Mode::kNone;
  double t0_ = 0.0;
  double duration_ = 0.0;
  double accel_duration_ = 0.0;
  std::vector<double> p0_, v0_, a0_;
};

}  // namespace aldmp::detail
