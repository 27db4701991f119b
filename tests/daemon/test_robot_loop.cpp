// The robot in the loop, through the whole tick (Executive), with a simulated robot in the
// test: a first-order lag behind the setpoints, and scripted holds, pushes and silences. Every
// test also checks that every published setpoint is finite and within the limits in force.
#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/rollout.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

constexpr double kDt = 1e-3;

ExecutiveOptions loop_options() {
  ExecutiveOptions o;
  o.robot.enabled = true;
  o.robot.state_timeout = 0.02;
  o.robot.slow_from = 0.02;
  o.robot.halt_at = 0.05;
  o.robot.pause_beyond = 0.2;
  o.robot.stop_beyond = 0.4;
  return o;
}

// The executive, a recording sink and a robot that follows the published setpoints.
struct Loop {
  explicit Loop(const ExecutiveOptions& options, Eigen::Vector2d robot_at,
                std::vector<Primitive> primitives = {fitted("curve2d.csv")})
      : sink(2, 40000),
        executive(std::move(primitives), options, sink),
        robot(std::move(robot_at)) {
    executive.begin(0, 0);
  }

  // One tick: the robot's state (measured one period ago) goes in, a setpoint may come out,
  // and the robot moves towards it.
  void step() {
    ++tick;
    const std::int64_t now = tick * executive.period_ns();
    if (publishing) {
      RobotState state;
      state.received_ns = now - executive.period_ns();
      for (int j = 0; j < 2; ++j) state.position[static_cast<std::size_t>(j)] = robot[j];
      executive.submit_robot_state(state);
    }
    const std::size_t before = sink.size();
    executive.tick(now);
    if (sink.size() > before && !held) {
      robot += (1.0 - std::exp(-kDt / lag)) * (sink.position(sink.size() - 1) - robot);
    }
    CommandOutcome outcome;
    while (executive.outcomes().try_pop(outcome)) outcomes.push_back(outcome);
  }
  void run(double seconds, const std::function<void()>& each = {}) {
    const auto ticks = static_cast<std::int64_t>(std::llround(seconds / kDt));
    for (std::int64_t k = 0; k < ticks; ++k) {
      step();
      if (each) each();
    }
  }
  // Moves the (held) robot by `by` over `seconds`, as a hand or a collision can: a robot does
  // not jump, and a sample that says it did is an outlier (docs/daemon.md).
  void push(const Eigen::Vector2d& by, double seconds = 0.05) {
    held = true;
    const auto ticks = static_cast<std::int64_t>(std::llround(seconds / kDt));
    for (std::int64_t k = 0; k < ticks; ++k) {
      robot += by / static_cast<double>(ticks);
      step();
    }
  }
  // Sends a command (as the LCM thread does: also a sign of life of the commander).
  Rejection command(Command c) {
    c.sender = 1;
    c.sequence = ++sequence;
    executive.note_command(tick * executive.period_ns());
    EXPECT_TRUE(executive.submit(c));
    const std::size_t seen = outcomes.size();
    step();
    for (std::size_t i = seen; i < outcomes.size(); ++i) {
      if (outcomes[i].sequence == c.sequence) return outcomes[i].rejection;
    }
    ADD_FAILURE() << "no outcome for " << to_string(c.kind);
    return Rejection::kUnknownAction;
  }
  Rejection start() { return command(make_start(0, 0)); }
  MotionState state() const {
    return sink.size() ? sink.state(sink.size() - 1) : MotionState::kIdle;
  }
  Eigen::VectorXd last_position() const { return sink.position(sink.size() - 1); }

