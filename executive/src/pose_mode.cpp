// Pose mode of the executive: one PoseStepper per pose primitive, limits on the norms of the
// linear and angular motion, a workspace box, one PoseSetpoint per tick to a PoseSetpointSink.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_set>

#include "aldmp/envelope.hpp"
#include "aldmp/error.hpp"
#include "aldmp/executive/limits.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/quaternion.hpp"
#include "executive_core.hpp"

namespace aldmp {
namespace {

Pose pose_of(const std::array<double, kMaxCommandDofs>& values) noexcept {
  Pose pose;
  pose.position = Eigen::Vector3d(values[0], values[1], values[2]);
  pose.orientation = Eigen::Quaterniond(values[3], values[4], values[5], values[6]);
  return pose;
}

// An explicit start pose is accepted where the setpoint is (no approach move in pose mode).
constexpr double kStartPositionTolerance = 1e-4;  // [m]
constexpr double kStartAngleTolerance = 1e-4;     // [rad]

class PoseMode final : public ExecutiveMode {
 public:
  PoseMode(ExecutiveBase::Core& core, PoseSetpointSink& sink) : core_(core), sink_(sink) {}

  int primitive_count() const noexcept override { return static_cast<int>(steppers.size()); }
  const std::string& primitive_name(int index) const override { return primitive(index).name(); }
  ExecutiveBase::Summary summary(int index) const override {
    const PosePrimitive& p = primitive(index);
    const PosePrimitiveData& d = p.data();
    return {p.kind() == Kind::kAlDmp ? p.length() : (d.goal.position - d.start.position).norm(),
            p.duration()};
  }
  MotionState state() const noexcept override { return setpoint.state; }
  MotionState path_state() const noexcept override { return stepper().state(); }
  bool advancing() const noexcept override {
    const MotionState now = stepper().state();
    return now == MotionState::kRunning || now == MotionState::kSettling;
  }
  bool in_motion() const noexcept override {
    const MotionState now = stepper().state();
    return advancing() || now == MotionState::kPaused || now == MotionState::kStopping;
  }
  Rejection start(const Command& command) noexcept override;
  Rejection set_goal(const Command& command) noexcept override;
  Rejection admit(const Command& command) const noexcept override {
    if (command.kind == CommandKind::kStart &&
        (command.primitive < 0 || command.primitive >= static_cast<int>(steppers.size()))) {
      return Rejection::kUnknownPrimitive;
    }
    // The goal the start or goal change would take: its own, or the primitive's.
    const bool given = command.kind == CommandKind::kSetGoal || command.has_goal;
    const Pose goal =
        given ? pose_of(command.goal)
              : steppers[static_cast<std::size_t>(command.primitive)]->primitive().data().goal;
    return in_workspace(goal) ? Rejection::kNone : Rejection::kOutsideLimits;
  }
  Rejection path_command(CommandKind kind, double value) noexcept override {
    return rejection_of(aldmp::path_command(stepper(), kind, value));
  }
  void halt(CommandKind kind) noexcept override { halt_along_path(stepper(), kind); }
  double stop_ramp_time() const noexcept override;
  double speed_ramp_time() const noexcept override { return core_.options.stepper.speed_ramp_time; }
  bool advance() noexcept override {
    update_cap();
    return stepper().step(setpoint) == StepResult::kOk;
  }
  void pack(Components& p, Components& v, Components& a) noexcept override;
  void unpack(const Components& p, const Components& v, const Components& a) noexcept override;
  void braked() noexcept override;
  void after_period() noexcept override;
  void brake_done() noexcept override {
    Pose here;
    here.position = setpoint.position;
    here.orientation = setpoint.orientation;
    stepper().hold(here);
  }
  void report(std::array<std::atomic<double>, kMaxCommandDofs>& goal, double& arc_length,
              double& progress) const noexcept override {
    for (std::size_t j = 0; j < kPoseValues; ++j)
      goal[j].store(goal_in_force[j], std::memory_order_relaxed);
    arc_length = setpoint.arc_length;
    progress = progress_of(setpoint.phase, stepper().primitive().chart_primitive().end_phase());
  }
  void publish(const SetpointInfo& info) noexcept override { sink_.publish(setpoint, info); }

