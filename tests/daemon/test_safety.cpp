// What aldmpd guarantees (docs/daemon.md, "What aldmpd guarantees"), through the real tick
// (Executive) driven tick by tick: STOP always wins, the supervisor keeps every setpoint inside
// the limits, a measured state is a sensor reading. The first tests are the defects a robot
// integrator measured (issue 21), each as it was found; the last one crosses random commands
// with random faults and checks every invariant on every tick.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/demonstration.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/limits.hpp"
#include "aldmp/executive/supervisor.hpp"
#include "aldmp/fit.hpp"
#include "daemon_test_util.hpp"
#include "safety_checks.hpp"

namespace aldmp::test {
namespace {

constexpr double kDt = 1e-3;

// The executive, a recording sink and (robot loop on) a robot that follows the setpoints with
// a first-order lag unless held; its states are fed as the LCM thread would, one per tick.
struct Rig {
  explicit Rig(const ExecutiveOptions& options,
               std::vector<Primitive> primitives = {fitted("curve2d.csv")},
               std::size_t capacity = 60000)
      : sink(primitives.front().dofs(), capacity), executive(std::move(primitives), options, sink) {
    executive.begin(0, 0);
    const Limits& l = executive.limits();
    robot = 0.5 * (l.position_min + l.position_max);
  }
  void feed(const Eigen::VectorXd& measured) {
    RobotState state;
    state.received_ns = tick * executive.period_ns();
    for (Eigen::Index j = 0; j < measured.size(); ++j)
      state.position[static_cast<std::size_t>(j)] = measured[j];
    executive.submit_robot_state(state);
  }
  void step() {
    ++tick;
    if (executive.options().robot.enabled && !silent) feed(robot);
    const std::size_t before = sink.size();
    executive.tick(tick * executive.period_ns());
    if (sink.size() > before && !held) {
      robot += (1.0 - std::exp(-kDt / 0.01)) * (sink.position(sink.size() - 1) - robot);
    }
    CommandOutcome outcome;
    while (executive.outcomes().try_pop(outcome)) outcomes.push_back(outcome);
  }
  void run(double seconds) {
    for (long k = std::lround(seconds / kDt); k > 0; --k) step();
  }
  // Submits, runs one tick, returns the outcome of that command.
  Rejection command(Command c) {
    c.sender = 1;
    c.sequence = ++sequence;
    executive.note_command(tick * executive.period_ns());
    EXPECT_TRUE(executive.submit(c));
    const std::size_t before = outcomes.size();
    step();
    for (std::size_t i = before; i < outcomes.size(); ++i) {
      if (outcomes[i].sequence == c.sequence && outcomes[i].kind == c.kind)
        return outcomes[i].rejection;
    }
    ADD_FAILURE() << "no outcome for " << to_string(c.kind);
    return Rejection::kUnknownAction;
  }
  Rejection start(const Eigen::VectorXd* at = nullptr) {
    Command c = make_start(0, 0);
    if (at != nullptr) {
      c.has_start = true;
      for (Eigen::Index j = 0; j < at->size(); ++j)
        c.start_position[static_cast<std::size_t>(j)] = (*at)[j];
    }
    return command(c);
  }
  MotionState state() const { return sink.state(sink.size() - 1); }
  Eigen::VectorXd last_position() const { return sink.position(sink.size() - 1); }
  Eigen::VectorXd last_velocity() const { return sink.velocity(sink.size() - 1); }
  // Every setpoint from `from` on: finite, inside the limits in force, |v| and |a| within them,
  // and per tick |dp| <= v_max dt, |dv| <= a_max dt, |da| <= j_max dt, p, v and a agreeing
  // (safety_checks.hpp). Empty if so, else the first violation.
  std::string violations(std::size_t from = 0) const {
    const Limits& l = executive.limits();
    for (std::size_t i = from; i < sink.size(); ++i) {
      const Eigen::VectorXd p = sink.position(i), v = sink.velocity(i), a = sink.acceleration(i);
      const std::string at = " at setpoint " + std::to_string(i);
      if (!p.allFinite()) return "non-finite" + at;
      const Eigen::VectorXd p0 = i > 0 ? sink.position(i - 1) : p;
      const Eigen::VectorXd v0 = i > 0 ? sink.velocity(i - 1) : v;
      const Eigen::VectorXd a0 = i > 0 ? sink.acceleration(i - 1) : a;
      for (Eigen::Index j = 0; j < p.size(); ++j) {
        if (p[j] < l.position_min[j] || p[j] > l.position_max[j])
          return "outside the position limits" + at;
        const NormLimits dof{
            l.velocity[j], l.acceleration[j],
            l.jerk.size() == p.size() ? l.jerk[j] : std::numeric_limits<double>::infinity()};
        const char* found = value_violation(v.segment(j, 1), a.segment(j, 1), dof);
        if (found == nullptr && i > 0) {
          const Eigen::Matrix<double, 1, 1> moved(p[j] - p0[j]);
          found = step_violation(moved, v0.segment(j, 1), a0.segment(j, 1), v.segment(j, 1),
                                 a.segment(j, 1), dof, kDt);
        }
        if (found != nullptr) return found + at;
      }
    }
    return "";
  }
  // The published setpoints for after_stop() (safety_checks.hpp).
  Trace trace() const {
    Trace t;
    t.size = sink.size();
    t.state = [this](std::size_t i) { return sink.state(i); };
    t.at_rest = [this](std::size_t i) { return sink.velocity(i).norm() == 0.0; };
    t.same = [this](std::size_t i, std::size_t j) { return sink.position(i) == sink.position(j); };
    return t;
  }
  // The largest |v1 - v0 - dt (a0 + a1) / 2| / (a_max dt) over consecutive setpoints: a
  // velocity change the published accelerations do not explain.
  double worst_velocity_residual() const {
    const Limits& l = executive.limits();
    double worst = 0.0;
    for (std::size_t i = 1; i < sink.size(); ++i) {
      for (Eigen::Index j = 0; j < l.acceleration.size(); ++j) {
        const double residual = sink.velocity(i)[j] - sink.velocity(i - 1)[j] -
                                0.5 * kDt * (sink.acceleration(i)[j] + sink.acceleration(i - 1)[j]);
        worst = std::max(worst, std::abs(residual) / (l.acceleration[j] * kDt));
      }
    }
    return worst;
  }
  // Index of the first setpoint after `from` in `state`, or npos.
  std::size_t first(MotionState wanted, std::size_t from) const {
    for (std::size_t i = from; i < sink.size(); ++i) {
      if (sink.state(i) == wanted) return i;
    }
    return std::string::npos;
  }

