// Issue 21's end-to-end proof: random command sequences crossed with random faults against the
// real aldmpd process over real LCM (udpm inside the test binary's private network namespace,
// main.cpp), in joint mode (the shipped examples/primitives/curve2d.yaml, the robot loop on, this
// test the robot) and in pose mode (pose primitives fitted from examples/poses/reach.csv and
// turn180.csv, no robot loop). Every setpoint the daemon publishes is received and checked
// (safety_checks.hpp, stream_violation), and after every acknowledged STOP, after a commander
// silence and after the final SIGTERM what docs/daemon.md, "What aldmpd guarantees", promises.
//
// Seeds: 1 .. ALDMP_DAEMON_SAFETY_SEEDS (default 4 per mode, about 8 s each; 2 under ASan),
// else ALDMP_SAFETY_SEEDS, or the one ALDMP_SAFETY_SEED a failure names.
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_pose_setpoint.hpp"
#include "aldmp/lcmt_pose_target.hpp"
#include "aldmp/lcmt_robot_state.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/lcmt_status.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/quaternion.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "safety_checks.hpp"

namespace aldmp::test {
namespace {

constexpr double kDt = 1e-3;        // rate 1000 (the default; the configurations below keep it)
constexpr double kSpeedRamp = 0.2;  // stepper.speed_ramp_time (the default)
constexpr std::int64_t kStopSlack =
    3;  // ticks beyond a STOP's deadline: rounding of the seconds to ticks
// The test's own lag, in time stamps: between a command's send and the daemon's reading of it
// (loopback udpm; the daemon's LCM thread), between the kill() and the daemon's signal handler.
constexpr double kTransportSlack = 0.05;  // [s]
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr std::int64_t kMain = 2101, kSecond = 2102;  // the test's two senders

std::int64_t epoch_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// ---------------------------------------------------------------------------------------------
// What one run recorded and what it is checked against (independent of LCM, so that a synthetic
// recording checks the checker: DaemonRandom.TheCheckerCatchesBadTraces).

struct Recording {
  StreamLimits limits;
  std::vector<StreamPoint> points;  // every setpoint received, in order
  struct Stop {
    std::int64_t tick = 0;      // an accepted STOP, applied after this tick's setpoint
    std::int64_t deadline = 0;  // at rest by this tick: the status's stop_time + one speed ramp
    double stop_time = 0.0;
  };
  std::vector<Stop> stops;
  std::vector<std::int64_t> starts;  // ticks after which accepted STARTs were applied
  // robot.commander_timeout (0: not watched): no RUNNING or SETTLING setpoint stamped more than
  // timeout + allowance after the last message the test's senders sent (an upper bound of what
  // the daemon heard: it hears no message before it is sent).
  double commander_timeout = 0.0;
  double watchdog_allowance = 0.0;  // [s] the longest stop_time reported + one ramp + transport
  std::vector<std::int64_t> heard;  // epoch us, increasing
  // The shutdown: SIGTERM at `signal_utime`; at rest (and staying so) by `shutdown_deadline`.
  bool signalled = false;
  std::int64_t signal_utime = 0;
  std::int64_t shutdown_deadline = 0;
  std::optional<int> exit_code;
  bool final_status = false;
  std::vector<std::string> refused_halts;        // STOP or PAUSE refused: never allowed
  std::vector<std::string> duplicates_accepted;  // a sequence used again and accepted
};

struct Summary {
  long setpoints = 0;
  int stops = 0;
  double velocity = 0.0, acceleration = 0.0;  // largest |v|/v_max, |a|/a_max
  long running_checked = 0;  // RUNNING/SETTLING setpoints checked by the watchdog rule
  int approach_stops = 0;    // of the stops, those in an approach move
};

// Index of the first point with tick > `tick` (size if none).
std::size_t after_tick(const std::vector<StreamPoint>& points, std::int64_t tick) {
  return static_cast<std::size_t>(
      std::upper_bound(points.begin(), points.end(), tick,
                       [](std::int64_t t, const StreamPoint& p) { return t < p.tick; }) -
      points.begin());
}

// Empty if every invariant holds, else the first violation.
std::string check(const Recording& r, Summary& summary) {
  const std::vector<StreamPoint>& points = r.points;
  summary.setpoints += static_cast<long>(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string found =
        stream_violation(r.limits, i > 0 ? &points[i - 1] : nullptr, points[i]);
    if (!found.empty()) return "setpoint " + std::to_string(i) + ": " + found;
    double v = 0.0, a = 0.0;
    stream_ratios(r.limits, points[i], v, a);
    summary.velocity = std::max(summary.velocity, v);
    summary.acceleration = std::max(summary.acceleration, a);
  }
  if (!r.refused_halts.empty()) return "a halt refused: " + r.refused_halts.front();
  if (!r.duplicates_accepted.empty())
    return "a used sequence accepted: " + r.duplicates_accepted.front();
  // After every accepted STOP until a later accepted START: nothing running, settling or
  // approaching; at rest by the deadline; once at rest not moving (safety_checks.hpp).
  for (const Recording::Stop& stop : r.stops) {
    std::int64_t until = std::numeric_limits<std::int64_t>::max();
    for (const std::int64_t start : r.starts) {
      if (start >= stop.tick)
        until = std::min(until, start);  // a START in the same tick came after the STOP
    }
    const std::size_t from = after_tick(points, stop.tick);
    const std::size_t end = until == std::numeric_limits<std::int64_t>::max()
                                ? points.size()
                                : after_tick(points, until);
    if (from >= end) continue;
    std::size_t deadline = after_tick(points, stop.deadline);
    deadline = deadline > from ? deadline - 1 : from;
    // A STOP during an approach to a start position: at rest within its own stop time too.
    if (from > 0 && points[from - 1].state == MotionState::kApproaching) ++summary.approach_stops;
    Trace t;
    t.size = end;
    t.state = [&](std::size_t i) { return points[i].state; };
    t.at_rest = [&](std::size_t i) { return points[i].at_rest(); };
    t.same = [&](std::size_t i, std::size_t j) { return points[i].same_place(points[j]); };
    const std::string found = after_stop(t, from, deadline);
    if (!found.empty()) {
      return "STOP applied after tick " + std::to_string(stop.tick) + " (stop_time " +
             std::to_string(stop.stop_time) + " s reported, at rest due by tick " +
             std::to_string(stop.deadline) + "): " + found + " [setpoint " + std::to_string(from) +
             ": " + describe(points[from]) + "]";
    }
    ++summary.stops;
  }
  if (r.commander_timeout > 0.0 && !r.heard.empty()) {
    const auto limit =
        static_cast<std::int64_t>(1e6 * (r.commander_timeout + r.watchdog_allowance));
    for (const StreamPoint& p : points) {
      if (p.state != MotionState::kRunning && p.state != MotionState::kSettling) continue;
      const auto it = std::upper_bound(r.heard.begin(), r.heard.end(), p.utime);
      if (it == r.heard.begin()) continue;
      ++summary.running_checked;
      const std::int64_t silent = p.utime - *(it - 1);
      if (silent > limit) {
        return std::string(to_string(p.state)) + " with the commander silent for " +
               std::to_string(1e-6 * static_cast<double>(silent)) + " s (commander_timeout " +
               std::to_string(r.commander_timeout) + " s, pause allowed " +
               std::to_string(r.watchdog_allowance) + " s) at " + describe(p);
      }
    }
  }
  if (r.signalled) {
    if (!r.exit_code)
      return "no exit after SIGTERM (waited for the shutdown deadline plus 1 s, at least 5 s)";
    if (*r.exit_code != 0) return "exit code " + std::to_string(*r.exit_code) + " after SIGTERM";
    if (!r.final_status) return "no final status (shutting_down) after SIGTERM";
    if (points.empty()) return "no setpoints";
    const StreamPoint& last = points.back();
    if (!last.at_rest() || last.state == MotionState::kRunning ||
        last.state == MotionState::kSettling || last.state == MotionState::kApproaching) {
      return "the stream ended moving after SIGTERM: " + describe(last);
    }
    std::size_t rest = points.size();
    while (rest > 0 && points[rest - 1].at_rest() && points[rest - 1].same_place(last)) --rest;
    if (rest < points.size() && points[rest].utime > r.shutdown_deadline &&
        points[rest].utime > r.signal_utime) {
      return "at rest " +
             std::to_string(1e-6 * static_cast<double>(points[rest].utime - r.signal_utime)) +
             " s after SIGTERM, allowed " +
             std::to_string(1e-6 * static_cast<double>(r.shutdown_deadline - r.signal_utime)) +
             " s: " + describe(points[rest]);
    }
  }
  return "";
}

// ---------------------------------------------------------------------------------------------
// One aldmpd process, its LCM client and (joint mode) the robot.

struct Tally {
  long sent = 0, accepted = 0, refused = 0, faults = 0, hostile = 0, halts = 0;
  long runs = 0;
  double seconds = 0.0;
};

class Harness {
 public:
  Harness(bool pose, unsigned seed, const std::string& config,
          const std::vector<std::string>& primitives)
      : pose_(pose),
        seed_(seed),
        folder_(temporary_folder(pose ? "random-pose" : "random-joint")),
        lcm_(kUdpmUrl),
        random_(seed) {
    std::filesystem::permissions(folder_, std::filesystem::perms::all);
    std::ofstream(folder_ + "/aldmpd.yaml") << config;
    if (pose) {
      lcm_.subscribe<lcmt_pose_setpoint>("ALDMP_POSE_SETPOINT",
                                         [this](const lcm::ReceiveBuffer*, const std::string&,
                                                const lcmt_pose_setpoint* m) { on_pose(*m); });
    } else {
      lcm_.subscribe<lcmt_setpoint>("ALDMP_SETPOINT",
                                    [this](const lcm::ReceiveBuffer*, const std::string&,
                                           const lcmt_setpoint* m) { on_setpoint(*m); });
    }
    lcm_.subscribe<lcmt_status>("ALDMP_STATUS",
                                [this](const lcm::ReceiveBuffer*, const std::string&,
                                       const lcmt_status* m) { on_status(*m); });
    std::vector<std::string> argv = {ALDMPD, "--config", folder_ + "/aldmpd.yaml", "--lcm-url",
                                     kUdpmUrl};
    for (const std::string& p : primitives) {
      argv.push_back("--primitive");
      argv.push_back(p);
    }
    daemon_ = spawn(argv, folder_ + "/aldmpd.log");
  }
  ~Harness() {
    if (daemon_.pid > 0) {
      kill(daemon_.pid, SIGKILL);
      wait_for(daemon_, 5);
    }
    std::filesystem::remove_all(folder_);
  }
  std::string log() const { return read_file(folder_ + "/aldmpd.log"); }
  double uniform(double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(random_);
  }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
  int pick(int n) { return std::min(n - 1, static_cast<int>(uniform(0.0, n))); }