  // The largest |v1 - v0 - dt (a0 + a1) / 2| / (a_max dt) over consecutive setpoints: a
  // velocity change the published accelerations do not explain (1 = a full a_max dt).
  double worst_velocity_residual() const {
    const Limits& limits = executive.limits();
    double worst = 0.0;
    for (std::size_t i = 1; i < sink.size(); ++i) {
      for (int j = 0; j < 2; ++j) {
        const double residual = sink.velocity(i)[j] - sink.velocity(i - 1)[j] -
                                0.5 * kDt * (sink.acceleration(i)[j] + sink.acceleration(i - 1)[j]);
        worst = std::max(worst, std::abs(residual) / (limits.acceleration[j] * kDt));
      }
    }
    return worst;
  }

  // Empty, or the first setpoint that is not finite, beyond |v| or |a| of the limits, or that
  // moves farther than v_max dt or changes its velocity by more than a_max dt in one tick.
  std::string bounded() const {
    const Limits& limits = executive.limits();
    for (std::size_t i = 0; i < sink.size(); ++i) {
      const Eigen::VectorXd p = sink.position(i), v = sink.velocity(i), a = sink.acceleration(i);
      const std::string at = " at setpoint " + std::to_string(i);
      if (!p.allFinite() || !v.allFinite() || !a.allFinite()) return "non-finite" + at;
      for (int j = 0; j < 2; ++j) {
        const double vmax = limits.velocity[j] * (1 + 1e-9),
                     amax = limits.acceleration[j] * (1 + 1e-9);
        if (std::abs(v[j]) > vmax) return "|v| " + std::to_string(v[j]) + at;
        if (std::abs(a[j]) > amax) return "|a| " + std::to_string(a[j]) + at;
        if (i == 0) continue;
        if (std::abs(p[j] - sink.position(i - 1)[j]) > vmax * kDt) return "position step" + at;
        if (std::abs(v[j] - sink.velocity(i - 1)[j]) > amax * kDt) return "velocity step" + at;
      }
    }
    return "";
  }

  RecordingSink sink;
  Executive executive;
  Eigen::VectorXd robot;
  double lag = 0.01;
  bool held = false;
  bool publishing = true;
  std::int64_t tick = 0;
  std::int64_t sequence = 0;
  std::vector<CommandOutcome> outcomes;
};

TEST(RobotLoop, PublishesNothingUntilAValidStateThenHoldsExactlyThere) {
  Loop loop(loop_options(), Eigen::Vector2d(0.45, -0.35));
  loop.publishing = false;
  loop.run(0.2);
  EXPECT_EQ(loop.sink.size(), 0u) << "no setpoint before the robot's state";
  EXPECT_TRUE(loop.executive.robot_report().waiting);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kWaitingForRobot);
  EXPECT_EQ(loop.start(), Rejection::kWaitingForRobot);
  EXPECT_EQ(loop.command(make_command(CommandKind::kStop, 0)), Rejection::kNone)
      << "a stop always works";
  EXPECT_EQ(loop.sink.size(), 0u);

  loop.publishing = true;
  loop.run(0.1);
  ASSERT_GT(loop.sink.size(), 90u);
  for (std::size_t i = 0; i < loop.sink.size(); ++i) {
    EXPECT_EQ(loop.sink.position(i), Eigen::Vector2d(0.45, -0.35)) << i;  // exactly
    EXPECT_EQ(loop.sink.velocity(i), Eigen::Vector2d::Zero()) << i;
    EXPECT_EQ(loop.sink.state(i), MotionState::kIdle);
  }
  EXPECT_FALSE(loop.executive.robot_report().waiting);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kNone);
}