  RecordingSink sink;
  Executive executive;
  Eigen::VectorXd robot;
  bool held = false;
  bool silent = false;
  std::int64_t tick = 0;
  std::int64_t sequence = 0;
  std::vector<CommandOutcome> outcomes;
};

// A start position a little away from the primitive's start, inside the limits.
Eigen::VectorXd away_from_start(const Executive& executive) {
  const Limits& l = executive.limits();
  const Eigen::VectorXd start = executive.primitive(0).data().start;
  return start - 0.2 * (l.position_max - l.position_min).cwiseMin(start - l.position_min);
}

// Defect 1: a STOP (or PAUSE) late in an approach move was acknowledged, then the approach's
// end started the whole primitive.
TEST(Safety, AStopOrPauseLateInAnApproachIsNeverUndone) {
  std::int64_t approach_ticks = 0;
  {
    Rig reference{ExecutiveOptions{}};
    const Eigen::VectorXd at = away_from_start(reference.executive);
    ASSERT_EQ(reference.start(&at), Rejection::kNone);
    const std::size_t from = reference.sink.size();
    reference.run(5.0);
    const std::size_t running = reference.first(MotionState::kRunning, from);
    ASSERT_NE(running, std::string::npos);
    approach_ticks = static_cast<std::int64_t>(running - from);
    ASSERT_GT(approach_ticks, 100) << "a real approach";
  }
  for (const CommandKind halt : {CommandKind::kStop, CommandKind::kPause}) {
    for (const double fraction : {0.5, 0.75, 0.85, 0.9, 0.97, 0.995}) {
      Rig rig{ExecutiveOptions{}};
      const Eigen::VectorXd at = away_from_start(rig.executive);
      ASSERT_EQ(rig.start(&at), Rejection::kNone);
      rig.run(fraction * static_cast<double>(approach_ticks) * kDt);
      const std::size_t halted = rig.sink.size();
      ASSERT_EQ(rig.command(make_command(halt, 0)), Rejection::kNone);
      rig.run(6.0);
      const std::string what =
          std::string(to_string(halt)) + " at " + std::to_string(fraction) + " of the approach";
      EXPECT_EQ(rig.first(MotionState::kRunning, halted), std::string::npos) << what;
      EXPECT_EQ(rig.first(MotionState::kSettling, halted), std::string::npos) << what;
      EXPECT_EQ(rig.last_velocity().norm(), 0.0) << what;
      // At rest within the approach's own ramp (0.5 s at most here) and nothing moves after.
      const Eigen::VectorXd rest = rig.last_position();
      for (std::size_t i = halted + 600; i < rig.sink.size(); ++i) {
        ASSERT_LE((rig.sink.position(i) - rest).norm(), 1e-12)
            << what << ": moves at setpoint " << i;
      }
      EXPECT_EQ(rig.violations(), "") << what;
    }
  }
}

// Defect 5: a client streaming SPEED filled the queue and STOP was refused ("queue full").
TEST(Safety, AStopIsNeverRefusedForCapacity) {
  Rig rig{ExecutiveOptions{}};
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.3);
  int queued = 0;
  for (int i = 0; i < 200; ++i)
    queued += rig.executive.submit(make_command(CommandKind::kSpeed, ++rig.sequence, 1.0));
  EXPECT_EQ(queued, static_cast<int>(CommandInbox::capacity())) << "the queue is full";
  Command stop = make_command(CommandKind::kStop, 1);  // any sequence: never checked
  EXPECT_TRUE(rig.executive.submit(stop)) << "a halt is never refused";
  const std::size_t before = rig.sink.size();
  rig.step();
  EXPECT_EQ(rig.state(), MotionState::kStopping)
      << "the stop acts on the next tick, before the queue";
  rig.run(3.0);
  EXPECT_EQ(rig.state(), MotionState::kIdle);
  EXPECT_EQ(rig.first(MotionState::kRunning, before + 1), std::string::npos);
  bool acknowledged = false;
  for (const CommandOutcome& o : rig.outcomes)
    acknowledged |= o.kind == CommandKind::kStop && o.rejection == Rejection::kNone;
  EXPECT_TRUE(acknowledged);
}

// A START (or RESUME, SEEK) queued before a STOP is superseded by it; one sent after the STOP
// moves the robot again.
TEST(Safety, OnlyAStartAfterTheStopMovesAgain) {
  Rig rig{ExecutiveOptions{}};
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.4);
  ASSERT_TRUE(rig.executive.submit(make_start(++rig.sequence, 0)));
  const std::int64_t early = rig.sequence;
  ASSERT_TRUE(rig.executive.submit(make_command(CommandKind::kSeekPhase, ++rig.sequence, 0.5)));
  ASSERT_TRUE(rig.executive.submit(make_command(CommandKind::kStop, 0)));
  rig.run(3.0);
  EXPECT_EQ(rig.state(), MotionState::kIdle);
  int superseded = 0;
  for (const CommandOutcome& o : rig.outcomes) {
    if (o.sequence >= early && o.kind != CommandKind::kStop)
      superseded += o.rejection == Rejection::kSuperseded;
  }
  EXPECT_EQ(superseded, 2);
  EXPECT_EQ(rig.executive.counters().superseded, 2);
  ASSERT_EQ(rig.start(), Rejection::kNone) << "a start after the stop";
  rig.run(0.5);
  EXPECT_EQ(rig.state(), MotionState::kRunning);
  EXPECT_EQ(rig.violations(), "");
}