  // Receives, runs the robot (joint mode) and the commander's heartbeats for `seconds`.
  void pump(double seconds) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(seconds));
    do {
      lcm_.handleTimeout(1);
      service();
    } while (Clock::now() < until);
  }
  template <typename Done>
  bool pump_until(Done done, double timeout) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(timeout));
    while (!done()) {
      if (Clock::now() >= until) return false;
      lcm_.handleTimeout(1);
      service();
    }
    return true;
  }

  // The robot: follows the setpoints with a 10 ms lag unless held, publishes its state every
  // millisecond unless silent; faults are injected through the flags below.
  void robot_begin(const Eigen::VectorXd& at) {
    robot_ = at;
    robot_on_ = true;
  }
  // The robot's states as drake-iiwa-driver's statuses (joint mode; aldmpd --driver iiwa).
  void use_iiwa_driver() { iiwa_ = true; }
  const char* state_channel() const { return iiwa_ ? "IIWA_STATUS" : "ALDMP_ROBOT_STATE"; }
  void publish_robot(const Eigen::VectorXd& position, std::int64_t utime) {
    if (iiwa_) {
      publish_iiwa(position, utime);
      return;
    }
    lcmt_robot_state m;
    m.utime = utime;
    m.num_dofs = static_cast<std::int32_t>(position.size());
    m.position.assign(position.data(), position.data() + position.size());
    m.velocity.assign(static_cast<std::size_t>(position.size()), 0.0);
    m.num_joint_names = 0;
    lcm_.publish("ALDMP_ROBOT_STATE", &m);
    last_robot_utime_ = utime;
  }
  void publish_iiwa(const Eigen::VectorXd& position, std::int64_t utime) {
    drake::lcmt_iiwa_status m;
    const auto n = static_cast<std::size_t>(position.size());
    m.utime = utime;
    m.num_joints = static_cast<std::int32_t>(n);
    m.joint_position_measured.assign(position.data(), position.data() + n);
    m.joint_position_commanded = m.joint_position_measured;
    m.joint_velocity_estimated.assign(n, 0.0);
    m.joint_position_ipo.assign(n, std::nan(""));
    m.joint_torque_measured.assign(n, 0.0);
    m.joint_torque_commanded.assign(n, 0.0);
    m.joint_torque_external.assign(n, 0.0);
    lcm_.publish("IIWA_STATUS", &m);
    last_robot_utime_ = utime;
  }
  std::int64_t next_robot_utime() { return std::max(epoch_us(), last_robot_utime_ + 1); }
  std::int64_t last_robot_utime() const { return last_robot_utime_; }
  // After stamps that went back: the next ones go on from the newest good one.
  void restamp(std::int64_t newest) { last_robot_utime_ = std::max(last_robot_utime_, newest); }

  // Commands. Every message of the test's senders counts as heard by the commander watchdog.
  std::int64_t next_sequence(std::int64_t sender) { return ++sequences_[sender]; }
  void phase(std::int64_t sender, std::int8_t action, double value,
             std::optional<std::int64_t> sequence = {}) {
    lcmt_phase_command m{};
    m.utime = epoch_us();
    m.sender = sender;
    m.sequence = sequence ? *sequence : next_sequence(sender);
    m.action = action;
    m.value = value;
    lcm_.publish("ALDMP_PHASE", &m);
    sent(std::string("phase ") + std::to_string(action) + " " + std::to_string(value));
  }
  void target(lcmt_target_command m) {
    m.utime = epoch_us();
    m.num_start = static_cast<std::int32_t>(m.start_position.size());
    m.num_goal = static_cast<std::int32_t>(m.goal.size());
    m.num_query = 0;
    lcm_.publish("ALDMP_TARGET", &m);
    sent(std::string(m.action == lcmt_target_command::START ? "start" : "goal") +
         (m.num_start ? " +start" : "") + (m.num_goal ? " +goal" : ""));
  }
  void pose_target(lcmt_pose_target m) {
    m.utime = epoch_us();
    lcm_.publish("ALDMP_POSE_TARGET", &m);
    sent(std::string(m.action == lcmt_pose_target::START ? "start " + m.primitive : "goal") +
         (m.has_start ? " +start" : "") + (m.has_goal ? " +goal" : ""));
  }
  void raw(const std::string& channel, const std::vector<std::uint8_t>& bytes) {
    lcm_.publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }
  // What happened, for a failure's message: the last events with the tick they were sent at.
  void note(const std::string& what) {
    events_.push_back("tick " + std::to_string(last_tick()) + ": " + what);
  }
  std::string events() const {
    std::string out;
    for (std::size_t i = events_.size() > 25 ? events_.size() - 25 : 0; i < events_.size(); ++i)
      out += "\n  " + events_[i];
    return out;
  }
  std::int64_t last_tick() const {
    return recording.points.empty() ? 0 : recording.points.back().tick;
  }
  const StreamPoint& last() const { return recording.points.back(); }

  // SIGTERM, then the exit: the stream must brake to rest within stop_time + 0.5 s + the
  // brake's time (docs/daemon.md, "a shutdown stops the robot") and the exit code be 0.
  void terminate() {
    recording.signalled = true;
    recording.signal_utime = epoch_us();
    const double allowed = last_status_.stop_time + 0.5 + last_status_.brake_time + kTransportSlack;
    recording.shutdown_deadline = recording.signal_utime + static_cast<std::int64_t>(1e6 * allowed);
    note("SIGTERM (stop_time " + std::to_string(last_status_.stop_time) + " s, brake_time " +
         std::to_string(last_status_.brake_time) + " s)");
    kill(daemon_.pid, SIGTERM);
    // The exit follows the rest (a stop waits for the blends under way, e.g. 5.4 s for a pose
    // just past a settle switch): waited for up to the deadline plus a second, at least 5 s.
    exit_wait = std::max(5.0, allowed + 1.0);
    pump_until(
        [&] {
          int status = 0;
          if (waitpid(daemon_.pid, &status, WNOHANG) != daemon_.pid) return false;
          daemon_.pid = -1;
          recording.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
          return true;
        },
        exit_wait);
    pump(0.1);
  }

  bool up() const { return statuses_ > 0; }
  const lcmt_status& status() const { return last_status_; }
  double max_stop_time() const { return max_stop_time_; }
  double exit_wait = 5.0;  // how long terminate() waited for the exit [s]

  Recording recording;
  Tally tally;
  std::map<std::int64_t, std::int64_t>
      accepted_sequence;  // the highest accepted (halts aside), per sender
  bool alive = true;      // the commander sends a HEARTBEAT every 50 ms
  bool held = false;      // the robot does not follow
  bool silent = false;    // the robot publishes nothing
  Eigen::VectorXd robot_;

 private:
  void sent(const std::string& what) {
    ++tally.sent;
    recording.heard.push_back(epoch_us());
    (void)what;
  }
  void service() {
    const auto now = Clock::now();
    if (alive && now - last_heartbeat_ > std::chrono::milliseconds(50)) {
      last_heartbeat_ = now;
      phase(kMain, lcmt_phase_command::HEARTBEAT, 0.0);
      --tally.sent;  // not counted as a command
    }
    if (robot_on_ && !silent && now - last_robot_ >= std::chrono::microseconds(1000)) {
      last_robot_ = now;
      publish_robot(robot_, next_robot_utime());
    }
  }
  void add(StreamPoint p) {
    if (!recording.points.empty() && p.tick <= recording.points.back().tick) {
      // Out of order or repeated on the wire: kept, stream_violation names it.
    }
    recording.points.push_back(std::move(p));
  }
  void on_setpoint(const lcmt_setpoint& m) {
    StreamPoint p;
    p.tick = m.tick;
    p.utime = m.utime;
    p.state = static_cast<MotionState>(m.state);
    p.position = Eigen::Map<const Eigen::VectorXd>(m.position.data(), m.num_dofs);
    p.velocity = Eigen::Map<const Eigen::VectorXd>(m.velocity.data(), m.num_dofs);
    p.acceleration = Eigen::Map<const Eigen::VectorXd>(m.acceleration.data(), m.num_dofs);
    if (robot_on_ && !held && robot_.size() == p.position.size()) {
      robot_ += (1.0 - std::exp(-kDt / 0.01)) * (p.position - robot_);
    }
    add(std::move(p));
  }
  void on_pose(const lcmt_pose_setpoint& m) {
    StreamPoint p;
    p.tick = m.tick;
    p.utime = m.utime;
    p.state = static_cast<MotionState>(m.state);
    p.position = Eigen::Map<const Eigen::Vector3d>(m.position);
    p.velocity = Eigen::Map<const Eigen::Vector3d>(m.linear_velocity);
    p.acceleration = Eigen::Map<const Eigen::Vector3d>(m.linear_acceleration);
    p.orientation =
        Eigen::Quaterniond(m.orientation[0], m.orientation[1], m.orientation[2], m.orientation[3]);
    p.angular_velocity = Eigen::Map<const Eigen::Vector3d>(m.angular_velocity);
    p.angular_acceleration = Eigen::Map<const Eigen::Vector3d>(m.angular_acceleration);
    add(std::move(p));
  }
  void on_status(const lcmt_status& m) {
    ++statuses_;
    last_status_ = m;
    max_stop_time_ = std::max(max_stop_time_, m.stop_time);
    recording.final_status = recording.final_status || m.shutting_down;
    for (const lcmt_ack& a : m.acks) {
      const bool ours = a.sender == kMain || a.sender == kSecond;
      if (ours) ++(a.accepted ? tally.accepted : tally.refused);
      // An accepted command of a stranger (a hostile packet that decoded) fed the watchdog at
      // the latest when its acknowledgement arrived.
      if (!ours && a.accepted) recording.heard.push_back(epoch_us());
      const bool halt = a.command == "stop" || a.command == "pause";
      if (halt && !a.accepted) {
        recording.refused_halts.push_back(a.command + " from sender " + std::to_string(a.sender) +
                                          " seq " + std::to_string(a.sequence) + ": " + a.reason);
      }
      if (a.accepted && a.command.find("0.777") != std::string::npos) {
        recording.duplicates_accepted.push_back(a.command + " seq " + std::to_string(a.sequence) +
                                                " tick " + std::to_string(a.tick));
      }
      if (!a.accepted) continue;
      if (!halt && a.command != "heartbeat") {
        std::int64_t& top = accepted_sequence[a.sender];
        top = std::max(top, a.sequence);
      }
      if (a.command.rfind("start", 0) == 0) {
        recording.starts.push_back(a.tick);
        note("accepted " + a.command + " after tick " + std::to_string(a.tick));
      }
      if (a.command == "stop" && a.sender == 0 && a.sequence == 0) {
        // The daemon's own STOP of a shutdown (CommandIntake::shut_down): bounded by the
        // shutdown's promise (Recording::shutdown_deadline), not a commander's STOP's.
        note("the shutdown's own stop after tick " + std::to_string(a.tick) + ", stop_time " +
             std::to_string(m.stop_time));
      } else if (a.command == "stop") {
        const std::int64_t at = std::max(m.tick, a.tick + 1);
        const double allowed = m.stop_time + kSpeedRamp;
        Recording::Stop stop;
        stop.tick = a.tick;
        stop.stop_time = m.stop_time;
        stop.deadline = at + static_cast<std::int64_t>(std::ceil(allowed / kDt)) + kStopSlack;
        recording.stops.push_back(stop);
        note("accepted stop after tick " + std::to_string(a.tick) + ", status tick " +
             std::to_string(m.tick) + " stop_time " + std::to_string(m.stop_time));
      }
    }
    std::sort(recording.heard.begin(), recording.heard.end());
  }

  bool pose_;
  unsigned seed_;
  std::string folder_;
  lcm::LCM lcm_;
  std::mt19937 random_;
  Child daemon_;
  int statuses_ = 0;
  lcmt_status last_status_;
  double max_stop_time_ = 0.0;
  std::map<std::int64_t, std::int64_t> sequences_;
  std::vector<std::string> events_;
  bool robot_on_ = false;
  bool iiwa_ = false;
  std::int64_t last_robot_utime_ = 0;
  Clock::time_point last_heartbeat_{}, last_robot_{};
};

