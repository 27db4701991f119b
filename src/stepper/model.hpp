#pragma once
// The constants of a primitive that the Stepper's parts read on every tick, and the names of the
// slots of the integrated state vector. Internal to the library.
#include <cmath>
#include <vector>

#include "aldmp/primitive.hpp"
#include "aldmp/spatial_scaling.hpp"

namespace aldmp::detail {

// The integrated state: y (dofs), z (dofs), the arc-length phase x, and the timing clock u_t
// (time phase x_t = exp(-alpha_x u_t), du_t/dt = k v_ref / L = k / T; constant 0 unless
// time-phase timing). y[slots.z + j] is z_j, y[slots.phase] is x, y[slots.clock] is u_t.
struct StateSlots {
  int dofs;   // y_j at j
  int z;      // z_j at z + j
  int phase;  // x
  int clock;  // u_t
  int size;

  explicit StateSlots(int dof_count) noexcept
      : dofs(dof_count),
        z(dof_count),
        phase(2 * dof_count),
        clock(2 * dof_count + 1),
        size(2 * dof_count + 2) {}
};

// A duration rounded up to whole periods (so that blend and ramp ends fall on ticks).
double round_up(double duration, double period) noexcept;

struct Model {
  const Primitive& primitive;
  int dofs;
  int basis_count;
  bool arc_length_model;
  bool time_phase;  // an AL-DMP with time-phase timing (Timing::kTimePhase)
  bool offset_scaling;
  // Similarity scaling (not a closed loop): F = S F_ref with a full matrix S (spatial_scaling).
  bool similarity;
  SpatialScaling spatial;
  double length, duration, alpha_z, beta_z, alpha_x, end_phase;
  double speed_reference, accel_reference, speed_floor, envelope_width;
  double speed_knee;  // of the clamp of time-phase timing (kSpeedClampFraction v_ref)
  // Beyond the path: Eqs. (39)-(40) with tau = L / v_ref (= T by default, = L as in the paper
  // when v_ref = 1); the duration tau for a standard DMP.
  double settle_tau;
  std::vector<double> weights;  // dofs x N, row-major
  const double* speed_weights;
  const double* accel_weights;
  std::vector<double> metric;

  explicit Model(const Primitive& p, int spatial_dofs = 0);

  // Arc length of the AL-DMP from the phase (Eq. 12), and u = s / L.
  double arc_length_of(double x) const noexcept { return -length * std::log(x) / alpha_x; }
  double u_of(double x) const noexcept { return -std::log(x) / alpha_x; }
  // S of the motion from start to goal (dofs x dofs, row-major, into `matrix`): the identity
  // for fixed scaling, diag((g - y0) / (g_ref - y0_ref)) for goal-offset, s R for similarity.
  void path_transform(const double* start, const double* goal, double* matrix) const noexcept {
    spatial.compute(start, goal, matrix);
  }
  // (S v)_j for a v in the primitive's own frame.
  static double apply(const double* matrix, int dofs, int j, const double* v) noexcept {
    double sum = 0.0;
    for (int k = 0; k < dofs; ++k) sum += matrix[j * dofs + k] * v[k];
    return sum;
  }
};

}  // namespace aldmp::detail
