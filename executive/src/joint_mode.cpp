#include "joint_mode.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <unordered_set>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "robot_loop.hpp"

namespace aldmp {
namespace {

// The shortest speed ramp with the robot in the loop [s] (phase stopping reacts within it).
constexpr double kRobotLoopRampTime = 0.05;

}  // namespace

// A Stepper whose transitions (seeks, restarts, speed ramps, the settle switch) are shaped
// within min(its primitive's own peaks, the shaping fractions of the limits): with limits far
// above the motion (derived ones included) an unmodified motion is the primitive's rollout bit
// for bit, and tight configured limits tighten the transitions. Allocates.
std::unique_ptr<Stepper> JointMode::make_stepper(Primitive primitive) const {
  const ExecutiveOptions& options = core_.options;
  auto stepper = std::make_unique<Stepper>(primitive, options.stepper);
  if (!has_guard) return stepper;
  StepperOptions o = options.stepper;
  o.velocity_bound = stepper->peak_velocity().cwiseMin(options.shaping_velocity_fraction *
                                                       options.limits.velocity);
  o.acceleration_bound = stepper->peak_acceleration().cwiseMin(
      options.shaping_acceleration_fraction * options.limits.acceleration);
  if (options.robot.enabled) {
    // Phase stopping has to slow the path as fast as the limits allow (a held robot sees the
    // setpoints run ahead while the speed ramps down): speed ramps use the shaping share of
    // the limits, not the primitive's own peaks, and no longer floor.
    o.acceleration_bound = options.shaping_acceleration_fraction * options.limits.acceleration;
    o.speed_ramp_time = std::min(o.speed_ramp_time, kRobotLoopRampTime);
  }
  if (o.velocity_bound != stepper->velocity_bound() ||
      o.acceleration_bound != stepper->acceleration_bound() ||
      o.speed_ramp_time != options.stepper.speed_ramp_time) {
    stepper = std::make_unique<Stepper>(std::move(primitive), o);
  }
  // The Stepper plans its speed ramps ahead along the primitive's own profile
  // (Stepper::set_planning_limits): within the margin of the velocity limits, and of the
  // acceleration limits less the share the shaped transitions (speed ramps) may add on top.
  // The reactive cap (speed_cap()) covers what the profile does not know (goal changes).
  // With the robot in the loop the speed is also planned within held_robot_speed().
  const double reserve = options.limits.margin - options.shaping_acceleration_fraction;
  if (reserve > 0.0) {
    Eigen::VectorXd velocity = options.limits.margin * options.limits.velocity;
    if (options.robot.enabled) velocity = velocity.cwiseMin(held_robot_speed(options));
    stepper->set_planning_limits(velocity, reserve * options.limits.acceleration);
  }
  return stepper;
}

const Primitive& JointMode::primitive(int index) const {
  const int loaded = static_cast<int>(steppers.size());
  if (index >= loaded && index < loaded + PrimitiveSlots::kSlots &&
      slots[static_cast<std::size_t>(index - loaded)]) {
    return slots[static_cast<std::size_t>(index - loaded)]->primitive();
  }
  return steppers.at(static_cast<std::size_t>(index))->primitive();
}

ExecutiveBase::Summary JointMode::summary(int index) const {
  const Primitive& p = primitive(index);
  return {p.kind() == Kind::kAlDmp ? p.length() : (p.data().goal - p.data().start).norm(),
          p.duration()};
}

int JointMode::install(Primitive primitive) {
  if (primitive.dofs() != dofs) {
    throw Error("executive: primitive '" + primitive.name() + "' has " +
                std::to_string(primitive.dofs()) + " degrees of freedom, the loaded ones " +
                std::to_string(dofs));
  }
  const int loaded = static_cast<int>(steppers.size());
  for (int slot = 0; slot < PrimitiveSlots::kSlots; ++slot) {
    const int index = loaded + slot;
    if (slot_busy[static_cast<std::size_t>(slot)].load(std::memory_order_acquire)) continue;
    if (core_.active_primitive.load(std::memory_order_acquire) == index) continue;
    slots[static_cast<std::size_t>(slot)] = make_stepper(std::move(primitive));
    slot_busy[static_cast<std::size_t>(slot)].store(true, std::memory_order_release);
    return index;
  }
  return -1;
}

void JointMode::release_slot(int index) noexcept {
  const int slot = index - static_cast<int>(steppers.size());
  if (slot >= 0 && slot < PrimitiveSlots::kSlots)
    slot_busy[static_cast<std::size_t>(slot)].store(false, std::memory_order_release);
}

Stepper& JointMode::at(int index) noexcept {
  const int loaded = static_cast<int>(steppers.size());
  return index < loaded ? *steppers[static_cast<std::size_t>(index)]
                        : *slots[static_cast<std::size_t>(index - loaded)];
}

double JointMode::phase_factor() const noexcept {
  return core_.robot != nullptr ? core_.robot->phase_factor() : 1.0;
}

MotionState JointMode::state() const noexcept {
  if (approach.active) {
    if (approach.stopping) return MotionState::kStopping;  // decelerating along the approach
    return approach.paused && approach.k <= 0.0 ? MotionState::kPaused : MotionState::kApproaching;
  }
  return setpoint.state;
}

bool JointMode::advancing() const noexcept {
  if (approach.active) return !approach.paused && !approach.stopping;
  const MotionState now = stepper().state();
  return now == MotionState::kRunning || now == MotionState::kSettling;
}

bool JointMode::in_motion() const noexcept {
  if (approach.active) return true;
  const MotionState now = stepper().state();
  return now == MotionState::kRunning || now == MotionState::kPaused ||
         now == MotionState::kSettling || now == MotionState::kStopping;
}

// Starts `command` at once: from the current setpoint (position and velocity), or at rest
// from its start position, which must then be where the setpoint is.
//
// With limits in force the primitive starts translated to where the robot is, towards its
// own goal translated alike, and the goal is then shaped to the one wanted. Both kinds are
// translation invariant (the forcing term does not depend on y), so the translated start
// has no attractor jump; started as it is from elsewhere, the spring of Eqs. (1)/(35) would
// pull towards the demonstrated path with about alpha_z beta_z |y - y0| (sdot / L)^2, e.g.
// 78 /s^2 for a 1 s standard DMP half a unit away. Under similarity scaling the start from
// elsewhere has no attractor jump either (D = 0: the shape is turned and scaled onto the
// robot's start-to-goal vector), so it starts towards the wanted goal, unshaped; a closed loop
// falls back to translation and is shaped like fixed scaling.
Rejection JointMode::start_now(const Command& command) noexcept {
  Stepper& current = stepper();
  Stepper& next = at(command.primitive);
  if (&next != &current) next.set_speed_scale(core_.speed_scale * phase_factor());
  next.set_speed_cap(core_.cap);
  const double* position =
      command.has_start ? command.start_position.data() : setpoint.position.data();
  const double* velocity = command.has_start ? rest.data() : setpoint.velocity.data();
  const double* acceleration = command.has_start ? rest.data() : setpoint.acceleration.data();
  const PrimitiveData& data = next.primitive().data();
  const bool shape_follows =
      data.scaling == ForcingScaling::kSimilarity && !next.spatial_scaling().closed_loop();
  std::array<double, kMaxCommandDofs> wanted{};
  std::array<double, kMaxCommandDofs> translated{};
  bool shaped = false;
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    wanted[i] = command.has_goal ? command.goal[i] : data.goal[j];
    translated[i] =
        has_guard && !shape_follows ? data.goal[j] + (position[j] - data.start[j]) : wanted[i];
    shaped = shaped || translated[i] != wanted[i];
  }
  const Rejection rejection =
      rejection_of(next.start(position, velocity, translated.data(), acceleration));
  if (rejection != Rejection::kNone) {
    if (command.primitive != core_.active) release_slot(command.primitive);
    return rejection;
  }
  if (command.primitive != core_.active) release_slot(core_.active);
  core_.active = command.primitive;
  if (core_.robot != nullptr) core_.robot->started();
  goal_in_force = translated;
  shaper.active = shaped;
  if (shaped) {
    shaper.goal = translated;
    shaper.rate.fill(0.0);
    shaper.target = wanted;
  }
  return rejection;
}