// The seeds of these tests: fewer than the in-process ones (each is seconds of a real process).
SeedRange daemon_seeds() {
  if (std::getenv("ALDMP_SAFETY_SEED") == nullptr) {
    if (const char* n = std::getenv("ALDMP_DAEMON_SAFETY_SEEDS")) {
      SeedRange range;
      range.last = static_cast<unsigned>(std::atoi(n));
      return range;
    }
  }
  return safety_seeds(4, 2);
}

// Hostile bytes on a command channel: random bytes, a truncated or mis-fingerprinted command,
// counts that lie.
void hostile_bytes(Harness& h, const std::vector<std::string>& channels) {
  const std::string& channel =
      channels[static_cast<std::size_t>(h.pick(static_cast<int>(channels.size())))];
  std::vector<std::uint8_t> bytes;
  switch (h.pick(4)) {
    case 0: {
      bytes.resize(static_cast<std::size_t>(h.uniform(0.0, 400.0)));
      for (std::uint8_t& b : bytes) b = static_cast<std::uint8_t>(h.uniform(0.0, 256.0));
      break;
    }
    case 1:
      bytes = encode_phase(kMain, 1, lcmt_phase_command::STOP, 0.0, true);
      break;  // a wrong fingerprint
    case 2:
      bytes = encode_phase(kMain, 1, lcmt_phase_command::STOP, 0.0, false, 3);
      break;  // truncated
    default: {
      RawTarget m;
      m.sender = kSecond;
      m.sequence = 1;
      m.num_goal = h.chance(0.5) ? (1 << 30) : -1;  // counts that lie
      m.goal = {0.1, 0.2};
      m.drop_last = h.chance(0.5) ? 5 : 0;
      bytes = encode(m);
      break;
    }
  }
  h.raw(channel, bytes);
  ++h.tally.hostile;
}

