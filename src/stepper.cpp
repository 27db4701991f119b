#include "aldmp/stepper.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "aldmp/error.hpp"
#include "aldmp/wire_names.hpp"
#include "ode_solver.hpp"
#include "stepper/dynamics.hpp"
#include "stepper/goal_filter.hpp"
#include "stepper/look_ahead.hpp"
#include "stepper/model.hpp"
#include "stepper/motion.hpp"
#include "stepper/offset_blend.hpp"
#include "stepper/reference_table.hpp"
#include "stepper/speed_ramp.hpp"
#include "stepper/timing_table.hpp"

namespace aldmp {

const char* to_string(MotionState state) noexcept {
  return wire::state_name(static_cast<int>(state)).data();
}

const char* to_string(CommandResult result) noexcept {
  switch (result) {
    case CommandResult::kAccepted: return "accepted";
    case CommandResult::kNonFinite: return "non-finite value";
    case CommandResult::kOutOfRange: return "out of range";
    case CommandResult::kNotApplicable: return "not applicable in this state";
  }
  return "unknown";
}

namespace {

using detail::Command;
using detail::Equations;
using detail::Motion;
using detail::PendingSeek;
using detail::Ramp;
using detail::round_up;
using detail::Transition;
using detail::transition;

// A seek re-synchronizes the timing clock at the earliest time the fitted arc length is within
// this fraction of L of the target (0.1 ms early at the mean speed, the fit's own error).
constexpr double kSeekArcTolerance = 1e-4;
// A seek from a moving state goes through rest (PendingSeek) unless the offset it leaves blends
// out within blend_min_time adding at most this share of the acceleration bounds: blended at
// speed, the offset adds up to A_j to the motion's own acceleration for as long as the blend
// runs, and carries the old velocity towards the position limits (Stepper::seek_phase).
constexpr double kSeekAtSpeedShare = 0.05;
// A pause's or a resume's ramp may exceed the motion's own peak acceleration by this factor.
constexpr double kRampProfileTolerance = 1.02;
// Below this executed speed scale a measured velocity is noise (reset_state).
constexpr double kResetSpeedFloor = 0.02;
// A standard DMP's phase is flushed to 0 below this (no denormals; F(x) ~ x is 0 to 1e-12).
constexpr double kPhaseFlush = 1e-12;
// The settle's rate over the least one that reaches g without crossing it (switch_to_settle).
constexpr double kSettleApproachMargin = 2.0;
// Ticks before s = L at which an arc-phase path switches to Eqs. (39)-(40)
// (path_ends_within_tick).
constexpr double kEarlySwitchTicks = 3.0;
constexpr double kSettleExcursion = 1e-3;
constexpr double kNoLimit = std::numeric_limits<double>::infinity();

bool all_finite(const double* values, int count) noexcept {
  for (int i = 0; i < count; ++i) {
    if (!std::isfinite(values[i])) return false;
  }
  return true;
}

// The bounds in use: the options' or, where empty, the primitive's own peaks; floored at 1e-3
// of the largest entry so that a DOF that does not move still gets finite blend times.
Eigen::VectorXd bound_of(const Eigen::VectorXd& given, const Eigen::VectorXd& peak,
                         const char* name) {
  Eigen::VectorXd bound = given.size() == 0 ? peak : given;
  const auto dofs = peak.size();
  if (bound.size() != dofs) {
    throw Error(std::string("stepper: ") + name + " needs " + std::to_string(dofs) +
                " values, got " + std::to_string(given.size()));
  }
  for (int j = 0; j < dofs; ++j) {
    if ((!(bound[j] > 0.0) || !std::isfinite(bound[j])) && given.size() != 0) {
      throw Error(std::string("stepper: ") + name + "[" + std::to_string(j) +
                  "] must be positive and finite, got " + std::to_string(bound[j]));
    }
  }
  const double largest =
      std::isfinite(bound.maxCoeff()) && bound.maxCoeff() > 0.0 ? bound.maxCoeff() : 1.0;
  for (int j = 0; j < dofs; ++j) {
    if (!(bound[j] >= 1e-3 * largest) || !std::isfinite(bound[j])) bound[j] = 1e-3 * largest;
  }
  return bound;
}

}  // namespace

// The per-DOF bounds that shape transitions.
struct Bounds {
  Eigen::VectorXd velocity, acceleration;
  double speed_shaping = 0.0;  // max_j peak_v_j / A_j: time per unit of speed-scale change
};

// What the stepper published, and the state vector's last good value.
struct Published {
  std::vector<double> last_position;
  std::vector<double> hold_position;  // while idle
  std::vector<double> last_good;
  double chord_length = 0.0;  // arc length of a standard DMP, accumulated per tick
};

// Scratch of the commands and the tick (published and nominal state at the current time).
struct Scratch {
  explicit Scratch(int dofs, int state_size)
      : pub_p(dofs),
        pub_v(dofs),
        pub_a(dofs),
        nom_p(dofs),
        nom_v(dofs),
        nom_a(dofs),
        off_v(dofs),
        goal(dofs),
        derivative(state_size),
        transform(static_cast<std::size_t>(dofs) * dofs),
        filtered_goal(dofs) {}
  std::vector<double> pub_p, pub_v, pub_a, nom_p, nom_v, nom_a, off_v, goal, derivative;
  // S of the spatial scaling (dofs x dofs), for the const queries too.
  mutable std::vector<double> transform, filtered_goal;
};

struct Stepper::Impl {
  Primitive primitive;
  StepperOptions options;
  detail::Model model;
  detail::StateSlots slots;
  // The parts: the integration's right-hand side, the tables, the speed, the goal, the offset.
  detail::Dynamics dynamics;
  detail::TimingTable timing;
  detail::ReferenceTable reference;
  detail::LookAhead look_ahead;
  Bounds bounds;
  detail::SpeedRamp speed;
  detail::GoalFilter goal;
  detail::OffsetBlend offset;
  // The state machine (detail::kTransitions).
  Motion motion = Motion::kIdle;
  PendingSeek pending_seek;
  // While resuming after a seek made at rest, k stays 0 until the move to the path ends: speed
  // ramps planned meanwhile (a cap, a limit ahead, a speed scale) start there.
  double held_speed_until = 0.0;
  // Integration.
  detail::OdeSolver solver;
  bool dirty = true;
  std::uint64_t tick = 0;
  double time = 0.0;
  Published published;
  Scratch scratch;

  Impl(Primitive p, const StepperOptions& o);

  double period() const noexcept { return options.period; }
  MotionState public_state() const noexcept {
    return detail::reported(motion, dynamics.beyond_path(solver.state()));
  }

  // Integration and the nominal motion.
  void rhs(double t, const double* y, double* ydot, double* factor, double* factor_rate,
           bool with_rate) noexcept;
  static void rhs_callback(double t, const double* y, double* ydot, void* self) noexcept {
    static_cast<Impl*>(self)->rhs(t, y, ydot, nullptr, nullptr, false);
  }
  double nominal_now(double* p, double* v, double* a) noexcept;
  void published_now(double* p, double* v, double* a) noexcept;
  void set_offset(const double* p, const double* v, const double* a, bool held) noexcept;
  void unfreeze_offset() noexcept;

  // The speed scale.
  bool moving_state() const noexcept {
    return motion == Motion::kStarting || motion == Motion::kRunning ||
           motion == Motion::kResuming || motion == Motion::kSettling ||
           motion == Motion::kFinished;
  }
  double state_speed_target() const noexcept { return moving_state() ? speed.commanded() : 0.0; }
  // What the speed ramp plans towards: min(state target, cap, planned limit).
  double speed_goal() const noexcept {
    return std::min({state_speed_target(), speed.cap(), look_ahead.planned});
  }
  double unit_speed_ratio() noexcept;
  void replan_speed(double base) noexcept {
    speed.replan(std::max(time, held_speed_until), period(), base, speed_goal(),
                 [this] { return unit_speed_ratio(); });
  }
  // PAUSE's and RESUME's speed ramps (not STOP's, whose time the executive plans with, nor
  // urgent ones) start at `start` and are lengthened until they fit the profile.
  void replan_pause_or_resume(double start) noexcept;
  bool ramp_fits_profile(const Ramp& ramp) noexcept;
  double lookahead() const noexcept;
  void update_planned_limit() noexcept;