Rejection JointMode::start(const Command& command) noexcept {
  const MotionState now = state();
  if (command.has_start && now != MotionState::kIdle && now != MotionState::kFinished) {
    if (command.primitive != core_.active) release_slot(command.primitive);
    return Rejection::kStartWhileMoving;
  }
  if (approach.active) {  // a start from the current setpoint ends the approach, continuously
    approach.active = false;
    const int pending = approach.start.primitive;
    if (pending != command.primitive && pending != core_.active) release_slot(pending);
    const Rejection rejection = start_now(command);
    if (rejection != Rejection::kNone) core_.trip(SupervisorFault::kStepFailure);  // moving: brake
    return rejection;
  }
  if (!command.has_start) return start_now(command);
  // An explicit start position away from the setpoint: move there first (rest to rest,
  // within the shaping fractions of the limits), then start.
  const double duration = approach_duration(command.start_position.data());
  if (duration <= 0.0 || !has_guard) return start_now(command);
  begin_approach(command, duration);
  return Rejection::kNone;  // an installed primitive's slot stays busy until the start
}

void JointMode::begin_approach(const Command& command, double duration) noexcept {
  approach = Approach{};
  approach.active = true;
  approach.duration = std::max(duration, 10.0 * core_.dt);
  approach.start = command;
  for (int j = 0; j < dofs; ++j) approach.from[static_cast<std::size_t>(j)] = setpoint.position[j];
}