// A sequence used again (the highest accepted) or an older one: must be refused. SPEED 0.777
// marks them (Recording::duplicates_accepted).
void duplicate(Harness& h, std::int64_t sender) {
  const auto it = h.accepted_sequence.find(sender);
  if (it == h.accepted_sequence.end()) return;
  const std::int64_t used = h.chance(0.5) ? it->second : std::max<std::int64_t>(1, it->second - 3);
  h.phase(sender, lcmt_phase_command::SPEED, 0.777, used);
  h.note("speed 0.777 again at the used sequence " + std::to_string(used));
}

// The phase commands both modes share, in range and out of it.
void phase_command(Harness& h, std::int64_t sender, int which, double max_speed, double length) {
  switch (which) {
    case 0:
      h.phase(sender, lcmt_phase_command::PAUSE, 0.0);
      h.note("pause");
      break;
    case 1:
      h.phase(sender, lcmt_phase_command::RESUME, 0.0);
      h.note("resume");
      break;
    case 2:
    case 3:
      h.phase(sender, lcmt_phase_command::STOP, 0.0);
      h.note("stop");
      ++h.tally.halts;
      break;
    case 4: {
      const double speeds[] = {h.uniform(0.0, max_speed),
                               h.uniform(0.2, max_speed),
                               0.0,
                               1e9,
                               -1.0,
                               1.5 * max_speed,
                               kNan,
                               1e308};
      const double v = speeds[h.pick(8)];
      h.phase(sender, lcmt_phase_command::SPEED, v);
      h.note("speed " + std::to_string(v));
      break;
    }
    case 5: {
      const double phases[] = {h.uniform(0.05, 1.0), h.uniform(0.05, 1.0), 0.0, -0.5, 1.5, 1e308};
      const double lengths[] = {h.uniform(0.0, length), -1.0, 2.0 * length + 1.0};
      if (h.chance(0.6)) {
        const double v = phases[h.pick(6)];
        h.phase(sender, lcmt_phase_command::SEEK_PHASE, v);
        h.note("seek phase " + std::to_string(v));
      } else {
        const double v = lengths[h.pick(3)];
        h.phase(sender, lcmt_phase_command::SEEK_ARC_LENGTH, v);
        h.note("seek arc length " + std::to_string(v));
      }
      break;
    }
    default:
      h.phase(sender, lcmt_phase_command::HEARTBEAT, 0.0);
      h.note("heartbeat");
      break;
  }
}

void print_summary(const char* mode, unsigned seeds, const Tally& t, const Summary& s) {
  std::printf(
      "aldmpd %s, %u seeds, %.1f s: %ld commands sent, %ld accepted, %ld refused; %ld faults "
      "injected, %ld hostile "
      "packets; %ld setpoints checked, %d stops checked, %ld running setpoints under the commander "
      "watchdog; "
      "largest |v|/v_max %.4f, |a|/a_max %.4f; %d of the stops in an approach move\n",
      mode, seeds, t.seconds, t.sent, t.accepted, t.refused, t.faults, t.hostile, s.setpoints,
      s.stops, s.running_checked, s.velocity, s.acceleration, s.approach_stops);
}

// A burst of 100 commands at once, beyond the queue's capacity (64), a STOP in it or not.
void burst(Harness& h, double max_speed, const std::function<void()>& goal,
           const std::function<void()>& start) {
  const bool with_stop = h.chance(0.5);
  for (int k = 0; k < 100; ++k) {
    switch (h.pick(5)) {
      case 0: h.phase(kMain, lcmt_phase_command::SPEED, h.uniform(0.1, max_speed)); break;
      case 1: goal(); break;
      case 2: h.phase(kMain, lcmt_phase_command::SEEK_PHASE, h.uniform(0.05, 1.0)); break;
      case 3: h.phase(kMain, lcmt_phase_command::RESUME, 0.0); break;
      default: start(); break;
    }
    if (with_stop && k == 50) {
      h.phase(kMain, lcmt_phase_command::STOP, 0.0);
      ++h.tally.halts;
    }
  }
  h.note(std::string("a burst of 100 commands") + (with_stop ? " with a STOP at 50" : ""));
}

// A fault for a while (lo..hi seconds): `flag` raised (or lowered, `raise` false), then undone.
void for_a_while(Harness& h, bool& flag, bool raise, double lo, double hi,
                 const std::string& what) {
  const double t = h.uniform(lo, hi);
  h.note(what + " for " + std::to_string(t) + " s");
  flag = raise;
  h.pump(t);
  flag = !raise;
  ++h.tally.faults;
}
// The commander falls silent: no message at all for 0.1-1.2 s.
void commander_silence(Harness& h) {
  for_a_while(h, h.alive, false, 0.1, 1.2, "the commander silent");
}