  // Commands and their steps.
  CommandResult start(const double* position, const double* velocity, const double* goal,
                      const double* acceleration) noexcept;
  void begin_path(double target) noexcept;
  double entry_speed(double along_tangent) const noexcept;
  void begin_entry_blend(double entry, double target) noexcept;
  void begin_from_rest(double target) noexcept;
  void begin_catch_up(double clock, double first) noexcept;
  CommandResult set_goal(const double* goal) noexcept;
  CommandResult set_speed_scale(double scale) noexcept;
  CommandResult pause() noexcept;
  CommandResult resume() noexcept;
  CommandResult stop() noexcept;
  CommandResult seek(double phase) noexcept;
  double seek_velocity_mismatch(double phase) const noexcept;
  bool seek_is_small(double phase) noexcept;
  void seek_through_rest(double phase) noexcept;
  void jump_to_path(double phase) noexcept;
  CommandResult reset_state(const double* position, const double* velocity) noexcept;
  CommandResult hold(const double* position) noexcept;
  CommandResult set_speed_cap(double cap) noexcept;
  void cap_below_speed(double cap) noexcept;
  CommandResult set_urgent_ramps(const double* acceleration) noexcept;
  void enter_hold(const double* position) noexcept;

  // The tick's steps.
  StepResult integrate() noexcept;
  void hold_last_good(const double* position) noexcept;
  void write_hold(Setpoint& out) const noexcept;
  bool write_motion(Setpoint& out) noexcept;
  bool path_done() const noexcept;
  bool path_ends_within_tick() const noexcept;
  double path_factor = 0.0;  // sdot / L of the last setpoint (write_motion)
  void switch_to_settle(const Setpoint& out) noexcept;
  void flush_phase() noexcept;
  void advance_motion(double k, const Eigen::VectorXd& velocity) noexcept;
  bool at_goal(const Eigen::VectorXd& velocity) const noexcept;
  void write_common(Setpoint& out) const noexcept;
  double length_ratio() const noexcept;
};

Stepper::Impl::Impl(Primitive p, const StepperOptions& o)
    : primitive(std::move(p)),
      options(o),
      model(primitive, options.spatial_dofs),
      slots(model.dofs),
      dynamics(model, timing, o.acceleration),
      timing(model, dynamics.phi, dynamics.dphi),
      reference(model, dynamics.phi),
      look_ahead(reference, timing, dynamics),
      speed(model.dofs),
      goal(primitive.data().goal),
      offset(model.dofs, o.period, o.blend_min_time, o.acceleration_blend_time),
      solver(slots.size, &Impl::rhs_callback, this, o.integrator, o.period, o.erk_order,
             o.cvode_relative_tolerance, o.cvode_absolute_tolerance),
      scratch(model.dofs, slots.size) {
  bounds.velocity = bound_of(o.velocity_bound, look_ahead.peak_velocity(), "velocity_bound");
  bounds.acceleration =
      bound_of(o.acceleration_bound, look_ahead.peak_acceleration(), "acceleration_bound");
  for (int j = 0; j < model.dofs; ++j) {
    bounds.speed_shaping =
        std::max(bounds.speed_shaping, look_ahead.peak_velocity()[j] / bounds.acceleration[j]);
  }
  published.last_position = dynamics.start;
  published.hold_position = dynamics.start;
  published.last_good.assign(slots.size, 0.0);
}

// The right-hand side of the integration: Dynamics at the speed scale and the filtered goal;
// nothing moves while idle.
void Stepper::Impl::rhs(double t, const double* y, double* ydot, double* factor,
                        double* factor_rate, bool with_rate) noexcept {
  if (motion == Motion::kIdle) {
    for (int i = 0; i < slots.size; ++i) ydot[i] = 0.0;
    if (factor) *factor = 0.0;
    if (factor_rate) *factor_rate = 0.0;
    return;
  }
  double k = 0.0;
  double k_rate = 0.0;
  speed.at(t, k, k_rate);
  double* g = scratch.goal.data();
  goal.at(t, g);
  dynamics.rhs(t, y, ydot, k, k_rate, g, factor, factor_rate, with_rate);
}

// Nominal position, velocity and acceleration (Eq. 38) at the current time and state; returns
// the time factor (sdot / L, k / tau).
double Stepper::Impl::nominal_now(double* p, double* v, double* a) noexcept {
  const int d = model.dofs;
  if (motion == Motion::kIdle) {
    for (int j = 0; j < d; ++j) {
      p[j] = published.hold_position[j];
      v[j] = 0.0;
      a[j] = 0.0;
    }
    return 0.0;
  }
  const double* y = solver.state();
  double* derivative = scratch.derivative.data();
  double factor = 0.0;
  double factor_rate = 0.0;
  rhs(time, y, derivative, &factor, &factor_rate, true);
  for (int j = 0; j < d; ++j) {
    p[j] = y[j];
    v[j] = derivative[j];
    // Eq. (38): yddot = (sdot zdot + sddot z) / L, i.e. factor zdot + factor' z.
    a[j] = factor * derivative[slots.z + j] + factor_rate * y[slots.z + j];
  }
  return factor;
}

// Published = nominal + offset, at the current time.
void Stepper::Impl::published_now(double* p, double* v, double* a) noexcept {
  nominal_now(p, v, a);
  for (int j = 0; j < model.dofs; ++j) {
    double op, ov, oa;
    offset.at(time, j, op, ov, oa);
    p[j] += op;
    v[j] += ov;
    a[j] += oa;
  }
}

// Starts a new offset so that the published state at the current time is (p, v, a).
void Stepper::Impl::set_offset(const double* p, const double* v, const double* a,
                               bool held) noexcept {
  Scratch& s = scratch;
  nominal_now(s.nom_p.data(), s.nom_v.data(), s.nom_a.data());
  offset.set(time, p, v, a, s.nom_p.data(), s.nom_v.data(), s.nom_a.data(), bounds.velocity,
             bounds.acceleration, held);
}

void Stepper::Impl::unfreeze_offset() noexcept {
  if (!offset.held()) return;
  Scratch& s = scratch;
  published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), false);
}

// max_j |velocity of the nominal motion at speed scale 1| / (the bound of a speed ramp).
double Stepper::Impl::unit_speed_ratio() noexcept {
  const double* y = solver.state();
  const double unit = dynamics.unit_rate(y);
  double ratio = 0.0;
  for (int j = 0; j < model.dofs; ++j) {
    ratio =
        std::max(ratio, std::abs(unit * y[slots.z + j]) / speed.ramp_bound(j, bounds.acceleration));
  }
  return ratio;
}

// The smallest allowed speed scale (set_planning_limits) over the stretch of the profile that
// the motion covers within one full speed ramp from now; Inf when off or not on the path.
double Stepper::Impl::lookahead() const noexcept {
  if (!look_ahead.enabled() || dynamics.equations != Equations::kPath) return kNoLimit;
  if (motion == Motion::kIdle || motion == Motion::kPaused || motion == Motion::kSettling ||
      motion == Motion::kFinished) {
    return kNoLimit;
  }
  const double* y = solver.state();
  const double u = model.time_phase ? y[slots.clock]
                                    : -std::log(std::max(y[slots.phase], 1e-300)) / model.alpha_x;
  double k = 0.0;
  double slope = 0.0;
  speed.at(time, k, slope);
  k = std::max(k, std::min(speed.commanded(), speed.cap()));
  if (!std::isfinite(k)) return kNoLimit;
  // A ramp from k to 0 takes at most this (replan_speed), plus two ticks of reaction.
  const double horizon =
      std::max(options.speed_ramp_time, 1.5 * 1.25 * k * bounds.speed_shaping) + 2.0 * period();
  return look_ahead.smallest(u, k * horizon);
}