// Under similarity scaling (docs/design.md, "Spatial scaling") a start away from the
// demonstrated one needs no translation and no goal shaping: the demonstrated shape turned and
// scaled onto the robot's start-to-goal vector, without a jump, within limits that allow it.
TEST(RobotLoop, ASimilarityPrimitiveStartsTurnedAndScaledTowardsItsGoal) {
  PrimitiveData data = fitted("curve2d.csv").data();
  data.scaling = ForcingScaling::kSimilarity;
  const Primitive primitive(data);
  const Eigen::Vector2d far = data.start + Eigen::Vector2d(0.5, -0.4);
  ExecutiveOptions options = loop_options();
  options.limits.position_min = Eigen::Vector2d(-3.0, -3.0);
  options.limits.position_max = Eigen::Vector2d(3.0, 3.0);
  options.limits.velocity = Eigen::Vector2d(10.0, 10.0);
  options.limits.acceleration = Eigen::Vector2d(100.0, 100.0);
  Loop loop(options, far, {primitive});
  loop.run(0.05);
  const std::size_t begin = loop.sink.size();
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(5.0);
  EXPECT_EQ(loop.bounded(), "");
  EXPECT_EQ(loop.state(), MotionState::kFinished);
  EXPECT_LT((loop.last_position() - data.goal).norm(), 1e-4);
  // Every setpoint on the offline similarity rollout from `far` (its nearest sample).
  RolloutOptions offline;
  offline.start = far;
  const Trajectory expected = rollout(primitive, offline);
  double worst = 0.0;
  for (std::size_t i = begin; i < loop.sink.size(); ++i) {
    double nearest = 1e9;
    for (int k = 0; k < expected.samples(); ++k) {
      nearest =
          std::min(nearest, (loop.sink.position(i) - expected.position.row(k).transpose()).norm());
    }
    worst = std::max(worst, nearest);
  }
  EXPECT_LT(worst, 2e-3) << "off the turned and scaled path";
}

TEST(RobotLoop, StartsWhereTheRobotIsWithoutAJumpAndReachesTheGoal) {
  const Primitive& primitive = fitted("curve2d.csv");
  const Eigen::Vector2d far = primitive.data().start + Eigen::Vector2d(0.5, -0.4);  // 0.64 away
  Loop loop(loop_options(), far);
  loop.run(0.05);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(5.0);
  EXPECT_EQ(loop.bounded(), "");
  EXPECT_EQ(loop.sink.position(0), far);
  EXPECT_EQ(loop.state(), MotionState::kFinished);
  EXPECT_LT((loop.last_position() - primitive.data().goal).norm(), 1e-4)
      << "the demonstrated goal, reached from wherever the robot began";
  EXPECT_LT((loop.robot - primitive.data().goal).norm(), 1e-3);
}

TEST(RobotLoop, PhaseStoppingWaitsForAHeldRobotAndGoesOnAlongTheSamePath) {
  const Eigen::Vector2d start = fitted("curve2d.csv").data().start;
  Loop reference(loop_options(), start);
  reference.run(0.01);
  ASSERT_EQ(reference.start(), Rejection::kNone);
  reference.run(4.0);
  ASSERT_EQ(reference.state(), MotionState::kFinished);

  Loop held(loop_options(), start);
  held.run(0.01);
  ASSERT_EQ(held.start(), Rejection::kNone);
  held.run(0.6);
  const std::size_t hold_from = held.sink.size();
  held.held = true;  // blocked for 0.8 s
  double slowest = std::numeric_limits<double>::infinity();
  double worst_error = 0.0;
  held.run(0.8, [&] {
    slowest = std::min(slowest, held.sink.velocity(held.sink.size() - 1).norm());
    worst_error = std::max(worst_error, held.executive.robot_report().tracking_error);
  });
  const Eigen::VectorXd waiting_at = held.last_position();
  const double speed_at_hold = held.sink.velocity(hold_from).norm();
  EXPECT_EQ(held.executive.robot_report().reason, HoldReason::kPhaseStopping);
  EXPECT_EQ(held.executive.robot_report().phase_stop_factor, 0.0);
  held.held = false;
  held.run(4.0);
  EXPECT_EQ(held.bounded(), "");
  EXPECT_LT(held.worst_velocity_residual(), 0.01) << "phase stopping is smooth";
  EXPECT_EQ(held.state(), MotionState::kFinished) << "released, the motion goes on by itself";
  EXPECT_EQ(held.executive.robot_report().phase_stop_factor, 1.0);
  EXPECT_EQ(held.executive.robot_report().reason, HoldReason::kNone);
  EXPECT_LT(slowest, 1e-6) << "the setpoints stop and wait";
  EXPECT_LT(worst_error, loop_options().robot.pause_beyond)
      << "phase stopping alone absorbed the hold";
  // How far the setpoints ran ahead of the blocked robot: the speed ramps down within the
  // shaping share of the acceleration limits (docs/daemon.md, "Robot in the loop").
  const double run_ahead = (waiting_at - held.sink.position(hold_from)).norm();
  EXPECT_LT(run_ahead, 0.2) << "at " << speed_at_hold << " /s";
  RecordProperty("run_ahead", std::to_string(run_ahead));
  std::cout << "held at " << speed_at_hold << " /s: the setpoints ran " << run_ahead
            << " ahead, tracking error at most " << worst_error << "\n";
  // The same path: every setpoint of the held run lies on the reference run's path.
  Eigen::MatrixXd reference_path(reference.sink.size(), 2);
  for (std::size_t i = 0; i < reference.sink.size(); ++i) {
    reference_path.row(static_cast<Eigen::Index>(i)) = reference.sink.position(i).transpose();
  }
  double off_path = 0.0;
  for (std::size_t i = 0; i < held.sink.size(); i += 5) {
    off_path = std::max(off_path, distance_to_polyline(held.sink.position(i), reference_path));
  }
  EXPECT_LT(off_path, 2e-3) << "of a path 2.11 long";
}