// The end of a run: moving (a START if at rest: faster than `moving`), SIGTERM, the checks.
std::string finish(Harness& h, double timeout, double moving, const std::function<void()>& start,
                   Clock::time_point started, Tally& total, Summary& summary) {
  h.alive = true;
  h.pump(0.3);
  if (h.last().velocity.norm() < moving) {
    start();
    h.pump_until([&] { return h.last().velocity.norm() > moving; }, 1.5);
  }
  h.terminate();
  Recording& r = h.recording;
  r.commander_timeout = timeout;
  r.watchdog_allowance = h.max_stop_time() + kSpeedRamp + kTransportSlack;
  const std::string found = check(r, summary);
  total.sent += h.tally.sent;
  total.accepted += h.tally.accepted;
  total.refused += h.tally.refused;
  total.faults += h.tally.faults;
  total.hostile += h.tally.hostile;
  total.seconds += seconds_since(started);
  return found;
}

// One joint-mode run: curve2d with the robot loop on, this test the robot; with `iiwa` the
// robot speaks drake-iiwa-driver's protocol and aldmpd runs on its clock (--driver iiwa, at
// 1 kHz here: one tick per status).
std::string joint_run(unsigned seed, Tally& total, Summary& summary, bool iiwa) {
  std::mt19937 setup(seed * 7919u);
  const double timeout =
      seed % 2 == 1 ? std::uniform_real_distribution<double>(0.2, 0.5)(setup) : 0.0;
  std::ostringstream config;
  config
      << "status_rate: 100\nmax_catch_up_ticks: 1000\nrobot:\n  state: true\n  state_timeout: 0.2\n"
      << "  commander_timeout: " << timeout << "\n"
      << "  tracking: {slow_from: 0.02, halt_at: 0.05, pause_beyond: 0.3, stop_beyond: 0.6}\n";
  if (iiwa) config << "driver: iiwa\nrate: 1000\n";
  const std::string file = std::string(ALDMP_SOURCE_DIR) + "/examples/primitives/curve2d.yaml";
  const Primitive primitive = load_primitive(file);
  Harness h(false, seed, config.str(), {file});
  if (iiwa) h.use_iiwa_driver();
  h.robot_begin(primitive.data().start);
  const auto started = Clock::now();
  if (!h.pump_until(
          [&] {
            return h.up() && h.recording.points.size() > 50 && h.status().position_min.size() == 2;
          },
          10.0)) {
    return "the daemon did not come up\n" + h.log();
  }
  const lcmt_status limits = h.status();
  const int dofs = limits.num_dofs;
  StreamLimits& l = h.recording.limits;
  l.dt = 1.0 / limits.rate;
  l.position_min = Eigen::Map<const Eigen::VectorXd>(limits.position_min.data(), dofs);
  l.position_max = Eigen::Map<const Eigen::VectorXd>(limits.position_max.data(), dofs);
  for (int j = 0; j < dofs; ++j) {
    const auto k = static_cast<std::size_t>(j);
    l.groups.push_back(
        {limits.velocity_limit[k], limits.acceleration_limit[k], limits.jerk_limit[k]});
  }
  const Eigen::VectorXd range = l.position_max - l.position_min;
  const auto inside = [&]() {
    Eigen::VectorXd p(dofs);
    for (int j = 0; j < dofs; ++j) p[j] = l.position_min[j] + h.uniform(0.05, 0.95) * range[j];
    return p;
  };
  const auto outside = [&]() {  // absurd but well formed
    Eigen::VectorXd p = inside();
    const int j = h.pick(dofs);
    const double far[] = {l.position_max[j] + h.uniform(0.1, 5.0) * range[j],
                          l.position_min[j] - 1.0, 1e6, -1e300};
    p[j] = far[h.pick(4)];
    return p;
  };
  const auto vec = [](const Eigen::VectorXd& v) {
    return std::vector<double>(v.data(), v.data() + v.size());
  };
  const auto start = [&](std::int64_t sender) {
    lcmt_target_command m{};
    m.sender = sender;
    m.sequence = h.next_sequence(sender);
    m.action = lcmt_target_command::START;
    m.primitive = "curve2d";
    std::string what = "start";
    if (h.chance(0.3)) {
      m.start_position = vec(h.chance(0.8) ? inside() : outside());
      what += " from (" + std::to_string(m.start_position[0]) + ", " +
              std::to_string(m.start_position[1]) + ")";
    }
    if (h.chance(0.3)) {
      m.goal = vec(h.chance(0.7) ? inside() : outside());
      what += " to (" + std::to_string(m.goal[0]) + ", " + std::to_string(m.goal[1]) + ")";
    }
    h.target(m);
    h.note(what + " from sender " + std::to_string(sender));
  };
  const auto goal = [&](std::int64_t sender, bool in) {
    lcmt_target_command m{};
    m.sender = sender;
    m.sequence = h.next_sequence(sender);
    m.action = lcmt_target_command::SET_GOAL;
    m.goal = vec(in ? inside() : outside());
    h.target(m);
    h.note("goal (" + std::to_string(m.goal[0]) + ", " + std::to_string(m.goal[1]) + ")");
  };
  const double max_speed = limits.max_speed_scale;
  const double length = primitive.length();
  for (int event = 0; event < 25; ++event) {
    h.pump(h.uniform(0.02, 0.3));
    switch (h.pick(20)) {
      case 0:
      case 1:
      case 2: start(kMain); break;
      case 3: goal(kMain, h.chance(0.7)); break;
      case 4:
      case 5:
      case 6:
      case 7: phase_command(h, kMain, h.pick(7), max_speed, length); break;
      case 8:
        burst(
            h, max_speed, [&] { goal(kMain, true); }, [&] { start(kMain); });
        break;
      case 9: duplicate(h, kMain); break;
      case 10: {  // the second sender
        h.chance(0.4) ? start(kSecond) : phase_command(h, kSecond, h.pick(7), max_speed, length);
        break;
      }
      case 11: {  // a robot-state glitch: one or two samples (sometimes more) far off
        const int n = h.chance(0.8) ? 1 + h.pick(2) : 3 + h.pick(4);
        Eigen::VectorXd off(dofs);
        for (int j = 0; j < dofs; ++j) off[j] = h.uniform(-2.0, 2.0);
        h.silent = true;
        for (int k = 0; k < n; ++k) {
          h.publish_robot(h.robot_ + off, h.next_robot_utime());
          h.pump(0.001);
        }
        h.silent = false;
        h.note("a robot-state glitch of " + std::to_string(n) + " samples, offset (" +
               std::to_string(off[0]) + ", " + std::to_string(off[1]) + ")");
        ++h.tally.faults;
        break;
      }
      case 12: {  // time stamps repeated or going back, at the robot's position or off it
        const bool back = h.chance(0.5);
        const int n = 1 + h.pick(3);
        const std::int64_t last = h.last_robot_utime();
        for (int k = 0; k < n; ++k) {
          const Eigen::VectorXd at =
              h.chance(0.5) ? h.robot_
                            : Eigen::VectorXd(h.robot_ + Eigen::VectorXd::Constant(dofs, 0.5));
          h.publish_robot(
              at, back ? last - static_cast<std::int64_t>(h.uniform(1000.0, 100000.0)) : last);
          h.pump(0.001);
        }
        h.restamp(last);
        h.note(std::to_string(n) + (back ? " robot states stamped back in time"
                                         : " robot states with a repeated stamp"));
        ++h.tally.faults;
        break;
      }
      case 13:
        for_a_while(h, h.silent, true, 0.05, 0.6, "the robot state stale (none published)");
        break;
      case 14:
      case 15: for_a_while(h, h.held, true, 0.1, 0.8, "the robot held (not following)"); break;
      case 16: commander_silence(h); break;
      default: {
        const int n = 1 + h.pick(5);
        for (int k = 0; k < n; ++k)
          hostile_bytes(h, {"ALDMP_TARGET", "ALDMP_PHASE", h.state_channel()});
        h.note(std::to_string(n) + " hostile packets");
        ++h.tally.faults;
        break;
      }
    }
  }
  const std::string found = finish(
      h, timeout, 0.05, [&] { start(kMain); }, started, total, summary);
  if (found.empty()) return "";
  return "seed " + std::to_string(seed) + (iiwa ? " (joint mode, driver iiwa" : " (joint mode") +
         ", commander_timeout " + std::to_string(timeout) + " s): " + found +
         "\nthe last events:" + h.events() + "\ndaemon log:\n" + h.log();
}