// A pause or a resume is no harsher than the motion: along the ramp's stretch of the profile
// (the look-ahead's nodes at speed scale 1, the clock advanced by the ramp's k), every DOF's
// |k^2 a_j + k' v_j| stays within kRampProfileTolerance times the larger of its bound A_j and
// the motion's own peak |a_j| at kmax, the larger of the ramp's ends; else the ramp is made
// 1.25 times longer (at most 12 times; not one that begins moving away from its target, nor one
// that SpeedRamp::replan shortens so as not to undershoot). The
// tolerance: where the motion is at its peak as the ramp begins, k' v_j grows faster than k^2
// falls, so that any ramp exceeds the peak there for a moment.
// Time-phase timing and standard DMPs advance their clock at a rate uniform in k; the arc-phase
// AL-DMP's rate is taken at its largest (a conservative stretch).
void Stepper::Impl::replan_pause_or_resume(double start) noexcept {
  double base = options.speed_ramp_time;
  for (int attempt = 0; attempt < 12; ++attempt) {
    speed.replan(start, period(), base, speed_goal(), [this] { return unit_speed_ratio(); });
    const Ramp& ramp = speed.ramp();
    // A ramp that begins away from its target (a pause in the start ramp) would overshoot
    // further the longer it is.
    const bool away = ramp.slope0 * (ramp.k1 - ramp.k0) < 0.0;
    if (speed.urgent() || away || ramp_fits_profile(ramp)) return;
    // Shortened so as not to undershoot (one that begins moving fast towards its target).
    if (ramp.duration < base - 0.5 * period()) return;
    base = 1.25 * ramp.duration;
  }
}

bool Stepper::Impl::ramp_fits_profile(const Ramp& ramp) noexcept {
  const int nodes = look_ahead.samples();
  if (nodes < 2 || ramp.duration <= 0.0) return true;
  double* transform = scratch.transform.data();  // the spatial scaling moves the path with S
  model.path_transform(dynamics.start.data(), goal.target(), transform);
  const double* y = solver.state();
  double clock = model.time_phase ? y[slots.clock] : model.u_of(y[slots.phase]);
  const double kmax = std::max(ramp.k0, ramp.k1);
  constexpr int kChecks = 32;
  const double dt = ramp.duration / kChecks;
  double k_before = ramp.k0;
  for (int i = 1; i <= kChecks; ++i) {
    double k = 0.0;
    double slope = 0.0;
    ramp.evaluate(ramp.t0 + i * dt, k, slope);
    clock += look_ahead.rate() * 0.5 * (k_before + k) * dt;
    k_before = k;
    const double position = std::clamp(clock / look_ahead.step(), 0.0, nodes - 1.0);
    const int node = std::min(static_cast<int>(position), nodes - 2);
    const double w = position - node;
    for (int j = 0; j < model.dofs; ++j) {
      double v = 0.0;
      double a = 0.0;
      for (int m = 0; m < model.dofs; ++m) {
        const double s = transform[j * model.dofs + m];
        v += s * ((1 - w) * look_ahead.velocity(node, m) + w * look_ahead.velocity(node + 1, m));
        a += s * ((1 - w) * look_ahead.acceleration(node, m) +
                  w * look_ahead.acceleration(node + 1, m));
      }
      const double allowed =
          std::max(bounds.acceleration[j], kmax * kmax * look_ahead.peak_acceleration()[j]);
      if (std::abs(k * k * a + slope * v) > kRampProfileTolerance * allowed) return false;
    }
  }
  return true;
}

// Follows the look-ahead: a lower limit ahead lowers the ramp's target (C1, never a step: the
// limit is a ramp's time ahead), a higher one raises it.
void Stepper::Impl::update_planned_limit() noexcept {
  const double limit = lookahead();
  if (limit == look_ahead.planned) return;
  const double before = speed_goal();
  look_ahead.planned = limit;
  if (speed_goal() != before) replan_speed(options.speed_ramp_time);
}

void Stepper::Impl::enter_hold(const double* position) noexcept {
  pending_seek = PendingSeek{};
  held_speed_until = 0.0;
  speed.end_urgent();
  look_ahead.planned = kNoLimit;
  motion = Motion::kIdle;
  dynamics.equations = Equations::kPath;
  offset.clear();
  speed.set_ramp(Ramp::constant(time, 0.0));
  dynamics.end_entry(time);
  for (int j = 0; j < model.dofs; ++j) {
    published.hold_position[j] = position[j];
    published.last_position[j] = position[j];
  }
}

Stepper::Stepper(Primitive primitive, StepperOptions options) {
  if (!(options.period > 0.0) || !std::isfinite(options.period)) {
    throw Error("stepper: period must be positive, got " + std::to_string(options.period));
  }
  for (double value : {options.start_ramp_time, options.speed_ramp_time, options.goal_time_constant,
                       options.blend_min_time, options.acceleration_blend_time}) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      throw Error("stepper: ramp, blend and goal times must be >= 0 and finite");
    }
  }
  if (options.erk_order < 2 || options.erk_order > 8) {
    throw Error("stepper: erk_order must be 2..8, got " + std::to_string(options.erk_order));
  }
  impl_ = std::make_unique<Impl>(std::move(primitive), options);
  // Warm up: the first evolve of ERKStep allocates, so run one step here, then go idle.
  Impl& s = *impl_;
  const detail::StateSlots& slot = s.slots;
  s.motion = Motion::kRunning;
  double* y = s.solver.state();
  for (int j = 0; j < s.model.dofs; ++j) {
    y[j] = s.dynamics.start[j];
    y[slot.z + j] = 0.0;
  }
  y[slot.phase] = 1.0;
  y[slot.clock] = 0.0;
  s.solver.reset(0.0);
  s.solver.advance(s.period());
  y[slot.phase] = 1.0;
  y[slot.clock] = 0.0;
  for (int j = 0; j < s.model.dofs; ++j) y[j] = s.dynamics.start[j];
  s.solver.reset(0.0);
  s.enter_hold(s.dynamics.start.data());
  s.dirty = true;
}

Stepper::~Stepper() = default;

const Primitive& Stepper::primitive() const noexcept { return impl_->primitive; }
const SpatialScaling& Stepper::spatial_scaling() const noexcept { return impl_->model.spatial; }
const StepperOptions& Stepper::options() const noexcept { return impl_->options; }
MotionState Stepper::state() const noexcept { return impl_->public_state(); }
double Stepper::time() const noexcept { return impl_->time; }
const Eigen::VectorXd& Stepper::peak_velocity() const noexcept {
  return impl_->look_ahead.peak_velocity();
}
const Eigen::VectorXd& Stepper::peak_acceleration() const noexcept {
  return impl_->look_ahead.peak_acceleration();
}
const Eigen::VectorXd& Stepper::velocity_bound() const noexcept { return impl_->bounds.velocity; }
const Eigen::VectorXd& Stepper::acceleration_bound() const noexcept {
  return impl_->bounds.acceleration;
}
long Stepper::solver_errors() const noexcept { return impl_->solver.error_count(); }
double Stepper::blend_time_left() const noexcept {
  const Impl& s = *impl_;
  return s.offset.moving(s.time) ? std::max(0.0, s.offset.end_time() - s.time) : 0.0;
}

Setpoint Stepper::make_setpoint() const {
  const int d = impl_->model.dofs;
  Setpoint setpoint;
  setpoint.position = Eigen::Map<const Eigen::VectorXd>(impl_->published.last_position.data(), d);
  setpoint.velocity = Eigen::VectorXd::Zero(d);
  setpoint.acceleration = Eigen::VectorXd::Zero(d);
  setpoint.path_velocity = Eigen::VectorXd::Zero(d);
  setpoint.path_acceleration = Eigen::VectorXd::Zero(d);
  return setpoint;
}