double JointMode::approach_duration(const double* target) const noexcept {
  double duration = 0.0;
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    const double distance = std::abs(target[j] - setpoint.position[j]);
    if (distance <= 1e-12 * (1.0 + std::abs(setpoint.position[j]))) continue;
    duration = std::max(duration,
                        Approach::duration_for(distance, shape_velocity[i], shape_acceleration[i]));
  }
  return duration;
}

// A ramp of the approach's time scale from k: a ramp by dk adds up to v_peak 1.5 dk / duration
// to the acceleration (v_peak = 1.875 |span| / T, the cubic's steepest slope): at least
// speed_ramp_time, longer where that would exceed the shaping acceleration.
double JointMode::approach_ramp_time(double k) const noexcept {
  double ramp = core_.options.stepper.speed_ramp_time;
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    const double peak =
        1.875 * std::abs(approach.start.start_position[i] - approach.from[i]) / approach.duration;
    ramp = std::max(ramp, 1.5 * std::max(k, 1.0) * peak / shape_acceleration[i]);
  }
  return ramp;
}

// Pause, resume, stop and speed of the approach move ramp its time scale; seeks do not apply.
Rejection JointMode::approach_command(const Command& command) noexcept {
  double k = 0.0;
  double slope = 0.0;
  approach.ramp.at(approach.time, k, slope);
  const double ramp = approach_ramp_time(k);
  switch (command.kind) {
    case CommandKind::kPause:
      if (approach.stopping || approach.paused) return Rejection::kNone;
      approach.paused = true;
      approach.ramp = ScaleRamp{approach.time, ramp, k, slope, 0.0};
      return Rejection::kNone;
    case CommandKind::kResume:
      if (!approach.paused || approach.stopping) return Rejection::kNotApplicable;
      approach.paused = false;
      approach.ramp = ScaleRamp{approach.time, ramp, k, slope, 1.0};
      return Rejection::kNone;
    case CommandKind::kStop:
      if (approach.stopping) return Rejection::kNone;
      approach.stopping = true;
      approach.paused = false;
      approach.ramp = ScaleRamp{approach.time, ramp, k, slope, 0.0};
      return Rejection::kNone;
    case CommandKind::kSpeed:  // for the primitive; the approach keeps its own timing
      if (!(command.value >= 0.0) || !std::isfinite(command.value)) return Rejection::kOutOfRange;
      core_.speed_scale = command.value;
      if (approach.start.primitive >= 0) {
        at(approach.start.primitive).set_speed_scale(command.value * phase_factor());
      }
      return Rejection::kNone;
    case CommandKind::kSeekPhase:
    case CommandKind::kSeekArcLength: return Rejection::kDuringApproach;
    case CommandKind::kStart:
    case CommandKind::kSetGoal: break;
  }
  return Rejection::kUnknownAction;
}