// Defect 4: start and goal inside the limits, the path outside them (y reached 2.06 against
// position_max 1.13). The supervisor brakes ahead of the limit and holds, and says why.
TEST(Safety, ThePathNeverLeavesThePositionLimits) {
  Rig rig{ExecutiveOptions{}};
  const Limits& l = rig.executive.limits();
  const Primitive& p = rig.executive.primitive(0);
  // The primitive translated to start just below the top of the range in every DOF.
  Eigen::VectorXd at = l.position_max - 0.02 * (l.position_max - l.position_min);
  ASSERT_EQ(rig.start(&at), Rejection::kNone);
  rig.run(2.0 * p.duration() + 2.0);
  EXPECT_EQ(rig.violations(), "");
  const ExecutiveCounters c = rig.executive.counters();
  EXPECT_GE(c.supervisor_faults, 1);
  EXPECT_EQ(c.supervisor_fault, static_cast<std::uint8_t>(SupervisorFault::kPositionLimit));
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kSupervisor);
  EXPECT_EQ(rig.state(), MotionState::kIdle);
  EXPECT_TRUE(c.at_rest);
  // A start releases the hold (the motion may well hit the limit again; it stays inside).
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.2);
  EXPECT_EQ(rig.violations(), "");
}

ExecutiveOptions robot_options() {
  ExecutiveOptions o;
  o.robot.enabled = true;
  o.robot.state_timeout = 0.02;
  return o;
}

// Defect 2: robot at rest, 2 ms of states with x + 1.2 (a glitching encoder) moved the setpoint
// 1.2 to the bad sample.
TEST(Safety, TwoBadRobotSamplesMoveNothing) {
  Rig rig{robot_options()};
  rig.run(0.2);
  const Eigen::VectorXd rest = rig.last_position();
  const std::size_t from = rig.sink.size();
  for (int k = 0; k < 2; ++k) {
    rig.silent = true;
    rig.feed(rig.robot + Eigen::Vector2d(1.2, 0.0));
    rig.step();
  }
  rig.silent = false;
  rig.run(2.0);
  for (std::size_t i = from; i < rig.sink.size(); ++i) {
    ASSERT_LE((rig.sink.position(i) - rest).norm(), 1e-12) << "setpoint " << i;
  }
  EXPECT_EQ(rig.executive.counters().robot_outliers, 2);
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kNone);
  EXPECT_EQ(rig.start(), Rejection::kNone) << "nothing latched";
}

// Several outliers in a row while moving are a fault: brake in place, hold, never towards them.
TEST(Safety, OutliersInARowStopInPlace) {
  Rig rig{robot_options()};
  rig.run(0.1);
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.5);
  ASSERT_EQ(rig.state(), MotionState::kRunning);
  const Eigen::VectorXd bad = rig.robot + Eigen::Vector2d(1.2, 0.0);
  const Eigen::VectorXd at_fault = rig.last_position();
  const std::size_t from = rig.sink.size();
  rig.silent = true;
  for (int k = 0; k < 5; ++k) {
    rig.feed(bad);
    rig.step();
  }
  rig.silent = false;
  rig.held = true;  // the real robot stays where it is
  rig.run(2.0);
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kRobotOutliers);
  EXPECT_EQ(rig.state(), MotionState::kIdle);
  const Limits& l = rig.executive.limits();
  double farthest = 0.0;
  for (std::size_t i = from; i < rig.sink.size(); ++i)
    farthest = std::max(farthest, (rig.sink.position(i) - at_fault).norm());
  // The brake's distance from the speed at the fault, never the 1.2 to the bad samples.
  const double v = rig.sink.velocity(from).norm();
  EXPECT_LE(farthest, v * v / (2.0 * l.acceleration.minCoeff()) + v * 0.01);
  EXPECT_LE((rig.last_position() - bad).norm(), (at_fault - bad).norm() + 1e-9)
      << "not towards the outliers";
  EXPECT_EQ(rig.violations(), "");
}

// Robot time stamps that repeat or go back are refused (a driver stamps -1 until synchronized).
TEST(Safety, RepeatedOrOlderRobotStampsAreRefused) {
  Rig rig{robot_options()};
  RobotState state;
  state.utime = 1000;
  state.received_ns = 0;
  for (Eigen::Index j = 0; j < 2; ++j) state.position[static_cast<std::size_t>(j)] = rig.robot[j];
  rig.silent = true;
  rig.executive.submit_robot_state(state);
  rig.step();
  for (const std::int64_t utime : {1000, 999, 1000}) {
    state.utime = utime;
    state.received_ns = rig.tick * rig.executive.period_ns();
    rig.executive.submit_robot_state(state);
    rig.step();
  }
  EXPECT_EQ(rig.executive.counters().robot_outliers, 3);
  state.utime = 2000;
  rig.executive.submit_robot_state(state);
  rig.step();
  EXPECT_EQ(rig.executive.counters().robot_outliers, 3);
  EXPECT_EQ(rig.executive.robot_report().received, 2);
}

// A burst the transport delivered late: states the robot stamped 10 ms apart arrive 50 us apart
// (an LCM thread that was not scheduled). Judged by their arrival they would imply a speed the
// robot cannot have; the robot's own stamps say how long it moved, so they are no outliers. The
// same step stamped 1 ms apart still is one.
TEST(Safety, ABurstTheTransportDeliveredLateIsNoOutlier) {
  Rig rig{robot_options()};  // state_timeout 0.02 s: a sample may be held back that long
  rig.run(0.1);
  rig.silent = true;
  const double v_max = rig.executive.limits().velocity.minCoeff();
  const double slow_from = rig.executive.options().robot.slow_from;
  const double step = std::min(0.15, 1.5 * v_max * 0.01);  // 75 % of 2 v_max over 10 ms
  ASSERT_GT(step, std::max(2.0 * v_max * kDt, slow_from)) << "an outlier by arrival alone";
  RobotState state;
  for (Eigen::Index j = 0; j < 2; ++j) state.position[static_cast<std::size_t>(j)] = rig.robot[j];
  const auto send = [&](std::int64_t utime, std::int64_t received_ns) {
    state.utime = utime;
    state.received_ns = received_ns;
    rig.executive.submit_robot_state(state);
    rig.step();
  };
  const std::int64_t now = rig.tick * rig.executive.period_ns();
  send(1'000'000, now);
  for (int k = 1; k <= 3; ++k) {
    state.position[0] += step;
    send(1'000'000 + k * 10'000, now + k * 50'000);
  }
  EXPECT_EQ(rig.executive.counters().robot_outliers, 0);
  state.position[0] += step;
  send(1'000'000 + 3 * 10'000 + 1'000, now + 4 * 50'000);
  EXPECT_EQ(rig.executive.counters().robot_outliers, 1) << "the same step within 1 ms";
}

// The robot loop on, a motion started and running, then the robot held where it is.
void hold_the_robot_while_running(Rig& rig) {
  rig.run(0.1);
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.4);
  ASSERT_EQ(rig.state(), MotionState::kRunning);
  rig.held = true;
}

