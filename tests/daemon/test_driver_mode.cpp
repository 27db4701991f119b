// aldmpd beside Drake's LCM robot drivers (issue 23; docs/daemon.md, "With a KUKA iiwa /
// Franka Panda driver"): the driver's clock (one tick per status), its start-up rules, the
// configuration of a driver, and the real aldmpd against aldmp_sim_robot --driver iiwa|panda,
// a stand-in that keeps the rules of drake-iiwa-driver and drake-franka-driver (it exits with
// status 3 when a command breaks one), over udpm in this binary's private network namespace.
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/executive/daemon_config.hpp"
#include "aldmp/executive/driver_clock.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/realtime.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"
#include "drake/lcmt_iiwa_command.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "drake/lcmt_panda_command.hpp"
#include "drake/lcmt_panda_status.hpp"

namespace aldmp::test {
namespace {

// ---------------------------------------------------------------------------------------------
// The driver's clock in process.

// A robot state as a driver's status gives it, arriving at `ms`.
RobotState driver_state(const Eigen::Vector2d& measured, const Eigen::Vector2d& commanded,
                        std::int64_t ms) {
  RobotState state;
  state.received_ns = ms * 1'000'000;
  state.has_commanded = true;
  for (int j = 0; j < 2; ++j) {
    state.position[static_cast<std::size_t>(j)] = measured[j];
    state.commanded[static_cast<std::size_t>(j)] = commanded[j];
  }
  return state;
}

// Each wake-up on the driver's clock is one period of the motion per status, whatever the
// daemon's own clock says; statuses that came together are one wake-up, its setpoint published.
TEST(DriverClock, OneTickPerStatusWhateverTheWallClock) {
  RecordingSink sink(2, 100);
  ExecutiveOptions options;
  options.rate = 200.0;
  Executive executive({fitted("curve2d.csv")}, options, sink);
  executive.begin(0, 0);
  executive.tick_cycles(10'000'000'000, 1);  // 10 s of wall clock: still one period
  ASSERT_EQ(sink.size(), 1u);
  EXPECT_EQ(sink.info(0).tick, 1);
  executive.tick_cycles(10'000'000'001, 3);
  ASSERT_EQ(sink.size(), 2u);
  EXPECT_EQ(sink.info(1).tick, 4);
  EXPECT_EQ(executive.counters().skipped_ticks, 2) << "two statuses without their own command";
  executive.tick_cycles(0, 1);  // a clock that went back changes nothing either
  EXPECT_EQ(sink.info(2).tick, 5);
}

TEST(DriverClock, AWaitEndsAtTheFirstStatusAndCountsThoseThatCameTogether) {
  DriverClock clock;
  MonotonicClock monotonic;
  for (int k = 0; k < 3; ++k) clock.post(monotonic.now());
  EXPECT_EQ(clock.wait_until(monotonic.now() + 1'000'000'000), 3);
  std::int64_t start = monotonic.now();
  EXPECT_EQ(clock.wait_until(start + 20'000'000), 0) << "no status: the deadline";
  EXPECT_GE(monotonic.now(), start + 20'000'000);
  std::atomic<std::int64_t> posted{0};
  std::thread poster([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    posted = monotonic.now();
    clock.post(posted);
  });
  start = monotonic.now();
  EXPECT_EQ(clock.wait_until(start + 5'000'000'000), 1);
  EXPECT_GE(monotonic.now(), posted.load()) << "woken by the status, not before it";
  EXPECT_EQ(clock.last_arrival(), posted.load());
  poster.join();
}

TEST(DriverClock, MeasuresTheStatusPeriodOverItsWindow) {
  DriverClock clock;
  std::int64_t t = 1'000'000'000;
  for (int k = 0; k < DriverClock::kWindow; ++k) clock.post(t += 1'000'000);
  EXPECT_EQ(clock.measured_period(), 0) << "not before a whole window";
  clock.post(t += 1'000'000);
  EXPECT_EQ(clock.measured_period(), 1'000'000);
  // A burst the transport delivered late (10 statuses 1 us apart after a 10 ms gap) is still
  // about the period over the window.
  t += 10'000'000;
  for (int k = 0; k < 10; ++k) clock.post(t += 1'000);
  EXPECT_NEAR(static_cast<double>(clock.measured_period()), 1'000'000.0, 20'000.0);
}

// A driver faster than the configured rate (a 1 kHz FRI with rate: 200): each status one tick
// would run the motion 5 times faster than its limits. The motion never runs ahead of the wall
// clock, a running one stops along the path, a start is refused and the status says why.
TEST(DriverClock, ADriverFasterThanTheRateNeverRunsTheMotionAheadOfTheWallClock) {
  RecordingSink sink(2, 20000);
  ExecutiveOptions options;
  options.rate = 200.0;
  options.robot.enabled = true;
  options.robot.state_timeout = 0.1;
  Executive executive({fitted("curve2d.csv")}, options, sink);
  DriverClock driver;
  MonotonicClock clock;
  std::atomic<bool> stop{false};
  std::atomic<bool> fast{false};
  executive.begin(clock.now(), 0);
  std::thread tick([&] { executive.run_on_driver(clock, driver, stop); });
  std::thread poster([&] {  // the driver: at 200 Hz, then at 1 kHz
    const Eigen::Vector2d at = fitted("curve2d.csv").data().start;
    for (std::int64_t next = clock.now(); !stop.load();) {
      next += fast.load() ? 1'000'000 : 5'000'000;
      clock.sleep_until(next);
      const std::int64_t now = clock.now();
      RobotState state = driver_state(at, at, 0);
      state.received_ns = now;
      executive.submit_robot_state(state);
      driver.post(now);
    }
  });
  const auto outcome_of = [&](std::int64_t sequence) {
    for (int k = 0; k < 400; ++k) {
      CommandOutcome o;
      while (executive.outcomes().try_pop(o)) {
        if (o.sequence == sequence) return o.rejection;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return Rejection::kUnknownAction;
  };
  std::this_thread::sleep_for(std::chrono::milliseconds(700));  // past the window of 64
  Command start = make_start(1, 0);
  start.sender = 1;
  ASSERT_TRUE(executive.submit(start));
  EXPECT_EQ(outcome_of(1), Rejection::kNone) << "at the configured rate";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const std::int64_t ticks_before = executive.counters().last_tick;
  const std::int64_t from = clock.now();
  fast = true;
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  const double seconds = 1e-9 * static_cast<double>(clock.now() - from);
  const std::int64_t ticks = executive.counters().last_tick - ticks_before;
  EXPECT_LE(static_cast<double>(ticks), seconds * 200.0 * 1.11 + 2.0)
      << "periods of motion in " << seconds << " s of a 1 kHz driver";
  EXPECT_GE(static_cast<double>(ticks), seconds * 200.0 * 0.8);
  EXPECT_EQ(executive.robot_report().reason, HoldReason::kDriverPeriod);
  EXPECT_NE(executive.counters().state, MotionState::kRunning) << "stopped along the path";
  Command again = make_start(2, 0);
  again.sender = 1;
  ASSERT_TRUE(executive.submit(again));
  EXPECT_EQ(outcome_of(2), Rejection::kDriverPeriod);
  stop = true;
  poster.join();
  tick.join();
}

// drake-iiwa-driver aborts on a command within 0.25 s of its first status; the first command
// is its commanded position (FRI's filter lies between it and the measured one).
TEST(DriverStartGuard, NothingBeforeTheGuardThenAHoldAtTheCommandedPosition) {
  RecordingSink sink(2, 2000);
  ExecutiveOptions options;
  options.robot.enabled = true;
  options.robot.state_timeout = 0.05;
  options.robot.start_guard = 0.3;
  Executive executive({fitted("curve2d.csv")}, options, sink);
  executive.begin(0, 0);
  // Found by the demo: before the first tick (on a driver's clock, its first status) the status
  // said idle, and a START sent on it was refused as waiting.
  EXPECT_TRUE(executive.robot_report().waiting) << "waiting from begin() on, not idle";
  const Eigen::Vector2d commanded = fitted("curve2d.csv").data().start;
  const Eigen::Vector2d measured = commanded + Eigen::Vector2d(0.004, -0.003);
  std::int64_t first_setpoint_ms = -1;
  for (std::int64_t ms = 1; ms <= 600; ++ms) {
    if (ms >= 100) executive.submit_robot_state(driver_state(measured, commanded, ms));
    executive.tick(ms * 1'000'000);
    if (first_setpoint_ms < 0 && sink.size() > 0) first_setpoint_ms = ms;
  }
  ASSERT_GT(sink.size(), 0u);
  EXPECT_GE(first_setpoint_ms, 100 + 300) << "not within the guard after the first status";
  EXPECT_LE(first_setpoint_ms, 100 + 300 + 2);
  EXPECT_EQ(sink.position(0), commanded) << "exactly the commanded position, not the measured";
  EXPECT_EQ(sink.velocity(0), Eigen::Vector2d::Zero());
}

// A robot that follows exactly and reports `torque(t)` on every joint as the driver's external
// torque estimate; returns the seconds from the start to the motion's end (or -1) and the
// longest stretch [s] at rest while running.
struct PushRun {
  double finished = -1.0;
  double longest_rest = 0.0;
  bool said_torque = false;
};
PushRun run_with_push(double torque_halt_at, const std::function<double(double)>& torque) {
  RecordingSink sink(2, 20000);
  ExecutiveOptions options;
  options.robot.enabled = true;
  options.robot.state_timeout = 0.05;
  options.robot.torque_slow_from = 5.0;
  options.robot.torque_halt_at = torque_halt_at;
  Executive executive({fitted("curve2d.csv")}, options, sink);
  executive.begin(0, 0);
  Eigen::Vector2d at = fitted("curve2d.csv").data().start;
  PushRun out;
  std::int64_t started = -1;
  std::int64_t rest = 0;
  for (std::int64_t ms = 1; ms <= 12000 && out.finished < 0.0; ++ms) {
    const double t = started < 0 ? 0.0 : 1e-3 * static_cast<double>(ms - started);
    RobotState state = driver_state(at, at, ms);
    state.has_torque = true;
    state.external_torque.fill(torque(t));
    executive.submit_robot_state(state);
    executive.tick(ms * 1'000'000);
    if (sink.size() == 0) continue;
    at = sink.position(sink.size() - 1);
    if (started < 0 && ms > 50) {
      Command start = make_start(1, 0);
      start.sender = 1;
      executive.note_command(ms * 1'000'000);
      EXPECT_TRUE(executive.submit(start));
      started = ms;
    }
    const MotionState state_now = sink.state(sink.size() - 1);
    rest = state_now == MotionState::kRunning && sink.velocity(sink.size() - 1).norm() == 0.0
               ? rest + 1
               : 0;
    out.longest_rest = std::max(out.longest_rest, 1e-3 * static_cast<double>(rest));
    out.said_torque =
        out.said_torque || executive.robot_report().reason == HoldReason::kExternalTorque;
    if (state_now == MotionState::kFinished) out.finished = t;
  }
  return out;
}

// robot.torque: a push on the arm (the driver's joint_torque_external) slows the motion, a firm
// one holds it on its path until it is let go; off (the default), the torque changes nothing.
TEST(DriverTorque, APushSlowsTheMotionAndAFirmOneHoldsItUntilLetGo) {
  const auto push = [](double t) { return t >= 0.3 && t < 1.3 ? 20.0 : 0.2; };
  const PushRun off = run_with_push(0.0, push);
  const PushRun on = run_with_push(15.0, push);
  const PushRun none = run_with_push(15.0, [](double) { return 0.2; });  // sensor noise only
  ASSERT_GT(off.finished, 0.0);
  ASSERT_GT(on.finished, 0.0) << "let go, the motion goes on to its end";
  EXPECT_NEAR(off.finished, none.finished, 1e-9) << "off: the torque changes nothing";
  EXPECT_LT(off.longest_rest, 0.01) << "(the first ticks of a start from rest)";
  EXPECT_GT(on.longest_rest, 0.5) << "held while pushed (1 s, less the ramps)";
  EXPECT_GT(on.finished, off.finished + 0.7);
  EXPECT_TRUE(on.said_torque) << "the status says why";
  EXPECT_FALSE(none.said_torque);
}

// ---------------------------------------------------------------------------------------------
// The configuration of a driver.

DaemonConfig applied(const std::string& yaml) {
  DaemonConfig config = daemon_config_from_yaml(yaml, "driver.yaml", "");
  apply_driver(config);
  return config;
}

TEST(DriverConfig, EachDriverBringsItsRateGuardAndChannels) {
  const DaemonConfig iiwa = applied("driver: iiwa\n");
  EXPECT_TRUE(iiwa.executive.robot.enabled);
  EXPECT_EQ(iiwa.executive.rate, kIiwaRate);
  EXPECT_EQ(iiwa.executive.robot.start_guard, kIiwaStartGuard);
  EXPECT_EQ(iiwa.channels.driver_status, "IIWA_STATUS");
  EXPECT_EQ(iiwa.channels.driver_command, "IIWA_COMMAND");
  EXPECT_FALSE(iiwa.driver.own_clock);
  const DaemonConfig panda = applied("driver: panda\n");
  EXPECT_EQ(panda.executive.rate, kPandaRate);
  EXPECT_EQ(panda.executive.robot.start_guard, 0.0);
  EXPECT_EQ(panda.channels.driver_status, "PANDA_STATUS");
  EXPECT_EQ(panda.channels.driver_command, "PANDA_COMMAND");
  // What is configured stays, and the prefix goes in front of the driver's channels too.
  const DaemonConfig mine = applied(
      "driver: iiwa\nrate: 500\ndriver_clock: own\nrobot: {start_guard: 0.5}\n"
      "channels: {driver_status: ARM_STATUS, driver_command: ARM_COMMAND}\n");
  EXPECT_EQ(mine.executive.rate, 500.0);
  EXPECT_TRUE(mine.driver.own_clock);
  EXPECT_EQ(mine.executive.robot.start_guard, 0.5);
  const Channels prefixed = with_prefix(mine.channels, "LEFT_");
  EXPECT_EQ(prefixed.driver_status, "LEFT_ARM_STATUS");
  EXPECT_EQ(prefixed.driver_command, "LEFT_ARM_COMMAND");
  EXPECT_EQ(applied("rate: 300\n").channels.driver_status, "") << "aldmp's own driver";
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(DriverConfig, ErrorsNameTheKeyAndTheValue) {
  EXPECT_NE(error_of([] { applied("driver: kuka\n"); }).find("driver.yaml:1: driver"),
            std::string::npos);
  EXPECT_NE(error_of([] { applied("driver: kuka\n"); }).find("kuka"), std::string::npos);
  const std::string off = error_of([] { applied("driver: iiwa\nrobot:\n  state: false\n"); });
  EXPECT_NE(off.find("driver.yaml:3: robot.state: false, but driver iiwa"), std::string::npos)
      << off;
  EXPECT_NE(error_of([] { applied("driver_clock: fast\n"); }).find("fast"), std::string::npos);
  EXPECT_NE(error_of([] { applied("robot: {start_guard: 11}\n"); }).find("start_guard"),
            std::string::npos);
  const std::string torque =
      error_of([] { applied("robot: {torque: {slow_from: 20, halt_at: 10}}\n"); });
  EXPECT_NE(torque.find("robot.torque.halt_at: must be above torque.slow_from, got 10"),
            std::string::npos)
      << torque;
  EXPECT_EQ(
      applied("robot: {torque: {slow_from: 5, halt_at: 15}}\n").executive.robot.torque_halt_at,
      15.0);
  const DaemonConfig panda = applied("driver: panda\n");
  const std::string two = error_of([&] { check_driver_dofs(panda, false, 2); });
  EXPECT_NE(two.find("driver.yaml:1: driver panda: the Panda has 7 joints, the primitives have 2"),
            std::string::npos)
      << two;
  EXPECT_EQ(error_of([&] { check_driver_dofs(panda, false, 7); }), "");
  EXPECT_NE(error_of([&] {
              check_driver_dofs(applied("driver: iiwa\n"), true, 7);
            }).find("pose primitives are not supported"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// The real aldmpd beside the driver stand-in.

std::string joined(const Eigen::VectorXd& v) {
  std::ostringstream out;
  out.precision(17);
  for (Eigen::Index j = 0; j < v.size(); ++j) out << (j ? "," : "") << v[j];
  return out.str();
}

// One aldmp_sim_robot --driver process; SIGTERM at the end (it prints its counts).
class DriverStandIn {
 public:
  DriverStandIn(const std::string& folder, const std::string& driver,
                const Eigen::VectorXd& initial, std::vector<std::string> extra = {})
      : log_(folder + "/driver.log") {
    std::vector<std::string> argv = {ALDMP_SIM_ROBOT, "--driver",  driver,         "--lcm-url",
                                     kUdpmUrl,        "--initial", joined(initial)};
    argv.insert(argv.end(), extra.begin(), extra.end());
    child_ = spawn(argv, log_);
  }
  ~DriverStandIn() {
    if (child_.pid > 0) {
      kill(child_.pid, SIGKILL);
      wait_for(child_, 5);
    }
  }
  DriverStandIn(const DriverStandIn&) = delete;
  DriverStandIn& operator=(const DriverStandIn&) = delete;
  // Still running: no rule of the driver was broken.
  bool alive() {
    int status = 0;
    return child_.pid > 0 && waitpid(child_.pid, &status, WNOHANG) == 0;
  }
  // SIGTERM; its last line ("N statuses published, N commands taken, N dropped").
  std::string finish() {
    kill(child_.pid, SIGTERM);
    wait_for(child_, 5);
    child_.pid = -1;
    return read_file(log_);
  }
  std::string log() const { return read_file(log_); }

 private:
  std::string log_;
  Child child_;
};

// What the test hears of a driver's traffic: statuses and commands with when they came.
struct DriverTraffic {
  std::vector<Clock::time_point> statuses;
  std::vector<Eigen::VectorXd> status_commanded, status_measured;
  std::vector<Clock::time_point> commands;
  std::vector<Eigen::VectorXd> command_positions;
  std::vector<std::int64_t> command_utimes, command_wall;  // utime, the wall clock on receipt
  std::vector<std::int8_t> control_modes;
};

void listen_iiwa(lcm::LCM& lcm, DriverTraffic& t) {
  lcm.subscribe<drake::lcmt_iiwa_status>(
      "IIWA_STATUS",
      [&t](const lcm::ReceiveBuffer*, const std::string&, const drake::lcmt_iiwa_status* m) {
        t.statuses.push_back(Clock::now());
        t.status_commanded.push_back(
            Eigen::Map<const Eigen::VectorXd>(m->joint_position_commanded.data(), m->num_joints));
        t.status_measured.push_back(
            Eigen::Map<const Eigen::VectorXd>(m->joint_position_measured.data(), m->num_joints));
      });
  lcm.subscribe<drake::lcmt_iiwa_command>(
      "IIWA_COMMAND",
      [&t](const lcm::ReceiveBuffer*, const std::string&, const drake::lcmt_iiwa_command* m) {
        t.commands.push_back(Clock::now());
        t.command_positions.push_back(
            Eigen::Map<const Eigen::VectorXd>(m->joint_position.data(), m->num_joints));
        t.command_utimes.push_back(m->utime);
        t.command_wall.push_back(epoch_microseconds());
      });
}

void listen_panda(lcm::LCM& lcm, DriverTraffic& t) {
  lcm.subscribe<drake::lcmt_panda_status>(
      "PANDA_STATUS",
      [&t](const lcm::ReceiveBuffer*, const std::string&, const drake::lcmt_panda_status* m) {
        t.statuses.push_back(Clock::now());
        t.status_measured.push_back(
            Eigen::Map<const Eigen::VectorXd>(m->joint_position.data(), m->num_joints));
      });
  lcm.subscribe<drake::lcmt_panda_command>(
      "PANDA_COMMAND",
      [&t](const lcm::ReceiveBuffer*, const std::string&, const drake::lcmt_panda_command* m) {
        t.commands.push_back(Clock::now());
        t.command_positions.push_back(
            Eigen::Map<const Eigen::VectorXd>(m->joint_position.data(), m->num_joint_position));
        t.command_utimes.push_back(m->utime);
        t.command_wall.push_back(epoch_microseconds());
        t.control_modes.push_back(m->control_mode_expected);
      });
}

// The median spacing [s] of `times` from index `from` on.
double median_spacing(const std::vector<Clock::time_point>& times, std::size_t from) {
  std::vector<double> gaps;
  for (std::size_t i = from + 1; i < times.size(); ++i)
    gaps.push_back(std::chrono::duration<double>(times[i] - times[i - 1]).count());
  if (gaps.empty()) return 0.0;
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<long>(gaps.size() / 2), gaps.end());
  return gaps[gaps.size() / 2];
}

// Commands that came while statuses [first, last) came; each status answered at most once.
std::size_t commands_between(const DriverTraffic& t, Clock::time_point from, Clock::time_point to) {
  return static_cast<std::size_t>(std::count_if(t.commands.begin(), t.commands.end(),
                                                [&](auto c) { return c >= from && c < to; }));
}

// A stale state is one older than 0.2 s here (a loaded 2-core VM stalls processes for tens of
// ms); everything else is the driver's defaults.
const std::string kDriverConfig =
    "status_rate: 20\nmax_catch_up_ticks: 1000\nrobot:\n  state_timeout: 0.2\n";

TEST(DriverProcess, IiwaOneCommandPerStatusAfterItsStartRulesToTheGoal) {
  REQUIRE_NETWORK();
  DaemonRun run("driver-iiwa", kDriverConfig, {}, {"--driver", "iiwa"}, kUdpmUrl, "", "arm7.csv");
  DriverTraffic traffic;
  listen_iiwa(run.lcm(), traffic);
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  run.pump(0.5);
  EXPECT_TRUE(traffic.commands.empty()) << "no command before the driver's first status";
  EXPECT_EQ(run.last_status.state_text, "waiting for the robot");

  const Primitive& arm = fitted("arm7.csv");
  Eigen::VectorXd offset = Eigen::VectorXd::Constant(7, 0.004);  // measured != commanded
  DriverStandIn driver(run.folder(), "iiwa", arm.data().start,
                       {"--measured-offset", joined(offset), "--sync-samples", "100"});
  ASSERT_TRUE(run.pump_until([&] { return traffic.commands.size() > 50; }, 10.0))
      << run.log() << driver.log();
  ASSERT_FALSE(traffic.statuses.empty());
  const double guard =
      std::chrono::duration<double>(traffic.commands.front() - traffic.statuses.front()).count();
  EXPECT_GE(guard, 0.25) << "drake-iiwa-driver aborts on a command within 0.25 s";
  EXPECT_EQ(traffic.command_positions.front(), traffic.status_commanded.front())
      << "the first command is the driver's commanded position";
  EXPECT_NE(traffic.command_positions.front(), traffic.status_measured.front());
  EXPECT_GT(traffic.command_utimes.front(), 0) << "never -1 (no command)";

  const auto ack = run.ack(run.send_start("arm7"));
  ASSERT_TRUE(ack && ack->accepted) << (ack ? ack->reason : "no ack") << run.log();
  const std::size_t statuses_at_start = traffic.statuses.size();
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.back().sample.state == 4; }, 20.0))
      << run.last_status.reason << run.log();
  const Clock::time_point from = traffic.statuses[statuses_at_start];
  const Clock::time_point to = traffic.statuses.back();
  const std::size_t statuses = traffic.statuses.size() - 1 - statuses_at_start;
  const std::size_t commands = commands_between(traffic, from, to);
  EXPECT_LE(commands, statuses + 1) << "at most one command per status";
  EXPECT_GE(static_cast<double>(commands), 0.9 * static_cast<double>(statuses))
      << "a command for (nearly) every status: " << commands << " for " << statuses;
  EXPECT_NEAR(median_spacing(traffic.commands, traffic.commands.size() / 2), 0.005, 0.001)
      << "at the driver's 5 ms";
  EXPECT_EQ(run.last_status.rate, kIiwaRate);
  EXPECT_LT((traffic.command_positions.back() - arm.data().goal).norm(), 1e-4);
  EXPECT_LT(run.last_status.tracking_error, 0.02) << "the arm followed";
  EXPECT_EQ(check_bounded(run.samples(), run.last_status, 1.0 / kIiwaRate), "");
  EXPECT_TRUE(driver.alive()) << "no rule of the driver broken: " << driver.log();
}

TEST(DriverProcess, ASilentIiwaStopsTheMotion) {
  REQUIRE_NETWORK();
  DaemonRun run("driver-silent", kDriverConfig, {}, {"--driver", "iiwa"}, kUdpmUrl, "", "arm7.csv");
  DriverTraffic traffic;
  listen_iiwa(run.lcm(), traffic);
  const Primitive& arm = fitted("arm7.csv");
  DriverStandIn driver(run.folder(), "iiwa", arm.data().start, {"--silent-after", "2.0"});
  ASSERT_TRUE(run.pump_until([&] { return traffic.commands.size() > 50; }, 10.0)) << run.log();
  const auto ack = run.ack(run.send_start("arm7"));
  ASSERT_TRUE(ack && ack->accepted) << (ack ? ack->reason : "no ack");
  ASSERT_TRUE(run.pump_until(
      [&] { return run.last_status.reason.find("stale") != std::string::npos; }, 5.0))
      << run.last_status.reason << run.log();
  run.pump(1.0);
  EXPECT_NE(run.last_status.state_text, "running");
  EXPECT_NE(run.last_status.state_text, "finished") << "stopped, not run to its end";
  ASSERT_FALSE(run.setpoints.empty());
  EXPECT_EQ(run.setpoints.back().sample.velocity.norm(), 0.0) << "at rest";
  EXPECT_EQ(check_bounded(run.samples(), run.last_status, 1.0 / kIiwaRate), "");
}

TEST(DriverProcess, PandaCommandsInPositionModeOnTheWallClockToTheGoal) {
  REQUIRE_NETWORK();
  DaemonRun run("driver-panda", kDriverConfig, {}, {"--driver", "panda"}, kUdpmUrl, "", "arm7.csv");
  DriverTraffic traffic;
  listen_panda(run.lcm(), traffic);
  const Primitive& arm = fitted("arm7.csv");
  DriverStandIn driver(run.folder(), "panda", arm.data().start);
  ASSERT_TRUE(run.pump_until([&] { return traffic.commands.size() > 100; }, 10.0))
      << run.log() << driver.log();
  EXPECT_EQ(traffic.command_positions.front(), traffic.status_measured.front())
      << "the first command is the measured position";
  const auto ack = run.ack(run.send_start("arm7"));
  ASSERT_TRUE(ack && ack->accepted) << (ack ? ack->reason : "no ack");
  const std::size_t statuses_at_start = traffic.statuses.size();
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.back().sample.state == 4; }, 20.0))
      << run.last_status.reason << run.log();
  // On the wall clock (drake-franka-driver drops commands more than 0.1 s from it).
  std::int64_t worst = 0;
  for (std::size_t i = 0; i < traffic.command_utimes.size(); ++i)
    worst = std::max(worst, std::abs(traffic.command_wall[i] - traffic.command_utimes[i]));
  EXPECT_LT(worst, 50'000) << "us between a command's utime and the wall clock on receipt";
  for (const std::int8_t mode : traffic.control_modes) ASSERT_EQ(mode, 1) << "position mode";
  const std::size_t statuses = traffic.statuses.size() - 1 - statuses_at_start;
  const std::size_t commands =
      commands_between(traffic, traffic.statuses[statuses_at_start], traffic.statuses.back());
  EXPECT_LE(commands, statuses + 1);
  EXPECT_GE(static_cast<double>(commands), 0.9 * static_cast<double>(statuses));
  EXPECT_EQ(run.last_status.rate, kPandaRate);
  EXPECT_LT((traffic.command_positions.back() - arm.data().goal).norm(), 1e-4);
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
  const std::string counts = driver.finish();
  EXPECT_NE(counts.find(" 0 dropped"), std::string::npos) << counts;
  EXPECT_EQ(counts.find("unexpected"), std::string::npos) << counts;
}

// FRI runs at 1 ms too: an iiwa driver at 1 kHz beside aldmpd at the iiwa's default 200 Hz
// would run each 5 ms period of the motion in 1 ms. A start is refused and says why.
TEST(DriverProcess, AnIiwaFasterThanTheRateIsRefused) {
  REQUIRE_NETWORK();
  DaemonRun run("driver-fast", kDriverConfig, {}, {"--driver", "iiwa"}, kUdpmUrl, "", "arm7.csv");
  DriverTraffic traffic;
  listen_iiwa(run.lcm(), traffic);
  DriverStandIn driver(run.folder(), "iiwa", fitted("arm7.csv").data().start, {"--rate", "1000"});
  ASSERT_TRUE(run.pump_until([&] { return traffic.commands.size() > 50; }, 10.0)) << run.log();
  run.pump(0.3);  // a whole window of statuses measured
  const auto ack = run.ack(run.send_start("arm7"));
  ASSERT_TRUE(ack);
  EXPECT_FALSE(ack->accepted);
  EXPECT_NE(ack->reason.find("the driver's status period"), std::string::npos) << ack->reason;
  // Commands at aldmpd's rate at most, whatever the driver's.
  const double seconds =
      std::chrono::duration<double>(traffic.commands.back() - traffic.commands.front()).count();
  EXPECT_LE(static_cast<double>(traffic.commands.size() - 1), seconds * kIiwaRate * 1.12 + 2.0);
}

// A daemon with the wrong driver for its primitives refuses to start and says why.
TEST(DriverProcess, APandaForTwoDegreesOfFreedomIsRefusedAtStart) {
  const std::string folder = temporary_folder("driver-refused");
  save_primitive(fitted("curve2d.csv"), folder + "/curve2d.yaml");
  Child child =
      spawn({ALDMPD, "--driver", "panda", "--primitive", folder + "/curve2d.yaml", "--check"},
            folder + "/aldmpd.log");
  EXPECT_EQ(wait_for(child, 20), 1);
  EXPECT_NE(read_file(folder + "/aldmpd.log")
                .find("driver panda: the Panda has 7 joints, the primitives have 2"),
            std::string::npos)
      << read_file(folder + "/aldmpd.log");
}

}  // namespace
}  // namespace aldmp::test
