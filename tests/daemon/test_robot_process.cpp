// The robot in the loop with real processes: aldmpd --robot-state and aldmp_sim_robot, over
// udpm inside this test binary's private network namespace.
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/rollout.hpp"
#include "daemon_run.hpp"

namespace aldmp::test {
namespace {

// The robot loop's settings for these tests: a stale state is one older than 0.2 s (this
// shared 2-core VM stalls processes for tens of ms now and then; the default is 5 ticks).
const std::string kLoopConfig =
    "status_rate: 50\nmax_catch_up_ticks: 1000\n"
    "robot:\n  state: true\n  state_timeout: 0.2\n"
    "  tracking: {slow_from: 0.02, halt_at: 0.05, pause_beyond: 0.3, stop_beyond: 0.6}\n";

// One aldmp_sim_robot process.
class SimRobot {
 public:
  SimRobot(const std::string& folder, const Eigen::VectorXd& initial,
           std::vector<std::string> extra = {}) {
    std::ostringstream pose;
    pose.precision(17);
    for (Eigen::Index j = 0; j < initial.size(); ++j) pose << (j ? "," : "") << initial[j];
    std::vector<std::string> argv = {ALDMP_SIM_ROBOT, "--lcm-url", kUdpmUrl, "--initial",
                                     pose.str()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    child_ = spawn(argv, folder + "/sim_robot.log");
  }
  ~SimRobot() {
    if (child_.pid > 0) {
      kill(child_.pid, SIGKILL);
      wait_for(child_, 5);
    }
  }

 private:
  Child child_;
};

TEST(RobotProcess, NoSetpointBeforeTheRobotStateThenAHoldExactlyAtTheMeasuredPose) {
  REQUIRE_NETWORK();
  DaemonRun run("robot-wait", kLoopConfig);
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  run.pump(0.5);
  EXPECT_TRUE(run.setpoints.empty()) << "setpoints before any robot state";
  EXPECT_EQ(run.last_status.state, 7) << "WAITING";
  EXPECT_EQ(run.last_status.state_text, "waiting for the robot");
  EXPECT_TRUE(run.last_status.robot_state_enabled);
  const std::int64_t refused = run.send_start("curve2d");
  const auto ack = run.ack(refused);
  ASSERT_TRUE(ack);
  EXPECT_FALSE(ack->accepted);
  EXPECT_NE(ack->reason.find("waiting for the first robot state"), std::string::npos)
      << ack->reason;

  const Eigen::Vector2d pose(0.4375, -0.3125);  // exactly representable, far from the start
  SimRobot robot(run.folder(), pose);
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.size() > 200; }, 10.0)) << run.log();
  for (const auto& r : run.setpoints) {
    ASSERT_EQ(r.sample.position, pose);  // exactly
    ASSERT_EQ(r.sample.velocity, Eigen::Vector2d::Zero());
  }
  EXPECT_EQ(run.setpoints.front().joint_names, (std::vector<std::string>{"dof0", "dof1"}));
  ASSERT_TRUE(run.pump_until([&] { return run.last_status.robot_states_received > 100; }, 5.0));
  EXPECT_TRUE(run.last_status.robot_state_fresh);
  EXPECT_EQ(run.last_status.state_text, "idle");
  EXPECT_EQ(run.last_status.reason, "");
  EXPECT_EQ(run.last_status.measured_position, (std::vector<double>{pose[0], pose[1]}));
}

TEST(RobotProcess, StartsFromAFarPoseWithoutAJumpAndReachesTheGoal) {
  REQUIRE_NETWORK();
  DaemonRun run("robot-far", kLoopConfig);
  const Primitive& primitive = fitted("curve2d.csv");
  const Eigen::Vector2d far = primitive.data().start + Eigen::Vector2d(0.5, -0.4);
  SimRobot robot(run.folder(), far);
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.size() > 100 && run.statuses_ > 0; }, 10.0))
      << run.log();
  const std::int64_t start = run.send_start("curve2d");
  const auto ack = run.ack(start);
  ASSERT_TRUE(ack && ack->accepted) << (ack ? ack->reason : "no ack");
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.back().sample.state == 4; }, 10.0))
      << "not finished";
  run.pump(0.1);
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
  EXPECT_EQ(run.setpoints.front().sample.position, far);
  EXPECT_LT((run.setpoints.back().sample.position - primitive.data().goal).norm(), 1e-4);
  EXPECT_NEAR(run.last_status.progress, 1.0, 1e-9);
  EXPECT_LT(run.last_status.tracking_error, 1e-3) << "the robot followed";
}