TEST(RobotLoop, AStaleStateStopsWithinTheLimitsAndAStartWaitsForFreshStates) {
  Loop loop(loop_options(), fitted("curve2d.csv").data().start);
  loop.run(0.01);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(0.8);
  ASSERT_EQ(loop.state(), MotionState::kRunning);
  loop.publishing = false;  // the driver died
  loop.run(0.03);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kRobotStateStale);
  EXPECT_FALSE(loop.executive.robot_report().fresh);
  loop.run(1.5);
  EXPECT_EQ(loop.state(), MotionState::kIdle) << "stopped and holding";
  EXPECT_EQ(loop.sink.velocity(loop.sink.size() - 1), Eigen::Vector2d::Zero());
  EXPECT_EQ(loop.bounded(), "");
  EXPECT_EQ(loop.start(), Rejection::kRobotStateStale);
  EXPECT_EQ(loop.command(make_command(CommandKind::kResume, 0)), Rejection::kRobotStateStale);
  loop.publishing = true;
  loop.run(0.05);
  EXPECT_EQ(loop.state(), MotionState::kIdle) << "fresh states alone do not restart it";
  EXPECT_EQ(loop.start(), Rejection::kNone);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kNone);
}

TEST(RobotLoop, BeyondThePauseToleranceThePhasePausesUntilResumed) {
  ExecutiveOptions options = loop_options();
  options.robot.pause_beyond = 0.055;  // just beyond where phase stopping halts
  Loop loop(options, fitted("curve2d.csv").data().start);
  loop.run(0.01);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(0.6);
  loop.held = true;
  loop.run(1.0);
  EXPECT_EQ(loop.state(), MotionState::kPaused);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kTrackingPause);
  EXPECT_EQ(loop.command(make_command(CommandKind::kResume, 0)), Rejection::kTrackingError)
      << "still held: resuming would only pause again";
  loop.held = false;
  loop.run(0.3);
  EXPECT_EQ(loop.state(), MotionState::kPaused) << "a pause waits for RESUME";
  EXPECT_EQ(loop.command(make_command(CommandKind::kResume, 0)), Rejection::kNone);
  loop.run(4.0);
  EXPECT_EQ(loop.state(), MotionState::kFinished);
  EXPECT_EQ(loop.bounded(), "");
}