Rejection JointMode::path_command(CommandKind kind, double value) noexcept {
  if (approach.active) {
    Command command;
    command.kind = kind;
    command.value = value;
    return approach_command(command);
  }
  const double scaled = kind == CommandKind::kSpeed ? value * phase_factor() : value;
  return rejection_of(aldmp::path_command(stepper(), kind, scaled));
}

Rejection JointMode::set_goal(const Command& command) noexcept {
  if (approach.active) {  // the goal of the start that follows
    if (command.primitive >= 0 && command.primitive != approach.start.primitive)
      return Rejection::kWrongPrimitive;
    approach.start.goal = command.goal;
    approach.start.has_goal = true;
    return Rejection::kNone;
  }
  if (command.primitive >= 0 && command.primitive != core_.active)
    return Rejection::kWrongPrimitive;
  const MotionState now = stepper().state();
  // After a STOP nothing moves until a START: a goal while stopping would move the stopped
  // motion's attractor (the Stepper takes it, in time, at any speed scale).
  if (now == MotionState::kIdle || now == MotionState::kStopping) return Rejection::kNotApplicable;
  if (!has_guard) return rejection_of(stepper().set_goal(command.goal.data()));
  if (!shaper.active) {  // shaping starts from the goal in force, at rest
    shaper.goal = goal_in_force;
    shaper.rate.fill(0.0);
  }
  shaper.target = command.goal;
  shaper.active = true;
  return Rejection::kNone;
}

void JointMode::halt(CommandKind kind) noexcept {
  if (kind == CommandKind::kStop) shaper.active = false;
  if (approach.active) {
    Command command;
    command.kind = approach.recovery() ? CommandKind::kStop : kind;
    approach_command(command);
    return;
  }
  halt_along_path(stepper(), kind);
}

// The speed ramp of a STOP: along the path at least speed_ramp_time and longer where
// 1.5 |v_j| / T would exceed the acceleration bound A_j of the ramps (stepper.hpp), and no
// shorter than the blends under way; during an approach move, the ramp of its time scale.
double JointMode::stop_ramp_time() const noexcept {
  if (approach.active) {  // the approach's own ramp of its time scale to 0 (approach_command)
    if (approach.stopping)
      return std::max(0.0, approach.ramp.t0 + approach.ramp.duration - approach.time);
    return approach_ramp_time(approach.k);
  }
  const Stepper& s = stepper();
  const double* velocity = core_.supervisor.velocity();
  double ramp = s.options().speed_ramp_time;
  for (int j = 0; j < dofs; ++j) {
    const double own = s.acceleration_bound()[j];
    const double bound =
        has_guard ? std::min(own, shape_acceleration[static_cast<std::size_t>(j)]) : own;
    if (bound > 0.0) ramp = std::max(ramp, 1.5 * std::abs(velocity[j]) / bound);
  }
  return std::max(ramp, s.blend_time_left());  // a seek's move to the path at rest ends first
}

bool JointMode::advance() noexcept {
  if (approach.active) {
    advance_approach();
    return true;
  }
  if (shaper.active) {
    shaper.active =
        shaper.advance(dofs, shape_velocity.data(), shape_acceleration.data(), core_.dt);
    goal_in_force = shaper.goal;
    if (stepper().set_goal(shaper.goal.data()) != CommandResult::kAccepted) shaper.active = false;
  }
  update_cap();
  return stepper().step(setpoint) == StepResult::kOk;
}