// A robot released after it was held springs back to its setpoint faster than the limits of
// the motion (an impedance controller; the lag of a stiff servo after a setpoint that skipped
// missed ticks). Found by CI under load: aldmp_sim_robot, held with the setpoints 0.17 ahead,
// caught up at 16 /s and the motion stopped on "3 outliers". Samples between the last accepted
// one and the setpoint are no outliers, however fast.
TEST(Safety, ARobotCatchingUpWithItsSetpointIsNoOutlier) {
  Rig rig{robot_options()};
  ASSERT_NO_FATAL_FAILURE(hold_the_robot_while_running(rig));
  rig.run(0.4);
  const Eigen::VectorXd gap = rig.last_position() - rig.robot;
  const double v_max = rig.executive.limits().velocity.maxCoeff();
  const double slow_from = rig.executive.options().robot.slow_from;
  ASSERT_GT(0.5 * gap.cwiseAbs().maxCoeff(), std::max(2.0 * v_max * kDt, slow_from))
      << "an outlier by its speed alone";
  rig.held = false;
  rig.silent = true;
  for (int k = 0; k < 20; ++k) {  // half of the gap left each tick
    rig.robot += 0.5 * (rig.last_position() - rig.robot);
    rig.feed(rig.robot);
    rig.step();
  }
  rig.silent = false;
  EXPECT_EQ(rig.executive.counters().robot_outliers, 0);
  EXPECT_NE(rig.executive.robot_report().reason, HoldReason::kRobotOutliers);
  rig.run(rig.executive.primitive(0).duration() + 3.0);
  EXPECT_EQ(rig.state(), MotionState::kFinished);
  EXPECT_EQ(rig.violations(), "");
}

// A second publisher beside a held robot, echoing the setpoints: its samples follow the
// setpoint, the robot's own do not, and each kind alone would be taken. Interleaved, the robot's
// are the outliers among them, and three of the last eight are a fault: stopped in place, never
// a motion that runs on as if a blocked robot followed it.
TEST(Safety, ASecondPublisherInterleavedWithTheRobotIsAFault) {
  Rig rig{robot_options()};
  ASSERT_NO_FATAL_FAILURE(hold_the_robot_while_running(rig));
  rig.silent = true;
  for (int k = 0; k < 3000; ++k) {
    rig.feed(k % 2 == 0 ? rig.robot : rig.last_position());
    rig.step();
  }
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kRobotOutliers);
  EXPECT_EQ(rig.state(), MotionState::kIdle);
  EXPECT_LT((rig.last_position() - rig.robot).cwiseAbs().maxCoeff(),
            rig.executive.options().robot.stop_beyond)
      << "the setpoints stayed with the blocked robot";
  EXPECT_EQ(rig.violations(), "");
}

// A START while moving is made from rest (docs/daemon.md, "Restarts"): the motion pauses along
// its path and starts there; until then a goal is the pending start's, a RESUME is accepted and
// changes nothing, a seek is refused, a refused START leaves the pending one, and a STOP, a
// PAUSE or a fault ends it (nothing starts after them). A finished motion starts at once.
TEST(Safety, AStartWhileMovingIsMadeFromRest) {
  const auto mid_motion = [] {
    auto rig = std::make_unique<Rig>(ExecutiveOptions{});
    EXPECT_EQ(rig->start(), Rejection::kNone);
    rig->run(0.4 * rig->executive.primitive(0).duration());
    return rig;
  };
  {
    auto rig = mid_motion();
    const Limits& l = rig->executive.limits();
    const Eigen::VectorXd goal = 0.5 * (l.position_min + l.position_max);
    const std::size_t from = rig->sink.size();
    ASSERT_EQ(rig->start(), Rejection::kNone);
    EXPECT_EQ(rig->command(make_command(CommandKind::kSeekPhase, 0, 0.5)),
              Rejection::kNotApplicable);
    EXPECT_EQ(rig->command(make_command(CommandKind::kResume, 0)), Rejection::kNone);
    Eigen::VectorXd away = rig->last_position();
    ASSERT_EQ(rig->start(&away), Rejection::kStartWhileMoving);  // refused: the pending one stays
    ASSERT_EQ(rig->command(make_goal(0, goal)), Rejection::kNone);
    rig->step();
    EXPECT_EQ(rig->executive.robot_report().reason, HoldReason::kStartFromRest)
        << "the status says why the motion pauses";
    std::size_t rest = from;
    for (int k = 0; k < 5000 && rest == from; ++k) {
      rig->step();
      if (rig->last_velocity().norm() == 0.0) rest = rig->sink.size() - 1;
    }
    ASSERT_GT(rest, from) << "never at rest";
    EXPECT_LT(rig->sink.phase(rest), 0.9) << "paused along the first motion's path";
    for (int k = 0; k < 30000 && rig->state() != MotionState::kFinished; ++k) rig->step();
    EXPECT_EQ(rig->state(), MotionState::kFinished) << "started from rest, to the goal given";
    EXPECT_EQ(rig->executive.robot_report().reason, HoldReason::kNone);
    EXPECT_LT((rig->last_position() - goal).norm(), 1e-3);
    EXPECT_EQ(rig->violations(), "");
    EXPECT_EQ(rig->executive.counters().supervisor_faults, 0);
  }
  {
    auto rig = mid_motion();
    ASSERT_EQ(rig->start(), Rejection::kNone);
    rig->run(0.05);
    ASSERT_EQ(rig->command(make_command(CommandKind::kStop, 0)), Rejection::kNone);
    rig->run(3.0);
    EXPECT_EQ(rig->state(), MotionState::kIdle) << "the STOP wins over the pending start";
    EXPECT_EQ(rig->executive.robot_report().reason, HoldReason::kNone);
    const std::size_t end = rig->sink.size() - 1;
    for (std::size_t i = end - 1000; i <= end; ++i) {
      ASSERT_EQ(rig->sink.position(i), rig->sink.position(end)) << "moved at setpoint " << i;
    }
    EXPECT_EQ(rig->violations(), "");
  }
  {  // a PAUSE ends the pending start: a RESUME then resumes the first motion
    auto rig = mid_motion();
    ASSERT_EQ(rig->start(), Rejection::kNone);
    rig->run(0.05);
    ASSERT_EQ(rig->command(make_command(CommandKind::kPause, 0)), Rejection::kNone);
    rig->run(3.0);
    ASSERT_EQ(rig->state(), MotionState::kPaused);
    const double paused_at = rig->sink.phase(rig->sink.size() - 1);
    ASSERT_EQ(rig->command(make_command(CommandKind::kResume, 0)), Rejection::kNone);
    rig->run(0.5);
    EXPECT_LT(rig->sink.phase(rig->sink.size() - 1), paused_at) << "the first motion goes on";
    EXPECT_EQ(rig->violations(), "");
  }
  {  // a finished motion is over: a START is made at once (its velocity is ~1e-14, not 0)
    Rig rig{ExecutiveOptions{}};
    ASSERT_EQ(rig.start(), Rejection::kNone);
    for (int k = 0; k < 20000 && rig.state() != MotionState::kFinished; ++k) rig.step();
    ASSERT_EQ(rig.state(), MotionState::kFinished);
    rig.run(1.0);
    ASSERT_EQ(rig.start(), Rejection::kNone);
    EXPECT_GT(rig.sink.phase(rig.sink.size() - 1), 0.999) << "started again";
    rig.run(0.5);
    EXPECT_EQ(rig.state(), MotionState::kRunning);
  }
  {  // a fault the supervisor finds during the pending start's pause ends it
    ExecutiveOptions options;
    const Primitive& p = fitted("curve2d.csv");
    Rig probe{options};
    ASSERT_EQ(probe.start(), Rejection::kNone);
    probe.run(p.duration() + 1.0);
    double lowest = 1e9;
    for (std::size_t i = 0; i < probe.sink.size(); ++i)
      lowest = std::min(lowest, probe.sink.position(i)[0]);
    options.limits.position_min = Eigen::Vector2d(lowest + 0.01, -10.0);
    options.limits.position_max = Eigen::Vector2d(10.0, 10.0);
    Rig rig{options};
    ASSERT_EQ(rig.start(), Rejection::kNone);
    while (rig.sink.size() < 20000 && rig.last_position()[0] > lowest + 0.3) rig.step();
    ASSERT_EQ(rig.start(), Rejection::kNone);
    rig.run(4.0);
    const ExecutiveCounters c = rig.executive.counters();
    ASSERT_GE(c.supervisor_faults, 1) << "no fault: the case does not test what it should";
    EXPECT_EQ(c.supervisor_faults, 1) << "moved again after the brake";
    EXPECT_EQ(rig.state(), MotionState::kIdle);
    EXPECT_EQ(rig.violations(), "");
  }
}

