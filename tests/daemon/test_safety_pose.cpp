// What aldmpd guarantees (docs/daemon.md, "What aldmpd guarantees") in pose mode, through the
// real tick (PoseExecutive) driven tick by tick: the commander watchdog, and random sequences of
// every pose command crossed with the faults pose mode can meet (hostile values, floods beyond
// the queue, late wake-ups, brake requests, a silent commander), every invariant on every tick.
// The checks are test_safety.cpp's (safety_checks.hpp), on the norms of the linear and the
// angular parts.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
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
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The executive and a recording sink, ticked by a test clock; the commander (note_command) is
// heard as the intake hears it: on every command handed over, and on HEARTBEATs.
struct PoseRig {
  explicit PoseRig(const PoseExecutiveOptions& options,
                   std::vector<PosePrimitive> primitives = {fitted_pose("reach")})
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
      const std::int64_t gap = sink.infos.size() > 1
                                   ? sink.infos.back().tick - sink.infos[sink.infos.size() - 2].tick
                                   : 1;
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
      if (outcomes[i].sequence == sequence && outcomes[i].kind == c.kind)
        return outcomes[i].rejection;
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
    // a_max dt). Measured: 13 of the 200 default seeds above 1 a_max dt, 5 above 1.2, none
    // above 1.5.
    constexpr double agreement = 2.0;
    const std::vector<PoseSetpoint>& s = sink.setpoints;
    for (std::size_t i = from; i < s.size(); ++i) {
      const PoseSetpoint& p = s[i];
      const std::string at = " at setpoint " + std::to_string(i);
      if (!p.position.allFinite() || !p.orientation.coeffs().allFinite()) return "non-finite" + at;
      if (std::abs(p.orientation.norm() - 1.0) > 1e-9) return "not a unit quaternion" + at;
      for (int k = 0; k < 3; ++k) {
        const std::size_t j = static_cast<std::size_t>(k);
        if (!(p.position[k] >= l.workspace_min[j] && p.position[k] <= l.workspace_max[j]))
          return "outside the workspace" + at;
      }
      const char* found = value_violation(p.linear_velocity, p.linear_acceleration, linear);
      if (found == nullptr)
        found = value_violation(p.angular_velocity, p.angular_acceleration, angular);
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
        found = step_violation(turned, q.angular_velocity, q.angular_acceleration,
                               p.angular_velocity, p.angular_acceleration, angular, kDt, agreement);
        if (found != nullptr) return found + std::string(" (angular)") + at;
      } else {
        const double span = static_cast<double>(k) * kDt * kSlack;
        if (moved.norm() > l.linear_velocity * span)
          return "position step across a late wake-up" + at;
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
      std::snprintf(line, sizeof line,
                    "\n  %zu tick %lld %s k %.4g |v| %.4g |a| %.4g |w| %.4g |alpha| %.4g w (%.5g "
                    "%.5g %.5g) alpha (%.5g %.5g %.5g)",
                    i, static_cast<long long>(sink.infos[i].tick), to_string(p.state),
                    p.speed_scale, p.linear_velocity.norm(), p.linear_acceleration.norm(),
                    p.angular_velocity.norm(), p.angular_acceleration.norm(),
                    p.angular_velocity.x(), p.angular_velocity.y(), p.angular_velocity.z(),
                    p.angular_acceleration.x(), p.angular_acceleration.y(),
                    p.angular_acceleration.z());
      out += line;
      std::snprintf(line, sizeof line, "\n     p (%.17g %.17g %.17g) q (%.17g %.17g %.17g %.17g)",
                    p.position.x(), p.position.y(), p.position.z(), p.orientation.w(),
                    p.orientation.x(), p.orientation.y(), p.orientation.z());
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
      return sink.setpoints[i].linear_velocity.isZero(0.0) &&
             sink.setpoints[i].angular_velocity.isZero(0.0);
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

// The setpoint a violation names (4 if none), for the lines around it in a failure's message.
std::size_t first_bad(const std::string& found) {
  const std::size_t at = found.rfind("setpoint ");
  return at == std::string::npos ? 4 : std::max<std::size_t>(4, std::stoul(found.substr(at + 9)));
}
std::string recent_outcomes(const std::vector<CommandOutcome>& outcomes) {
  std::string out;
  for (std::size_t i = outcomes.size() > 12 ? outcomes.size() - 12 : 0; i < outcomes.size(); ++i) {
    out += std::string(" ") + to_string(outcomes[i].kind) + "@" + std::to_string(outcomes[i].tick) +
           ":" + to_string(outcomes[i].rejection);
  }
  return out;
}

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
// The status says when the executive slows a pose motion itself (as in joint mode): with the
// linear velocity limit at a sixth of the derived one (which is f k_max = 3x the motion's own
// peak), half the motion's own, the cap binds and the reason is the speed cap with its factor.
TEST(SafetyPose, TheStatusSaysWhenTheSpeedCapSlowsAPose) {
  const PoseLimits derived = PoseRig{PoseExecutiveOptions{}}.executive.pose_limits();
  PoseExecutiveOptions options;
  options.limits = derived;
  options.limits.linear_velocity = derived.linear_velocity / 6.0;
  options.limits.workspace_min =
      options.limits.workspace_max = {PoseLimits::kUnset, PoseLimits::kUnset, PoseLimits::kUnset};
  PoseRig rig{options};
  ASSERT_EQ(rig.command(start_of(0)), Rejection::kNone);
  bool slowed = false;
  double factor = 1.0;
  for (int k = 0; k < 3000 && !slowed; ++k) {
    rig.step();
    const RobotLoopReport report = rig.executive.robot_report();
    slowed = report.reason == HoldReason::kSpeedCap;
    factor = report.reason_value;
  }
  ASSERT_TRUE(slowed) << "the cap never bound";
  EXPECT_LT(factor, 0.99);
  EXPECT_GT(factor, 0.0);
  EXPECT_EQ(rig.violations(0), "");
}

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

// Defect found by the random test below (seed 2): a STOP soon after a far goal change, or
// after a switch to a primitive far from its own path, ramped the speed scale to 0 while the
// PoseStepper's goal filter and entry blend, which run in time, carried the setpoint on at
// 0.21-0.25 m/s for 1.6 s (about 0.35 m) after the STOP, past the stop time reported at it
// (here, before the fix: at rest 1.73 s after the STOP against 1.57 s allowed, and still
// moving 1.35 s after it, 0.47 m on); a stop that would overrun now brakes at the limits in time
// (SupervisorFault::kStopOverrun).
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
      far.orientation =
          (quaternion_exp(Eigen::Vector3d(0.0, 0.0, 1.2)) * far.orientation).normalized();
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
    std::printf("%s: stop time %.3f s, moved %.3f m after the STOP, fault: %s\n", what.c_str(),
                stop_time, farthest,
                to_string(static_cast<SupervisorFault>(rig.executive.counters().supervisor_fault)));
    EXPECT_EQ(rig.violations(0), "") << what;
    EXPECT_EQ(rig.command(start_of(0)), Rejection::kNone) << what << ": a START moves again";
  }
}

