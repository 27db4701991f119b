#pragma once
// The right-hand side of the Stepper's integration: Eqs. (35)-(37) (AL-DMP), (1)-(2), (5)
// (standard DMP) or (39)-(40) beyond the path, at a given speed scale and goal.
#include <cstdint>
#include <vector>

#include "aldmp/stepper.hpp"
#include "stepper/model.hpp"
#include "stepper/speed_ramp.hpp"
#include "stepper/timing_table.hpp"

namespace aldmp::detail {

// Which equations run: the primitive's or, for an AL-DMP beyond its path, Eqs. (39)-(40). Not
// a command state: it follows the phase.
enum class Equations : std::uint8_t { kPath, kSettle };

struct Dynamics {
  Dynamics(const Model& model, const TimingTable& timing, AccelerationSource acceleration);

  const Model& model;
  const TimingTable& timing;
  StateSlots slots;
  AccelerationSource acceleration;
  Equations equations = Equations::kPath;
  // Eqs. (39)-(40) run with tau_s = max(settle_tau, sqrt(alpha_z beta_z |g_j - y_j| / A_j)),
  // chosen at the switch: a motion that reaches the end of its path away from g (a late goal
  // change) converges within the acceleration bound instead of at the model's stiffness.
  double settle_tau_run;
  // A start from a moving state (AL-DMP): executed sdot = k ((1 - b) entry_unit + b sdot(x)),
  // b ramping 0 -> 1, so |ydot| starts at the entry speed along the start tangent.
  Ramp entry_blend = Ramp::constant(0.0, 1.0);
  double entry_unit = 0.0;
  // Time-phase timing, a start from rest with the clock started ahead (a demonstration that
  // starts moving, Stepper::Impl::begin_from_rest): s lags the fitted s(u_t) by the fitted arc
  // length at the starting clock, arc L, for good. The catch-up adds arc L h(w) to s over the
  // clock, w = (u_t - begin) / span, h(w) = 1 - (1 - w)^3, i.e. v_ref arc h'(w) / span to the
  // speed at k = 1. h' and h'' are 0 at w = 1, and it begins with the motion, where k = k' = 0
  // make sdot and sddot 0 whatever it adds: velocity and acceleration stay continuous. Front-
  // loaded, it makes up most of the distance while the start ramp is still speeding up (LASA's
  // worst temporal RMS 0.59 % of L; 0.91 % with h'(0) = 0 too, 1.08 % with the quintic
  // smoothstep). On the clock, so it scales with k and stops with a pause. arc = 0: none.
  struct CatchUp {
    double arc = 0.0;  // [L]
    double begin = 0.0;
    double span = 1.0;
    bool active() const noexcept { return arc != 0.0; }
    // The added speed over v_ref at clock u and its d/du.
    void at(double u, double& unit, double& rate_u) const noexcept {
      const double w = (u - begin) / span;
      if (!(w >= 0.0 && w < 1.0)) {
        unit = 0.0;
        rate_u = 0.0;
        return;
      }
      double slope = 0.0;
      double curvature = 0.0;
      shape(w, slope, curvature);
      unit = arc * slope / span;
      rate_u = arc * curvature / (span * span);
    }
    // h'(w) and h''(w) on [0, 1].
    static void shape(double w, double& slope, double& curvature) noexcept {
      const double rest = 1.0 - w;
      slope = 3.0 * rest * rest;
      curvature = -6.0 * rest;
    }
  } catch_up;
  std::vector<double> start;                 // y0 of the running motion (Eq. 3 scaling)
  std::vector<double> phi, dphi;             // basis values (room for either basis)
  std::vector<double> transform;             // S of the spatial scaling (dofs x dofs)
  std::vector<double> raw_forcing, forcing;  // sum w phi, and F

  // F of Eqs. (1) / (35) per DOF into `forcing`, at the basis values in phi.
  void forcing_terms(const BasisSpan& span, const double* g) noexcept;

  // ydot at (t, y) with the speed scale k, dk/dt and the goal g; also the common time factor
  // (sdot / L, k / tau) and, with_rate, its time derivative.
  void rhs(double t, const double* y, double* ydot, double k, double k_rate, const double* g,
           double* factor_out, double* factor_rate_out, bool with_rate) noexcept;
  // Eq. (25) with the floor, its phase derivative, and the fitted Eq. (27).
  double executed_speed_at(const BasisSpan& span, double x, double* derivative_x) noexcept {
    const Model& m = model;
    const double fitted = m.speed_reference * (1.0 + Basis::dot(span, phi.data(), m.speed_weights));
    const double fitted_slope =
        derivative_x != nullptr ? m.speed_reference * Basis::dot(span, dphi.data(), m.speed_weights)
                                : 0.0;
    const ExecutedSpeed e = executed_speed(fitted, fitted_slope, x, m.alpha_x, m.length,
                                           m.envelope_width, m.speed_floor);
    if (derivative_x != nullptr) *derivative_x = e.slope_x;
    return e.speed;
  }
  // du/dt of the nominal motion at speed scale 1 in the state y (u = s / L, t / tau, or the
  // settle time), for shaping speed ramps.
  double unit_rate(const double* y) noexcept;
  bool beyond_path(const double* y) const noexcept {
    if (model.arc_length_model) return equations == Equations::kSettle;
    return y[slots.phase] < model.end_phase;
  }
  // No entry blend (a start from rest, a hold).
  void end_entry(double t) noexcept {
    entry_blend = Ramp::constant(t, 1.0);
    entry_unit = 0.0;
    catch_up = CatchUp{};
  }
};

}  // namespace aldmp::detail
