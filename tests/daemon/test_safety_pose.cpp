// What aldmpd guarantees (docs/daemon.md, "What aldmpd guarantees") in pose mode, through the
// real tick (PoseExecutive) driven tick by tick: the commander watchdog, a STOP at rest in time.
// The checks are test_safety.cpp's (safety_checks.hpp), on the norms of the linear and the
// angular parts.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/executive/supervisor.hpp"
#include "aldmp/quaternion.hpp"
#include "daemon_test_util.hpp"
#include "safety_checks.hpp"

namespace aldmp::test {
namespace {

constexpr double kDt = 1e-3;
constexpr std::size_t kNone = std::string::npos;

// The executive and a recording sink, ticked by a test clock; the commander (note_command) is
// heard as the intake hears it: on every command handed over, and on HEARTBEATs.
struct PoseRig {
  explicit PoseRig(const PoseExecutiveOptions& options, std::vector<PosePrimitive> primitives = {fitted_pose("reach")})
      : executive(std::move(primitives), options, sink) {
    sink.reserve(20000);
    executive.begin(0, 0);
  }
  std::int64_t now() const { return tick * executive.period_ns(); }
  // One wake-up `late` periods after the next deadline (a late wake-up skips ticks).
  void step(int late = 0) {
    tick += 1 + late;
    const std::size_t before = sink.setpoints.size();
    executive.tick(now());
    if (sink.setpoints.size() > before) {
      const std::int64_t gap = sink.infos.size() > 1 ? sink.infos.back().tick - sink.infos[sink.infos.size() - 2].tick : 1;
      periods.push_back((periods.empty() ? 0 : periods.back()) +
                        std::min<std::int64_t>(gap, executive.options().max_catch_up_ticks));
    }
    CommandOutcome outcome;
    while (executive.outcomes().try_pop(outcome)) outcomes.push_back(outcome);
  }
  void run(double seconds) {
    for (long k = std::lround(seconds / kDt); k > 0; --k) step();
  }
  void hear() {
    executive.note_command(now());
    heard = now();
  }
  // Submits (heard when handed over, as the intake does); false: the queue was full.
  bool submit(Command c) {
    c.sender = 1;
    c.sequence = ++sequence;
    const bool queued = executive.submit(c);
    if (queued) hear();
    return queued;
  }
  // Submits, runs one tick, returns the outcome of that command.
  Rejection command(const Command& c) {
    const std::size_t before = outcomes.size();
    EXPECT_TRUE(submit(c));
    step();
    for (std::size_t i = before; i < outcomes.size(); ++i) {
      if (outcomes[i].sequence == sequence && outcomes[i].kind == c.kind) return outcomes[i].rejection;
    }
    ADD_FAILURE() << "no outcome for " << to_string(c.kind);
    return Rejection::kUnknownAction;
  }
  const PoseSetpoint& last() const { return sink.setpoints.back(); }
  Pose pose() const {
    Pose p;
    p.position = last().position;
    p.orientation = last().orientation;
    return p;
  }