// A uniformly random rotation.
Eigen::Quaterniond random_rotation(std::mt19937& random) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(random), normal(random), normal(random), normal(random));
  return q.normalized();
}

// Random commands crossed with random faults. Commands: START of either primitive from the
// setpoint (with or without a goal pose), START with an explicit start pose (here, -q, a
// centimetre off, hostile), goal changes (positions in the workspace, random orientations),
// SPEED in and out of range (negative, NaN, Inf, above max_speed_scale, 1e9), PAUSE, RESUME,
// STOP, seeks by phase and arc length in and out of range, several commands in one tick.
// Faults: hostile poses (outside the box, 1e300, NaN, Inf, |q| != 1, q = 0) as they would come
// past the intake, floods of 100 commands within one tick (beyond the queue's 64, a STOP among
// them or not), late wake-ups of 1-120 periods (beyond max_catch_up_ticks too), brake requests,
// a commander that falls silent (no heartbeats) under commander_timeout 0.05-0.5 s in half the
// seeds; derived limits, configured ones below the primitives' peaks, a tight workspace box.
// Checked: every invariant on every tick (PoseRig::violations), no halt ever refused, and after
// every accepted STOP (or a brake request while moving): at rest within the stop time the state
// at it allows plus one speed ramp, no RUNNING, SETTLING or APPROACHING, the pose constant bit
// for bit at rest until a later accepted START; with the commander watched, no RUNNING or
// SETTLING once it was silent for the timeout plus the time a pause takes.
// Seeds: ALDMP_SAFETY_SEEDS sequences of 30 events (default 200: about a million ticks in 4 s
// here; 50 under AddressSanitizer); ALDMP_SAFETY_SEED=N reruns one.
TEST(SafetyPose, RandomCommandsCrossedWithRandomFaultsKeepEveryInvariant) {
  const SeedRange range = safety_seeds(200, 50);
  const unsigned seeds = range.count();
  struct Tally {
    long ticks = 0;
    int stops = 0, moving_stops = 0, overruns = 0, brakes = 0, watchdog = 0, floods_refused = 0,
        late = 0, faults = 0, accepted = 0, refused = 0;
  } tally;
  for (unsigned seed = range.first; seed <= range.last; ++seed) {
    std::mt19937 random(seed);
    const auto uniform = [&](double a, double b) {
      return std::uniform_real_distribution<double>(a, b)(random);
    };
    const auto chance = [&](double p) { return uniform(0.0, 1.0) < p; };
    PoseExecutiveOptions options;
    if (seed % 3 != 0)
      options.limits = {0.3, 2.0, 1.0, 5.0};  // configured, below the primitives' own peaks
    if (seed % 3 == 2) {                      // a box close around the reach
      options.limits.workspace_min = {-0.1, -0.3, 0.0};
      options.limits.workspace_max = {0.7, 0.5, 0.8};
    }
    const double timeout = seed % 2 == 1 ? uniform(0.05, 0.5) : 0.0;
    options.executive.robot.commander_timeout = timeout;
    PoseRig rig{options, {fitted_pose("reach"), fitted_pose("turn180")}};
    const PoseLimits& l = rig.executive.pose_limits();
    const double ramp = options.executive.stepper.speed_ramp_time;
    const double top = rig.executive.limits().max_speed_scale;
    const auto inside = [&]() {
      Eigen::Vector3d p;
      for (int k = 0; k < 3; ++k) {
        const std::size_t j = static_cast<std::size_t>(k);
        p[k] = l.workspace_min[j] + uniform(0.05, 0.95) * (l.workspace_max[j] - l.workspace_min[j]);
      }
      return p;
    };
    const auto random_pose = [&]() {
      Pose pose;
      pose.position = inside();
      pose.orientation = chance(0.5)
                             ? random_rotation(random)
                             : (quaternion_exp(Eigen::Vector3d(
                                    uniform(-0.3, 0.3), uniform(-0.3, 0.3), uniform(-0.3, 0.3))) *
                                rig.pose().orientation)
                                   .normalized();
      return pose;
    };
    // A hostile pose: far outside, huge, non-finite, or a quaternion that is not a rotation.
    const auto hostile = [&](std::array<double, kMaxCommandDofs>& out) {
      put_pose(out, random_pose());
      switch (static_cast<int>(uniform(0.0, 6.0))) {
        case 0: out[0] = l.workspace_max[0] + 10.0; break;
        case 1: out[1] = 1e300; break;
        case 2: out[2] = kNan; break;
        case 3: out[3] = 2.0; break;  // |q| = sqrt(4 + ...)
        case 4:
          for (int j = 3; j < 7; ++j) out[static_cast<std::size_t>(j)] = 0.0;
          break;
        default: out[4] = kInf; break;
      }
    };
    std::size_t stopped_at = kNone;  // the setpoint of the first accepted STOP since the last START
    double stop_allowance = 0.0;     // its braking time plus one speed ramp [s]
    std::size_t silent_at = kNone;  // the setpoint at which the commander was first silent too long
    double silent_allowance = 0.0;
    std::size_t checked = 0;
    bool alive = true;  // the commander sends heartbeats
    std::size_t outcomes_seen = 0;
    // Everything since the last look: outcomes (accepted STOPs and STARTs), the watchdog.
    const auto look = [&]() {
      for (; outcomes_seen < rig.outcomes.size(); ++outcomes_seen) {
        const CommandOutcome& o = rig.outcomes[outcomes_seen];
        (o.rejection == Rejection::kNone ? tally.accepted : tally.refused) += 1;
        if (o.kind == CommandKind::kStop || o.kind == CommandKind::kPause) {
          EXPECT_EQ(o.rejection, Rejection::kNone) << "seed " << seed << ": a halt refused";
        }
        if (o.rejection != Rejection::kNone) continue;
        // Outcomes of one tick are its halts first, then its queued commands in order: the
        // setpoint of the tick that applied them is the last one.
        if (o.kind == CommandKind::kStop && stopped_at == kNone)
          stopped_at = rig.sink.setpoints.size() - 1;
        if (o.kind == CommandKind::kStart) stopped_at = kNone;
      }
    };
    // One tick with the bookkeeping the checks need (the braking time before it, the watchdog).
    const auto tick = [&](int late = 0) {
      const ExecutiveCounters before = rig.executive.counters();
      const double stop_time = before.stop_time;
      const std::size_t stops_before = stopped_at;
      rig.step(late);
      look();
      const std::uint8_t fault = rig.executive.counters().supervisor_fault;
      tally.overruns += fault != before.supervisor_fault &&
                        fault == static_cast<std::uint8_t>(SupervisorFault::kStopOverrun);
      if (stopped_at != kNone && stops_before == kNone) {
        stop_allowance = stop_time + ramp;
        tally.moving_stops += before.at_rest ? 0 : 1;
      }
      if (timeout > 0.0) {
        if (rig.heard > rig.now() - std::llround(timeout * 1e9)) {
          silent_at = kNone;
        } else if (silent_at == kNone) {
          silent_at = rig.sink.setpoints.size() - 1;
          silent_allowance = stop_time + ramp + 2.0 * kDt;  // the watchdog trips one tick later
          ++tally.watchdog;
        }
      }
    };
    const auto run = [&](double seconds) {
      for (long k = std::lround(seconds / kDt); k > 0; --k) {
        if (alive && rig.tick % 50 == 0) rig.hear();
        tick();
      }
    };
    const auto command = [&](const Command& c) {
      EXPECT_TRUE(rig.submit(c)) << "seed " << seed;
      tick();
    };
    for (int event = 0; event < 30 && rig.sink.setpoints.size() < 15000; ++event) {
      run(uniform(0.01, 0.3));
      const int pick = static_cast<int>(uniform(0.0, 17.0));
      switch (pick) {
        case 0:
        case 1: {  // START from the setpoint, with or without a goal
          Command c = start_of(chance(0.7) ? 0 : 1);
          if (chance(0.3)) {
            c.has_goal = true;
            put_pose(c.goal, random_pose());
          }
          command(c);
          break;
        }
        case 2: {  // START with an explicit start pose: here (either sign), a little off, or
                   // hostile
          Command c = start_of(chance(0.7) ? 0 : 1);
          c.has_start = true;
          Pose from = rig.pose();
          if (chance(0.3)) from.orientation.coeffs() *= -1.0;
          if (chance(0.2)) from.position.x() += 0.01;
          put_pose(c.start_position, from);
          if (chance(0.1)) hostile(c.start_position);
          command(c);
          break;
        }
        case 3: command(goal_of(random_pose())); break;  // a goal change, orientation too
        case 4: {  // a hostile goal (the intake refuses most of these; the tick must too)
          Command c = goal_of(random_pose());
          hostile(c.goal);
          command(c);
          break;
        }
        case 5: command(make_command(CommandKind::kSpeed, 0, uniform(0.0, top))); break;
        case 6: {  // a speed out of range
          const double values[] = {-1.0, kNan, kInf, 1.5 * top, 1e9, 0.0};
          command(
              make_command(CommandKind::kSpeed, 0, values[static_cast<int>(uniform(0.0, 6.0))]));
          break;
        }
        case 7: command(make_command(CommandKind::kPause, 0)); break;
        case 8: command(make_command(CommandKind::kResume, 0)); break;
        case 9:
        case 10: command(make_command(CommandKind::kStop, 0)); break;
        case 11: {  // seeks, in range or not
          const double phases[] = {uniform(0.05, 1.0), uniform(0.05, 1.0), 0.0, -0.5, 1.5, kNan};
          const double length = rig.executive.primitive(0).length();
          const double lengths[] = {uniform(0.0, length), -1.0, 2.0 * length + 1.0, kInf};
          if (chance(0.6)) {
            command(make_command(CommandKind::kSeekPhase, 0,
                                 phases[static_cast<int>(uniform(0.0, 6.0))]));
          } else {
            command(make_command(CommandKind::kSeekArcLength, 0,
                                 lengths[static_cast<int>(uniform(0.0, 4.0))]));
          }
          break;
        }
        case 12:
          alive = !alive;
          rig.hear();
          break;    // a heartbeat; the commander falls silent or wakes
        case 13: {  // a flood beyond the queue's capacity within one tick, a STOP inside it or not
          const bool with_stop = chance(0.4);
          int refused = 0;
          for (int k = 0; k < 100; ++k) {
            Command c;
            switch (static_cast<int>(uniform(0.0, 5.0))) {
              case 0: c = make_command(CommandKind::kSpeed, 0, uniform(0.0, top)); break;
              case 1: c = goal_of(random_pose()); break;
              case 2: c = make_command(CommandKind::kSeekPhase, 0, uniform(0.05, 1.0)); break;
              case 3: c = make_command(CommandKind::kResume, 0); break;
              default: c = start_of(0); break;
            }
            refused += rig.submit(c) ? 0 : 1;
            if (with_stop && k == 50) {
              EXPECT_TRUE(rig.submit(make_command(CommandKind::kStop, 0))) << "seed " << seed;
            }
          }
          EXPECT_GE(refused, 100 - static_cast<int>(CommandInbox::capacity())) << "seed " << seed;
          tally.floods_refused += refused;
          tick();
          break;
        }
        case 14: {  // a late wake-up, within max_catch_up_ticks or beyond
          tick(static_cast<int>(uniform(1.0, 120.0)));
          ++tally.late;
          break;
        }
        case 15: {  // a brake request (a shutdown whose stop took too long)
          const ExecutiveCounters before = rig.executive.counters();
          rig.executive.request_brake();
          tick();
          if (!before.at_rest) {
            EXPECT_NE(rig.executive.counters().supervisor_fault, 0)
                << "seed " << seed << ": the brake request was ignored";
            if (stopped_at == kNone) {
              stopped_at = rig.sink.setpoints.size() - 1;
              stop_allowance = before.brake_time + before.stop_time + ramp;
            }
            ++tally.brakes;
          }
          break;
        }
        default: {  // several commands at once, queued within one tick
          for (int k = static_cast<int>(uniform(2.0, 6.0)); k > 0; --k) {
            const double x = uniform(0.0, 4.0);
            rig.submit(x < 1.0   ? make_command(CommandKind::kPause, 0)
                       : x < 2.0 ? make_command(CommandKind::kResume, 0)
                       : x < 3.0 ? goal_of(random_pose())
                                 : start_of(0));
          }
          tick();
          break;
        }
      }
      const std::string found = rig.violations(checked);
      ASSERT_EQ(found, "") << "seed " << seed << " event " << event
                           << rig.describe(first_bad(found) - 4, first_bad(found) + 3)
                           << "\nlast outcomes:" << recent_outcomes(rig.outcomes);
      checked = rig.sink.setpoints.size();
      if (stopped_at != kNone) {
        ASSERT_EQ(after_stop(rig.trace(), stopped_at, rig.after(stopped_at, stop_allowance)), "")
            << "seed " << seed << " event " << event << ", braking time allowed " << stop_allowance
            << " s" << rig.describe(stopped_at > 0 ? stopped_at - 1 : 0, stopped_at + 3)
            << "\nlast outcomes:" << recent_outcomes(rig.outcomes);
      }
      if (silent_at != kNone) {
        for (std::size_t i = rig.after(silent_at, silent_allowance); i < rig.sink.setpoints.size();
             ++i) {
          const MotionState s = rig.sink.setpoints[i].state;
          ASSERT_TRUE(s != MotionState::kRunning && s != MotionState::kSettling)
              << "seed " << seed << ": " << to_string(s) << " at setpoint " << i
              << ", the commander silent since setpoint " << silent_at << " (timeout " << timeout
              << " s, pause allowed " << silent_allowance << " s)";
        }
      }
    }
    if (stopped_at != kNone) {
      for (long k = std::lround((stop_allowance + 0.1) / kDt); k > 0; --k) tick();
    }
    if (stopped_at != kNone) {  // (a START still queued from a flood may have come after it)
      ASSERT_EQ(after_stop(rig.trace(), stopped_at, rig.after(stopped_at, stop_allowance)), "")
          << "seed " << seed;
      ASSERT_LT(rig.after(stopped_at, stop_allowance), rig.sink.setpoints.size())
          << "seed " << seed;
      ++tally.stops;
    }
    ASSERT_EQ(rig.violations(checked), "") << "seed " << seed;
    tally.faults += static_cast<int>(rig.executive.counters().supervisor_faults);
    tally.ticks += rig.tick;
  }
  std::printf(
      "%u sequences, %ld ticks; %d STOPs while moving, %d of them braked for an overrun; %d ended "
      "in a stop, each at rest in time; %d brake requests while "
      "moving, %d commander silences, %d late wake-ups, %d flood commands refused for capacity, "
      "%d supervisor faults; %d commands accepted, %d refused\n",
      seeds, tally.ticks, tally.moving_stops, tally.overruns, tally.stops, tally.brakes,
      tally.watchdog, tally.late, tally.floods_refused, tally.faults, tally.accepted,
      tally.refused);
  EXPECT_GE(tally.stops, static_cast<int>(seeds) / 10);
}

}  // namespace
}  // namespace aldmp::test