TEST(RobotProcess, AHeldRobotStopsThePhaseAndTheMotionGoesOnAlongThePath) {
  REQUIRE_NETWORK();
  DaemonRun run("robot-hold", kLoopConfig);
  const Primitive& primitive = fitted("curve2d.csv");
  SimRobot robot(run.folder(), primitive.data().start,
                 {"--lag", "0.01", "--hold-at", "0.6", "--hold-for", "0.8"});
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.size() > 100 && run.statuses_ > 0; }, 10.0))
      << run.log();
  const auto ack = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(ack && ack->accepted) << (ack ? ack->reason : "no ack");
  bool slowed = false;
  double lowest_factor = 1.0;
  ASSERT_TRUE(run.pump_until(
      [&] {
        slowed = slowed || run.last_status.reason.find("phase stopping") != std::string::npos;
        lowest_factor = std::min(lowest_factor, run.last_status.phase_stop_factor);
        return run.setpoints.back().sample.state == 4;
      },
      15.0))
      << "not finished: " << run.last_status.reason;
  run.pump(0.1);
  EXPECT_TRUE(slowed) << "the status said why it slowed";
  EXPECT_EQ(lowest_factor, 0.0) << "the phase stopped";
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
  // Waited: a stretch of 0.4 s with the setpoints at rest while the robot was held.
  std::size_t longest = 0, current = 0;
  for (const auto& r : run.setpoints) {
    current = r.sample.state == 1 && r.sample.velocity.norm() < 1e-6 ? current + 1 : 0;
    longest = std::max(longest, current);
  }
  EXPECT_GT(longest, 400u) << "ticks at rest while running";
  // On the path of the primitive's own rollout.
  RolloutOptions options;
  const Trajectory reference = rollout(primitive, options);
  double off_path = 0.0;
  for (std::size_t i = 0; i < run.setpoints.size(); i += 10) {
    off_path = std::max(off_path,
                        distance_to_polyline(run.setpoints[i].sample.position, reference.position));
  }
  EXPECT_LT(off_path, 2e-3) << "of a path 2.11 long";
}

TEST(RobotProcess, AStaleRobotStateStopsTheMotionWithinTheLimits) {
  REQUIRE_NETWORK();
  DaemonRun run("robot-stale", kLoopConfig);
  const Primitive& primitive = fitted("curve2d.csv");
  SimRobot robot(run.folder(), primitive.data().start, {"--silent-after", "1.5"});
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.size() > 100 && run.statuses_ > 0; }, 10.0))
      << run.log();
  const auto ack = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(ack && ack->accepted) << (ack ? ack->reason : "no ack");
  ASSERT_TRUE(run.pump_until(
      [&] { return run.last_status.reason.find("stale") != std::string::npos; }, 5.0))
      << run.last_status.reason;
  EXPECT_NE(run.setpoints.back().sample.state, 4) << "stopped mid-motion, not finished";
  ASSERT_TRUE(run.pump_until([&] { return run.setpoints.back().sample.state == 0; }, 3.0))
      << "not idle";
  run.pump(0.2);
  EXPECT_EQ(run.setpoints.back().sample.velocity, Eigen::Vector2d::Zero());
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
  EXPECT_FALSE(run.last_status.robot_state_fresh);
  const auto refused = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(refused);
  EXPECT_FALSE(refused->accepted);
  EXPECT_NE(refused->reason.find("stale"), std::string::npos) << refused->reason;
}