// One period of the approach move; at its end the start it was made for.
void JointMode::advance_approach() noexcept {
  Approach& m = approach;
  const double dt = core_.dt;
  const double k_before = m.k;
  m.time += dt;
  double slope = 0.0;
  m.ramp.at(m.time, m.k, slope);
  m.u = std::min(1.0, m.u + 0.5 * (k_before + m.k) * dt / m.duration);
  double d1 = 0.0;
  double d2 = 0.0;
  const double s = Approach::sigma(m.u, d1, d2);
  const double rate = m.k / m.duration;
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    const double span = m.start.start_position[i] - m.from[i];
    setpoint.position[j] = m.from[i] + span * s;
    setpoint.velocity[j] = span * d1 * rate;
    setpoint.acceleration[j] = span * (d2 * rate * rate + d1 * slope / m.duration);
  }
  setpoint.phase = 1.0;
  setpoint.arc_length = 0.0;
  setpoint.arc_speed = setpoint.velocity.norm();
  setpoint.speed_scale = m.k;
  setpoint.state = state();
  // A stop is tested first: an approach that was told to stop never starts the primitive,
  // also when it reaches its end while braking; one paused there starts it paused.
  if (m.u >= 1.0 && !(m.stopping && m.k <= 0.0)) {
    end_approach();
  } else if (m.stopping && m.k <= 0.0) {
    m.active = false;
    if (m.start.primitive != core_.active) release_slot(m.start.primitive);
    hold(setpoint.position.data());
  }
}

// The approach is at its start position: the start it was made for (paused if it was), or a
// hold there.
void JointMode::end_approach() noexcept {
  Approach& m = approach;
  m.active = false;
  for (int j = 0; j < dofs; ++j)
    setpoint.position[j] = m.start.start_position[static_cast<std::size_t>(j)];
  setpoint.velocity.setZero();
  setpoint.acceleration.setZero();
  const bool go = m.start.primitive >= 0 && !m.stopping;
  if (!go || start_now(m.start) != Rejection::kNone) {
    if (m.start.primitive >= 0 && m.start.primitive != core_.active)
      release_slot(m.start.primitive);
    hold(setpoint.position.data());
  } else if (m.paused) {
    stepper().pause();
  }
}

// The active stepper holds `position` at rest; so does the setpoint.
void JointMode::hold(const double* position) noexcept {
  stepper().hold(position);
  setpoint.velocity.setZero();
  setpoint.acceleration.setZero();
  setpoint.state = MotionState::kIdle;
}

void JointMode::pack(Components& p, Components& v, Components& a) noexcept {
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    p[i] = setpoint.position[j];
    v[i] = setpoint.velocity[j];
    a[i] = setpoint.acceleration[j];
  }
}

void JointMode::unpack(const Components& p, const Components& v, const Components& a) noexcept {
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    setpoint.position[j] = p[i];
    setpoint.velocity[j] = v[i];
    setpoint.acceleration[j] = a[i];
  }
}

// A STOP along the path that has come to rest stays there: the Stepper holds its offsets
// and goal filter, which run on in time (a blend from a restart), from then on.
void JointMode::after_period() noexcept {
  if (core_.braking() || approach.active || stepper().state() != MotionState::kStopping) return;
  for (int j = 0; j < dofs; ++j) {
    if (setpoint.velocity[j] != 0.0 || setpoint.acceleration[j] != 0.0) return;
  }
  stepper().hold(setpoint.position.data());
}

void JointMode::tripped() noexcept {
  if (approach.active && approach.start.primitive != core_.active)
    release_slot(approach.start.primitive);
  approach.active = false;
  shaper.active = false;
}