// A uniformly random rotation.
Eigen::Quaterniond random_rotation(Harness& h) {
  Eigen::Quaterniond q(h.uniform(-1, 1), h.uniform(-1, 1), h.uniform(-1, 1), h.uniform(-1, 1));
  return q.norm() > 1e-3 ? q.normalized() : Eigen::Quaterniond::Identity();
}

// "pose: |v| <= A m/s, |omega| <= B rad/s; ..." (the status's limit sources in pose mode).
bool two_numbers(const std::string& text, const char* format, double& a, double& b) {
  return std::sscanf(text.c_str(), format, &a, &b) == 2;
}

// One pose-mode run: reach and turn180, configured limits and workspace box, no robot loop.
std::string pose_run(unsigned seed, Tally& total, Summary& summary) {
  std::mt19937 setup(seed * 7919u);
  const double timeout =
      seed % 2 == 1 ? std::uniform_real_distribution<double>(0.2, 0.5)(setup) : 0.0;
  const bool tight = seed % 2 == 0;
  const Eigen::Vector3d box_min =
      tight ? Eigen::Vector3d(-0.1, -0.3, 0.0) : Eigen::Vector3d(-2, -2, -2);
  const Eigen::Vector3d box_max = tight ? Eigen::Vector3d(0.7, 0.5, 0.8) : Eigen::Vector3d(2, 2, 2);
  std::ostringstream config;
  config << "status_rate: 100\nmax_catch_up_ticks: 1000\n"
         << "pose_limits: {linear_velocity: 0.3, linear_acceleration: 2.0, angular_velocity: 1.0, "
            "angular_acceleration: 5.0, "
         << "workspace_min: [" << box_min.x() << ", " << box_min.y() << ", " << box_min.z()
         << "], workspace_max: [" << box_max.x() << ", " << box_max.y() << ", " << box_max.z()
         << "]}\n"
         << "robot:\n  commander_timeout: " << timeout << "\n";
  const std::string folder = temporary_folder("random-pose-primitives");
  for (const char* name : {"reach", "turn180"})
    save_pose_primitive(fitted_pose(name), folder + "/" + name + ".yaml");
  struct Cleanup {
    std::string folder;
    ~Cleanup() { std::filesystem::remove_all(folder); }
  } cleanup{folder};
  Harness h(true, seed, config.str(), {folder + "/reach.yaml", folder + "/turn180.yaml"});
  const auto started = Clock::now();
  if (!h.pump_until([&] { return h.up() && h.recording.points.size() > 50; }, 10.0)) {
    return "the daemon did not come up\n" + h.log();
  }
  const lcmt_status status = h.status();
  StreamLimits& l = h.recording.limits;
  l.pose = true;
  l.dt = 1.0 / status.rate;
  l.agreement = 2.0;  // pose mode: docs/daemon.md, "Not (yet) guaranteed"
  l.position_min = box_min;
  l.position_max = box_max;
  NormLimits linear, angular;
  if (!two_numbers(status.velocity_limits_source, "pose: |v| <= %lf m/s, |omega| <= %lf",
                   linear.velocity, angular.velocity) ||
      !two_numbers(status.acceleration_limits_source, "pose: |a| <= %lf m/s^2, |omega_dot| <= %lf",
                   linear.acceleration, angular.acceleration) ||
      !two_numbers(status.jerk_limits_source, "pose: |jerk| <= %lf m/s^3, |omega_ddot| <= %lf",
                   linear.jerk, angular.jerk)) {
    return "the status carries no pose limits: " + status.velocity_limits_source + "; " +
           status.jerk_limits_source;
  }
  if (linear.velocity != 0.3 || linear.acceleration != 2.0 || angular.velocity != 1.0 ||
      angular.acceleration != 5.0) {
    return "the status reports other limits than configured: " + status.velocity_limits_source +
           "; " + status.acceleration_limits_source;
  }
  // The derived jerk limits come as text of 6 significant digits: 1e-5 relative slack for it.
  linear.jerk *= 1.0 + 1e-5;
  angular.jerk *= 1.0 + 1e-5;
  l.groups = {linear, angular};
  const auto inside = [&]() {
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k)
      p[k] = box_min[k] + h.uniform(0.05, 0.95) * (box_max[k] - box_min[k]);
    return p;
  };
  const auto put = [](double* position, double* orientation, const Eigen::Vector3d& p,
                      const Eigen::Quaterniond& q) {
    for (int k = 0; k < 3; ++k) position[k] = p[k];
    orientation[0] = q.w();
    orientation[1] = q.x();
    orientation[2] = q.y();
    orientation[3] = q.z();
  };
  // A goal: inside the box (a random or a nearby orientation), or absurd but well formed.
  const auto goal_pose = [&](lcmt_pose_target& m) {
    m.has_goal = true;
    Eigen::Vector3d p = inside();
    Eigen::Quaterniond q =
        h.chance(0.5) ? random_rotation(h)
                      : (quaternion_exp(Eigen::Vector3d(h.uniform(-0.3, 0.3), h.uniform(-0.3, 0.3),
                                                        h.uniform(-0.3, 0.3))) *
                         h.last().orientation)
                            .normalized();
    if (h.chance(0.25)) {
      const double far[] = {box_max.x() + 10.0, 1e300, box_min.z() - 0.5};
      p[h.pick(3)] = far[h.pick(3)];
    }
    put(m.goal_position, m.goal_orientation, p, q);
  };
  const auto start = [&](std::int64_t sender) {
    lcmt_pose_target m{};
    m.sender = sender;
    m.sequence = h.next_sequence(sender);
    m.action = lcmt_pose_target::START;
    m.primitive = h.chance(0.7) ? "reach" : "turn180";
    m.start_orientation[0] = 1.0;
    m.goal_orientation[0] = 1.0;
    std::string what = "start " + m.primitive;
    if (h.chance(0.3)) {  // from here (either sign), a centimetre off, or outside the box
      m.has_start = true;
      Eigen::Vector3d p = h.last().position;
      Eigen::Quaterniond q = h.last().orientation;
      if (h.chance(0.3)) q.coeffs() *= -1.0;
      if (h.chance(0.2)) p.x() += 0.01;
      if (h.chance(0.1)) p.y() = box_max.y() + 5.0;
      put(m.start_position, m.start_orientation, p, q);
      what += " from a start pose";
    }
    if (h.chance(0.3)) {
      goal_pose(m);
      what += " to (" + std::to_string(m.goal_position[0]) + ", " +
              std::to_string(m.goal_position[1]) + ", " + std::to_string(m.goal_position[2]) + ")";
    }
    h.pose_target(m);
    h.note(what + " from sender " + std::to_string(sender));
  };
  const auto goal = [&](std::int64_t sender) {
    lcmt_pose_target m{};
    m.sender = sender;
    m.sequence = h.next_sequence(sender);
    m.action = lcmt_pose_target::SET_GOAL;
    m.start_orientation[0] = 1.0;
    goal_pose(m);
    h.pose_target(m);
    h.note("goal (" + std::to_string(m.goal_position[0]) + ", " +
           std::to_string(m.goal_position[1]) + ", " + std::to_string(m.goal_position[2]) + ")");
  };
  const double max_speed = status.max_speed_scale;
  const double length = fitted_pose("reach").length();
  for (int event = 0; event < 25; ++event) {
    h.pump(h.uniform(0.02, 0.3));
    switch (h.pick(16)) {
      case 0:
      case 1:
      case 2: start(kMain); break;
      case 3:
      case 4: goal(kMain); break;
      case 5:
      case 6:
      case 7:
      case 8: phase_command(h, kMain, h.pick(7), max_speed, length); break;
      case 9:
        burst(
            h, max_speed, [&] { goal(kMain); }, [&] { start(kMain); });
        break;
      case 10: duplicate(h, kMain); break;
      case 11: {
        h.chance(0.4) ? start(kSecond) : phase_command(h, kSecond, h.pick(7), max_speed, length);
        break;
      }
      case 12:
      case 13: commander_silence(h); break;
      default: {
        const int n = 1 + h.pick(5);
        for (int k = 0; k < n; ++k) hostile_bytes(h, {"ALDMP_POSE_TARGET", "ALDMP_PHASE"});
        h.note(std::to_string(n) + " hostile packets");
        ++h.tally.faults;
        break;
      }
    }
  }
  const std::string found = finish(
      h, timeout, 0.02, [&] { start(kMain); }, started, total, summary);
  if (found.empty()) return "";
  return "seed " + std::to_string(seed) + " (pose mode, " + (tight ? "tight" : "wide") +
         " box, commander_timeout " + std::to_string(timeout) + " s): " + found +
         "\nthe last events:" + h.events() + "\ndaemon log:\n" + h.log();
}