  // Setpoints [from, end): finite, unit quaternions, inside the workspace box, |v|, |a|, |omega|,
  // |omega_dot| within the limits; from one tick to the next the quaternion's sign continuous
  // (the wire convention), the linear and the angular parts as step_violation() says (the
  // orientation's change as the rotation vector 2 log(q1 q0^-1)); across a late wake-up of k
  // integrated periods, |dp| <= k v_max dt, the turn <= k omega_max dt, |dv| <= k a_max dt.
  std::string violations(std::size_t from) const {
    const PoseLimits& l = executive.pose_limits();
    const NormLimits linear{l.linear_velocity, l.linear_acceleration};
    const NormLimits angular{l.angular_velocity, l.angular_acceleration};
    constexpr double kSlack = 1.0 + 1e-9;
    // The velocity agrees with the accelerations to 2 a_max dt here (1 in joint mode): pose mode
    // has no planned speed cap, the reactive one binds tick after tick, and each cap below the
    // executed speed steps k down at once (Stepper::set_speed_cap: the velocity steps by that
    // ratio, the published acceleration does not show it; the supervisor bounds the step to
    // a_max dt). Measured: 12 of 200 seeds above 1 a_max dt, none above 2.
    constexpr double agreement = 2.0;
    const std::vector<PoseSetpoint>& s = sink.setpoints;
    for (std::size_t i = from; i < s.size(); ++i) {
      const PoseSetpoint& p = s[i];
      const std::string at = " at setpoint " + std::to_string(i);
      if (!p.position.allFinite() || !p.orientation.coeffs().allFinite()) return "non-finite" + at;
      if (std::abs(p.orientation.norm() - 1.0) > 1e-9) return "not a unit quaternion" + at;
      for (int k = 0; k < 3; ++k) {
        const std::size_t j = static_cast<std::size_t>(k);
        if (!(p.position[k] >= l.workspace_min[j] && p.position[k] <= l.workspace_max[j])) return "outside the workspace" + at;
      }
      const char* found = value_violation(p.linear_velocity, p.linear_acceleration, linear);
      if (found == nullptr) found = value_violation(p.angular_velocity, p.angular_acceleration, angular);
      if (found != nullptr) return found + std::string(" (linear or angular)") + at;
      if (i == 0) continue;
      const PoseSetpoint& q = s[i - 1];
      if (p.orientation.dot(q.orientation) < 0.0) return "a quaternion sign flip" + at;
      const Eigen::Vector3d moved = p.position - q.position;
      const Eigen::Vector3d turned = orientation_error(p.orientation, q.orientation);
      const std::int64_t k = periods[i] - periods[i - 1];
      if (k == 1) {
        found = step_violation(moved, q.linear_velocity, q.linear_acceleration, p.linear_velocity,
                               p.linear_acceleration, linear, kDt, agreement);
        if (found != nullptr) return found + std::string(" (linear)") + at;
        found = step_violation(turned, q.angular_velocity, q.angular_acceleration, p.angular_velocity,
                               p.angular_acceleration, angular, kDt, agreement);
        if (found != nullptr) return found + std::string(" (angular)") + at;
      } else {
        const double span = static_cast<double>(k) * kDt * kSlack;
        if (moved.norm() > l.linear_velocity * span) return "position step across a late wake-up" + at;
        if (turned.norm() > l.angular_velocity * span) return "turn across a late wake-up" + at;
        if ((p.linear_velocity - q.linear_velocity).norm() > l.linear_acceleration * span ||
            (p.angular_velocity - q.angular_velocity).norm() > l.angular_acceleration * span) {
          return "velocity step across a late wake-up" + at;
        }
      }
    }
    return "";
  }
  // Setpoints [from, to) in words, for a failure's message.
  std::string describe(std::size_t from, std::size_t to) const {
    std::string out;
    char line[400];
    for (std::size_t i = from; i < std::min(to, sink.setpoints.size()); ++i) {
      const PoseSetpoint& p = sink.setpoints[i];
      std::snprintf(line, sizeof line, "\n  %zu tick %lld %s k %.4g |v| %.4g |a| %.4g |w| %.4g |alpha| %.4g w (%.5g %.5g %.5g) alpha (%.5g %.5g %.5g)",
                    i, static_cast<long long>(sink.infos[i].tick), to_string(p.state), p.speed_scale,
                    p.linear_velocity.norm(), p.linear_acceleration.norm(), p.angular_velocity.norm(),
                    p.angular_acceleration.norm(), p.angular_velocity.x(), p.angular_velocity.y(),
                    p.angular_velocity.z(), p.angular_acceleration.x(), p.angular_acceleration.y(),
                    p.angular_acceleration.z());
      out += line;
      std::snprintf(line, sizeof line, "\n     p (%.17g %.17g %.17g) q (%.17g %.17g %.17g %.17g)", p.position.x(), p.position.y(),
                    p.position.z(), p.orientation.w(), p.orientation.x(), p.orientation.y(), p.orientation.z());
      out += line;
    }
    return out;
  }
  // The published setpoints for after_stop() (safety_checks.hpp).
  Trace trace() const {
    Trace t;
    t.size = sink.setpoints.size();
    t.state = [this](std::size_t i) { return sink.setpoints[i].state; };
    t.at_rest = [this](std::size_t i) {
      return sink.setpoints[i].linear_velocity.isZero(0.0) && sink.setpoints[i].angular_velocity.isZero(0.0);
    };
    t.same = [this](std::size_t i, std::size_t j) {
      return sink.setpoints[i].position == sink.setpoints[j].position &&
             sink.setpoints[i].orientation.coeffs() == sink.setpoints[j].orientation.coeffs();
    };
    return t;
  }
  // The first setpoint at least `seconds` of integrated periods after setpoint `from` began
  // (late wake-ups beyond max_catch_up_ticks lose time, as if paused), or npos.
  std::size_t after(std::size_t from, double seconds) const {
    const std::int64_t base = from > 0 ? periods[from - 1] : 0;
    const auto wanted = static_cast<std::int64_t>(std::ceil(seconds / kDt));
    for (std::size_t i = from; i < periods.size(); ++i) {
      if (periods[i] - base >= wanted) return i;
    }
    return kNone;
  }