// The supervisor's brake is at rest: hold there, then (a hard tracking fault) the robot loop's
// move on to the confirmed measured position.
void JointMode::brake_done() noexcept {
  if (approach.active && approach.start.primitive >= 0 &&
      approach.start.primitive != core_.active) {
    release_slot(approach.start.primitive);
  }
  approach.active = false;
  shaper.active = false;
  stepper().hold(setpoint.position.data());
  if (core_.robot != nullptr) core_.robot->brake_done();
}

// The reactive speed cap (limits.hpp): released at rest, never kept from a motion that
// carries no information about it.
void JointMode::update_cap() noexcept {
  if (!has_dynamic_limits) return;
  const MotionState now = stepper().state();
  if (now == MotionState::kIdle || now == MotionState::kFinished || now == MotionState::kPaused) {
    core_.cap = std::numeric_limits<double>::infinity();
  } else {
    // With the robot in the loop the cap may lead the executed k by one (short) speed
    // ramp: the Stepper reaches a raised cap by such a ramp, within its acceleration bound,
    // so a cap one tick ahead would only creep back to speed after phase stopping.
    const double ahead = core_.robot != nullptr ? kRobotLoopRampTime : core_.options.stepper.period;
    core_.cap = speed_cap(core_.options.limits, setpoint, ahead, core_.cap);
  }
  stepper().set_speed_cap(core_.cap);
}

void JointMode::report(std::array<std::atomic<double>, kMaxCommandDofs>& goal, double& arc_length,
                       double& progress) const noexcept {
  for (int j = 0; j < dofs; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    goal[i].store(goal_in_force[i], std::memory_order_relaxed);
  }
  arc_length = setpoint.arc_length;
  progress = progress_of(setpoint.phase, stepper().primitive().end_phase());
}

namespace {

// Throws aldmp::Error for what joint mode cannot load: no primitives, more DOFs than a
// command carries, primitives of different dof counts or with the same name.
int check_primitives(const std::vector<Primitive>& primitives) {
  if (primitives.empty()) throw Error("executive: no primitives loaded");
  const int dofs = primitives.front().dofs();
  if (dofs > kMaxCommandDofs) {
    throw Error("executive: primitive '" + primitives.front().name() + "' has " +
                std::to_string(dofs) + " degrees of freedom, at most " +
                std::to_string(kMaxCommandDofs) + " are supported");
  }
  std::unordered_set<std::string> names;
  for (const Primitive& p : primitives) {
    if (p.dofs() != dofs) {
      throw Error("executive: primitive '" + p.name() + "' has " + std::to_string(p.dofs()) +
                  " degrees of freedom, '" + primitives.front().name() + "' has " +
                  std::to_string(dofs) + " (one robot: all primitives alike)");
    }
    if (!names.insert(p.name()).second)
      throw Error("executive: two primitives are named '" + p.name() + "'");
  }
  return dofs;
}

// The limits in force: the configured ones, the missing kinds derived from the primitives'
// own rollouts (derive_missing_limits in limits.hpp).
void fill_limits(Limits& limits, const std::vector<Primitive>& primitives,
                 const ExecutiveOptions& options) {
  if (!options.derive_limits) {
    derive_missing_limits(limits, {});
    return;
  }
  std::vector<MotionEnvelope> envelopes;
  for (const Primitive& p : primitives) {
    try {
      envelopes.push_back(motion_envelope(p));
    } catch (const Error& e) {
      throw Error("executive: " + std::string(e.what()));
    }
  }
  derive_missing_limits(limits, envelopes, options.initial_position);
}

// The position held until the first start (the robot loop: until the first robot state).
Eigen::VectorXd initial_position(const ExecutiveOptions& options, const Stepper& first,
                                 const Limits& limits) {
  const int dofs = first.primitive().dofs();
  Eigen::VectorXd initial = options.initial_position.size() != 0 ? options.initial_position
                                                                 : first.primitive().data().start;
  if (initial.size() != dofs || !initial.allFinite()) {
    throw Error("executive: initial_position needs " + std::to_string(dofs) + " finite values");
  }
  const int outside = position_violation(limits, initial.data());
  if (outside >= 0) {
    std::ostringstream message;
    message << "executive: the initial position [" << outside << "] = " << initial[outside]
            << " is outside the position limits [" << limits.position_min[outside] << ", "
            << limits.position_max[outside] << "]";
    throw Error(message.str());
  }
  return initial;
}

// The supervisor's components: one per DOF, each with its own limits.
void configure_supervisor(Supervisor& supervisor, const Limits& limits, int dofs, bool has_guard) {
  const bool jerk = has_guard && limits.jerk.size() == dofs;
  for (int j = 0; j < dofs; ++j) {
    supervisor.add_group(1, has_guard ? limits.velocity[j] : 0.0,
                         has_guard ? limits.acceleration[j] : 0.0, jerk ? limits.jerk[j] : 0.0,
                         true);
    if (limits.position_min.size() == dofs) {
      supervisor.set_position_limits(j, limits.position_min[j], limits.position_max[j]);
    }
  }
}

}  // namespace