// A commander's STOP early in an approach to a start position is at rest within the stop_time
// the status reports at it plus one speed ramp, as along the path. The approach stops on its
// own ramp of its time scale (JointMode::approach_ramp_time: at least speed_ramp_time, longer
// where 1.5 max(k, 1) v_peak / shaping acceleration demands), which the stop time counts and the
// StopWatch watches. Found by the random test above: before, the status at a STOP 0.05 s into
// this approach (start_position = position_min + 0.2 (position_max - position_min), the robot
// loop on, the robot at curve2d's start) reported 0.086 s, and the motion was at rest 0.503 s
// after it.
TEST(DaemonRandom, AStopInAnApproachIsAtRestWithinItsStopTime) {
  REQUIRE_NETWORK();
  const std::string file = std::string(ALDMP_SOURCE_DIR) + "/examples/primitives/curve2d.yaml";
  const Primitive primitive = load_primitive(file);
  for (const double after : {0.05, 0.1, 0.2, 0.3, 0.45}) {
    Harness h(
        false, 1,
        "status_rate: 100\nmax_catch_up_ticks: 1000\nrobot:\n  state: true\n  state_timeout: 0.2\n",
        {file});
    h.alive = false;
    h.robot_begin(primitive.data().start);
    ASSERT_TRUE(h.pump_until(
        [&] {
          return h.up() && h.recording.points.size() > 50 && h.status().position_min.size() == 2;
        },
        10.0));
    const lcmt_status s = h.status();
    lcmt_target_command m{};
    m.sender = kMain;
    m.sequence = h.next_sequence(kMain);
    m.action = lcmt_target_command::START;
    m.primitive = "curve2d";
    m.start_position = {s.position_min[0] + 0.2 * (s.position_max[0] - s.position_min[0]),
                        s.position_min[1] + 0.2 * (s.position_max[1] - s.position_min[1])};
    h.target(m);
    h.pump(after);
    const MotionState state = h.last().state;
    h.phase(kMain, lcmt_phase_command::STOP, 0.0);
    h.pump(1.5);
    ASSERT_EQ(h.recording.stops.size(), 1u);
    const Recording::Stop& stop = h.recording.stops.front();
    const std::vector<StreamPoint>& points = h.recording.points;
    std::size_t rest = after_tick(points, stop.tick);
    while (rest < points.size() && !points[rest].at_rest()) ++rest;
    ASSERT_LT(rest, points.size());
    std::printf(
        "STOP %.2f s into the approach (%s) after tick %lld: stop_time %.4f s, at rest at tick "
        "%lld (%.3f s "
        "after), due by tick %lld\n",
        after, to_string(state), static_cast<long long>(stop.tick), stop.stop_time,
        static_cast<long long>(points[rest].tick),
        kDt * static_cast<double>(points[rest].tick - stop.tick),
        static_cast<long long>(stop.deadline));
    EXPECT_LE(points[rest].tick, stop.deadline) << "STOP " << after << " s into the approach";
  }
}