// ---------------------------------------------------------------------------------------------
// Commands. Each consults detail::kTransitions for whether it applies and the state it leaves.

CommandResult Stepper::start(const double* position, const double* velocity, const double* goal,
                             const double* acceleration) noexcept {
  return impl_->start(position, velocity, goal, acceleration);
}

CommandResult Stepper::Impl::start(const double* position, const double* velocity,
                                   const double* goal_or_null,
                                   const double* acceleration) noexcept {
  const int d = model.dofs;
  if ((position && !all_finite(position, d)) || (velocity && !all_finite(velocity, d)) ||
      (goal_or_null && !all_finite(goal_or_null, d)) ||
      (acceleration && !all_finite(acceleration, d))) {
    return CommandResult::kNonFinite;
  }
  const Transition next = transition(motion, Command::kStart);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  Scratch& s = scratch;
  published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  if (position) std::copy(position, position + d, s.pub_p.begin());
  if (velocity) std::copy(velocity, velocity + d, s.pub_v.begin());
  if (acceleration) std::copy(acceleration, acceleration + d, s.pub_a.begin());
  double* y = solver.state();
  for (int j = 0; j < d; ++j) {
    dynamics.start[j] = s.pub_p[j];
    y[j] = s.pub_p[j];
    y[slots.z + j] = 0.0;
  }
  goal.restart(time, goal_or_null ? goal_or_null : primitive.data().goal.data());
  y[slots.phase] = 1.0;
  y[slots.clock] = 0.0;  // the timing clock starts with the motion
  motion = next.from(motion);
  pending_seek = PendingSeek{};
  held_speed_until = 0.0;
  speed.end_urgent();
  dynamics.equations = Equations::kPath;
  offset.clear();
  dynamics.end_entry(time);
  published.chord_length = 0.0;
  look_ahead.planned = kNoLimit;
  const double target = std::min(speed.commanded(), speed.cap());
  speed.set_ramp(Ramp::constant(time, target));
  if (model.arc_length_model) begin_path(target);
  dirty = true;
  // From a moving state, the rest of the published state (velocity across the tangent, a
  // standard DMP's whole velocity, the acceleration) is an offset blended out. From rest the
  // primitive starts as the model says (a standard DMP with its own initial acceleration,
  // Eq. 1 at t = 0; rollouts and envelopes depend on it).
  bool at_rest = true;
  for (int j = 0; j < d; ++j) at_rest = at_rest && s.pub_v[j] == 0.0 && s.pub_a[j] == 0.0;
  if (!at_rest) set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), false);
  return CommandResult::kAccepted;
}

// AL-DMP: z = L S y'(0) (Eq. 32; S of the spatial scaling, Eq. 3 for goal-offset), and the entry
// arc speed: the published velocity's component along the start tangent, blended into the
// primitive's own; from rest, the start ramp.
void Stepper::Impl::begin_path(double target) noexcept {
  const PrimitiveData& data = primitive.data();
  double* y = solver.state();
  double along = 0.0;
  double norm = 0.0;
  double* transform = scratch.transform.data();
  model.path_transform(dynamics.start.data(), goal.target(), transform);
  for (int j = 0; j < model.dofs; ++j) {
    const double c = transform[j * model.dofs + j];
    y[slots.z + j] = model.similarity ? model.length * model.apply(transform, model.dofs, j,
                                                                   data.start_tangent.data())
                                      : model.length * data.start_tangent[j] * c;
    const double tangent = y[slots.z + j] / model.length;
    along += model.metric[j] * scratch.pub_v[j] * tangent;
    norm += model.metric[j] * tangent * tangent;
  }
  const double entry = entry_speed(norm > 0.0 ? std::max(0.0, along / norm) : 0.0);
  if (entry > 0.0 && target > 1e-6) {
    begin_entry_blend(entry, target);
  } else {
    begin_from_rest(target);
  }
}

// The entry arc speed (>= 0) at most the speed at which the attractor's correction of a start
// away from the demonstrated one, |d2y/du2| <= alpha_z beta_z |D_j| (D as in
// ReferenceTable::at), stays within A_j.
double Stepper::Impl::entry_speed(double along_tangent) const noexcept {
  const PrimitiveData& data = primitive.data();
  double entry = along_tangent;
  double* transform = scratch.transform.data();
  model.path_transform(dynamics.start.data(), goal.target(), transform);
  for (int j = 0; j < model.dofs; ++j) {
    double mapped = 0.0;  // (S (y0_ref - g_ref))_j
    for (int k = 0; k < model.dofs; ++k) {
      mapped += transform[j * model.dofs + k] * (data.start[k] - data.goal[k]);
    }
    const double D = std::abs((dynamics.start[j] - goal.target(j)) - mapped);
    if (D > 0.0) {
      entry = std::min(entry, model.length * std::sqrt(bounds.acceleration[j] /
                                                       (model.alpha_z * model.beta_z * D)));
    }
  }
  return entry;
}

void Stepper::Impl::begin_entry_blend(double entry, double target) noexcept {
  const double* y = solver.state();
  dynamics.entry_unit = entry / target;
  double shaping = 0.0;
  for (int j = 0; j < model.dofs; ++j) {
    shaping =
        std::max(shaping, entry * std::abs(y[slots.z + j] / model.length) / bounds.acceleration[j]);
  }
  dynamics.entry_blend = Ramp{
      time, round_up(std::max(options.speed_ramp_time, 1.5 * shaping), period()), 0.0, 0.0, 1.0};
}

// From rest over start_ramp_time, longer where k' ydot / k would exceed A (fast speed scales,
// or a path that does not start at rest). Both timings' fits account for the default ramp's lag
// (FitOptions::start_ramp_time); it also lets a speed cap learn from the first ticks before the
// speed scale reaches it.
void Stepper::Impl::begin_from_rest(double target) noexcept {
  // Within the limit ahead from the start (else the first tick would re-plan the ramp).
  look_ahead.planned = lookahead();
  const double first = std::min(target, look_ahead.planned);
  const double shaping = 1.5 * first * unit_speed_ratio();
  speed.set_ramp(
      Ramp{time, round_up(std::max(options.start_ramp_time, shaping), period()), 0.0, 0.0, first});
  if (model.time_phase) {
    // The clock runs with k, so a ramp R lags it by k1 R / 2 of real time; the fit models the
    // default ramp's lag only. A longer ramp (a path that starts moving) would delay the whole
    // motion by the difference: the clock starts that much ahead instead (the speed still ramps
    // from 0), and from the ramp's end on it is where the fit put it.
    const double extra = 0.5 * (speed.ramp().duration - options.start_ramp_time);
    if (extra > 0.0) {
      const double clock = std::min(1.0, first * extra * model.speed_reference / model.length);
      solver.state()[slots.clock] = clock;
      begin_catch_up(clock, first);
    }
  }
}

