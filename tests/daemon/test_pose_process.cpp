// aldmpd in pose mode (issue 15), the real binary with a client over udpm inside the test
// binary's private network namespace: a pose primitive fitted from examples/poses/reach.csv,
// prefixed channels, configured frames and limits; a pose goal and the phase commands; the
// received lcmt_pose_setpoints are unit, finite, continuous, within the limits and reach the
// goal; bad pose targets are refused with their reason; lcm-spy's decoding of the traffic;
// the configurations pose mode refuses.
#include <signal.h>
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_pose_setpoint.hpp"
#include "aldmp/lcmt_pose_target.hpp"
#include "aldmp/lcmt_status.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/quaternion.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kLinearVelocity = 0.3, kLinearAcceleration = 2.0;
constexpr double kAngularVelocity = 1.0, kAngularAcceleration = 5.0;
constexpr const char* kPrefix = "R1_";

std::string pose_config() {
  std::ostringstream text;
  text << "status_rate: 20\nmax_catch_up_ticks: 1000\nchannel_prefix: " << kPrefix
       << "\nrobot_id: arm1\nframe_id: base\nchild_frame_id: flange\n"
       << "pose_limits: {linear_velocity: " << kLinearVelocity
       << ", linear_acceleration: " << kLinearAcceleration
       << ", angular_velocity: " << kAngularVelocity
       << ", angular_acceleration: " << kAngularAcceleration << "}\n";
  return text.str();
}

const PosePrimitive& reach() {
  static const PosePrimitive primitive = [] {
    PoseFitOptions options;
    options.name = "reach";
    return fit_pose(read_pose_csv(std::string(ALDMP_SOURCE_DIR) + "/examples/poses/reach.csv"),
                    options);
  }();
  return primitive;
}

struct Received {
  lcmt_pose_setpoint message;
  Clock::time_point when;
};

class PoseRun {
 public:
  explicit PoseRun(const std::string& tag, const std::string& config = pose_config())
      : folder_(temporary_folder(tag)), lcm_(kUdpmUrl) {
    std::filesystem::permissions(folder_, std::filesystem::perms::all);
    save_pose_primitive(reach(), folder_ + "/reach.yaml");
    std::ofstream(folder_ + "/aldmpd.yaml") << config;
    lcm_.subscribe<lcmt_pose_setpoint>(
        std::string(kPrefix) + "ALDMP_POSE_SETPOINT",
        [this](const lcm::ReceiveBuffer*, const std::string&, const lcmt_pose_setpoint* m) {
          setpoints.push_back({*m, Clock::now()});
        });
    lcm_.subscribe<lcmt_status>(
        std::string(kPrefix) + "ALDMP_STATUS",
        [this](const lcm::ReceiveBuffer*, const std::string&, const lcmt_status* m) {
          last_status = *m;
          ++statuses;
          for (const lcmt_ack& a : m->acks) {
            if (a.sender == kSender) acks[a.sequence] = a;
          }
        });
    daemon_ = spawn({ALDMPD, "--config", folder_ + "/aldmpd.yaml", "--primitive",
                     folder_ + "/reach.yaml", "--lcm-url", kUdpmUrl},
                    folder_ + "/aldmpd.log");
  }
  ~PoseRun() {
    if (daemon_.pid > 0) {
      kill(daemon_.pid, SIGKILL);
      wait_for(daemon_, 5);
    }
    std::filesystem::remove_all(folder_);
  }
  const std::string& folder() const { return folder_; }
  std::string log() const { return read_file(folder_ + "/aldmpd.log"); }