  RecordingPoseSink sink;
  PoseExecutive executive;
  std::vector<std::int64_t> periods;  // periods integrated up to each setpoint
  std::vector<CommandOutcome> outcomes;
  std::int64_t tick = 0;
  std::int64_t sequence = 0;
  std::int64_t heard = 0;
};

Command start_of(int primitive) {
  Command c = make_command(CommandKind::kStart, 0);
  c.primitive = primitive;
  return c;
}

Command goal_of(const Pose& goal) {
  Command c = make_command(CommandKind::kSetGoal, 0);
  c.has_goal = true;
  put_pose(c.goal, goal);
  return c;
}

// Defect 7 in pose mode: commander_timeout did nothing (PoseExecutive::note_command was empty).
TEST(SafetyPose, TheCommanderWatchdogPausesAMovingPose) {
  PoseExecutiveOptions options;
  options.executive.robot.commander_timeout = 0.2;
  PoseRig rig{options};
  ASSERT_EQ(rig.command(start_of(0)), Rejection::kNone);
  rig.run(0.15);
  ASSERT_EQ(rig.last().state, MotionState::kRunning);
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kNone);
  EXPECT_NEAR(rig.executive.robot_report().commander_age, 0.15, 2e-3);
  rig.hear();  // a HEARTBEAT of the commander
  rig.run(0.15);
  EXPECT_EQ(rig.last().state, MotionState::kRunning) << "a heartbeat feeds the watchdog";
  rig.run(0.1);
  const RobotLoopReport report = rig.executive.robot_report();
  EXPECT_EQ(report.reason, HoldReason::kCommanderSilent);
  EXPECT_GT(report.reason_value, 0.2);
  EXPECT_EQ(report.reason_limit, 0.2);
  rig.run(1.0);
  EXPECT_EQ(rig.last().state, MotionState::kPaused);
  EXPECT_TRUE(rig.last().linear_velocity.isZero(0.0));
  EXPECT_EQ(rig.violations(0), "");
  // RESUME continues (and clears the reason); the watchdog pauses it again when silent.
  ASSERT_EQ(rig.command(make_command(CommandKind::kResume, 0)), Rejection::kNone);
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kNone);
  rig.run(0.1);
  EXPECT_EQ(rig.last().state, MotionState::kRunning);
  rig.run(1.0);
  EXPECT_EQ(rig.last().state, MotionState::kPaused);
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kCommanderSilent);
  // Not watched: the motion runs on, and the age says "not watched".
  PoseRig free{PoseExecutiveOptions{}};
  ASSERT_EQ(free.command(start_of(0)), Rejection::kNone);
  free.run(0.5);
  EXPECT_EQ(free.last().state, MotionState::kRunning);
  EXPECT_EQ(free.executive.robot_report().commander_age, -1.0);
}

// Defect found by the random test (seed 2): a STOP soon after a far goal change, or
// after a switch to a primitive far from its own path, ramped the speed scale to 0 while the
// PoseStepper's goal filter and entry blend, which run in time, carried the setpoint on at
// 0.21-0.25 m/s for 1.6 s (0.35 m) after the STOP, past the stop time reported at it; a stop
// that would overrun now brakes at the limits in time (SupervisorFault::kStopOverrun).
TEST(SafetyPose, AStopIsAtRestWithinItsStopTimeAfterAFarGoalOrASwitch) {
  for (const bool switched : {false, true}) {
    PoseExecutiveOptions options;
    options.limits = {0.3, 2.0, 1.0, 5.0};
    options.limits.workspace_min = {-2.0, -2.0, -2.0};
    options.limits.workspace_max = {2.0, 2.0, 2.0};
    PoseRig rig{options, {fitted_pose("reach"), fitted_pose("turn180")}};
    ASSERT_EQ(rig.command(start_of(0)), Rejection::kNone);
    rig.run(0.7);
    if (switched) {
      ASSERT_EQ(rig.command(start_of(1)), Rejection::kNone);
    } else {
      Pose far = rig.pose();
      far.position += Eigen::Vector3d(0.8, -0.6, 0.5);
      far.orientation = (quaternion_exp(Eigen::Vector3d(0.0, 0.0, 1.2)) * far.orientation).normalized();
      ASSERT_EQ(rig.command(goal_of(far)), Rejection::kNone);
    }
    rig.run(0.3);
    const double stop_time = rig.executive.counters().stop_time;
    const double allowed = stop_time + options.executive.stepper.speed_ramp_time;
    const std::size_t stopped_at = rig.sink.setpoints.size();
    const Eigen::Vector3d at_stop = rig.last().position;
    ASSERT_EQ(rig.command(make_command(CommandKind::kStop, 0)), Rejection::kNone);
    rig.run(allowed + 1.0);
    const std::string what = switched ? "after a switch" : "after a far goal";
    EXPECT_EQ(after_stop(rig.trace(), stopped_at, rig.after(stopped_at, allowed)), "") << what;
    double farthest = 0.0;
    for (std::size_t i = stopped_at; i < rig.sink.setpoints.size(); ++i) {
      farthest = std::max(farthest, (rig.sink.setpoints[i].position - at_stop).norm());
    }
    std::printf("%s: stop time %.3f s, moved %.3f m after the STOP, fault: %s\n", what.c_str(), stop_time, farthest,
                to_string(static_cast<SupervisorFault>(rig.executive.counters().supervisor_fault)));
    EXPECT_EQ(rig.violations(0), "") << what;
    EXPECT_EQ(rig.command(start_of(0)), Rejection::kNone) << what << ": a START moves again";
  }
}

}  // namespace
}  // namespace aldmp::test