// The clock started ahead at u_0 leaves s behind the fitted s(u_t) by the fitted arc length at
// u_0, D, for the whole motion (s = L (s_fit(u_t) - s_fit(u_0)) / L whatever k does). The
// catch-up makes it up over the clock from u_0 on, overlapping the start ramp (which scales it
// from 0): Delta s = D h(w), w = tau / T_c, tau the time at the ramp's speed scale k1 (d tau /
// dt = k / k1). T_c is the shortest for which the catch-up's own sddot, D (h'' (k / k1)^2 /
// T_c^2 + h' k' / (k1 T_c)), stays within min_j A_j / |y'_j(0)| along the planned ramp and
// after it (the start tangent; a few fixed-point steps from 6 D / T_c^2, the peak at constant
// speed). Done within the first half of the rest of the clock.
void Stepper::Impl::begin_catch_up(double clock, double first) noexcept {
  const double arc = timing.arc_at(clock);
  if (!(arc > 0.0) || !(first > 0.0)) return;
  const double* y = solver.state();
  double allowed = kNoLimit;  // |sddot| that adds at most A_j along the start tangent
  for (int j = 0; j < model.dofs; ++j) {
    const double tangent = std::abs(y[slots.z + j] / model.length);
    if (tangent > 0.0) {
      allowed = std::min(allowed, speed.ramp_bound(j, bounds.acceleration) / tangent);
    }
  }
  if (!std::isfinite(allowed)) return;
  const double distance = arc * model.length;
  const Ramp& ramp = speed.ramp();
  double duration = std::sqrt(6.0 * distance / allowed);
  for (int iteration = 0; iteration < 6; ++iteration) {
    constexpr int kChecks = 128;
    const double dt = (ramp.duration + duration) / kChecks;
    double tau = 0.0;
    double k_before = 0.0;
    double peak = 0.0;
    for (int i = 1; i <= kChecks; ++i) {
      double k = 0.0;
      double slope = 0.0;
      ramp.evaluate(ramp.t0 + i * dt, k, slope);
      tau += 0.5 * (k_before + k) / first * dt;
      k_before = k;
      const double w = std::min(tau / duration, 1.0);
      double h1 = 0.0;
      double h2 = 0.0;
      detail::Dynamics::CatchUp::shape(w, h1, h2);
      if (w >= 1.0) {
        h1 = 0.0;
        h2 = 0.0;
      }
      const double ratio = k / first;
      peak = std::max(peak, distance * std::abs(h2 * ratio * ratio / (duration * duration) +
                                                h1 * slope / (first * duration)));
    }
    if (!(peak > 0.0)) break;
    duration *= std::sqrt(peak / allowed);
  }
  const double span = first * duration * model.speed_reference / model.length;
  dynamics.catch_up = detail::Dynamics::CatchUp{arc, clock, std::min(span, 0.5 * (1.0 - clock))};
  if (!(dynamics.catch_up.span > 0.0)) dynamics.catch_up = detail::Dynamics::CatchUp{};
}

CommandResult Stepper::set_goal(const double* goal) noexcept { return impl_->set_goal(goal); }