  template <typename Predicate>
  bool pump_until(Predicate done, double timeout) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(timeout));
    while (!done()) {
      if (Clock::now() >= until) return false;
      lcm_.handleTimeout(2);
    }
    return true;
  }
  void pump(double seconds) {
    pump_until([] { return false; }, seconds);
  }

  // START (no goal: the primitive's) or SET_GOAL with a goal pose.
  std::int64_t send_target(std::int8_t action, const std::optional<Pose>& goal,
                           const std::array<double, 4>* raw_orientation = nullptr) {
    lcmt_pose_target m{};
    m.sender = kSender;
    m.sequence = ++sequence_;
    m.action = action;
    m.primitive = action == lcmt_pose_target::START ? "reach" : "";
    m.has_start = false;
    m.start_orientation[0] = 1.0;
    m.has_goal = goal.has_value();
    if (goal) {
      for (int i = 0; i < 3; ++i) m.goal_position[i] = goal->position[i];
      const Eigen::Quaterniond& q = goal->orientation;
      const std::array<double, 4> wxyz{q.w(), q.x(), q.y(), q.z()};
      for (int i = 0; i < 4; ++i)
        m.goal_orientation[i] = raw_orientation ? (*raw_orientation)[i] : wxyz[i];
    }
    lcm_.publish(std::string(kPrefix) + "ALDMP_POSE_TARGET", &m);
    return m.sequence;
  }
  std::int64_t send_phase(std::int8_t action, double value = 0.0) {
    lcmt_phase_command m{};
    m.sender = kSender;
    m.sequence = ++sequence_;
    m.action = action;
    m.value = value;
    lcm_.publish(std::string(kPrefix) + "ALDMP_PHASE", &m);
    return m.sequence;
  }
  std::optional<lcmt_ack> ack(std::int64_t sequence, double timeout = 3.0) {
    pump_until([&] { return acks.count(sequence) != 0; }, timeout);
    const auto found = acks.find(sequence);
    return found == acks.end() ? std::nullopt : std::optional<lcmt_ack>(found->second);
  }
  std::optional<int> stop() {
    kill(daemon_.pid, SIGTERM);
    std::optional<int> code;
    pump_until(
        [&] {
          int status = 0;
          if (waitpid(daemon_.pid, &status, WNOHANG) != daemon_.pid) return false;
          daemon_.pid = -1;
          code = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
          return true;
        },
        5.0);
    pump(0.1);
    return code;
  }

  static constexpr std::int64_t kSender = 1515;
  std::vector<Received> setpoints;
  std::map<std::int64_t, lcmt_ack> acks;
  lcmt_status last_status;
  int statuses = 0;

 private:
  std::string folder_;
  lcm::LCM lcm_;
  Child daemon_;
  std::int64_t sequence_ = 0;
};

Eigen::Vector3d vec(const double* v) { return Eigen::Vector3d(v[0], v[1], v[2]); }
Eigen::Quaterniond quat(const double* q) { return Eigen::Quaterniond(q[0], q[1], q[2], q[3]); }