// Defect 3: two restarts 50 ms apart latched the speed cap near zero for good.
TEST(Safety, RestartsNeverLatchTheSpeedCap) {
  Rig rig{ExecutiveOptions{}};
  const Primitive& p = rig.executive.primitive(0);
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.6 * p.duration());
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.05);
  ASSERT_EQ(rig.start(), Rejection::kNone);
  // Each restart pauses along the path first (about 1 s from full speed here), and the one
  // made near the goal settles onto it from the translated path's end (Eqs. 39-40, ~5 s).
  for (int k = 0; k < 12000 && rig.state() != MotionState::kFinished; ++k) rig.step();
  EXPECT_EQ(rig.state(), MotionState::kFinished) << "the restarted motion ran to its end";
  rig.run(0.01);  // the cap of a tick is the state's before it
  EXPECT_TRUE(std::isinf(rig.executive.counters().speed_cap)) << "released at rest";
  ASSERT_EQ(rig.command(make_command(CommandKind::kStop, 0)), Rejection::kNone);
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.3);
  EXPECT_GT(rig.sink.speed_scale(rig.sink.size() - 1), 0.5);
  EXPECT_EQ(rig.violations(), "");
}

// Defect 7: commander_timeout did nothing without the robot loop.
TEST(Safety, TheCommanderWatchdogWorksWithoutTheRobotLoop) {
  ExecutiveOptions options;
  options.robot.commander_timeout = 0.2;
  Rig rig{options};
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.5);
  EXPECT_NE(rig.state(), MotionState::kRunning);
  EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kCommanderSilent);
  rig.run(1.0);
  EXPECT_EQ(rig.state(), MotionState::kPaused);
}

// A goal change queued before a STOP does not move the goal during the stop.
TEST(Safety, AGoalQueuedBeforeAStopIsSuperseded) {
  Rig rig{ExecutiveOptions{}};
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.4);
  const Limits& l = rig.executive.limits();
  ASSERT_TRUE(
      rig.executive.submit(make_goal(++rig.sequence, 0.5 * (l.position_min + l.position_max))));
  ASSERT_TRUE(rig.executive.submit(make_command(CommandKind::kStop, 0)));
  rig.run(3.0);
  int superseded = 0;
  for (const CommandOutcome& o : rig.outcomes)
    superseded += o.kind == CommandKind::kSetGoal && o.rejection == Rejection::kSuperseded;
  EXPECT_EQ(superseded, 1);
  EXPECT_EQ(rig.state(), MotionState::kIdle);
}

// A glitch of many samples at rest (a second publisher, a bad driver filter): at most a fault
// and a hold; never a recovery move towards where the doubtful samples say the robot is.
TEST(Safety, AGlitchOfManySamplesAtRestMovesNothing) {
  for (const int burst : {3, 4, 6, 10, 30}) {
    Rig rig{robot_options()};
    rig.run(0.2);
    const Eigen::VectorXd rest = rig.last_position();
    const std::size_t from = rig.sink.size();
    // Far beyond the tracking tolerances, inside the limits: where a recovery could go.
    const Limits& l = rig.executive.limits();
    const Eigen::VectorXd glitch = rig.robot + 0.3 * (l.position_max - l.position_min);
    ASSERT_EQ(position_violation(l, glitch.data()), -1);
    rig.silent = true;
    for (int k = 0; k < burst; ++k) {
      rig.feed(glitch);
      rig.step();
    }
    rig.silent = false;
    rig.run(2.0);
    for (std::size_t i = from; i < rig.sink.size(); ++i) {
      ASSERT_LE((rig.sink.position(i) - rest).norm(), 1e-12) << burst << " samples: setpoint " << i;
    }
    EXPECT_EQ(rig.violations(), "");
  }
}