TEST(RobotLoop, BeyondTheStopToleranceItBrakesMovesToTheMeasuredPoseAndHolds) {
  Loop loop(loop_options(), fitted("curve2d.csv").data().start);
  loop.run(0.01);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(0.7);
  loop.push(Eigen::Vector2d(0.5, 0.0));  // pushed away, and held there
  const Eigen::VectorXd pushed_to = loop.robot;
  loop.run(0.05);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kTrackingStop);
  EXPECT_EQ(loop.start(), Rejection::kFaultRecovery);
  loop.run(3.0);
  EXPECT_EQ(loop.state(), MotionState::kIdle);
  EXPECT_LT((loop.last_position() - pushed_to).norm(), 1e-12) << "holding where the robot is";
  EXPECT_EQ(loop.bounded(), "");
  loop.held = false;
  EXPECT_EQ(loop.start(), Rejection::kNone) << "at rest, a start works again";
  loop.run(5.0);
  EXPECT_EQ(loop.state(), MotionState::kFinished);
  EXPECT_EQ(loop.bounded(), "");
}

TEST(RobotLoop, AtRestARobotMovedBeyondTheStopToleranceGetsTheHoldMovedToIt) {
  Loop loop(loop_options(), fitted("curve2d.csv").data().start);
  loop.run(0.1);
  loop.push(Eigen::Vector2d(0.0, 0.3));  // moved by hand between 0.2 (pause) and 0.4 (stop)
  loop.held = true;
  loop.run(0.1);
  EXPECT_EQ(loop.start(), Rejection::kTrackingError) << "it would first pull the robot back";
  loop.push(Eigen::Vector2d(0.0, 0.2), 0.02);  // now beyond the stop tolerance
  const Eigen::VectorXd moved_to = loop.robot;
  loop.run(2.0);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kTrackingStop);
  // The recovery goes to where the robot was confirmed when it began, here within the last
  // tick of the hand's move (0.01), then no further (inside the tracking tolerances).
  EXPECT_LT((loop.last_position() - moved_to).norm(), loop_options().robot.slow_from)
      << "the hold is where the robot is";
  EXPECT_EQ(loop.bounded(), "");
  loop.held = false;
  EXPECT_EQ(loop.start(), Rejection::kNone);
}

// Review findings: a robot that goes silent while the executive recovers from a tracking fault
// is not followed blindly, and once heard again the hold still reaches it; a robot measured
// outside the position limits is not commanded.
TEST(RobotLoop, ARecoveryCutShortByASilentRobotStillReachesItOnceHeard) {
  Loop loop(loop_options(), fitted("curve2d.csv").data().start);
  loop.run(0.01);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(0.7);
  loop.push(Eigen::Vector2d(0.5, 0.0));
  const Eigen::VectorXd pushed_to = loop.robot;
  loop.run(0.1);
  ASSERT_EQ(loop.executive.robot_report().reason, HoldReason::kTrackingStop);
  loop.publishing = false;  // silent in the middle of the recovery
  loop.run(1.0);
  EXPECT_EQ(loop.state(), MotionState::kIdle);
  const Eigen::VectorXd stopped_at = loop.last_position();
  loop.run(0.5);
  EXPECT_EQ(loop.last_position(), stopped_at) << "nothing moves while the robot is not heard";
  loop.publishing = true;
  loop.run(3.0);
  EXPECT_LT((loop.last_position() - pushed_to).norm(), 1e-9) << "heard again: the hold reaches it";
  EXPECT_EQ(loop.bounded(), "");
  loop.held = false;
  EXPECT_EQ(loop.start(), Rejection::kNone);
}

TEST(RobotLoop, ARobotMeasuredOutsideThePositionLimitsIsNotCommanded) {
  ExecutiveOptions options = loop_options();
  options.limits.position_min = Eigen::Vector2d(-1.0, -1.0);
  options.limits.position_max = Eigen::Vector2d(1.0, 1.0);
  Loop loop(options, Eigen::Vector2d(1.5, 0.0));
  loop.run(0.2);
  EXPECT_EQ(loop.sink.size(), 0u);
  EXPECT_TRUE(loop.executive.robot_report().waiting);
  EXPECT_GT(loop.executive.robot_report().reason_value, 0.0) << "the status says why";
}