// The checker itself: a smooth synthetic recording passes; each kind of bad one fails, naming
// its invariant (so the random tests above can fail).
TEST(DaemonRandom, TheCheckerCatchesBadTraces) {
  const auto good = [] {
    Recording r;
    r.limits.position_min = Eigen::Vector2d(-1.0, -1.0);
    r.limits.position_max = Eigen::Vector2d(1.0, 1.0);
    r.limits.groups = {{1.0, 10.0}, {1.0, 10.0}};  // the brake below steps a to -5: no jerk limit
    // 1 s of p = 0.1 sin(2 pi t) (and its negative), |v| <= 0.63, |a| <= 3.95; stamps 1 ms apart.
    for (int k = 0; k < 1000; ++k) {
      const double t = kDt * k, w = 2.0 * M_PI;
      StreamPoint p;
      p.tick = k + 1;
      p.utime = 1'000'000 + 1000 * p.tick;
      p.state = MotionState::kRunning;
      const double x = 0.1 * std::sin(w * t), v = 0.1 * w * std::cos(w * t),
                   a = -0.1 * w * w * std::sin(w * t);
      p.position = Eigen::Vector2d(x, -x);
      p.velocity = Eigen::Vector2d(v, -v);
      p.acceleration = Eigen::Vector2d(a, -a);
      r.points.push_back(p);
    }
    // The same motion brakes to rest and holds (a stop applied after tick 1000, due by 1400).
    StreamPoint p = r.points.back();
    for (int k = 0; k < 600; ++k) {
      p.tick += 1;
      p.utime += 1000;
      p.state = MotionState::kStopping;
      const double v0 = p.velocity[0];
      const double v1 = v0 > 0.0 ? std::max(0.0, v0 - 5.0 * kDt) : std::min(0.0, v0 + 5.0 * kDt);
      const double a = v0 == v1 ? 0.0 : (v1 - v0) / kDt;
      p.position += kDt * 0.5 * (p.velocity + Eigen::Vector2d(v1, -v1));
      p.velocity = Eigen::Vector2d(v1, -v1);
      p.acceleration = Eigen::Vector2d(a, -a);
      if (v1 == 0.0) p.state = MotionState::kIdle;
      r.points.push_back(p);
    }
    r.stops.push_back({1000, 1400, 0.2});
    return r;
  };
  Summary summary;
  ASSERT_EQ(check(good(), summary), "") << "a good recording";
  EXPECT_EQ(summary.stops, 1);
  const auto fails = [&](Recording r, const std::string& invariant) {
    Summary s;
    const std::string found = check(r, s);
    EXPECT_NE(found.find(invariant), std::string::npos)
        << "expected '" << invariant << "', got '" << found << "'";
  };
  {
    Recording r = good();
    r.points[500].position[0] += 1e-3;
    fails(r, "position and velocity disagree");
  }
  {
    Recording r = good();
    r.points[500].position[1] = kNan;
    fails(r, "non-finite");
  }
  {
    Recording r = good();
    r.points[500].acceleration[0] = 10.5;
    fails(r, "|a| above the limit");
  }
  {
    Recording r = good();
    r.points[500].velocity[1] = 1.0 + 1e-6;
    fails(r, "|v| above the limit");
  }
  {
    Recording r = good();
    r.limits.position_max[0] = 0.05;
    fails(r, "outside the position limits");
  }
  {
    Recording r = good();
    r.limits.groups[0].jerk = 10.0;
    fails(r, "|jerk| above the limit");
  }
  {
    Recording r = good();
    r.points.erase(r.points.begin() + 300, r.points.begin() + 310);
    r.points[300].position[0] += 0.02;
    fails(r, "position step across 11 ticks");
  }
  {
    Recording r = good();
    r.stops[0].deadline = 1010;
    fails(r, "not at rest by");
  }
  {
    Recording r = good();
    r.points.back().position[0] += 1e-9;
    r.points.back().velocity[0] = 1e-6;
    fails(r, "STOP applied after tick 1000");
  }
  {
    Recording r = good();
    r.points[1300].state = MotionState::kRunning;
    fails(r, "running at setpoint");
  }
  {
    Recording r = good();
    r.starts.push_back(1200);
    r.points[1300].state = MotionState::kRunning;
    Summary s;
    EXPECT_EQ(check(r, s), "") << "a START ends the STOP's watch";
  }
  {
    Recording r = good();
    r.refused_halts.push_back("stop: queue full");
    fails(r, "a halt refused");
  }
  {
    Recording r = good();
    r.duplicates_accepted.push_back("speed 0.777");
    fails(r, "a used sequence accepted");
  }
  {  // the commander silent 0.5 s with a timeout of 0.2 s: RUNNING after 0.2 + 0.25 s
    Recording r = good();
    r.commander_timeout = 0.2;
    r.watchdog_allowance = 0.25;
    r.heard = {1'000'000};
    fails(r, "with the commander silent");
    r.heard = {1'000'000, 1'400'000, 1'800'000};
    Summary s;
    EXPECT_EQ(check(r, s), "") << "heard every 0.4 s";
  }
  {  // SIGTERM: the stream must end at rest, in time, with exit 0 and a final status
    Recording r = good();
    r.stops.clear();
    r.signalled = true;
    r.signal_utime = r.points[1000].utime;
    r.shutdown_deadline = r.signal_utime + 600'000;
    r.exit_code = 0;
    r.final_status = true;
    Summary s;
    EXPECT_EQ(check(r, s), "") << "braked to rest in time";
    Recording late = r;
    late.shutdown_deadline = r.signal_utime + 10'000;
    fails(late, "s after SIGTERM, allowed");
    Recording moving = r;
    moving.points.resize(1100);
    fails(moving, "the stream ended moving after SIGTERM");
    Recording code = r;
    code.exit_code = -9;
    fails(code, "exit code -9");
    Recording silent = r;
    silent.final_status = false;
    fails(silent, "no final status");
  }
  {  // pose mode: a quaternion sign flip and a turn the angular velocity does not explain
    Recording r;
    r.limits.pose = true;
    r.limits.position_min = Eigen::Vector3d::Constant(-1.0);
    r.limits.position_max = Eigen::Vector3d::Constant(1.0);
    r.limits.groups = {{0.3, 2.0}, {1.0, 5.0}};
    r.limits.agreement = 2.0;
    for (int k = 0; k < 100; ++k) {
      StreamPoint p;
      p.tick = k + 1;
      p.utime = 1000 * p.tick;
      p.position = Eigen::Vector3d::Zero();
      p.velocity = p.acceleration = Eigen::Vector3d::Zero();
      r.points.push_back(p);
    }
    Summary s;
    ASSERT_EQ(check(r, s), "");
    Recording flip = r;
    for (std::size_t i = 50; i < flip.points.size(); ++i)
      flip.points[i].orientation.coeffs() *= -1.0;
    fails(flip, "a quaternion sign flip");
    Recording turn = r;
    for (std::size_t i = 50; i < turn.points.size(); ++i)
      turn.points[i].orientation = quaternion_exp(Eigen::Vector3d(0.0, 0.0, 5e-4));
    fails(turn, "angular");
    Recording unit = r;
    unit.points[10].orientation.coeffs() *= 1.001;
    fails(unit, "not a unit quaternion");
  }
}

// Random commands crossed with random faults against the real aldmpd (module comment), every
// seed of daemon_seeds(); rerun a failure with ALDMP_SAFETY_SEED=N.
void run_seeds(const char* mode,
               const std::function<std::string(unsigned, Tally&, Summary&)>& run) {
  const SeedRange range = daemon_seeds();
  Tally tally;
  Summary summary;
  for (unsigned seed = range.first; seed <= range.last; ++seed) {
    const std::string failure = run(seed, tally, summary);
    ASSERT_EQ(failure, "");
  }
  print_summary(mode, range.count(), tally, summary);
  EXPECT_GE(summary.stops, 1);
}

TEST(DaemonRandom, JointRandomCommandsCrossedWithRandomFaultsKeepEveryInvariant) {
  REQUIRE_NETWORK();
  run_seeds("joint mode (curve2d, robot loop)",
            [](unsigned seed, Tally& t, Summary& s) { return joint_run(seed, t, s, false); });
}

// The same on Drake's iiwa driver protocol and its clock: the one supervisor, the same faults.
TEST(DaemonRandom, IiwaDriverRandomCommandsCrossedWithRandomFaultsKeepEveryInvariant) {
  REQUIRE_NETWORK();
  run_seeds("joint mode, driver iiwa (curve2d)",
            [](unsigned seed, Tally& t, Summary& s) { return joint_run(seed, t, s, true); });
}

TEST(DaemonRandom, PoseRandomCommandsCrossedWithRandomFaultsKeepEveryInvariant) {
  REQUIRE_NETWORK();
  run_seeds("pose mode (reach, turn180)", pose_run);
}

}  // namespace
}  // namespace aldmp::test