  const PosePrimitive& primitive(int index) const {
    return steppers.at(static_cast<std::size_t>(index))->primitive();
  }
  PoseStepper& stepper() noexcept { return *steppers[static_cast<std::size_t>(core_.active)]; }
  const PoseStepper& stepper() const noexcept {
    return *steppers[static_cast<std::size_t>(core_.active)];
  }
  void store_goal(const Pose& pose) noexcept {
    goal_in_force = {pose.position.x(),    pose.position.y(),    pose.position.z(),
                     pose.orientation.w(), pose.orientation.x(), pose.orientation.y(),
                     pose.orientation.z()};
  }
  bool in_workspace(const Pose& pose) const noexcept {
    const std::array<double, 6> p{
        pose.position.x(), pose.position.y(), pose.position.z(), 0.0, 0.0, 0.0};
    return core_.supervisor.inside(p.data());
  }

  std::vector<std::unique_ptr<PoseStepper>> steppers;
  PoseLimits limits;  // in force
  std::string limits_source;
  Limits status_limits;  // what the status and the intake read (max_speed_scale, sources)
  Limits cap_limits;     // 2 "DOFs": the linear and the angular norm
  std::string workspace_source;
  PoseSetpoint setpoint;
  std::array<double, kPoseValues> goal_in_force{};

 private:
  void update_cap() noexcept;

  ExecutiveBase::Core& core_;
  PoseSetpointSink& sink_;
  Setpoint cap_input_;  // the norms of the last setpoint, for speed_cap
  Pose published_;
  Eigen::Vector3d published_angular_velocity_ = Eigen::Vector3d::Zero();

