#pragma once
// The look-ahead of the Stepper: the primitive's own velocity and acceleration at speed scale 1
// along its profile (the timing table's clock u_t for time-phase timing, the reference table's
// u otherwise; nodes x dofs), its peaks, and, with planning limits, per node the largest speed
// scale within them as a sparse table of range minima (level l: the minimum over 2^l nodes from
// each node), so that the smallest over a stretch ahead costs O(1).
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "stepper/dynamics.hpp"
#include "stepper/reference_table.hpp"
#include "stepper/timing_table.hpp"

namespace aldmp::detail {

class LookAhead {
 public:
  LookAhead(const ReferenceTable& reference, const TimingTable& timing, Dynamics& dynamics);

  int samples() const noexcept { return samples_; }
  double step() const noexcept { return step_; }
  // The largest du/dt at speed scale 1.
  double rate() const noexcept { return rate_; }
  // Signed velocity of DOF j at node i (seeks compare velocities).
  double velocity(int i, int j) const noexcept {
    return v_[static_cast<std::size_t>(i) * dofs_ + j];
  }
  // Signed acceleration of DOF j at node i.
  double acceleration(int i, int j) const noexcept {
    return a_[static_cast<std::size_t>(i) * dofs_ + j];
  }
  const Eigen::VectorXd& peak_velocity() const noexcept { return peak_velocity_; }
  const Eigen::VectorXd& peak_acceleration() const noexcept { return peak_acceleration_; }

  // Per-DOF |v_j| <= V_j, |a_j| <= A_j (allocates; throws aldmp::Error on bad sizes or values);
  // empty vectors switch it off.
  void set_limits(const Eigen::VectorXd& velocity, const Eigen::VectorXd& acceleration);
  bool enabled() const noexcept { return levels_ > 0; }
  // The smallest allowed speed scale over the nodes from u to u + reach * rate() (Inf beyond
  // the profile).
  double smallest(double u, double reach) const noexcept;

  // The limit ahead in force (what the speed ramp plans towards; Inf when off).
  double planned = std::numeric_limits<double>::infinity();

 private:
  void build_time_phase(const ReferenceTable& reference, const TimingTable& timing,
                        const Model& model);
  void build_path(const ReferenceTable& reference, Dynamics& dynamics);
  void note_node(int i, int j, double velocity, double acceleration) noexcept;

  int dofs_;
  int samples_ = 0;
  double step_ = 0.0;
  double rate_ = 0.0;
  std::vector<double> v_, a_;
  Eigen::VectorXd peak_velocity_, peak_acceleration_;
  std::vector<double> allowed_;
  int levels_ = 0;
};

}  // namespace aldmp::detail