// A STOP of a recovery move (after a hard tracking fault) is final: no new recovery move
// starts on its own; a START is the operator's word again.
TEST(Safety, AStoppedRecoveryStaysStopped) {
  ExecutiveOptions options = robot_options();
  options.robot.pause_beyond = 0.2;
  options.robot.stop_beyond = 0.4;
  Rig rig{options};
  rig.run(0.1);
  ASSERT_EQ(rig.start(), Rejection::kNone);
  rig.run(0.6);
  rig.held = true;
  for (int k = 0; k < 50; ++k) {  // pushed 0.5 away over 50 ms, held there
    rig.robot += Eigen::Vector2d(0.01, 0.0);
    rig.step();
  }
  // The brake, then the recovery move towards the robot; a STOP as it begins.
  for (int k = 0; k < 2000 && rig.state() != MotionState::kApproaching; ++k) rig.step();
  ASSERT_EQ(rig.state(), MotionState::kApproaching);
  ASSERT_EQ(rig.executive.robot_report().reason, HoldReason::kTrackingStop);
  const std::size_t stopped_at = rig.sink.size();
  ASSERT_EQ(rig.command(make_command(CommandKind::kStop, 0)), Rejection::kNone);
  rig.run(4.0);
  std::size_t rest = stopped_at;
  while (rest < rig.sink.size() && rig.sink.velocity(rest).norm() != 0.0) ++rest;
  ASSERT_LT(rest, stopped_at + 500) << "at rest within the approach's ramp";
  for (std::size_t i = rest; i < rig.sink.size(); ++i) {
    ASSERT_EQ(rig.sink.position(i), rig.sink.position(rest))
        << "moves after the STOP, setpoint " << i;
  }
  EXPECT_EQ(rig.first(MotionState::kApproaching, stopped_at + 1), std::string::npos);
  EXPECT_EQ(rig.violations(), "");
}

// Defect 14: seeks and restarts mid-motion, at speed scales 1 and 2, under fixed and similarity
// scaling. Both go through rest: a seek pauses along the path (planned within the motion's own
// acceleration), jumps at rest, moves straight to the path and resumes; a START while moving
// pauses along the path and is made from rest (docs/daemon.md, "Restarts"). A seek stays within
// 1.05 of the undisturbed motion's own peak |a_j| (it was 1.57, and 6 of 20 braked ahead of a
// position limit); a restart within 1.05 of the larger of that and the peak of the same START
// made from rest at the same place (approach there, then start): it was up to 3.74x, and at
// speed 2 all five braked. A restart is braked (ahead of a position limit: the primitive
// translated to where it rests can leave the limits derived from its own path) only where that
// start from rest is braked too. Ratios and counts are printed.
struct TransitionCase {
  const Primitive* primitive;
  double speed;
};

Eigen::Vector2d peak_after(const Rig& rig, std::size_t from) {
  Eigen::Vector2d peak = Eigen::Vector2d::Zero();
  for (std::size_t i = from; i < rig.sink.size(); ++i)
    peak = peak.cwiseMax(rig.sink.acceleration(i).cwiseAbs());
  return peak;
}

std::unique_ptr<Rig> started_rig(const TransitionCase& c, double seconds,
                                 const Eigen::VectorXd* at = nullptr) {
  auto rig = std::make_unique<Rig>(ExecutiveOptions{}, std::vector<Primitive>{*c.primitive});
  EXPECT_EQ(rig->command(make_command(CommandKind::kSpeed, 0, c.speed)), Rejection::kNone);
  EXPECT_EQ(rig->start(at), Rejection::kNone);
  rig->run(seconds);
  return rig;
}

// The same START made from rest at `at`: its peak |a_j| once the approach there has ended, and
// whether it was braked.
std::pair<Eigen::Vector2d, bool> started_from_rest(const TransitionCase& c,
                                                   const Eigen::VectorXd& at) {
  auto rig = started_rig(c, c.primitive->duration() / c.speed + 4.0, &at);
  std::size_t from = 0;
  while (from < rig->sink.size() && rig->sink.state(from) != MotionState::kApproaching) ++from;
  while (from < rig->sink.size() && rig->sink.state(from) == MotionState::kApproaching) ++from;
  EXPECT_LT(from, rig->sink.size()) << "no approach to the rest position";
  return {peak_after(*rig, from), rig->executive.counters().supervisor_faults != 0};
}