CommandResult Stepper::Impl::set_goal(const double* new_goal) noexcept {
  if (new_goal == nullptr || !all_finite(new_goal, model.dofs)) return CommandResult::kNonFinite;
  const Transition next = transition(motion, Command::kSetGoal);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  goal.retarget(time, new_goal, bounds.acceleration, options.goal_time_constant);
  motion = next.from(motion);
  dirty = true;
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_speed_scale(double scale) noexcept {
  return impl_->set_speed_scale(scale);
}

CommandResult Stepper::Impl::set_speed_scale(double scale) noexcept {
  if (!std::isfinite(scale)) return CommandResult::kNonFinite;
  if (scale < 0.0) return CommandResult::kOutOfRange;
  const Transition next = transition(motion, Command::kSetSpeedScale);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  speed.command(scale);
  motion = next.from(motion);
  if (moving_state()) replan_speed(options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::pause() noexcept { return impl_->pause(); }

CommandResult Stepper::Impl::pause() noexcept {
  const Transition next = transition(motion, Command::kPause);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  if (!next.moves()) {  // pausing or paused: idempotent; a seek through rest stays paused
    if (pending_seek.pending()) pending_seek.then = PendingSeek::Then::kStayPaused;
    return CommandResult::kAccepted;
  }
  motion = next.next;
  held_speed_until = 0.0;
  replan_pause_or_resume(time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::resume() noexcept { return impl_->resume(); }

CommandResult Stepper::Impl::resume() noexcept {
  const Transition next = transition(motion, Command::kResume);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  if (pending_seek.pending()) {  // the seek happens at rest first; then this resume
    pending_seek.then = PendingSeek::Then::kResume;
    return CommandResult::kAccepted;
  }
  motion = next.from(motion);
  if (offset.held()) {
    // Paused off the path (a seek): first the move to the path at rest, a straight line within
    // the bounds, then the speed ramp, which starts where that move ends.
    unfreeze_offset();
    held_speed_until = offset.end_time();
    replan_pause_or_resume(held_speed_until);
    return CommandResult::kAccepted;
  }
  replan_pause_or_resume(time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::stop() noexcept { return impl_->stop(); }

CommandResult Stepper::Impl::stop() noexcept {
  const Transition next = transition(motion, Command::kStop);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  if (!next.moves()) return CommandResult::kAccepted;  // idle or stopping: idempotent
  motion = next.next;
  pending_seek = PendingSeek{};
  held_speed_until = 0.0;
  replan_speed(options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::seek_phase(double phase) noexcept { return impl_->seek(phase); }

CommandResult Stepper::seek_arc_length(double arc_length) noexcept {
  const detail::Model& m = impl_->model;
  if (!std::isfinite(arc_length)) return CommandResult::kNonFinite;
  if (!m.arc_length_model) return CommandResult::kNotApplicable;
  // Similarity scaling: the arc length of the running path, s L long.
  const double length = m.length * impl_->length_ratio();
  if (arc_length < 0.0 || arc_length > length) return CommandResult::kOutOfRange;
  return seek_phase(std::exp(-m.alpha_x * arc_length / length));  // Eq. (12)
}

CommandResult Stepper::Impl::seek(double phase) noexcept {
  if (!std::isfinite(phase)) return CommandResult::kNonFinite;
  const double lowest = model.arc_length_model ? model.end_phase : 0.0;
  if (!(phase > lowest * (1.0 - 1e-12) && phase <= 1.0)) return CommandResult::kOutOfRange;
  const Transition next = transition(motion, Command::kSeek);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  Scratch& s = scratch;
  published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  if (pending_seek.pending()) {  // still pausing for an earlier seek: this one replaces it
    pending_seek.phase = phase;
    return CommandResult::kAccepted;
  }
  const bool moving = seek_velocity_mismatch(phase) > 0.0;  // 0: at rest
  if (motion != Motion::kPaused && moving && !seek_is_small(phase)) {
    seek_through_rest(phase);
    return CommandResult::kAccepted;
  }
  jump_to_path(phase);
  // Settling or finished: running again, or settling for a standard DMP's phase beyond the path.
  if (next.moves()) {
    motion = dynamics.beyond_path(solver.state()) ? Motion::kSettling : next.next;
  }
  // A speed ramp under way (e.g. the 10 ms start ramp, made for the slow start of the path)
  // is re-planned for the speed at the new phase, from k' = 0: its k' ydot / k term at the new
  // phase would be another speed's (the acceleration this changes is in the offset below).
  if (motion != Motion::kPaused && !speed.done(time)) {
    double k = 0.0;
    double slope = 0.0;
    speed.at(time, k, slope);
    speed.set_ramp(Ramp::constant(time, k));
    replan_speed(options.speed_ramp_time);
  }
  set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), motion == Motion::kPaused);
  return CommandResult::kAccepted;
}

// max_j |ydot_j now - ydot_j of the motion at `phase`| / V_j, the motion at the target taken at
// the executed speed scale from the profile (the primitive's own start and goal).
double Stepper::Impl::seek_velocity_mismatch(double phase) const noexcept {
  if (look_ahead.samples() == 0) return 0.0;
  double k = 0.0;
  double slope = 0.0;
  speed.at(time, k, slope);
  const double u = model.u_of(phase);
  const double position = model.time_phase
                              ? timing.clock_of_arc(u - kSeekArcTolerance) / look_ahead.step()
                              : u / look_ahead.step();
  const int node =
      static_cast<int>(std::clamp(std::round(position), 0.0, look_ahead.samples() - 1.0));
  double worst = 0.0;
  bool at_rest = true;
  const std::vector<double>& published_velocity = scratch.pub_v;
  double* transform = scratch.transform.data();
  model.path_transform(dynamics.start.data(), goal.target(), transform);
  for (int j = 0; j < model.dofs; ++j) {
    // The spatial scaling moves the path with S (ReferenceTable::at).
    double mapped = 0.0;
    for (int i = 0; i < model.dofs; ++i) {
      mapped += transform[j * model.dofs + i] * look_ahead.velocity(node, i);
    }
    const double target = k * mapped;
    const double bound = bounds.velocity[j];
    worst = std::max(worst, std::abs(published_velocity[j] - target) / bound);
    // (finished: ~1e-6 L / T)
    at_rest = at_rest && std::abs(published_velocity[j]) <= 1e-3 * bound;
  }
  // From rest the offset only brings the motion up to the path's speed (published between 0
  // and the nominal); nothing is carried that a pause could leave behind.
  return at_rest ? 0.0 : worst;
}

// The offset a jump to `phase` would leave (what was published against the path there, at the
// executed speed scale) blends out within blend_min_time adding at most kSeekAtSpeedShare of
// the acceleration bounds: a seek that small is blended at speed. Uses scratch.pub_p/pub_v (the
// published state) and nom_p/nom_v.
bool Stepper::Impl::seek_is_small(double phase) noexcept {
  if (look_ahead.samples() == 0) return false;
  Scratch& s = scratch;
  double k = 0.0;
  double slope = 0.0;
  speed.at(time, k, slope);
  const double u = model.u_of(phase);
  reference.at(u, dynamics.start.data(), goal.target(), s.nom_p.data(), s.nom_v.data());
  const double position = model.time_phase
                              ? timing.clock_of_arc(u - kSeekArcTolerance) / look_ahead.step()
                              : u / look_ahead.step();
  const int node =
      static_cast<int>(std::clamp(std::round(position), 0.0, look_ahead.samples() - 1.0));
  const double T = options.blend_min_time;
  double* transform = s.transform.data();  // the spatial scaling moves the path with S
  model.path_transform(dynamics.start.data(), goal.target(), transform);
  for (int j = 0; j < model.dofs; ++j) {
    double mapped = 0.0;
    for (int i = 0; i < model.dofs; ++i)
      mapped += transform[j * model.dofs + i] * look_ahead.velocity(node, i);
    const double dp = s.pub_p[j] - s.nom_p[j];
    const double dv = s.pub_v[j] - k * mapped;
    if (detail::OffsetBlend::added_acceleration(dp, dv, T) >
        kSeekAtSpeedShare * bounds.acceleration[j]) {
      return false;
    }
  }
  return true;
}

// Pause now (the table's pause), seek once paused, then resume unless it was pausing already.
void Stepper::Impl::seek_through_rest(double phase) noexcept {
  pending_seek = PendingSeek{
      motion != Motion::kPausing ? PendingSeek::Then::kResume : PendingSeek::Then::kStayPaused,
      phase};
  const Transition pausing = transition(motion, Command::kPause);
  if (pausing.moves()) {
    motion = pausing.next;
    held_speed_until = 0.0;
    replan_pause_or_resume(time);
  }
}

// The nominal state jumps to the path at `phase`, towards the target goal.
void Stepper::Impl::jump_to_path(double phase) noexcept {
  // The goal filter is complete from now on (what it had left is part of the offset), else the
  // attractor would pull towards g(t).
  goal.complete();
  if (goal.changed() && !model.offset_scaling && !model.similarity) {
    // After a goal change the path is the demonstrated one towards the new goal (translated so
    // that it ends there): the path from the old start would carry the attractor's correction
    // of the start-goal difference, |d2y/du2| ~ alpha_z beta_z |D|, at the path's beginning
    // (goal-offset and similarity scaling have D = 0 by construction).
    const PrimitiveData& data = primitive.data();
    for (int j = 0; j < model.dofs; ++j) {
      dynamics.start[j] = goal.target(j) - (data.goal[j] - data.start[j]);
    }
    goal.forget_change();
  }
  double* y = solver.state();
  reference.at(model.u_of(phase), dynamics.start.data(), goal.target(), y, y + slots.z);
  y[slots.phase] = phase;
  // Time-phase timing: the clock moves to the earliest time the fitted timing is at this arc
  // length (within kSeekArcTolerance: in a dwell the fitted arc length creeps by ~1e-5 L, and
  // the clock must land at the dwell's beginning), so that the rest of the motion keeps the
  // demonstration's timing from there.
  if (model.time_phase) y[slots.clock] = timing.clock_of_arc(model.u_of(phase) - kSeekArcTolerance);
  dynamics.catch_up = detail::Dynamics::CatchUp{};  // s is on the fitted s(u_t) again
  dynamics.equations = Equations::kPath;
  dirty = true;
}

CommandResult Stepper::reset_state(const double* position, const double* velocity) noexcept {
  return impl_->reset_state(position, velocity);
}

CommandResult Stepper::Impl::reset_state(const double* position, const double* velocity) noexcept {
  const int d = model.dofs;
  if (position == nullptr || velocity == nullptr || !all_finite(position, d) ||
      !all_finite(velocity, d)) {
    return CommandResult::kNonFinite;
  }
  const Transition next = transition(motion, Command::kResetState);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  Scratch& s = scratch;
  published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  double k = 0.0;
  double slope = 0.0;
  speed.at(time, k, slope);
  // Nearly stopped: the measured velocity is noise. Compared with the executed speed scale
  // (and a floor), never with the commanded one (0 after a speed 0).
  const double planned = std::max(k, std::min(speed.ramp().k1, speed.cap()));
  const bool carries = k > std::max(kResetSpeedFloor, 0.05 * planned);
  for (int j = 0; j < d; ++j) {
    s.pub_p[j] = position[j];
    if (carries) {
      const double bound = look_ahead.peak_velocity()[j] * std::max(1.0, k) + bounds.velocity[j];
      s.pub_v[j] = std::clamp(velocity[j], -bound, bound);
    }
  }
  motion = next.from(motion);
  set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), motion == Motion::kPaused);
  return CommandResult::kAccepted;
}

CommandResult Stepper::hold(const double* position) noexcept { return impl_->hold(position); }

CommandResult Stepper::Impl::hold(const double* position) noexcept {
  if (position == nullptr || !all_finite(position, model.dofs)) return CommandResult::kNonFinite;
  const Transition next = transition(motion, Command::kHold);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  enter_hold(position);
  motion = next.from(motion);
  return CommandResult::kAccepted;
}

void Stepper::set_planning_limits(const Eigen::VectorXd& velocity,
                                  const Eigen::VectorXd& acceleration) {
  Impl& s = *impl_;
  s.look_ahead.set_limits(velocity, acceleration);
  if (s.motion != Motion::kIdle) s.update_planned_limit();  // re-planned if it binds (or bound)
}

double Stepper::speed_limit_ahead() const noexcept { return impl_->look_ahead.planned; }

CommandResult Stepper::set_urgent_ramps(const double* acceleration) noexcept {
  return impl_->set_urgent_ramps(acceleration);
}

CommandResult Stepper::Impl::set_urgent_ramps(const double* acceleration) noexcept {
  if (acceleration != nullptr) {
    for (int j = 0; j < model.dofs; ++j) {
      if (!std::isfinite(acceleration[j])) return CommandResult::kNonFinite;
      if (!(acceleration[j] > 0.0)) return CommandResult::kOutOfRange;
    }
  }
  const Transition next = transition(motion, Command::kSetUrgentRamps);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  motion = next.from(motion);
  if (acceleration == nullptr) {
    speed.end_urgent();
    return CommandResult::kAccepted;
  }
  speed.set_urgent(acceleration);
  if (motion != Motion::kIdle && motion != Motion::kPaused) replan_speed(options.speed_ramp_time);
  return CommandResult::kAccepted;
}

CommandResult Stepper::set_speed_cap(double cap) noexcept { return impl_->set_speed_cap(cap); }

CommandResult Stepper::Impl::set_speed_cap(double cap) noexcept {
  if (std::isnan(cap)) return CommandResult::kNonFinite;
  if (cap < 0.0) return CommandResult::kOutOfRange;
  const Transition next = transition(motion, Command::kSetSpeedCap);
  if (!next.applicable()) return CommandResult::kNotApplicable;
  motion = next.from(motion);
  if (cap == speed.cap()) return CommandResult::kAccepted;
  if (motion == Motion::kIdle || motion == Motion::kPaused) {
    speed.set_cap(cap);
    return CommandResult::kAccepted;
  }
  double k = 0.0;
  double slope = 0.0;
  speed.at(time, k, slope);
  if (cap < k) {
    cap_below_speed(cap);
    return CommandResult::kAccepted;
  }
  const double before = speed_goal();
  speed.set_cap(cap);
  // Only a change of the executed target re-plans (no integrator re-initialization either).
  if (speed_goal() != before || speed.ramp().k1 > cap) replan_speed(options.speed_ramp_time);
  return CommandResult::kAccepted;
}

// A limit demands it at once: k steps to the cap (the velocity steps by that ratio), and the
// acceleration step this causes is blended out (position, offset velocity kept).
void Stepper::Impl::cap_below_speed(double cap) noexcept {
  Scratch& s = scratch;
  published_now(s.pub_p.data(), s.pub_v.data(), s.pub_a.data());
  for (int j = 0; j < model.dofs; ++j) {
    double op, ov, oa;
    offset.at(time, j, op, ov, oa);
    s.off_v[j] = ov;
  }
  const bool held = offset.held();
  speed.set_cap(cap);
  speed.set_ramp(Ramp::constant(time, cap));
  replan_speed(options.speed_ramp_time);
  nominal_now(s.nom_p.data(), s.nom_v.data(), s.nom_a.data());
  for (int j = 0; j < model.dofs; ++j) s.pub_v[j] = s.nom_v[j] + s.off_v[j];
  set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), held);
}

// ---------------------------------------------------------------------------------------------
// The tick.

StepResult Stepper::step(Setpoint& out) noexcept {
  Impl& s = *impl_;
  const int d = s.model.dofs;
  if (out.position.size() != d || out.velocity.size() != d || out.acceleration.size() != d) {
    return StepResult::kBadSetpoint;
  }
  StepResult result = s.integrate();
  if (s.motion == Motion::kIdle) {
    s.write_hold(out);
  } else if (!s.write_motion(out)) {
    // Finite state, non-finite setpoint (overflow in Eq. 38): hold as for a solver failure.
    result = StepResult::kNonFinite;
    s.hold_last_good(s.scratch.pub_p.data());
    s.write_hold(out);
  } else {
    if (s.path_done() || s.path_ends_within_tick()) {
      s.switch_to_settle(out);
      out.phase = s.solver.state()[s.slots.phase];  // the path is complete (early: x > end)
    }
    s.flush_phase();
    s.advance_motion(out.speed_scale, out.velocity);
  }
  s.write_common(out);
  return result;
}

// One period of the integrator (nothing while idle); on a failure, the hold.
StepResult Stepper::Impl::integrate() noexcept {
  const std::uint64_t next_tick = tick + 1;
  const double next_time = static_cast<double>(next_tick) * period();  // not by adding h
  StepResult result = StepResult::kOk;
  if (motion != Motion::kIdle) {
    update_planned_limit();  // Inf without planning limits: a limit switched off is lifted
    double* y = solver.state();
    std::copy(y, y + slots.size, published.last_good.begin());
    if (dirty) {
      solver.reset(time);
      dirty = false;
    }
    const int flag = solver.advance(next_time);
    if (flag != 0 || !all_finite(y, slots.size)) {
      result = flag != 0 ? StepResult::kSolverFailure : StepResult::kNonFinite;
      tick = next_tick;
      time = next_time;
      hold_last_good(published.last_position.data());
    }
  }
  tick = next_tick;
  time = next_time;
  return result;
}

// Back to the last good state (finite phase), idle at `position`.
void Stepper::Impl::hold_last_good(const double* position) noexcept {
  std::copy(published.last_good.begin(), published.last_good.end(), solver.state());
  enter_hold(position);
  dirty = true;
}

void Stepper::Impl::write_hold(Setpoint& out) const noexcept {
  for (int j = 0; j < model.dofs; ++j) {
    out.position[j] = published.hold_position[j];
    out.velocity[j] = 0.0;
    out.acceleration[j] = 0.0;
  }
  out.phase = solver.state()[slots.phase];
  out.path_velocity.setZero();
  out.path_acceleration.setZero();
  out.arc_speed = 0.0;
  out.speed_scale = 0.0;
  out.speed_scale_rate = 0.0;
}

// Nominal plus offset; false (and `out` not to be used) when the setpoint is not finite.
bool Stepper::Impl::write_motion(Setpoint& out) noexcept {
  const int d = model.dofs;
  Scratch& s = scratch;
  std::vector<double>& last_position = published.last_position;
  std::copy(last_position.begin(), last_position.end(), s.pub_p.begin());  // last published
  const double factor = nominal_now(s.nom_p.data(), s.nom_v.data(), s.nom_a.data());
  path_factor = factor;
  offset.end_if_done(time);
  double speed_squared = 0.0;
  double chord = 0.0;
  for (int j = 0; j < d; ++j) {
    double op, ov, oa;
    offset.at(time, j, op, ov, oa);
    const double position = s.nom_p[j] + op;
    const double velocity = s.nom_v[j] + ov;
    const double step_length = position - last_position[j];
    chord += step_length * step_length;
    speed_squared += model.metric[j] * velocity * velocity;
    out.position[j] = position;
    out.velocity[j] = velocity;
    out.acceleration[j] = s.nom_a[j] + oa;
    last_position[j] = position;
  }
  if (out.path_velocity.size() == d && out.path_acceleration.size() == d) {
    for (int j = 0; j < d; ++j) {
      out.path_velocity[j] = s.nom_v[j];
      out.path_acceleration[j] = s.nom_a[j];
    }
  }
  if (!all_finite(out.position.data(), d) || !all_finite(out.velocity.data(), d) ||
      !all_finite(out.acceleration.data(), d) || !std::isfinite(speed_squared) ||
      !std::isfinite(chord)) {
    return false;
  }
  published.chord_length += std::sqrt(chord);
  double k = 0.0;
  double slope = 0.0;
  speed.at(time, k, slope);
  out.speed_scale = k;
  out.speed_scale_rate = slope;
  out.phase = solver.state()[slots.phase];
  out.arc_speed =
      (model.arc_length_model && dynamics.equations == Equations::kPath && !offset.active())
          ? factor * model.length * length_ratio()
          : std::sqrt(speed_squared);
  return true;
}

// The end of the demonstrated path (or, with time-phase timing, of the demonstrated time).
bool Stepper::Impl::path_done() const noexcept {
  const double* y = solver.state();
  return model.arc_length_model && dynamics.equations == Equations::kPath &&
         (y[slots.phase] <= model.end_phase || timing.done(y[slots.clock]));
}

// The arc-phase speed's terminal envelope E = (u (2 - u))^(2/3) (primitive.cpp) has an infinite
// slope at s = L: the path's sddot has an integrable spike there, and its acceleration
// setpoint a term sddot z / L that z != 0 (a goal shaped late, a restart's offset blending out)
// makes large. A tick that integrated across s = L sampled both sides of it (a velocity
// residual 4 times the property test's tolerance after a resume at speed scale 2.8; with a goal
// changed late, 0.05-0.10 at k = 3). So the switch is made kEarlySwitchTicks ticks early, where the
// path would reach s = L within them at its present speed (the spike's trapezoid error falls as
// u^(-7/3): 3^(7/3) = 13 times smaller three ticks out); the acceleration mismatch is then blended
// as at any switch. Only where z can be far from 0 at s = L: an offset blending out or a goal
// changed. A path that runs undisturbed arrives with z ~ 0 and switches at s = L as it always did
// (three ticks early, the fits' goal errors at the end triple: 3.3e-4 L against 1.2e-4 L).
bool Stepper::Impl::path_ends_within_tick() const noexcept {
  if (!model.arc_length_model || model.time_phase || dynamics.equations != Equations::kPath)
    return false;
  if (!offset.active() && !goal.changed()) return false;
  // A pause or a stop may come to rest within those ticks, short of s = L.
  if (motion == Motion::kPausing || motion == Motion::kStopping) return false;
  const double x = solver.state()[slots.phase];
  if (!(x > 0.0)) return false;
  const double s = -model.length * std::log(x) / model.alpha_x;  // Eq. (12)
  return model.length - s <= kEarlySwitchTicks * path_factor * model.length * period();
}

// Eqs. (39)-(40) from here, z = tau ydot / k so that the velocity (k / tau) z is kept; the
// acceleration mismatch of the switch is blended out.
void Stepper::Impl::switch_to_settle(const Setpoint& out) noexcept {
  const int d = model.dofs;
  Scratch& s = scratch;
  double* y = solver.state();
  const double k = out.speed_scale;
  double stiffness = 0.0;
  double damping = 0.0;  // the damping term's share of the acceleration bound, 2 w |v_j| <= A_j
  double distance_squared = 0.0;
  double speed_squared = 0.0;
  for (int j = 0; j < d; ++j) {
    const double error = y[j] - goal.target(j);
    stiffness = std::max(stiffness, std::abs(error) / bounds.acceleration[j]);
    damping = std::max(damping, 2.0 * std::abs(s.nom_v[j]) / bounds.acceleration[j]);
    distance_squared += model.metric[j] * error * error;
    speed_squared += model.metric[j] * s.nom_v[j] * s.nom_v[j];
  }
  // From (e, v) the critically damped Eqs. (39)-(40), e(t) = (e + (v + w e) t) exp(-w t) with
  // w = k sqrt(alpha_z beta_z) / tau_s, reach g without crossing it when v heads for g and
  // w >= |v| / |e|, and a velocity across (e, v) moves the distance by at most about
  // |v_across| / (e w). A path that ends before its motion has come to rest (a fitted speed that
  // reaches s = L early) overshot g at the model's tau_s = T and came back slowly (issue 24:
  // 1.8 mm away at s = L, 3.3 mm 0.4 s later); tau_s is therefore at most the one of
  // w = kSettleApproachMargin |v| / |e|, and never below what the acceleration bound allows
  // (the spring alpha_z beta_z |e_j| / tau_s^2 and the damping 2 w |v_j| within A_j).
  // Only where the model's tau_s would take the motion more than kSettleExcursion L past g
  // (|v| / (e w) at most): a path that ends at rest keeps its switch as it was.
  const double root_gain = std::sqrt(model.alpha_z * model.beta_z);
  double tau = model.settle_tau;
  const double nominal_speed = std::sqrt(speed_squared);
  if (k > 1e-9 &&
      nominal_speed * model.settle_tau / (M_E * k * root_gain) > kSettleExcursion * model.length) {
    tau = std::min(
        tau, k * root_gain * std::sqrt(distance_squared) / (kSettleApproachMargin * nominal_speed));
  }
  dynamics.settle_tau_run =
      std::max({tau, root_gain * std::sqrt(stiffness), k * root_gain * damping});
  for (int j = 0; j < d; ++j) {
    s.pub_p[j] = out.position[j];
    s.pub_v[j] = out.velocity[j];
    s.pub_a[j] = out.acceleration[j];
    y[slots.z + j] = k > 1e-9 ? dynamics.settle_tau_run * s.nom_v[j] / k : 0.0;
  }
  dynamics.equations = Equations::kSettle;
  dirty = true;
  // The path is complete (its phase says so to the setpoint and to seeks).
  y[slots.phase] = std::min(y[slots.phase], model.end_phase);
  set_offset(s.pub_p.data(), s.pub_v.data(), s.pub_a.data(), offset.held());
}

// No denormals: a standard DMP's F(x) ~ x is 0 here.
void Stepper::Impl::flush_phase() noexcept {
  double& x = solver.state()[slots.phase];
  if (!model.arc_length_model && x < kPhaseFlush && x != 0.0) {
    x = 0.0;
    dirty = true;
  }
}

// The automatic transitions at the end of a tick (k: the executed speed scale).
void Stepper::Impl::advance_motion(double k, const Eigen::VectorXd& velocity) noexcept {
  const bool ramp_done = speed.done(time);
  const bool beyond = dynamics.beyond_path(solver.state());
  const Motion path_or_settle = beyond ? Motion::kSettling : Motion::kRunning;
  switch (motion) {
    case Motion::kStarting:
      if (ramp_done && dynamics.entry_blend.done(time)) motion = path_or_settle;
      break;
    case Motion::kResuming:
      if (ramp_done) motion = path_or_settle;
      break;
    case Motion::kRunning:
      if (beyond) motion = Motion::kSettling;
      break;
    case Motion::kPausing:
      if (ramp_done && k == 0.0 && !offset.moving(time)) {
        motion = Motion::kPaused;
        if (pending_seek.pending()) {  // at rest now: the seek, then the resume it stood for
          const PendingSeek made = pending_seek;
          pending_seek = PendingSeek{};
          seek(made.phase);
          if (made.then == PendingSeek::Then::kResume) resume();
        }
      }
      break;
    case Motion::kStopping:
      if (ramp_done && k == 0.0 && !offset.moving(time)) {
        enter_hold(published.last_position.data());
      }
      break;
    default: break;
  }
  if (motion == Motion::kSettling && !offset.active() && at_goal(velocity)) {
    motion = Motion::kFinished;
  }
}

// |y - g| and tau |ydot| against a fraction of L (in the metric) for an AL-DMP; of the larger
// of |g - y0| and the distance travelled for a standard DMP (a closed motion has g = y0).
bool Stepper::Impl::at_goal(const Eigen::VectorXd& velocity) const noexcept {
  const double* y = solver.state();
  double offset_squared = 0.0;
  double motion_squared = 0.0;
  double span = 0.0;
  for (int j = 0; j < model.dofs; ++j) {
    const double m = model.metric[j];
    const double g = goal.target(j);
    offset_squared += m * (y[j] - g) * (y[j] - g);
    motion_squared += m * velocity[j] * velocity[j];
    span += (g - dynamics.start[j]) * (g - dynamics.start[j]);
  }
  const double scale = model.arc_length_model
                           ? model.length
                           : std::max({std::sqrt(span), published.chord_length, 1e-12});
  const double tau = model.arc_length_model ? model.settle_tau : model.duration;
  const double tolerance = options.finish_tolerance * scale;
  return std::sqrt(offset_squared) <= tolerance && tau * std::sqrt(motion_squared) <= tolerance;
}

void Stepper::Impl::write_common(Setpoint& out) const noexcept {
  out.time = time;
  out.tick = tick;
  out.state = public_state();
  // AL-DMP: from the phase (Eq. 12) also at rest, so that a finished stop keeps the arc length
  // where it stopped (the distance travelled, chord_length, is another quantity).
  const double x = solver.state()[slots.phase];
  out.arc_length =
      model.arc_length_model ? model.arc_length_of(x) * length_ratio() : published.chord_length;
}

// Similarity scaling: the arc length of the running path over the primitive's (the offset ratio
// s at the filtered goal); 1 otherwise. The phase is the primitive's, s / L the same.
double Stepper::Impl::length_ratio() const noexcept {
  if (!model.similarity) return 1.0;
  double* g = scratch.filtered_goal.data();
  goal.at(time, g);
  double ratio = 1.0;
  model.spatial.compute(dynamics.start.data(), g, scratch.transform.data(), &ratio);
  return ratio;
}

namespace detail {
Motion StepperAccess::motion(const Stepper& stepper) noexcept { return stepper.impl_->motion; }
bool StepperAccess::seek_pending(const Stepper& stepper) noexcept {
  return stepper.impl_->pending_seek.pending();
}
}  // namespace detail

}  // namespace aldmp