TEST(PoseDaemonProcess, RunsAPosePrimitiveWithinTheLimitsToAMovedGoal) {
  REQUIRE_NETWORK();
  PoseRun run("pose");
  ASSERT_TRUE(run.pump_until([&] { return run.statuses > 0; }, 10.0)) << run.log();
  const std::string log_file = run.folder() + "/traffic.lcm";
  Child logger = spawn({LCM_LOGGER, "--quiet", std::string("--lcm-url=") + kUdpmUrl, log_file},
                       run.folder() + "/logger.log");
  run.pump(0.3);

  // The goal moved by (0.05, -0.05, 0.03) and turned 30 degrees further about x.
  const PosePrimitiveData& d = reach().data();
  Pose moved;
  moved.position = d.goal.position + Eigen::Vector3d(0.05, -0.05, 0.03);
  moved.orientation =
      (quaternion_exp(Eigen::Vector3d(0.5 * 0.5235987755982988, 0.0, 0.0)) * d.goal.orientation)
          .normalized();

  const std::int64_t start = run.send_target(lcmt_pose_target::START, std::nullopt);
  const auto started = run.ack(start);
  ASSERT_TRUE(started && started->accepted) << (started ? started->reason : "no ack") << run.log();
  run.pump(0.6);
  const std::int64_t goal = run.send_target(lcmt_pose_target::SET_GOAL, moved);
  const std::array<double, 4> not_unit{2.0, 0.0, 0.0, 0.0};
  const std::int64_t refused_norm = run.send_target(lcmt_pose_target::SET_GOAL, moved, &not_unit);
  const std::array<double, 4> nan{std::nan(""), 0.0, 0.0, 1.0};
  const std::int64_t refused_nan = run.send_target(lcmt_pose_target::SET_GOAL, moved, &nan);
  run.pump(0.3);
  const std::int64_t pause = run.send_phase(lcmt_phase_command::PAUSE);
  run.pump(0.5);
  const std::int64_t resume = run.send_phase(lcmt_phase_command::RESUME);
  run.pump(0.3);
  const std::int64_t speed = run.send_phase(lcmt_phase_command::SPEED, 0.7);
  run.pump(0.3);
  const std::int64_t seek =
      run.send_phase(lcmt_phase_command::SEEK_PHASE, 0.9);  // back along the path
  ASSERT_TRUE(run.pump_until(
      [&] {
        return !run.setpoints.empty() &&
               run.setpoints.back().message.state == static_cast<int>(MotionState::kFinished);
      },
      20.0))
      << "the motion did not finish\n"
      << run.log();
  const std::int64_t stop = run.send_phase(lcmt_phase_command::STOP);
  run.pump(0.2);
  kill(logger.pid, SIGINT);
  ASSERT_TRUE(wait_for(logger, 5.0)) << read_file(run.folder() + "/logger.log");
  const std::optional<int> code = run.stop();
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << run.log();

  for (const std::int64_t sequence : {goal, pause, resume, speed, seek, stop}) {
    const auto a = run.ack(sequence, 0.0);
    ASSERT_TRUE(a && a->accepted) << sequence << (a ? ": " + a->reason : " no ack");
  }
  const auto norm_ack = run.ack(refused_norm, 0.0);
  ASSERT_TRUE(norm_ack);
  EXPECT_FALSE(norm_ack->accepted);
  EXPECT_NE(norm_ack->reason.find("goal orientation |q| = 2"), std::string::npos)
      << norm_ack->reason;
  const auto nan_ack = run.ack(refused_nan, 0.0);
  ASSERT_TRUE(nan_ack);
  EXPECT_FALSE(nan_ack->accepted);
  EXPECT_NE(nan_ack->reason.find("goal.qw = nan"), std::string::npos) << nan_ack->reason;

  // The status in pose mode.
  EXPECT_EQ(run.last_status.num_dofs, 7);
  ASSERT_EQ(run.last_status.joint_names.size(), 7u);
  EXPECT_EQ(run.last_status.joint_names[3], "qw");
  EXPECT_EQ(run.last_status.primitive, "reach");
  EXPECT_NE(run.last_status.velocity_limits_source.find("|v| <= 0.3 m/s"), std::string::npos)
      << run.last_status.velocity_limits_source;

  const auto& got = run.setpoints;
  ASSERT_GT(got.size(), 2000u);
  const double dt = 1e-3;
  double worst_norm = 0.0, worst_v = 0.0, worst_a = 0.0, worst_w = 0.0, worst_alpha = 0.0;
  double worst_step = 0.0, worst_turn = 0.0, worst_dv = 0.0, worst_dw = 0.0;
  int sign_flips = 0;
  std::size_t consecutive = 0;
  for (std::size_t k = 0; k < got.size(); ++k) {
    const lcmt_pose_setpoint& m = got[k].message;
    EXPECT_EQ(m.frame_id, "base");
    EXPECT_EQ(m.child_frame_id, "flange");
    EXPECT_EQ(m.robot_id, "arm1");
    for (const double* values : {m.position, m.linear_velocity, m.angular_velocity,
                                 m.linear_acceleration, m.angular_acceleration}) {
      ASSERT_TRUE(vec(values).allFinite()) << "tick " << m.tick;
    }
    ASSERT_TRUE(quat(m.orientation).coeffs().allFinite()) << "tick " << m.tick;
    worst_norm = std::max(worst_norm, std::abs(quat(m.orientation).norm() - 1.0));
    worst_v = std::max(worst_v, vec(m.linear_velocity).norm());
    worst_a = std::max(worst_a, vec(m.linear_acceleration).norm());
    worst_w = std::max(worst_w, vec(m.angular_velocity).norm());
    worst_alpha = std::max(worst_alpha, vec(m.angular_acceleration).norm());
    if (k == 0 || got[k - 1].message.tick + 1 != m.tick) continue;
    const lcmt_pose_setpoint& p = got[k - 1].message;
    ++consecutive;
    worst_step = std::max(worst_step, (vec(m.position) - vec(p.position)).norm());
    worst_turn = std::max(worst_turn, angle_between(quat(m.orientation), quat(p.orientation)));
    worst_dv = std::max(worst_dv, (vec(m.linear_velocity) - vec(p.linear_velocity)).norm());
    worst_dw = std::max(worst_dw, (vec(m.angular_velocity) - vec(p.angular_velocity)).norm());
    if (quat(m.orientation).dot(quat(p.orientation)) < 0.0) ++sign_flips;
  }
  std::printf(
      "pose setpoints: %zu (%zu consecutive pairs); max |q|-1 %.2e, |v| %.4f, |a| %.4f, |omega| "
      "%.4f, "
      "|omega_dot| %.4f; per tick: step %.3e, turn %.3e, dv %.3e, dw %.3e\n",
      got.size(), consecutive, worst_norm, worst_v, worst_a, worst_w, worst_alpha, worst_step,
      worst_turn, worst_dv, worst_dw);
  // The continuity checks below need pairs of consecutive ticks; a gap between two received
  // setpoints may only be a tick the daemon itself skipped (a late wake-up, counted in its
  // status), never a setpoint lost on the way. An ASan/UBSan daemon is not a real-time program
  // and skips many ticks on a loaded machine, so there only the coverage is asserted.
  EXPECT_GT(consecutive, 1000u) << "too few consecutive setpoints to check continuity";
#if !defined(ALDMP_SANITIZED)
  std::int64_t missing = 0;
  for (std::size_t k = 1; k < got.size(); ++k)
    missing += got[k].message.tick - got[k - 1].message.tick - 1;
  EXPECT_LE(missing, run.last_status.skipped_ticks) << "setpoints were lost on the way";
#endif
  EXPECT_LE(worst_norm, 1e-12);
  EXPECT_EQ(sign_flips, 0) << "published quaternions are sign continuous";
  constexpr double kSlack = 1.0 + 1e-6;
  EXPECT_LE(worst_v, kLinearVelocity * kSlack);
  EXPECT_LE(worst_a, kLinearAcceleration * kSlack);
  EXPECT_LE(worst_w, kAngularVelocity * kSlack);
  EXPECT_LE(worst_alpha, kAngularAcceleration * kSlack);
  // Continuous: per tick at most v_max dt of travel and a_max dt of velocity change.
  EXPECT_LE(worst_step, kLinearVelocity * dt * kSlack);
  EXPECT_LE(worst_turn, kAngularVelocity * dt * kSlack);
  EXPECT_LE(worst_dv, kLinearAcceleration * dt * kSlack);
  EXPECT_LE(worst_dw, kAngularAcceleration * dt * kSlack);
  // The limits bind: the demonstration's own peak speed is above them (0.42 m/s, 1.5 rad/s).
  EXPECT_GT(worst_v, 0.8 * kLinearVelocity);
  EXPECT_GT(worst_w, 0.8 * kAngularVelocity);
  // It reached the moved goal.
  const lcmt_pose_setpoint& last = got.back().message;
  EXPECT_LE((vec(last.position) - moved.position).norm(), 1e-3);
  EXPECT_LE(angle_between(quat(last.orientation), moved.orientation), 2e-3);
  EXPECT_LE(vec(last.linear_velocity).norm(), 1e-3);
  std::printf("at the end: position error %.2e m, angle error %.2e rad, limit interventions %lld\n",
              (vec(last.position) - moved.position).norm(),
              angle_between(quat(last.orientation), moved.orientation),
              static_cast<long long>(run.last_status.limit_interventions));

  // lcm-spy's decoding (lcm.spy.LCMTypeDatabase over the types jar) of the logged traffic.
  std::string out;
  EXPECT_EQ(run_command({JAVA, "-cp", std::string(LCM_JAR) + ":" + LCMTYPES_JAR + ":" + DECODE_JAR,
                         "DecodeLog", log_file},
                        out, 60.0),
            0)
      << out;
  EXPECT_NE(out.find("undecodable 0"), std::string::npos) << out;
  for (const char* expected : {"channel R1_ALDMP_POSE_SETPOINT aldmp.lcmt_pose_setpoint",
                               "channel R1_ALDMP_POSE_TARGET aldmp.lcmt_pose_target",
                               "channel R1_ALDMP_STATUS aldmp.lcmt_status"}) {
    EXPECT_NE(out.find(expected), std::string::npos) << expected << "\n" << out.substr(0, 2000);
  }
}