TEST(Safety, SeeksAndRestartsKeepEveryInvariant) {
  FitOptions similar;
  similar.name = "curve2d";
  similar.scaling = ForcingScaling::kSimilarity;
  const Primitive similarity = fit(read_csv(data_file("curve2d.csv")), similar);
  for (const Primitive* primitive : {&fitted("curve2d.csv"), &similarity}) {
    int braked = 0, transitions = 0;
    for (const double speed : {1.0, 2.0}) {
      const TransitionCase c{primitive, speed};
      const double duration = primitive->duration() / speed;
      const Eigen::Vector2d own = peak_after(*started_rig(c, duration + 1.0), 0);
      double worst_seek = 0.0, worst_restart = 0.0;
      for (const double at : {0.2, 0.35, 0.5, 0.65, 0.8}) {
        for (const double phase : {0.25, 0.5, 0.9, -1.0}) {  // -1: a restart
          auto rig = started_rig(c, at * duration);
          const std::size_t from = rig->sink.size();
          const Rejection r = phase > 0.0
                                  ? rig->command(make_command(CommandKind::kSeekPhase, 0, phase))
                                  : rig->start();
          ASSERT_EQ(r, Rejection::kNone);
          rig->run(duration + 1.0);
          const std::string what =
              (phase > 0.0 ? "seek to " + std::to_string(phase) : std::string("restart")) + " at " +
              std::to_string(at) + " of the motion, speed " + std::to_string(speed) + ", " +
              std::string(to_string(primitive->data().scaling)) + " scaling";
          EXPECT_EQ(rig->violations(), "") << what;
          const bool faulted = rig->executive.counters().supervisor_faults != 0;
          ++transitions;
          Eigen::Vector2d reference = own;
          if (phase < 0.0) {
            std::size_t rest = from;
            while (rest < rig->sink.size() && rig->sink.velocity(rest).norm() != 0.0) ++rest;
            ASSERT_LT(rest, rig->sink.size()) << what << ": never at rest";
            const auto [peak, reference_braked] = started_from_rest(c, rig->sink.position(rest));
            reference = reference.cwiseMax(peak);
            if (faulted) {
              EXPECT_TRUE(reference_braked) << what << ": braked, the start from rest is not";
              EXPECT_EQ(static_cast<SupervisorFault>(rig->executive.counters().supervisor_fault),
                        SupervisorFault::kPositionLimit)
                  << what;
              ++braked;
              continue;
            }
          }
          EXPECT_FALSE(faulted) << what;
          const double ratio = peak_after(*rig, from).cwiseQuotient(reference).maxCoeff();
          EXPECT_LE(ratio, 1.05) << what;
          double& worst = phase > 0.0 ? worst_seek : worst_restart;
          worst = std::max(worst, ratio);
        }
      }
      std::printf(
          "%s scaling, speed %.0f: own peak |a| %.2f, %.2f; seeks up to %.2fx of it, restarts "
          "up to %.2fx of it or of the start from rest\n",
          std::string(to_string(primitive->data().scaling)).c_str(), speed, own[0], own[1],
          worst_seek, worst_restart);
    }
    std::printf("%s scaling: of %d transitions %d restarts braked ahead of a position limit\n",
                std::string(to_string(primitive->data().scaling)).c_str(), transitions, braked);
  }
}

// Defect 13: a fast 2-DOF reach (L 2.91) held still 0.35 s into the motion: the setpoints ran
// 0.40 ahead of the held robot (14 % of L, 8x halt_at) before the tracking fault stopped them
// (this test, before the braking room: 0.24-0.28 at speed scale 1, up to 0.43 at 2, each a
// tracking fault). A minimum-jerk reach of 1 s from (0, 0) to (2.5, 1.49), fitted like any
// demonstration.
Primitive fast_reach() {
  Demonstration demo;
  constexpr int kSamples = 501;
  demo.time = Eigen::VectorXd::LinSpaced(kSamples, 0.0, 1.0);
  demo.positions.resize(kSamples, 2);
  for (int k = 0; k < kSamples; ++k) {
    const double u = demo.time[k];
    const double s = u * u * u * (10 - 15 * u + 6 * u * u);
    demo.positions(k, 0) = 2.5 * s;
    demo.positions(k, 1) = 1.49 * s;
  }
  FitOptions options;
  options.name = "fast_reach";
  return fit(demo, options);
}

// With the default tolerances (halt_at 0.05, pause_beyond 0.1, stop_beyond 0.2) and the derived
// limits, a robot held still at any time into the motion, at any speed scale up to the largest,
// never has the setpoints more than stop_beyond from it (max_j |setpoint_j - robot_j|, the
// tracking error's norm, on every tick of the hold), nothing leaves the limits, and released
// (RESUME where the error passed pause_beyond and paused the motion) the motion goes on to its
// goal along the path.
TEST(Safety, AHeldRobotIsNeverRunAwayFrom) {
  const Primitive reach = fast_reach();
  ASSERT_NEAR(reach.length(), 2.91, 0.01);
  const double stop_beyond = robot_options().robot.stop_beyond;  // 0.2, the default
  double worst = 0.0;
  for (const double scale : {0.5, 1.0, 1.5, 2.0}) {  // up to limits.max_speed_scale
    // Not held, the robot lagging 10 ms: the motion is only slowed (smoothly), never stopped.
    {
      Rig rig{robot_options(), {reach}};
      rig.robot = reach.data().start;
      rig.run(0.05);
      ASSERT_EQ(rig.command(make_command(CommandKind::kSpeed, 0, scale)), Rejection::kNone);
      ASSERT_EQ(rig.start(), Rejection::kNone);
      double fastest = 0.0;
      for (int k = 0; k < 4000; ++k) {
        rig.step();
        fastest = std::max(fastest, rig.last_velocity().norm());
      }
      const ExecutiveCounters c = rig.executive.counters();
      const std::string what = "speed scale " + std::to_string(scale) + ", not held";
      std::printf("%s: at most %.2f /s, velocity residual %.4f a_max dt\n", what.c_str(), fastest,
                  rig.worst_velocity_residual());
      EXPECT_EQ(rig.state(), MotionState::kFinished) << what;
      EXPECT_EQ(c.phase_brakes, 0) << what;
      EXPECT_EQ(c.supervisor_faults, 0) << what;
      EXPECT_EQ(c.limit_interventions, 0) << what;
      EXPECT_LT(rig.worst_velocity_residual(), 0.01) << what << ": smooth";
      EXPECT_EQ(rig.violations(), "") << what;
    }
    for (const double hold_at : {0.2, 0.35, 0.5}) {
      Rig rig{robot_options(), {reach}};
      rig.robot = reach.data().start;
      rig.run(0.05);
      ASSERT_EQ(rig.command(make_command(CommandKind::kSpeed, 0, scale)), Rejection::kNone);
      ASSERT_EQ(rig.start(), Rejection::kNone);
      rig.run(hold_at);
      const std::string what =
          "speed scale " + std::to_string(scale) + ", held at " + std::to_string(hold_at) + " s";
      ASSERT_EQ(rig.state(), MotionState::kRunning) << what;
      const double speed = rig.last_velocity().norm();
      rig.held = true;
      double ahead = 0.0;
      for (int k = 0; k < 1000; ++k) {
        rig.step();
        ahead = std::max(ahead, (rig.last_position() - rig.robot).cwiseAbs().maxCoeff());
      }
      worst = std::max(worst, ahead);
      const ExecutiveCounters c = rig.executive.counters();
      std::printf(
          "%s at %.2f /s: the setpoints ran %.3f ahead (stop_beyond %.2f), phase brakes %lld, "
          "faults %lld\n",
          what.c_str(), speed, ahead, stop_beyond, static_cast<long long>(c.phase_brakes),
          static_cast<long long>(c.supervisor_faults));
      EXPECT_LE(ahead, stop_beyond) << what;
      EXPECT_EQ(c.supervisor_faults, 0) << what << ": no tracking fault";
      EXPECT_EQ(c.limit_interventions, 0)
          << what << ": the stop of the phase kept the limits itself";
      EXPECT_LT(rig.last_velocity().norm(), 1e-9) << what << ": waiting at rest";
      // The stop along the path is C1 in the speed scale: the accelerations explain the
      // velocity changes (the supervisor's brake would step them to -a_max).
      EXPECT_LT(rig.worst_velocity_residual(), 0.01) << what;
      rig.held = false;
      rig.run(0.3);
      if (rig.state() == MotionState::kPaused) {
        EXPECT_EQ(rig.executive.robot_report().reason, HoldReason::kTrackingPause) << what;
        ASSERT_EQ(rig.command(make_command(CommandKind::kResume, 0)), Rejection::kNone) << what;
      }
      rig.run(3.0);
      EXPECT_EQ(rig.state(), MotionState::kFinished) << what << ": released, the motion goes on";
      EXPECT_LT((rig.last_position() - reach.data().goal).cwiseAbs().maxCoeff(), 1e-3) << what;
      EXPECT_EQ(rig.violations(), "") << what;
    }
  }
  RecordProperty("run_ahead", std::to_string(worst));
}