TEST(RobotProcess, TwoDaemonsWithChannelPrefixesShareOneNetwork) {
  REQUIRE_NETWORK();
  const Primitive& primitive = fitted("curve2d.csv");
  DaemonRun a("robot-a", kLoopConfig + "robot_id: left\njoint_names: [x, y]\n", {},
              {"--channel-prefix", "LEFT_"}, kUdpmUrl, "LEFT_");
  DaemonRun b("robot-b", kLoopConfig, {}, {"--channel-prefix", "RIGHT_", "--robot-id", "right"},
              kUdpmUrl, "RIGHT_");
  int unprefixed = 0;
  lcm::LCM listener(kUdpmUrl);
  listener.subscribeFunction(
      "ALDMP_.*", +[](const lcm::ReceiveBuffer*, const std::string&, int* count) { ++*count; },
      &unprefixed);
  const Eigen::Vector2d right_pose = primitive.data().start + Eigen::Vector2d(0.1, 0.1);
  SimRobot left(a.folder(), primitive.data().start,
                {"--channel-prefix", "LEFT_", "--robot-id", "left"});
  SimRobot right(b.folder(), right_pose, {"--channel-prefix", "RIGHT_"});
  const auto both = [&](double seconds) {
    for (int k = 0; k < static_cast<int>(seconds / 0.01); ++k) {
      a.pump(0.005);
      b.pump(0.005);
      listener.handleTimeout(0);
    }
  };
  for (int k = 0; k < 500 && (a.setpoints.size() < 100 || b.setpoints.size() < 100); ++k)
    both(0.02);
  ASSERT_GE(a.setpoints.size(), 100u) << a.log();
  ASSERT_GE(b.setpoints.size(), 100u) << b.log();
  a.send_start("curve2d");
  for (int k = 0; k < 400 && (a.setpoints.empty() || a.setpoints.back().sample.state != 4); ++k)
    both(0.02);
  EXPECT_EQ(a.setpoints.back().sample.state, 4) << "the left robot's motion finished";
  EXPECT_EQ(a.setpoints.back().robot_id, "left");
  EXPECT_EQ(a.setpoints.back().joint_names, (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(b.setpoints.back().robot_id, "right");
  for (const auto& r : b.setpoints) {
    ASSERT_EQ(r.sample.position, right_pose) << "the right robot was never commanded";
  }
  EXPECT_EQ(a.last_status.robot_id, "left");
  EXPECT_EQ(unprefixed, 0) << "nothing on the unprefixed channels";
}

}  // namespace
}  // namespace aldmp::test

namespace aldmp::test {
namespace {

// sd_notify: with NOTIFY_SOCKET and WATCHDOG_USEC set (as systemd sets them for Type=notify
// and WatchdogSec), aldmpd says READY=1 once running, WATCHDOG=1 at half the interval while
// the tick advances, and STOPPING=1 on SIGTERM.
TEST(SystemdNotify, ReadyWatchdogAndStoppingReachTheNotifySocket) {
  REQUIRE_NETWORK();
  const std::string folder = temporary_folder("notify");
  const std::string path = folder + "/notify.sock";
  const int socket_fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(socket_fd, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::snprintf(address.sun_path, sizeof address.sun_path, "%s", path.c_str());
  ASSERT_EQ(::bind(socket_fd, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
  timeval timeout{0, 100000};
  setsockopt(socket_fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "200000", 1);
  std::vector<std::string> messages;
  {
    DaemonRun run("notify-daemon");
    ::unsetenv("NOTIFY_SOCKET");
    ::unsetenv("WATCHDOG_USEC");
    const auto receive_for = [&](double seconds) {
      const auto until = Clock::now() + std::chrono::milliseconds(static_cast<int>(seconds * 1000));
      char buffer[256];
      while (Clock::now() < until) {
        const ssize_t n = ::recv(socket_fd, buffer, sizeof buffer, 0);
        if (n > 0) messages.emplace_back(buffer, static_cast<std::size_t>(n));
        run.pump(0.001);
      }
    };
    receive_for(1.5);
    const auto code = run.stop(SIGTERM);
    EXPECT_EQ(code, 0);
    receive_for(0.3);
  }
  ::close(socket_fd);
  std::filesystem::remove_all(folder);
  ASSERT_FALSE(messages.empty());
  EXPECT_EQ(messages.front(), "READY=1");
  const auto watchdogs = std::count(messages.begin(), messages.end(), std::string("WATCHDOG=1"));
  EXPECT_GE(watchdogs, 5) << "every 0.1 s for about a second";
  EXPECT_EQ(messages.back(), "STOPPING=1");
}

}  // namespace
}  // namespace aldmp::test