TEST(PoseDaemonProcess, RefusesWhatPoseModeDoesNotSupport) {
  const std::string folder = temporary_folder("poseconfig");
  save_pose_primitive(reach(), folder + "/reach.yaml");
  std::ofstream(folder + "/robot.yaml") << "rate: 1000\nrobot:\n  state: true\n";
  std::ofstream(folder + "/limits.yaml") << "limits:\n  velocity: [1, 1, 1]\n";
  std::ofstream(folder + "/bad_limits.yaml") << "pose_limits:\n  angular_velocity: -1\n";
  std::string out;
  EXPECT_EQ(run_command({ALDMPD, "--config", folder + "/robot.yaml", "--primitive",
                         folder + "/reach.yaml", "--check"},
                        out),
            1);
  EXPECT_NE(
      out.find(
          "robot.yaml:3: robot.state: the robot in the loop is not supported with pose primitives"),
      std::string::npos)
      << out;
  EXPECT_EQ(
      run_command({ALDMPD, "--primitive", folder + "/reach.yaml", "--robot-state", "--check"}, out),
      1);
  EXPECT_NE(out.find("robot.state (--robot-state): the robot in the loop is not supported"),
            std::string::npos)
      << out;
  EXPECT_EQ(run_command({ALDMPD, "--config", folder + "/limits.yaml", "--primitive",
                         folder + "/reach.yaml", "--check"},
                        out),
            1);
  EXPECT_NE(out.find("limits.yaml:"), std::string::npos) << out;
  EXPECT_NE(out.find("limits: per-DOF joint limits"), std::string::npos) << out;
  EXPECT_EQ(run_command({ALDMPD, "--config", folder + "/bad_limits.yaml", "--primitive",
                         folder + "/reach.yaml", "--check"},
                        out),
            1);
  EXPECT_NE(out.find("bad_limits.yaml:2: pose_limits.angular_velocity"), std::string::npos) << out;
  // One kind per daemon.
  save_primitive(fitted("curve2d.csv"), folder + "/curve2d.yaml");
  EXPECT_EQ(run_command({ALDMPD, "--primitive", folder + "/curve2d.yaml", "--primitive",
                         folder + "/reach.yaml", "--check"},
                        out),
            1);
  EXPECT_NE(out.find("reach.yaml: a pose primitive, but " + folder +
                     "/curve2d.yaml is a joint-space one"),
            std::string::npos)
      << out;
  EXPECT_EQ(run_command({ALDMPD, "--primitive", folder + "/reach.yaml", "--check"}, out), 0) << out;
  EXPECT_NE(out.find("pose limits: |v| <= "), std::string::npos) << out;
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace aldmp::test
