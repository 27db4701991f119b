// The tick of aldmp::Executive, driven deterministically: by hand (tick n at n periods) or
// through run() with an injected clock that never sleeps.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/rollout.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

constexpr std::int64_t kOriginUtime = 1'700'000'000'000'000;

struct Harness {
  explicit Harness(std::vector<Primitive> primitives, const ExecutiveOptions& options = {},
                   std::size_t capacity = 12000)
      : sink(primitives.front().dofs(), capacity), executive(std::move(primitives), options, sink) {
    executive.begin(0, kOriginUtime);
  }
  void run_to(std::int64_t tick) {
    while (last < tick) {
      ++last;
      executive.tick(last * executive.period_ns());
    }
  }
  void push(const Command& command) { ASSERT_TRUE(executive.submit(command)); }
  std::vector<CommandOutcome> outcomes() {
    std::vector<CommandOutcome> out;
    CommandOutcome outcome;
    while (executive.outcomes().try_pop(outcome)) out.push_back(outcome);
    return out;
  }
  std::vector<Sample> samples() const {
    std::vector<Sample> out;
    for (std::size_t i = 0; i < sink.size(); ++i) {
      Sample s;
      s.tick = sink.info(i).tick;
      s.state = static_cast<int>(sink.state(i));
      s.sequence = sink.info(i).sequence;
      s.phase = sink.phase(i);
      s.position = sink.position(i);
      s.velocity = sink.velocity(i);
      s.acceleration = sink.acceleration(i);
      out.push_back(std::move(s));
    }
    return out;
  }
  RecordingSink sink;
  Executive executive;
  std::int64_t last = 0;
};

// Largest |a - b| over the samples of `run` and the replay at the same ticks.
std::vector<Applied> accepted(const std::vector<CommandOutcome>& outcomes,
                              const std::vector<Command>& sent) {
  std::vector<Applied> out;
  for (const CommandOutcome& o : outcomes) {
    if (o.rejection != Rejection::kNone) continue;
    for (const Command& c : sent) {
      if (c.sequence == o.sequence) out.push_back({o.tick, c});
    }
  }
  return out;
}

TEST(Executive, IdlePublishesTheHeldPositionEveryTick) {
  const Primitive& curve = fitted("curve2d.csv");
  Harness h({curve});
  h.run_to(100);
  ASSERT_EQ(h.sink.size(), 100u);
  for (std::size_t i = 0; i < h.sink.size(); ++i) {
    const auto tick = static_cast<std::int64_t>(i + 1);
    EXPECT_EQ(h.sink.info(i).tick, tick);
    EXPECT_EQ(h.sink.info(i).utime, kOriginUtime + tick * 1000);
    EXPECT_EQ(h.sink.state(i), MotionState::kIdle);
    EXPECT_EQ(h.sink.position(i), curve.data().start);
    EXPECT_EQ(h.sink.velocity(i).cwiseAbs().maxCoeff(), 0.0);
  }
  const ExecutiveCounters c = h.executive.counters();
  EXPECT_EQ(c.ticks, 100);
  EXPECT_EQ(c.deadline_misses, 0);
  EXPECT_EQ(c.skipped_ticks, 0);
}

// Without limits (none configured, none derived) the executive is the plain Stepper.
ExecutiveOptions unlimited() {
  ExecutiveOptions options;
  options.derive_limits = false;
  return options;
}