// Random commands crossed with random faults (outlier bursts, silences, holds, pushes), every
// invariant on every tick, and after every STOP: at rest within the brake's time, no RUNNING or
// SETTLING until a later accepted START.
// Seeds: ALDMP_SAFETY_SEEDS sequences of 30 events, a few seconds each (default 400, 2.3
// million ticks in about 9 s here; 100 under AddressSanitizer).
TEST(Safety, RandomCommandsCrossedWithRandomFaultsKeepEveryInvariant) {
  const SeedRange range = safety_seeds(400, 100);
  const unsigned seeds = range.count();
  int stops_checked = 0;
  long ticks = 0;
  for (unsigned seed = range.first; seed <= range.last; ++seed) {
    const bool loop = seed % 2 == 0;
    Rig rig{loop ? robot_options() : ExecutiveOptions{}, {fitted("curve2d.csv")}, 8000};
    std::mt19937 random(seed);
    const auto uniform = [&](double a, double b) {
      return std::uniform_real_distribution<double>(a, b)(random);
    };
    const Limits& l = rig.executive.limits();
    std::size_t stopped_at = std::string::npos;  // setpoint index of the last accepted STOP
    double stop_time = 0.0;
    for (int event = 0; event < 30 && rig.sink.size() < 6500; ++event) {
      rig.run(uniform(0.01, 0.3));
      const int pick = static_cast<int>(uniform(0.0, 13.0));
      Rejection r = Rejection::kNone;
      Command c;
      switch (pick) {
        case 0:
        case 1:
          r = rig.start();
          c.kind = CommandKind::kStart;
          break;
        case 2: {
          Eigen::VectorXd goal =
              l.position_min +
              (l.position_max - l.position_min)
                  .cwiseProduct(Eigen::Vector2d(uniform(0.05, 0.95), uniform(0.05, 0.95)));
          r = rig.command(make_goal(0, goal));
          break;
        }
        case 3:
          r = rig.command(make_command(CommandKind::kSpeed, 0, uniform(0.0, l.max_speed_scale)));
          break;
        case 4: r = rig.command(make_command(CommandKind::kPause, 0)); break;
        case 5: r = rig.command(make_command(CommandKind::kResume, 0)); break;
        case 6:
        case 7:
          stop_time = rig.executive.counters().stop_time;
          r = rig.command(make_command(CommandKind::kStop, 0));
          if (r == Rejection::kNone) stopped_at = rig.sink.size();
          break;
        case 8: r = rig.command(make_command(CommandKind::kSeekPhase, 0, uniform(0.1, 1.0))); break;
        case 9: rig.held = !rig.held; break;
        case 10:  // an outlier burst of 1-8 samples (3 in a row are a fault, then a new reference)
          rig.silent = true;
          for (int k = static_cast<int>(uniform(1.0, 9.0)); k > 0; --k) {
            rig.feed(rig.robot + Eigen::Vector2d(uniform(-2.0, 2.0), uniform(-2.0, 2.0)));
            rig.step();
          }
          rig.silent = false;
          break;
        case 11:
          rig.silent = true;
          rig.run(uniform(0.005, 0.1));
          rig.silent = false;
          break;
        default: {  // a push at a speed a hand can give
          const Eigen::Vector2d by(uniform(-0.3, 0.3), uniform(-0.3, 0.3));
          for (int k = 0; k < 100; ++k) {
            rig.robot += by / 100.0;
            rig.step();
          }
          break;
        }
      }
      if (c.kind == CommandKind::kStart && r == Rejection::kNone) stopped_at = std::string::npos;
      if (stopped_at != std::string::npos) {
        // Since the STOP: nothing runs or approaches; at rest within the stop time reported
        // at it plus one speed ramp; once at rest nothing moves at all.
        const double allowed = stop_time + rig.executive.options().stepper.speed_ramp_time;
        const std::size_t deadline =
            stopped_at + static_cast<std::size_t>(std::ceil(allowed / kDt));
        ASSERT_EQ(after_stop(rig.trace(), stopped_at, deadline), "") << "seed " << seed;
      }
    }
    if (stopped_at != std::string::npos) {
      rig.run(stop_time + 1.5);
      EXPECT_EQ(rig.last_velocity().norm(), 0.0) << "seed " << seed << ": at rest after the stop";
      ++stops_checked;
    }
    ASSERT_EQ(rig.violations(), "") << "seed " << seed << (loop ? " (robot loop)" : "");
    ticks += rig.tick;
  }
  std::printf("%u sequences, %ld ticks; %d ended in a stop, each at rest\n", seeds, ticks,
              stops_checked);
  EXPECT_GE(stops_checked, static_cast<int>(seeds) / 10);
}

}  // namespace
}  // namespace aldmp::test