 public:
  void set_published(const Pose& pose) noexcept { published_ = pose; }
  void size_cap_input() {
    cap_input_.velocity = Eigen::Vector2d::Zero();
    cap_input_.acceleration = Eigen::Vector2d::Zero();
    cap_input_.position = Eigen::Vector2d::Zero();
  }
};

Rejection PoseMode::start(const Command& command) noexcept {
  const MotionState now = setpoint.state;
  const bool at_rest = now == MotionState::kIdle || now == MotionState::kFinished;
  if (command.primitive < 0 || command.primitive >= static_cast<int>(steppers.size())) {
    return Rejection::kUnknownPrimitive;  // the intake names only loaded ones
  }
  if (command.has_start) {
    if (!at_rest) return Rejection::kStartWhileMoving;
    const Pose from = pose_of(command.start_position);
    if ((from.position - setpoint.position).norm() > kStartPositionTolerance ||
        angle_between(from.orientation, setpoint.orientation) > kStartAngleTolerance) {
      return Rejection::kOutOfRange;  // no approach move in pose mode (docs/daemon.md)
    }
  }
  PoseStepper& next = *steppers[static_cast<std::size_t>(command.primitive)];
  if (&next != &stepper()) next.set_speed_scale(core_.speed_scale);
  next.set_speed_cap(core_.cap);
  Pose from;
  from.position = setpoint.position;
  from.orientation = setpoint.orientation;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  const Eigen::Vector3d& linear = command.has_start ? zero : setpoint.linear_velocity;
  const Eigen::Vector3d& angular = command.has_start ? zero : setpoint.angular_velocity;
  const Eigen::Vector3d& linear_acceleration =
      command.has_start ? zero : setpoint.linear_acceleration;
  const Eigen::Vector3d& angular_acceleration =
      command.has_start ? zero : setpoint.angular_acceleration;
  const Pose goal = command.has_goal ? pose_of(command.goal) : next.primitive().data().goal;
  if (!in_workspace(goal)) return Rejection::kOutsideLimits;
  // From the published state, accelerations included: a switch between primitives is
  // continuous in acceleration too.
  const Rejection rejection = rejection_of(
      next.start(&from, &linear, &angular, &goal, &linear_acceleration, &angular_acceleration));
  if (rejection != Rejection::kNone) return rejection;
  core_.active = command.primitive;
  store_goal(goal);
  return rejection;
}

Rejection PoseMode::set_goal(const Command& command) noexcept {
  if (command.primitive >= 0 && command.primitive != core_.active)
    return Rejection::kWrongPrimitive;
  if (stepper().state() == MotionState::kIdle) return Rejection::kNotApplicable;
  const Pose goal = pose_of(command.goal);
  if (!in_workspace(goal)) return Rejection::kOutsideLimits;
  const Rejection rejection = rejection_of(stepper().set_goal(goal));
  if (rejection == Rejection::kNone) store_goal(goal);
  return rejection;
}

// The chart Stepper's speed ramp to rest: at least speed_ramp_time and 1.5 x 1.25 |v_j| / A_j
// in every chart axis (its replan of the speed scale, stepper.hpp; A_j its acceleration bounds,
// which are the primitive's own peaks where those are below the shaping share of the limits,
// and the angular axes' rates |r_dot| >= |omega|), no shorter than the blends under way, plus
// a period.
double PoseMode::stop_ramp_time() const noexcept {
  const Eigen::VectorXd& bound = stepper().chart_stepper().acceleration_bound();
  const Eigen::VectorXd& rate = stepper().chart_setpoint().velocity;
  double ramp = core_.options.stepper.speed_ramp_time;
  for (Eigen::Index j = 0; j < bound.size() && j < rate.size(); ++j) {
    if (bound[j] > 0.0) ramp = std::max(ramp, 1.875 * std::abs(rate[j]) / bound[j]);
  }
  return std::max(ramp, stepper().chart_stepper().blend_time_left()) + core_.dt;
}

// The norms of the setpoint as two DOFs of speed_cap (limits.hpp): along a fixed path
// a = k^2 a_1 + (k'/k) v holds for the vectors, so the path part |a - (k'/k) v| is passed as
// |a - (k'/k) v| + (k'/k) |v|, which speed_cap turns back into it.
void PoseMode::update_cap() noexcept {
  const double k = setpoint.speed_scale;
  const double ratio = k > 0.0 ? setpoint.speed_scale_rate / k : 0.0;
  cap_input_.speed_scale = k;
  cap_input_.speed_scale_rate = setpoint.speed_scale_rate;
  const double linear_speed = setpoint.linear_velocity.norm();
  const double angular_speed = setpoint.angular_velocity.norm();
  cap_input_.velocity[0] = linear_speed;
  cap_input_.velocity[1] = angular_speed;
  cap_input_.acceleration[0] =
      (setpoint.linear_acceleration - ratio * setpoint.linear_velocity).norm() +
      ratio * linear_speed;
  cap_input_.acceleration[1] =
      (setpoint.angular_acceleration - ratio * setpoint.angular_velocity).norm() +
      ratio * angular_speed;
  const MotionState now = stepper().state();
  double& cap = core_.cap;
  cap = now == MotionState::kIdle || now == MotionState::kFinished || now == MotionState::kPaused
            ? std::numeric_limits<double>::infinity()
            : speed_cap(cap_limits, cap_input_, core_.dt, cap);
  stepper().set_speed_cap(cap);
}

// The supervisor's components: 0-2 position, linear velocity and acceleration; 3-5 the angular
// ones (no position: the orientation follows from omega). The orientation's step is bounded as
// the linear part is (counted), a non-finite one is a fault.
void PoseMode::pack(Components& p, Components& v, Components& a) noexcept {
  const double angle = angle_between(published_.orientation, setpoint.orientation);
  const double most = limits.angular_velocity * core_.dt;
  if (angle > most * (1.0 + 1e-9)) {
    setpoint.orientation =
        published_.orientation.slerp(most / angle, setpoint.orientation).normalized();
    bump(core_.limit_interventions);
  }
  for (int i = 0; i < 3; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    p[k] = setpoint.position[i];
    v[k] = setpoint.linear_velocity[i];
    v[k + 3] = setpoint.angular_velocity[i];
    a[k] = setpoint.linear_acceleration[i];
    a[k + 3] = setpoint.angular_acceleration[i];
  }
  if (!setpoint.orientation.coeffs().allFinite() || !std::isfinite(setpoint.phase) ||
      !std::isfinite(setpoint.arc_length) || !std::isfinite(setpoint.speed_scale)) {
    core_.trip(SupervisorFault::kNonFinite);
  }
}

void PoseMode::unpack(const Components& p, const Components& v, const Components& a) noexcept {
  for (int i = 0; i < 3; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    setpoint.position[i] = p[k];
    setpoint.linear_velocity[i] = v[k];
    setpoint.angular_velocity[i] = v[k + 3];
    setpoint.linear_acceleration[i] = a[k];
    setpoint.angular_acceleration[i] = a[k + 3];
  }
}

// The brake's orientation: integrated from the published one with the braked angular
// velocity. At rest the held orientation stays bit for bit (normalizing it again moves it by ulps).
void PoseMode::braked() noexcept {
  const Eigen::Vector3d turn =
      0.25 * (published_angular_velocity_ + setpoint.angular_velocity) * core_.dt;
  setpoint.orientation = turn.isZero(0.0)
                             ? published_.orientation
                             : (quaternion_exp(turn) * published_.orientation).normalized();
  mark_off_path(setpoint, core_.supervisor.braking());
}

void PoseMode::after_period() noexcept {
  if (setpoint.orientation.dot(published_.orientation) < 0.0) setpoint.orientation.coeffs() *= -1.0;
  published_.position = setpoint.position;
  published_.orientation = setpoint.orientation;
  published_angular_velocity_ = setpoint.angular_velocity;
}

// ---- Construction ------------------------------------------------------------------------

// Throws aldmp::Error for what pose mode does not support or bad pose limits.
void check_pose_options(const PoseExecutiveOptions& options) {
  const ExecutiveOptions& eo = options.executive;
  if (eo.robot.enabled) {
    throw Error(
        "executive: robot.state: the robot loop is not supported with pose primitives "
        "(docs/daemon.md, \"Pose mode\")");
  }
  if (eo.limits.position_min.size() != 0 || eo.limits.position_max.size() != 0 ||
      eo.limits.velocity.size() != 0 || eo.limits.acceleration.size() != 0) {
    throw Error(
        "executive: limits: per-DOF joint limits do not apply to pose primitives; "
        "use pose_limits (linear_velocity, linear_acceleration, angular_velocity, "
        "angular_acceleration)");
  }
  if (eo.initial_position.size() != 0)
    throw Error("executive: initial_position does not apply to pose primitives");
  validate_common(eo);
  validate(options.limits, "executive");
  validate(eo.limits, 0, "executive");
}

// The primitives' own peaks at speed scale 1 (the chart stepper's per-axis peaks; their norms
// bound |v| and |omega| >= the true peaks, since |omega| <= |r_dot|) and their charts' rollouts
// (the range of positions: the workspace; the jerk peaks).
struct PosePeaks {
  double linear_velocity = 0.0, linear_acceleration = 0.0, angular_velocity = 0.0,
         angular_acceleration = 0.0, linear_jerk = 0.0, angular_jerk = 0.0;
  std::vector<std::array<double, 4>> each;  // per primitive: |v|, |a|, |omega|, |omega_dot|
  std::vector<MotionEnvelope> envelopes;
};

PosePeaks pose_peaks(const std::vector<PosePrimitive>& primitives, const PoseStepperOptions& base) {
  PosePeaks peaks;
  double rho = 0.0;
  for (const PosePrimitive& p : primitives) {
    try {
      peaks.envelopes.push_back(motion_envelope(p.chart_primitive()));
    } catch (const Error& error) {
      throw Error("executive: " + std::string(error.what()));
    }
    peaks.linear_jerk =
        std::max(peaks.linear_jerk, peaks.envelopes.back().jerk_peak.head<3>().norm());
    peaks.angular_jerk =
        std::max(peaks.angular_jerk, peaks.envelopes.back().jerk_peak.tail<3>().norm());
    const PoseStepper probe(p, base);
    const Eigen::VectorXd& v = probe.chart_stepper().peak_velocity();
    const Eigen::VectorXd& a = probe.chart_stepper().peak_acceleration();
    peaks.each.push_back({v.head(3).norm(), a.head(3).norm(), v.tail(3).norm(), a.tail(3).norm()});
    peaks.linear_velocity = std::max(peaks.linear_velocity, peaks.each.back()[0]);
    peaks.linear_acceleration = std::max(peaks.linear_acceleration, peaks.each.back()[1]);
    peaks.angular_velocity = std::max(peaks.angular_velocity, peaks.each.back()[2]);
    peaks.angular_acceleration = std::max(peaks.angular_acceleration, peaks.each.back()[3]);
    rho = std::max(rho, p.angular_scale() > 0.0 ? p.angular_scale() : kDefaultAngularScale);
  }
  // A pure rotation has no linear peak (and a pure translation no angular one): those derive
  // from the other through the metric's length per radian, at a tenth.
  peaks.linear_velocity = std::max(peaks.linear_velocity, 0.1 * rho * peaks.angular_velocity);
  peaks.linear_acceleration =
      std::max(peaks.linear_acceleration, 0.1 * rho * peaks.angular_acceleration);
  peaks.angular_velocity = std::max(peaks.angular_velocity, 0.1 * peaks.linear_velocity / rho);
  peaks.angular_acceleration =
      std::max(peaks.angular_acceleration, 0.1 * peaks.linear_acceleration / rho);
  peaks.linear_jerk = std::max(peaks.linear_jerk, 0.1 * rho * peaks.angular_jerk);
  peaks.angular_jerk = std::max(peaks.angular_jerk, 0.1 * peaks.linear_jerk / rho);
  return peaks;
}

// The norm limits in force: the configured ones, the rest derived_factor x the peaks at
// max_speed_scale (k, k^2, k^3); returns where they came from.
std::string derive_pose_limits(PoseLimits& l, const PosePeaks& peaks, const Limits& joint) {
  const double f = joint.derived_factor;
  const double k = joint.max_speed_scale;
  std::vector<std::string> configured, derived;
  const auto fill = [&](double& value, double from_peaks, const char* key) {
    if (value > 0.0) {
      configured.push_back(key);
    } else {
      value = from_peaks;
      derived.push_back(key);
    }
  };
  fill(l.linear_velocity, f * k * peaks.linear_velocity, "linear_velocity");
  fill(l.linear_acceleration, f * k * k * peaks.linear_acceleration, "linear_acceleration");
  fill(l.angular_velocity, f * k * peaks.angular_velocity, "angular_velocity");
  fill(l.angular_acceleration, f * k * k * peaks.angular_acceleration, "angular_acceleration");
  fill(l.linear_jerk, f * k * k * k * peaks.linear_jerk, "linear_jerk");
  fill(l.angular_jerk, f * k * k * k * peaks.angular_jerk, "angular_jerk");
  if (!(l.linear_velocity > 0.0 && l.linear_acceleration > 0.0 && l.angular_velocity > 0.0 &&
        l.angular_acceleration > 0.0 && l.linear_jerk > 0.0 && l.angular_jerk > 0.0)) {
    throw Error("executive: the primitives do not move: configure every pose_limits key");
  }
  const auto listed = [](const std::vector<std::string>& keys) {
    std::string text;
    for (const std::string& key : keys) text += (text.empty() ? "" : ", ") + key;
    return text;
  };
  std::ostringstream rule_text;
  rule_text << "derived: " << f << " x the primitives' peak at speed scale " << k;
  const std::string rule = rule_text.str();
  return derived.empty() ? "configured"
         : configured.empty()
             ? rule
             : "configured: " + listed(configured) + "; " + rule + ": " + listed(derived);
}

// What the status and the intake read of the limits in pose mode (the per-DOF kinds do not
// apply): the speed scale bounds and the norms as text.
Limits status_limits_of(const PoseLimits& l, const Limits& joint, const std::string& source) {
  Limits status;
  status.max_speed_scale = joint.max_speed_scale;
  status.margin = joint.margin;
  status.derived_factor = joint.derived_factor;
  status.position_source = "none (pose mode)";
  std::ostringstream norms;
  norms << "pose: |v| <= " << l.linear_velocity << " m/s, |omega| <= " << l.angular_velocity
        << " rad/s; " << source;
  status.velocity_source = norms.str();
  norms.str("");
  norms << "pose: |a| <= " << l.linear_acceleration
        << " m/s^2, |omega_dot| <= " << l.angular_acceleration << " rad/s^2; " << source;
  status.acceleration_source = norms.str();
  norms.str("");
  norms << "pose: |jerk| <= " << l.linear_jerk << " m/s^3, |omega_ddot| <= " << l.angular_jerk
        << " rad/s^3; " << source;
  status.jerk_source = norms.str();
  return status;
}

// The primitives' range of positions (their charts' position part), widened on every axis by
// (derived_factor - 1) x its largest extent: a Cartesian box, so that a motion flat in one axis
// still has room in it; it always holds the initial position. Returns where it came from.
std::string derive_workspace(PoseLimits& l, const PosePeaks& peaks, const Eigen::Vector3d& initial,
                             double derived_factor) {
  if (l.has_workspace()) return "configured";
  Eigen::Vector3d low = initial, high = initial;
  for (const MotionEnvelope& e : peaks.envelopes) {
    low = low.cwiseMin(e.position_min.head<3>());
    high = high.cwiseMax(e.position_max.head<3>());
  }
  const double widen = (derived_factor - 1.0) * std::max((high - low).maxCoeff(), 1e-3);
  for (std::size_t i = 0; i < 3; ++i) {
    l.workspace_min[i] = low[static_cast<Eigen::Index>(i)] - widen;
    l.workspace_max[i] = high[static_cast<Eigen::Index>(i)] + widen;
  }
  std::ostringstream box;
  box << "derived: the primitives' range widened by " << derived_factor - 1.0
      << " x its largest extent on every side";
  return box.str();
}

// The supervisor's groups: the position (the workspace box, the linear norms) and the rotation
// (the angular norms); throws if the initial position is outside the box.
void configure_supervisor(Supervisor& supervisor, const PoseLimits& l,
                          const Eigen::Vector3d& initial, const std::string& workspace_source) {
  supervisor.add_group(3, l.linear_velocity, l.linear_acceleration, l.linear_jerk, true);
  supervisor.add_group(3, l.angular_velocity, l.angular_acceleration, l.angular_jerk, false);
  for (int i = 0; i < 3 && l.has_workspace(); ++i) {
    const double low = l.workspace_min[static_cast<std::size_t>(i)];
    const double high = l.workspace_max[static_cast<std::size_t>(i)];
    if (!(initial[i] >= low && initial[i] <= high)) {
      std::ostringstream message;
      message << "executive: the initial position [" << i << "] = " << initial[i]
              << " is outside the workspace [" << low << ", " << high
              << "] (pose_limits.workspace_min/max, " << workspace_source << ")";
      throw Error(message.str());
    }
    supervisor.set_position_limits(i, low, high);
  }
  const std::array<double, 6> rest_at{initial.x(), initial.y(), initial.z(), 0.0, 0.0, 0.0};
  supervisor.reset(rest_at.data());
}

// Transitions (seeks, restarts, ramps, goal changes) within min(the primitive's own peaks, the
// shaping fractions of the limits), as joint mode shapes them.
PoseStepperOptions shaped_options(const PoseStepperOptions& base, const std::array<double, 4>& own,
                                  const PoseLimits& l, const ExecutiveOptions& eo) {
  PoseStepperOptions o = base;
  const auto bound = [](double peak, double share) {
    return peak > 0.0 ? std::min(peak, share) : share;
  };
  o.linear_velocity_bound = bound(own[0], eo.shaping_velocity_fraction * l.linear_velocity);
  o.linear_acceleration_bound =
      bound(own[1], eo.shaping_acceleration_fraction * l.linear_acceleration);
  o.angular_velocity_bound = bound(own[2], eo.shaping_velocity_fraction * l.angular_velocity);
  o.angular_acceleration_bound =
      bound(own[3], eo.shaping_acceleration_fraction * l.angular_acceleration);
  return o;
}

const PoseMode& mode_of(const ExecutiveBase::Core& core) {
  return static_cast<const PoseMode&>(*core.mode);
}

}  // namespace

void validate(const PoseLimits& limits, const std::string& where) {
  const auto check = [&](double value, const char* key) {
    if (!(value >= 0.0) || !std::isfinite(value)) {
      std::ostringstream message;
      message << where << ": pose_limits." << key << ": must be finite and > 0 (0 = derived), got "
              << value;
      throw Error(message.str());
    }
  };
  check(limits.linear_velocity, "linear_velocity");
  check(limits.linear_acceleration, "linear_acceleration");
  check(limits.angular_velocity, "angular_velocity");
  check(limits.angular_acceleration, "angular_acceleration");
  check(limits.linear_jerk, "linear_jerk");
  check(limits.angular_jerk, "angular_jerk");
  if (std::isnan(limits.workspace_min[0]) && std::isnan(limits.workspace_max[0])) return;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!(limits.workspace_min[i] < limits.workspace_max[i]) ||
        !std::isfinite(limits.workspace_min[i]) || !std::isfinite(limits.workspace_max[i])) {
      std::ostringstream message;
      message << where << ": pose_limits.workspace_min[" << i << "] = " << limits.workspace_min[i]
              << " must be finite and below workspace_max[" << i
              << "] = " << limits.workspace_max[i]
              << " (give both, or neither for the derived box)";
      throw Error(message.str());
    }
  }
}