TEST(RobotLoop, ASilentCommanderPausesAMovingMotion) {
  ExecutiveOptions options = loop_options();
  options.robot.commander_timeout = 0.3;
  Loop loop(options, fitted("curve2d.csv").data().start);
  loop.run(0.01);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(0.25);
  EXPECT_EQ(loop.state(), MotionState::kRunning);
  loop.run(0.6);
  EXPECT_EQ(loop.state(), MotionState::kPaused);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kCommanderSilent);
  EXPECT_EQ(loop.command(make_command(CommandKind::kResume, 0)), Rejection::kNone);
  EXPECT_EQ(loop.executive.robot_report().reason, HoldReason::kNone);
  for (int k = 0; k < 40; ++k) {  // a heartbeat every 0.1 s keeps it going
    loop.executive.note_command(loop.tick * loop.executive.period_ns());
    loop.run(0.1);
  }
  EXPECT_EQ(loop.state(), MotionState::kFinished);
  EXPECT_EQ(loop.bounded(), "");
}

// Decided (docs/daemon.md, "Behaviour"): the commanded speed scale is an override, like a
// teach pendant's: it stays for the next motions until changed, and the status says it.
TEST(RobotLoop, TheCommandedSpeedScaleCarriesIntoTheNextMotion) {
  Loop loop(loop_options(), fitted("curve2d.csv").data().start);
  loop.run(0.01);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(0.3);
  ASSERT_EQ(loop.command(make_command(CommandKind::kSpeed, 0, 0.5)), Rejection::kNone);
  loop.run(6.0);
  ASSERT_EQ(loop.state(), MotionState::kFinished);
  EXPECT_EQ(loop.executive.robot_report().speed_scale, 0.5);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(1.0);
  EXPECT_NEAR(loop.sink.speed_scale(loop.sink.size() - 1), 0.5, 1e-12)
      << "the next motion at 0.5 too";
  ASSERT_EQ(loop.command(make_command(CommandKind::kSpeed, 0, 1.0)), Rejection::kNone);
  loop.run(1.0);
  EXPECT_NEAR(loop.sink.speed_scale(loop.sink.size() - 1), 1.0, 1e-12);
}

// The arc length stays where a stop left it (it jumped from 0.485 to 1.950, L = 2.11, when the
// stop finished: the distance travelled was reported at rest).
TEST(RobotLoop, TheArcLengthStaysWhereAStopEnded) {
  Loop loop(loop_options(), fitted("curve2d.csv").data().start);
  loop.run(0.01);
  ASSERT_EQ(loop.start(), Rejection::kNone);
  loop.run(0.7);
  ASSERT_EQ(loop.command(make_command(CommandKind::kStop, 0)), Rejection::kNone);
  double previous = loop.executive.robot_report().arc_length;
  double largest_step = 0.0;
  loop.run(1.0, [&] {
    const double now = loop.executive.robot_report().arc_length;
    largest_step = std::max(largest_step, std::abs(now - previous));
    previous = now;
  });
  EXPECT_EQ(loop.state(), MotionState::kIdle);
  EXPECT_LT(largest_step, 0.01) << "per tick";
  EXPECT_GT(previous, 0.1);
  EXPECT_LT(previous, fitted("curve2d.csv").data().length);
}

TEST(RobotLoop, RejectsBadOptionsNamingTheKey) {
  RobotLoopOptions o;
  o.halt_at = o.slow_from;
  EXPECT_THROW(validate(o, "test"), Error);
  o = RobotLoopOptions{};
  o.stop_beyond = 0.5 * o.pause_beyond;
  try {
    validate(o, "test");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("robot.tracking.stop_beyond"), std::string::npos)
        << e.what();
  }
  o = RobotLoopOptions{};
  o.state_timeout = std::nan("");
  EXPECT_THROW(validate(o, "test"), Error);
}

