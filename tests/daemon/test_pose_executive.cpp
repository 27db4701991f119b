// The PoseExecutive (pose mode of aldmpd) driven tick by tick with a test clock: derived limits
// hold and the motion reaches its goal, a primitive switch mid-motion stays continuous, and
// what pose mode refuses (commands and configurations).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "aldmp/executive/supervisor.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/quaternion.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

struct Harness {
  explicit Harness(std::vector<PosePrimitive> primitives, PoseExecutiveOptions options = {})
      : executive(std::move(primitives), options, sink) {
    sink.reserve(50000);
    executive.begin(0, 0);
  }
  void run_ticks(int count) {
    for (int k = 0; k < count; ++k) executive.tick((++tick) * executive.period_ns());
  }
  // Queues a command, runs one tick, returns the tick's verdict.
  Rejection apply(Command command) {
    command.sequence = ++sequence;
    EXPECT_TRUE(executive.submit(command));
    run_ticks(1);
    CommandOutcome outcome;
    EXPECT_TRUE(executive.outcomes().try_pop(outcome));
    return outcome.rejection;
  }
  RecordingPoseSink sink;
  PoseExecutive executive;
  std::int64_t tick = 0;
  std::int64_t sequence = 0;
};

Command start_of(int primitive) {
  Command command;
  command.kind = CommandKind::kStart;
  command.primitive = primitive;
  return command;
}

struct Extremes {
  double v = 0, a = 0, w = 0, alpha = 0, step = 0, turn = 0, dv = 0, dw = 0, norm = 0;
};
Extremes extremes(const std::vector<PoseSetpoint>& s) {
  Extremes e;
  for (std::size_t k = 0; k < s.size(); ++k) {
    e.v = std::max(e.v, s[k].linear_velocity.norm());
    e.a = std::max(e.a, s[k].linear_acceleration.norm());
    e.w = std::max(e.w, s[k].angular_velocity.norm());
    e.alpha = std::max(e.alpha, s[k].angular_acceleration.norm());
    e.norm = std::max(e.norm, std::abs(s[k].orientation.norm() - 1.0));
    if (k == 0) continue;
    e.step = std::max(e.step, (s[k].position - s[k - 1].position).norm());
    e.turn = std::max(e.turn, angle_between(s[k].orientation, s[k - 1].orientation));
    e.dv = std::max(e.dv, (s[k].linear_velocity - s[k - 1].linear_velocity).norm());
    e.dw = std::max(e.dw, (s[k].angular_velocity - s[k - 1].angular_velocity).norm());
    EXPECT_GE(s[k].orientation.dot(s[k - 1].orientation), 0.0) << "sign continuous at " << k;
  }
  return e;
}