Executive::Executive(std::vector<Primitive> primitives, const ExecutiveOptions& options,
                     SetpointSink& sink) {
  const int dofs = check_primitives(primitives);
  validate(options.limits, dofs, "executive");
  validate_common(options);
  if (options.robot.enabled && !options.derive_limits &&
      (options.limits.velocity.size() == 0 || options.limits.acceleration.size() == 0)) {
    throw Error(
        "executive: the robot loop needs velocity and acceleration limits (configured or derived)");
  }
  auto core = std::make_unique<Core>(options, inbox_);
  Core& s = *core;
  fill_limits(s.options.limits, primitives, options);
  const Limits& limits = s.options.limits;
  auto mode = std::make_unique<JointMode>(s, sink);
  JointMode& m = *mode;
  s.mode = std::move(mode);
  s.values = dofs;
  s.limits = &s.options.limits;
  s.slots = this;
  m.dofs = dofs;
  m.has_guard = limits.velocity.size() == dofs && limits.acceleration.size() == dofs;
  for (int j = 0; j < dofs && m.has_guard; ++j) {
    const std::size_t i = static_cast<std::size_t>(j);
    m.guard_velocity[i] = limits.velocity[j];
    m.guard_acceleration[i] = limits.acceleration[j];
    m.shape_velocity[i] = options.shaping_velocity_fraction * limits.velocity[j];
    m.shape_acceleration[i] = options.shaping_acceleration_fraction * limits.acceleration[j];
  }
  m.has_dynamic_limits = limits.has_dynamics();
  m.steppers.reserve(primitives.size());
  for (Primitive& p : primitives) m.steppers.push_back(m.make_stepper(std::move(p)));
  const Eigen::VectorXd initial = initial_position(options, *m.steppers.front(), limits);
  for (auto& stepper : m.steppers) stepper->hold(initial.data());
  m.setpoint = m.steppers.front()->make_setpoint();
  m.rest = Eigen::VectorXd::Zero(dofs);
  configure_supervisor(s.supervisor, limits, dofs, m.has_guard);
  s.supervisor.reset(initial.data());
  for (int j = 0; j < dofs; ++j) m.goal_in_force[static_cast<std::size_t>(j)] = initial[j];
  if (options.robot.enabled) {
    s.robot = std::make_unique<RobotLoop>(s, m);
    s.publishing = false;
    s.latched = HoldReason::kWaitingForRobot;
  }
  attach(std::move(core));
}

Executive::~Executive() = default;

const Primitive& Executive::primitive(int index) const {
  return static_cast<const JointMode&>(*core().mode).primitive(index);
}
int Executive::install(Primitive primitive) {
  return static_cast<JointMode&>(*core().mode).install(std::move(primitive));
}
void Executive::abandon(int index) noexcept {
  static_cast<JointMode&>(*core().mode).release_slot(index);
}

}  // namespace aldmp