// Random commands and random disturbances of the robot (holds, pushes, silences) through both
// kinds: every setpoint stays finite, within |v| and |a| of the limits, moves by at most
// v_max dt and changes its velocity by at most a_max dt per tick.
class RandomRobotLoop : public ::testing::TestWithParam<std::tuple<Kind, unsigned>> {};

TEST_P(RandomRobotLoop, EverySetpointStaysBoundedWhateverTheRobotAndTheCommandsDo) {
  const auto [kind, seed] = GetParam();
  FitOptions fit_options;
  fit_options.kind = kind;
  fit_options.name = "a";
  std::vector<Primitive> primitives = {fit(read_csv(data_file("curve2d.csv")), fit_options)};
  ExecutiveOptions options = loop_options();
  options.robot.pause_beyond = 0.1;
  options.robot.stop_beyond = 0.2;
  options.robot.commander_timeout = 1.0;
  Loop loop(options, primitives[0].data().start, primitives);
  const Limits& limits = loop.executive.limits();
  std::mt19937 random(seed);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(random);
  };
  int accepted = 0;
  for (int event = 0; event < 60; ++event) {
    loop.run(uniform(0.02, 0.4));
    const int pick = static_cast<int>(uniform(0.0, 12.0));
    Rejection r = Rejection::kNone;
    switch (pick) {
      case 0:
      case 1: r = loop.start(); break;
      case 2: {
        Eigen::Vector2d goal;
        for (int j = 0; j < 2; ++j) {
          goal[j] = 0.5 * (limits.position_min[j] + limits.position_max[j]) +
                    0.4 * uniform(-0.5, 0.5) * (limits.position_max[j] - limits.position_min[j]);
        }
        r = loop.command(make_goal(0, goal));
        break;
      }
      case 3:
        r = loop.command(
            make_command(CommandKind::kSpeed, 0, uniform(0.0, limits.max_speed_scale)));
        break;
      case 4: r = loop.command(make_command(CommandKind::kPause, 0)); break;
      case 5: r = loop.command(make_command(CommandKind::kResume, 0)); break;
      case 6: r = loop.command(make_command(CommandKind::kStop, 0)); break;
      case 7: r = loop.command(make_command(CommandKind::kSeekPhase, 0, uniform(0.2, 1.0))); break;
      case 8: loop.held = !loop.held; break;
      case 9: loop.push(Eigen::Vector2d(uniform(-0.3, 0.3), uniform(-0.3, 0.3))); break;
      case 10:
        loop.publishing = false;
        loop.run(uniform(0.01, 0.3));
        loop.publishing = true;
        break;
      default: loop.executive.note_command(loop.tick * loop.executive.period_ns()); break;
    }
    accepted += r == Rejection::kNone && pick <= 7;
  }
  loop.held = false;
  loop.run(2.0);
  EXPECT_EQ(loop.bounded(), "") << "seed " << seed;
  // Smooth: velocity changes the published accelerations explain, to 10 % of a_max dt, except
  // where a fault braked (the supervisor's brake steps the acceleration to -a_max: up to one
  // a_max dt in the trapezoid from an acceleration of +a_max).
  const double residual = loop.worst_velocity_residual();
  EXPECT_LE(residual, loop.executive.counters().limit_interventions == 0 ? 0.1 : 1.0)
      << "seed " << seed;
  EXPECT_EQ(loop.executive.counters().step_failures, 0);
  EXPECT_GE(accepted, 10);
}

INSTANTIATE_TEST_SUITE_P(BothKinds, RandomRobotLoop,
                         ::testing::Combine(::testing::Values(Kind::kAlDmp, Kind::kDmp),
                                            ::testing::Values(1u, 2u, 3u, 4u, 5u, 6u)));

}  // namespace
}  // namespace aldmp::test