TEST(PoseExecutive, DerivedLimitsHoldAndTheMotionReachesItsGoal) {
  Harness h({fitted_pose("reach")});
  const PoseLimits& l = h.executive.pose_limits();
  EXPECT_EQ(h.executive.pose_limits_source(),
            "derived: 1.5 x the primitives' peak at speed scale 2")
      << h.executive.pose_limits_source();
  EXPECT_GT(l.linear_velocity, 0.0);
  EXPECT_GT(l.angular_acceleration, 0.0);
  ASSERT_EQ(h.apply(start_of(0)), Rejection::kNone);
  h.run_ticks(4000);
  const std::vector<PoseSetpoint>& s = h.sink.setpoints;
  ASSERT_EQ(s.back().state, MotionState::kFinished);
  const Extremes e = extremes(s);
  EXPECT_LE(e.norm, 1e-12);
  EXPECT_LE(e.v, l.linear_velocity);
  EXPECT_LE(e.a, l.linear_acceleration);
  EXPECT_LE(e.w, l.angular_velocity);
  EXPECT_LE(e.alpha, l.angular_acceleration);
  EXPECT_EQ(h.executive.counters().limit_interventions, 0);
  const PosePrimitiveData& d = fitted_pose("reach").data();
  EXPECT_LE((s.back().position - d.goal.position).norm(), 1e-6);
  EXPECT_LE(angle_between(s.back().orientation, d.goal.orientation), 1e-6);
  // The status's view: the goal in force and the summary.
  const RobotLoopReport report = h.executive.robot_report();
  EXPECT_DOUBLE_EQ(report.goal[0], d.goal.position.x());
  EXPECT_NEAR(report.progress, 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(h.executive.summary(0).path_length, fitted_pose("reach").length());
}

TEST(PoseExecutive, ASwitchOfPrimitiveMidMotionIsContinuousWithinTheLimits) {
  PoseExecutiveOptions options;
  options.limits = {0.3, 2.0, 1.0, 5.0};
  // The switched motion leaves the box derived from the two primitives' own ranges (z 0.555):
  // a workspace of its own, as a user who switches between primitives configures.
  options.limits.workspace_min = {-2.0, -2.0, -2.0};
  options.limits.workspace_max = {2.0, 2.0, 2.0};
  Harness h({fitted_pose("reach"), fitted_pose("turn180")}, options);
  // (the jerk limits, left out, are derived)
  EXPECT_EQ(
      h.executive.pose_limits_source().rfind("configured: linear_velocity, linear_acceleration, "
                                             "angular_velocity, angular_acceleration; derived",
                                             0),
      0u)
      << h.executive.pose_limits_source();
  ASSERT_EQ(h.apply(start_of(0)), Rejection::kNone);
  h.run_ticks(700);
  ASSERT_EQ(h.sink.setpoints.back().state, MotionState::kRunning);
  const std::size_t before = h.sink.setpoints.size();
  ASSERT_EQ(h.apply(start_of(1)), Rejection::kNone) << "from the current setpoint, moving";
  // Started away from its own path, the spring's transient makes the speed cap bind (k about
  // 0.2) and the cap then rises slowly (docs/daemon.md, "Limitations"): 2.9 s at k = 1, here
  // 13 s after the start.
  h.run_ticks(40000);
  const std::vector<PoseSetpoint>& s = h.sink.setpoints;
  ASSERT_EQ(s.back().state, MotionState::kFinished)
      << "supervisor: "
      << to_string(static_cast<SupervisorFault>(h.executive.counters().supervisor_fault));
  std::size_t finished = 0;
  while (s[finished].state != MotionState::kFinished) ++finished;
  std::printf("the switched motion finished after %.2f s\n", 1e-3 * static_cast<double>(finished));
  const Extremes e = extremes(s);
  const double dt = 1e-3 * (1.0 + 1e-9);
  EXPECT_LE(e.v, 0.3 + 1e-9);
  EXPECT_LE(e.w, 1.0 + 1e-9);
  EXPECT_LE(e.step, 0.3 * dt);
  EXPECT_LE(e.turn, 1.0 * dt);
  EXPECT_LE(e.dv, 2.0 * dt);
  EXPECT_LE(e.dw, 5.0 * dt);
  // Continuous in acceleration through the switch (the new stepper starts from the published
  // accelerations): measured 0.022 m/s^2 across it (0.010 per tick at most in the 50 before),
  // against |a| up to the 2 m/s^2 limit that a start from rest or from the stepper's own state
  // would jump by.
  const auto jerk = [&](std::size_t k) {
    return std::max((s[k].linear_acceleration - s[k - 1].linear_acceleration).norm(),
                    0.1 * (s[k].angular_acceleration - s[k - 1].angular_acceleration).norm());
  };
  double usual = 0.0;
  for (std::size_t k = before - 50; k < before; ++k) usual = std::max(usual, jerk(k));
  std::printf(
      "acceleration change per tick: %.3g at the switch, %.3g at most in the 50 ticks before\n",
      jerk(before), usual);
  EXPECT_LE(jerk(before), 0.02 * 2.0);
  EXPECT_GT(usual, 0.0);
  const PosePrimitiveData& d = fitted_pose("turn180").data();
  EXPECT_LE((s.back().position - d.goal.position).norm(), 1e-5);
  EXPECT_LE(angle_between(s.back().orientation, d.goal.orientation), 1e-5);
}

TEST(PoseExecutive, RefusesCommandsItCannotCarryOut) {
  Harness h({fitted_pose("reach")});
  Command goal;
  goal.kind = CommandKind::kSetGoal;
  goal.has_goal = true;
  put_pose(goal.goal, fitted_pose("reach").data().goal);
  EXPECT_EQ(h.apply(goal), Rejection::kNotApplicable) << "no motion to move the goal of";
  Command pause;
  pause.kind = CommandKind::kPause;
  EXPECT_EQ(h.apply(pause), Rejection::kNone) << "idle: a pause is done already";
  Command resume;
  resume.kind = CommandKind::kResume;
  EXPECT_EQ(h.apply(resume), Rejection::kNotApplicable);
  // An explicit start pose must be where the setpoint is (no approach move in pose mode).
  Command elsewhere = start_of(0);
  elsewhere.has_start = true;
  Pose away = fitted_pose("reach").data().start;
  away.position.x() += 0.01;
  put_pose(elsewhere.start_position, away);
  EXPECT_EQ(h.apply(elsewhere), Rejection::kOutOfRange);
  Command here = start_of(0);
  here.has_start = true;
  put_pose(here.start_position, fitted_pose("reach").data().start);
  EXPECT_EQ(h.apply(here), Rejection::kNone);
  h.run_ticks(100);
  EXPECT_EQ(h.apply(here), Rejection::kStartWhileMoving);
  Command wrong = goal;
  wrong.primitive = 1;
  EXPECT_EQ(h.apply(wrong), Rejection::kWrongPrimitive);
  EXPECT_EQ(h.apply(goal), Rejection::kNone) << "moving: a goal change is fine";
  EXPECT_EQ(h.apply(start_of(3)), Rejection::kUnknownPrimitive);
  EXPECT_EQ(h.executive.slots(), nullptr);  // no generalized primitives in pose mode
}

TEST(PoseExecutive, RefusesConfigurationsPoseModeDoesNotSupport) {
  RecordingPoseSink sink;
  const auto message = [&](const PoseExecutiveOptions& options) {
    try {
      PoseExecutive executive({fitted_pose("reach")}, options, sink);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  PoseExecutiveOptions robot;
  robot.executive.robot.enabled = true;
  EXPECT_NE(
      message(robot).find("robot.state: the robot loop is not supported with pose primitives"),
      std::string::npos);
  PoseExecutiveOptions joint_limits;
  joint_limits.executive.limits.velocity = Eigen::VectorXd::Ones(7);
  EXPECT_NE(message(joint_limits).find("per-DOF joint limits do not apply"), std::string::npos);
  PoseExecutiveOptions negative;
  negative.limits.angular_velocity = -1.0;
  EXPECT_NE(message(negative).find("pose_limits.angular_velocity: must be finite and > 0"),
            std::string::npos);
  PoseExecutiveOptions not_unit;
  not_unit.initial_pose = Pose{};
  not_unit.initial_pose->orientation.coeffs() *= 2.0;
  EXPECT_NE(message(not_unit).find("initial pose must be finite with a unit quaternion"),
            std::string::npos);
  PoseExecutiveOptions fine;
  EXPECT_EQ(message(fine), "accepted");
  EXPECT_THROW(PoseExecutive({}, fine, sink), Error);
}

}  // namespace
}  // namespace aldmp::test