TEST(Executive, EqualsTheOfflineStepperAndRolloutAcrossCommands) {
  const Primitive& curve = fitted("curve2d.csv");
  Harness h({curve}, unlimited());
  const Eigen::VectorXd moved_goal = curve.data().goal + Eigen::Vector2d(0.1, -0.15);
  const std::vector<std::pair<std::int64_t, Command>> plan = {
      {50, make_start(1, 0)},
      {700, make_goal(2, moved_goal)},
      {1200, make_command(CommandKind::kPause, 3)},
      {1500, make_command(CommandKind::kResume, 4)},
      {1700, make_command(CommandKind::kSpeed, 5, 1.5)},
  };
  std::vector<Command> sent;
  for (const auto& [tick, command] : plan) {
    h.run_to(tick);
    h.push(command);
    sent.push_back(command);
  }
  h.run_to(5000);
  const std::vector<CommandOutcome> outcomes = h.outcomes();
  ASSERT_EQ(outcomes.size(), plan.size());
  for (std::size_t i = 0; i < plan.size(); ++i) {
    EXPECT_EQ(outcomes[i].rejection, Rejection::kNone) << i;
    EXPECT_EQ(outcomes[i].tick, plan[i].first) << "applied after the tick it was queued at";
  }
  const std::vector<Sample> run = h.samples();
  const std::vector<Sample> reference =
      replay({curve}, unlimited(), accepted(outcomes, sent), 5000);
  EXPECT_LE(deviation(run, reference), 1e-9);

  // Up to the goal change it is the plain rollout of the primitive (sample k at tick 50 + k).
  const Trajectory offline = rollout(curve);
  double worst = 0.0;
  for (int k = 1; k <= 650; ++k) {
    const Sample& s = run[static_cast<std::size_t>(50 + k - 1)];
    worst =
        std::max({worst, (s.position - offline.position.row(k).transpose()).cwiseAbs().maxCoeff(),
                  (s.velocity - offline.velocity.row(k).transpose()).cwiseAbs().maxCoeff()});
  }
  EXPECT_LE(worst, 1e-9);

  // It reaches the moved goal and says so; the setpoints carry the last sequence.
  EXPECT_EQ(run.back().state, static_cast<int>(MotionState::kFinished));
  EXPECT_LE((run.back().position - moved_goal).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_EQ(run.back().sequence, 5);
  EXPECT_EQ(run[49].sequence, 0);
  EXPECT_EQ(run[50].sequence, 1);
}

TEST(Executive, ALateWakeUpPublishesOnlyTheCurrentTick) {
  const Primitive& curve = fitted("curve2d.csv");
  ExecutiveOptions options;
  options.max_catch_up_ticks = 5;
  Harness h({curve}, options);
  h.push(make_start(1, 0));
  h.run_to(10);
  // Wake up 3.5 periods late: ticks 11 and 12 are skipped, tick 13 is published once.
  const std::int64_t next = h.executive.tick(13 * h.executive.period_ns() + 500'000);
  EXPECT_EQ(next, 14 * h.executive.period_ns());
  ASSERT_EQ(h.sink.size(), 11u);
  EXPECT_EQ(h.sink.info(10).tick, 13);
  // Early (spurious) wake-up: nothing.
  h.executive.tick(13 * h.executive.period_ns() + 900'000);
  EXPECT_EQ(h.sink.size(), 11u);
  ExecutiveCounters c = h.executive.counters();
  EXPECT_EQ(c.deadline_misses, 1);
  EXPECT_EQ(c.skipped_ticks, 2);

  const std::vector<Sample> reference = replay({curve}, options, {{0, make_start(1, 0)}}, 200);
  EXPECT_EQ(h.sink.position(10), reference[12].position) << "the setpoint is for tick 13";
  EXPECT_EQ(h.sink.velocity(10), reference[12].velocity);

  // 87 ticks late, beyond max_catch_up_ticks = 5: tick 100 is published with the motion
  // advanced by 5 periods only (it lost the rest, as if paused).
  h.executive.tick(100 * h.executive.period_ns());
  ASSERT_EQ(h.sink.size(), 12u);
  EXPECT_EQ(h.sink.info(11).tick, 100);
  EXPECT_EQ(h.sink.position(11), reference[17].position);
  c = h.executive.counters();
  EXPECT_EQ(c.deadline_misses, 2);
  EXPECT_EQ(c.skipped_ticks, 2 + 86);
}

// Wakes up `latency` after each deadline and takes `compute` per tick.
class ScriptedClock final : public Clock {
 public:
  std::int64_t now() noexcept override {
    const std::int64_t t = time_;
    time_ += compute_;  // woke = now(), done = now(): done - woke = compute
    return t;
  }
  void sleep_until(std::int64_t deadline) noexcept override {
    const std::int64_t latency = latencies_[wakeups_ % latencies_.size()];
    ++wakeups_;
    time_ = std::max(time_, deadline) + latency;
  }
  std::vector<std::int64_t> latencies_;
  std::int64_t compute_ = 0;
  std::int64_t time_ = 0;
  std::size_t wakeups_ = 0;
};

TEST(Executive, RunWithAnInjectedClockMeasuresLatencyAndComputeTime) {
  const Primitive& curve = fitted("curve2d.csv");
  ExecutiveOptions options;
  options.timing_window = 1000;
  Harness h({curve}, options, 2000);
  ScriptedClock clock;
  // 980 wake-ups 20 us late, 20 of them 700 us late; 60 us of compute.
  clock.latencies_.assign(1000, 20'000);
  for (int i = 0; i < 20; ++i) clock.latencies_[static_cast<std::size_t>(50 * i + 7)] = 700'000;
  clock.compute_ = 60'000;
  std::atomic<bool> stop{false};
  h.sink.stop_after(1000, &stop);
  h.push(make_start(1, 0));
  h.executive.run(clock, stop);

  ASSERT_EQ(h.sink.size(), 1000u);
  for (std::size_t i = 0; i < h.sink.size(); ++i) {
    ASSERT_EQ(h.sink.info(i).tick, static_cast<std::int64_t>(i + 1)) << "no tick skipped";
  }
  const TimingSummary latency = h.executive.latency_window().summarize();
  EXPECT_EQ(latency.samples, 1000u);
  EXPECT_DOUBLE_EQ(latency.p50_us, 20.0);
  EXPECT_DOUBLE_EQ(latency.p99_us, 700.0);
  EXPECT_DOUBLE_EQ(latency.max_us, 700.0);
  const TimingSummary compute = h.executive.compute_window().summarize();
  EXPECT_DOUBLE_EQ(compute.p50_us, 60.0);
  EXPECT_DOUBLE_EQ(compute.max_us, 60.0);
  // The run-wide histogram has 1 us bins.
  const TimingSummary whole = h.executive.latency_histogram().summarize();
  EXPECT_EQ(whole.samples, 1000u);
  EXPECT_NEAR(whole.p50_us, 20.5, 0.5);
  EXPECT_NEAR(whole.p99_us, 700.5, 0.5);
  EXPECT_DOUBLE_EQ(whole.max_us, 700.0);
  EXPECT_EQ(h.executive.counters().deadline_misses, 0);

  // A tick that overruns past the next deadline is a miss, and so is the late wake-up after it.
  clock.compute_ = 2'200'000;
  stop = false;
  h.sink.stop_after(1001, &stop);
  h.executive.run(clock, stop);
  EXPECT_GE(h.executive.counters().deadline_misses, 1);
}

TEST(Executive, CommandsAndPrimitiveSwitchesKeepTheMotionContinuous) {
  const Primitive& curve = fitted("curve2d.csv");
  // The same demonstration with fewer basis functions: a switch joins a similar path.
  const Primitive& other = fitted("curve2d.csv", 15, "curve2d_n15");
  Harness h({curve, other});
  const std::vector<std::pair<std::int64_t, Command>> plan = {
      {10, make_start(1, 0)},
      {400, make_goal(2, curve.data().goal + Eigen::Vector2d(-0.2, 0.1))},
      {600, make_command(CommandKind::kPause, 3)},
      {900, make_command(CommandKind::kResume, 4)},
      {1100, make_command(CommandKind::kSpeed, 5, 0.6)},
      {1300, make_command(CommandKind::kSeekPhase, 6, 0.5)},
      {1900, make_start(7, 1)},  // switch primitives mid-motion
      {2600, make_command(CommandKind::kStop, 8)},
  };
  std::vector<Command> sent;
  for (const auto& [tick, command] : plan) {
    h.run_to(tick);
    h.push(command);
    sent.push_back(command);
  }
  h.run_to(3200);
  const std::vector<CommandOutcome> outcomes = h.outcomes();
  for (const CommandOutcome& o : outcomes) EXPECT_EQ(o.rejection, Rejection::kNone) << o.sequence;
  std::vector<Sample> run = h.samples();
  const double period = 1e-3;
  // The switch mid-motion (tick 1900) pauses the motion along its path and starts the other
  // primitive from rest (its phase back at the start), so nothing steps, acceleration neither.
  std::size_t rest = 1900;
  while (rest < 2600 && run[rest].velocity.norm() != 0.0) ++rest;
  ASSERT_LT(rest, 2600u) << "no rest before the switch";
  EXPECT_LT(run[rest].phase, 0.9) << "the first primitive's phase, paused";
  EXPECT_GT(run[rest + 2].phase, 0.999) << "the second primitive, started";
  // A jump of a setpoint would show as a residual of its size; the smooth motion
  // leaves only the O(dt^3 jerk) error of the trapezoidal rule, a few percent of a step.
  const Continuity c = continuity(run, period);
  EXPECT_LE(c.position, 0.02 * c.position_step);
  EXPECT_LE(c.velocity, 0.05 * c.velocity_step);
  EXPECT_EQ(run.back().state, static_cast<int>(MotionState::kIdle)) << "stopped";
  EXPECT_EQ(h.executive.counters().limit_interventions, 0) << "the output guard never had to act";
  EXPECT_LE(run.back().velocity.norm(), 0.0);
  EXPECT_LE(deviation(run, replay({curve, other}, {}, accepted(outcomes, sent), 3200)), 1e-9);
}

TEST(Executive, StateDependentRejectionsLeaveTheMotionAlone) {
  const Primitive& curve = fitted("curve2d.csv");
  const Primitive& other = fitted("pause2d.csv");
  Harness h({curve, other});
  Command goal_while_idle = make_goal(1, curve.data().goal);
  h.push(goal_while_idle);
  h.run_to(5);
  h.push(make_start(2, 0));
  h.run_to(200);
  h.push(make_command(CommandKind::kResume, 3));  // not paused
  Command explicit_start = make_start(4, 1);
  explicit_start.has_start = true;  // a jump while moving
  explicit_start.start_position[0] = 0.0;
  explicit_start.start_position[1] = 0.0;
  h.push(explicit_start);
  Command other_goal = make_goal(5, curve.data().goal);
  other_goal.primitive = 1;  // not the active one
  h.push(other_goal);
  h.push(make_command(CommandKind::kSeekPhase, 6, 1e-9));  // below the end of the path
  h.run_to(800);
  const std::vector<CommandOutcome> outcomes = h.outcomes();
  ASSERT_EQ(outcomes.size(), 6u);
  EXPECT_EQ(outcomes[0].rejection, Rejection::kNotApplicable);
  EXPECT_EQ(outcomes[0].state, MotionState::kIdle);
  EXPECT_EQ(outcomes[1].rejection, Rejection::kNone);
  EXPECT_EQ(outcomes[2].rejection, Rejection::kNotApplicable);
  EXPECT_EQ(outcomes[2].state, MotionState::kRunning);
  EXPECT_EQ(outcomes[3].rejection, Rejection::kStartWhileMoving);
  EXPECT_EQ(outcomes[4].rejection, Rejection::kWrongPrimitive);
  EXPECT_EQ(outcomes[5].rejection, Rejection::kOutOfRange);
  EXPECT_EQ(h.executive.counters().primitive, 0);
  const std::vector<Sample> reference = replay({curve, other}, {}, {{5, make_start(2, 0)}}, 800);
  EXPECT_EQ(deviation(h.samples(), reference), 0.0) << "the rejected commands changed nothing";
}

TEST(Executive, LimitsSlowTheMotionAlongItsPathInsteadOfClipping) {
  const Primitive& curve = fitted("curve2d.csv");
  const Trajectory free = rollout(curve);
  ExecutiveOptions options;
  options.limits.velocity = 0.5 * free.velocity.cwiseAbs().colwise().maxCoeff().transpose();
  options.limits.acceleration = 0.4 * free.acceleration.cwiseAbs().colwise().maxCoeff().transpose();
  Harness h({curve}, options);
  h.push(make_start(1, 0));
  h.run_to(10000);
  EXPECT_EQ(h.executive.counters().limit_interventions, 0)
      << "bounded by the cap, not by the guard";
  const std::vector<Sample> run = h.samples();
  double velocity_ratio = 0.0;
  double acceleration_ratio = 0.0;
  double off_path = 0.0;
  std::int64_t finished_at = 0;
  for (const Sample& s : run) {
    velocity_ratio = std::max(
        velocity_ratio, s.velocity.cwiseAbs().cwiseQuotient(options.limits.velocity).maxCoeff());
    acceleration_ratio =
        std::max(acceleration_ratio,
                 s.acceleration.cwiseAbs().cwiseQuotient(options.limits.acceleration).maxCoeff());
    // Distance to the unconstrained path (its samples are ~1e-3 L apart).
    double nearest = 1e9;
    for (int k = 0; k < free.samples(); ++k) {
      nearest = std::min(nearest, (free.position.row(k).transpose() - s.position).norm());
    }
    off_path = std::max(off_path, nearest);
    if (finished_at == 0 && s.state == static_cast<int>(MotionState::kFinished))
      finished_at = s.tick;
  }
  EXPECT_LE(velocity_ratio, 1.0);
  // The cap acts through the Stepper's C1 re-plans of k (no velocity or acceleration steps when
  // it takes hold or lets go, rising only within the acceleration bound), which leave some of
  // the velocity limit unused: 0.72 of it here (0.95 with the old min(k, cap), which stepped).
  EXPECT_GE(velocity_ratio, 0.7) << "the cap should use most of the limit, not stay far below it";
  EXPECT_LE(acceleration_ratio, 1.0);
  EXPECT_LE(off_path, 2e-3) << "the same path, only slower";
  ASSERT_GT(finished_at, 0);
  EXPECT_GT(static_cast<double>(finished_at), 1.2 * free.samples()) << "slower than unconstrained";
  EXPECT_LE((run.back().position - curve.data().goal).norm(), 1e-5);
  double slowest = 1.0;
  for (std::size_t i = 0; i < h.sink.size(); ++i)
    slowest = std::min(slowest, h.sink.speed_scale(i));
  EXPECT_LT(slowest, 0.6);
  EXPECT_GT(slowest, 0.0) << "never stopped";
  // The velocity the setpoints trace (finite differences) has no jumps where the cap takes
  // hold or lets go. It is not bounded by the acceleration limit everywhere: where a velocity
  // limit on one DOF makes the speed scale fall, k' adds acceleration on the others (up to
  // 1.5x here) that only a look-ahead parametrization would avoid (docs/daemon.md).
  double traced = 0.0;
  for (std::size_t i = 1; i < run.size(); ++i) {
    traced = std::max(traced, ((run[i].velocity - run[i - 1].velocity) / 1e-3)
                                  .cwiseAbs()
                                  .cwiseQuotient(options.limits.acceleration)
                                  .maxCoeff());
  }
  EXPECT_LE(traced, 2.0);
}

TEST(Executive, RefusesInconsistentPrimitivesAndLimits) {
  const Primitive& curve = fitted("curve2d.csv");
  RecordingSink sink(2, 10);
  const auto message = [&](std::vector<Primitive> primitives, const ExecutiveOptions& options) {
    try {
      Executive executive(std::move(primitives), options, sink);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message({curve, fitted("viapoint3d.csv")}, {}).find("degrees of freedom"),
            std::string::npos);
  EXPECT_NE(message({curve, curve}, {}).find("two primitives are named 'curve2d'"),
            std::string::npos);
  EXPECT_NE(message({}, {}).find("no primitives"), std::string::npos);
  ExecutiveOptions outside;
  outside.limits.position_min = Eigen::Vector2d(-1.0, -1.0);
  outside.limits.position_max = Eigen::Vector2d(0.1, 1.0);  // the start has q1 = 0.6
  EXPECT_NE(message({curve}, outside).find("initial position [0] = 0.6"), std::string::npos);
  ExecutiveOptions sizes;
  sizes.limits.velocity = Eigen::Vector3d(1, 1, 1);
  EXPECT_NE(message({curve}, sizes).find("limits.velocity has 3 values"), std::string::npos);
  ExecutiveOptions rate;
  rate.rate = 0.0;
  EXPECT_NE(message({curve}, rate).find("rate"), std::string::npos);
}

}  // namespace
}  // namespace aldmp::test

namespace aldmp::test {
namespace {

// An explicit start away from the setpoint is approached first (minimum jerk, within the
// shaping fractions of tight configured limits), and pause, resume and stop act on the
// approach smoothly: no guard intervention, every setpoint within the limits.
TEST(Executive, AnApproachIsBoundedAndCanBePausedAndStopped) {
  const Primitive& curve = fitted("curve2d.csv");
  const Trajectory free = rollout(curve);
  ExecutiveOptions options;
  options.limits.velocity = 0.5 * free.velocity.cwiseAbs().colwise().maxCoeff().transpose();
  options.limits.acceleration = 0.4 * free.acceleration.cwiseAbs().colwise().maxCoeff().transpose();
  options.initial_position = curve.data().goal;  // far from the primitive's start
  for (const bool stop : {false, true}) {
    Harness h({curve}, options, 40001);
    Command start = make_start(1, 0);
    start.has_start = true;
    for (int j = 0; j < 2; ++j)
      start.start_position[static_cast<std::size_t>(j)] = curve.data().start[j];
    h.push(start);
    h.run_to(300);
    h.push(make_command(stop ? CommandKind::kStop : CommandKind::kPause, 2));
    h.run_to(3500);  // the ramp down takes 1.5 s at these limits
    if (!stop) h.push(make_command(CommandKind::kResume, 3));
    h.run_to(40000);
    for (const CommandOutcome& o : h.outcomes())
      EXPECT_EQ(o.rejection, Rejection::kNone) << o.sequence;
    const std::vector<Sample> run = h.samples();
    bool approached = false;
    bool paused = false;
    for (std::size_t i = 0; i < run.size(); ++i) {
      approached = approached || run[i].state == static_cast<int>(MotionState::kApproaching);
      paused = paused || run[i].state == static_cast<int>(MotionState::kPaused);
      EXPECT_LE(run[i].velocity.cwiseAbs().cwiseQuotient(options.limits.velocity).maxCoeff(), 1.0)
          << i;
      EXPECT_LE(
          run[i].acceleration.cwiseAbs().cwiseQuotient(options.limits.acceleration).maxCoeff(), 1.0)
          << i;
    }
    EXPECT_TRUE(approached);
    EXPECT_EQ(paused, !stop);
    const Continuity c = continuity(run, 1e-3);
    EXPECT_LE(c.position, 0.02 * c.position_step);
    EXPECT_LE(c.velocity, 0.05 * c.velocity_step);
    EXPECT_EQ(h.executive.counters().limit_interventions, 0) << (stop ? "stop" : "pause");
    if (stop) {
      EXPECT_EQ(run.back().state, static_cast<int>(MotionState::kIdle));
      EXPECT_GT((run.back().position - curve.data().start).norm(), 0.05) << "stopped on the way";
    } else {
      EXPECT_EQ(run.back().state, static_cast<int>(MotionState::kFinished))
          << "approached, then ran";
      EXPECT_LE((run.back().position - curve.data().goal).norm(), 1e-5);
    }
  }
}

}  // namespace
}  // namespace aldmp::test