PoseExecutive::PoseExecutive(std::vector<PosePrimitive> primitives,
                             const PoseExecutiveOptions& options, PoseSetpointSink& sink) {
  const ExecutiveOptions& eo = options.executive;
  if (primitives.empty()) throw Error("executive: no pose primitives loaded");
  check_pose_options(options);
  std::unordered_set<std::string> names;
  for (const PosePrimitive& p : primitives) {
    if (!names.insert(p.name()).second)
      throw Error("executive: two primitives are named '" + p.name() + "'");
  }
  auto core = std::make_unique<Core>(eo, inbox_);
  Core& s = *core;
  auto made = std::make_unique<PoseMode>(s, sink);
  PoseMode& m = *made;
  s.mode = std::move(made);
  s.values = kPoseValues;
  s.pose = true;
  PoseStepperOptions base;
  base.stepper = s.options.stepper;
  const PosePeaks peaks = pose_peaks(primitives, base);
  m.limits = options.limits;
  m.limits_source = derive_pose_limits(m.limits, peaks, eo.limits);
  m.status_limits = status_limits_of(m.limits, eo.limits, m.limits_source);
  s.limits = &m.status_limits;
  m.cap_limits.velocity = Eigen::Vector2d(m.limits.linear_velocity, m.limits.angular_velocity);
  m.cap_limits.acceleration =
      Eigen::Vector2d(m.limits.linear_acceleration, m.limits.angular_acceleration);
  m.cap_limits.margin = eo.limits.margin;
  m.size_cap_input();
  m.steppers.reserve(primitives.size());
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    m.steppers.push_back(std::make_unique<PoseStepper>(
        std::move(primitives[i]), shaped_options(base, peaks.each[i], m.limits, eo)));
  }
  const Pose initial =
      options.initial_pose ? *options.initial_pose : m.steppers.front()->primitive().data().start;
  if (!initial.position.allFinite() || !initial.orientation.coeffs().allFinite() ||
      std::abs(initial.orientation.norm() - 1.0) > 1e-6) {
    throw Error("executive: the initial pose must be finite with a unit quaternion");
  }
  for (auto& stepper : m.steppers) {
    if (stepper->hold(initial) != CommandResult::kAccepted) {
      throw Error("executive: primitive '" + stepper->primitive().name() +
                  "' cannot hold the initial pose (its orientation chart's far pole)");
    }
  }
  m.setpoint.position = initial.position;
  m.setpoint.orientation = initial.orientation;
  m.set_published(initial);
  m.workspace_source =
      derive_workspace(m.limits, peaks, initial.position, eo.limits.derived_factor);
  configure_supervisor(s.supervisor, m.limits, initial.position, m.workspace_source);
  m.store_goal(initial);
  attach(std::move(core));
}

PoseExecutive::~PoseExecutive() = default;

const PoseLimits& PoseExecutive::pose_limits() const noexcept { return mode_of(core()).limits; }
const std::string& PoseExecutive::pose_limits_source() const noexcept {
  return mode_of(core()).limits_source;
}
const PosePrimitive& PoseExecutive::primitive(int index) const {
  return mode_of(core()).primitive(index);
}

}  // namespace aldmp
