// The real aldmpd binary, started by the test, and clients over udpm inside the test binary's
// private network namespace: rate, equality with the offline Stepper and rollout, goal, no
// NaN, continuity across commands, rejections while the motion goes on, SIGTERM; the
// command-line client; the real-time fallback; configuration errors; lcm-spy's decoding.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>

#include <gtest/gtest.h>
#include <lcm/eventlog.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/executive_node.hpp"
#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_setpoint.hpp"
#include "aldmp/lcmt_status.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/rollout.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

using Clock = std::chrono::steady_clock;

// Limits far above the motion's own (configured, so none are derived): then the daemon is the
// offline Stepper and rollout exactly. (With the default derived limits the speed cap's rate
// bound holds the start ramp back slightly; HostileTraffic.* run with those.)
ExecutiveOptions wide_limits() {
  ExecutiveOptions options;
  options.limits.position_min = Eigen::Vector2d(-10, -10);
  options.limits.position_max = Eigen::Vector2d(10, 10);
  options.limits.velocity = Eigen::Vector2d(50, 50);
  options.limits.acceleration = Eigen::Vector2d(5000, 5000);
  options.max_catch_up_ticks = 1000;
  return options;
}
constexpr const char* kWideLimits =
    "status_rate: 20\nmax_catch_up_ticks: 1000\n"
    "limits: {position_min: [-10, -10], position_max: [10, 10], velocity: [50, 50],\n"
    "         acceleration: [5000, 5000]}\n";

TEST(DaemonProcess, FollowsCommandsExactlyLikeTheOfflineStepper) {
  REQUIRE_NETWORK();
  DaemonRun run("daemon", kWideLimits);
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const Primitive& curve = fitted("curve2d.csv");
  const std::vector<double> moved_goal = {curve.data().goal[0] + 0.1, curve.data().goal[1] - 0.1};

  const std::int64_t start = run.send_start("curve2d");
  const auto started = run.ack(start);
  ASSERT_TRUE(started && started->accepted) << (started ? started->reason : "no ack");
  const auto started_at = Clock::now();
  run.pump(0.5);
  const std::int64_t goal = run.send_goal(moved_goal);
  run.pump(0.2);
  const std::int64_t wrong_dofs = run.send_goal({0.1, 0.2, 0.3});
  const std::int64_t not_finite = run.send_goal({0.1, std::numeric_limits<double>::infinity()});
  const std::int64_t unknown = run.send_start("nothere");
  run.pump(0.2);
  const std::int64_t pause = run.send_phase(lcmt_phase_command::PAUSE);
  run.pump(0.4);
  const std::int64_t resume = run.send_phase(lcmt_phase_command::RESUME);
  run.pump_until([&] { return seconds_since(started_at) >= 2.2; }, 5.0);
  ASSERT_TRUE(run.pump_until(
      [&] {
        return !run.setpoints.empty() &&
               run.setpoints.back().sample.state == static_cast<int>(MotionState::kFinished);
      },
      10.0))
      << "the motion did not finish";
  run.pump(0.1);
  // SIGTERM submits a STOP of its own (sender 0): the replay below ends before it.
  const std::int64_t last_tick_before_signal = run.setpoints.back().sample.tick;
  const std::optional<int> code = run.stop(SIGTERM);
  ASSERT_TRUE(code.has_value()) << "aldmpd did not exit after SIGTERM";
  EXPECT_EQ(*code, 0) << run.log();
  EXPECT_TRUE(run.final_status) << "a final status before exiting";
  EXPECT_TRUE(run.last_status.shutting_down);

  // Rejections, with the reason, on receipt; the motion went on (checked below: it is the
  // offline motion of the accepted commands only).
  for (const auto& [sequence, expected] : std::vector<std::pair<std::int64_t, std::string>>{
           {wrong_dofs, "wrong number of degrees of freedom: goal has 3 values"},
           {not_finite, "NaN or Inf in the command: goal[1] = inf"},
           {unknown, "unknown primitive: 'nothere'"}}) {
    const auto a = run.ack(sequence, 0.0);
    ASSERT_TRUE(a) << sequence;
    EXPECT_FALSE(a->accepted);
    EXPECT_NE(a->reason.find(expected), std::string::npos) << a->reason;
  }
  for (const std::int64_t sequence : {goal, pause, resume}) {
    const auto a = run.ack(sequence, 0.0);
    ASSERT_TRUE(a && a->accepted) << sequence << (a ? a->reason : " no ack");
  }
  EXPECT_EQ(run.last_status.commands_rejected, 3);
  EXPECT_EQ(run.last_status.commands_accepted, 5) << "4 and the STOP of the SIGTERM";

  std::vector<Sample> samples;
  for (const auto& r : run.setpoints) {
    if (r.sample.tick <= last_tick_before_signal) samples.push_back(r.sample);
  }

  // Rate: >= 98 % of the ticks of 2 s arrive, and the ticks advance with the wall clock. The
  // best 2 s window of the ~4 s run counts: this shared VM stalls for tens of ms about once a
  // minute (cyclictest sees it too, docs/daemon.md), which no daemon can prevent.
  double best = 0.0;
  double best_span = 0.0;
  const auto& got = run.setpoints;
  std::size_t end = 0;
  for (std::size_t begin = 0; begin < got.size(); ++begin) {
    const auto window_end = got[begin].when + std::chrono::seconds(2);
    if (window_end > got.back().when) break;
    while (end < got.size() && got[end].when < window_end) ++end;
    const double count = static_cast<double>(end - begin);
    if (count > best) {
      best = count;
      best_span = static_cast<double>(got[end - 1].sample.tick - got[begin].sample.tick + 1);
    }
  }
#if defined(ALDMP_SANITIZED)
  // An ASan/UBSan daemon is several times slower per tick and not a real-time program: the
  // rate is asserted in the normal build only (CI runs both).
  EXPECT_GT(best, 0.0);
  EXPECT_GT(best_span, 0.0);
#else
  EXPECT_GE(best, 0.98 * 2000.0) << "setpoints received in the best 2 s";
  EXPECT_GE(best, 0.99 * best_span) << "ticks lost";
  EXPECT_NEAR(best_span, 2000.0, 40.0) << "ticks per 2 s of wall time";
#endif

  // No NaN, ever; continuous across every command (relative to the motion's own steps).
  for (const Sample& s : samples) {
    ASSERT_TRUE(s.position.allFinite() && s.velocity.allFinite() && s.acceleration.allFinite());
  }
  const Continuity c = continuity(samples, 1e-3);
  EXPECT_LE(c.position, 0.02 * c.position_step);
  EXPECT_LE(c.velocity, 0.05 * c.velocity_step);

  // Equal to the offline Stepper with the same commands after the same ticks.
  const auto tick_of = [&](std::int64_t sequence) { return run.ack(sequence, 0.0)->tick; };
  std::vector<Applied> applied = {
      {tick_of(start), make_start(start, 0)},
      {tick_of(goal), make_goal(goal, Eigen::Map<const Eigen::VectorXd>(moved_goal.data(), 2))},
      {tick_of(pause), make_command(CommandKind::kPause, pause)},
      {tick_of(resume), make_command(CommandKind::kResume, resume)},
  };
  const std::vector<Sample> reference =
      replay({curve}, wide_limits(), applied, samples.back().tick);
  EXPECT_LE(deviation(samples, reference), 1e-9);
  // Until the goal change it is aldmp::rollout of the primitive.
  const Trajectory offline = rollout(curve);
  double rollout_worst = 0.0;
  int compared = 0;
  for (const Sample& s : samples) {
    const std::int64_t k = s.tick - tick_of(start);
    if (k < 1 || s.tick > tick_of(goal)) continue;
    rollout_worst = std::max(
        rollout_worst, (s.position - offline.position.row(k).transpose()).cwiseAbs().maxCoeff());
    ++compared;
  }
  EXPECT_GT(compared, 300);
  EXPECT_LE(rollout_worst, 1e-9);

  // It reached the moved goal.
  EXPECT_LE((samples.back().position - Eigen::Map<const Eigen::VectorXd>(moved_goal.data(), 2))
                .cwiseAbs()
                .maxCoeff(),
            1e-5);
  EXPECT_NE(run.log().find("stopped after"), std::string::npos) << run.log();
}

TEST(DaemonProcess, CommandLineClientSendsAndEchoes) {
  REQUIRE_NETWORK();
  DaemonRun run("cli");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const std::string url = std::string("--lcm-url=") + kUdpmUrl;
  std::string out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "start", "curve2d", url}, out), 0) << out;
  EXPECT_NE(out.find("accepted #1 start curve2d"), std::string::npos) << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "goal", "0.1", url}, out), 1) << out;
  EXPECT_NE(out.find("rejected #1 goal: wrong number of degrees of freedom"), std::string::npos)
      << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "goal", "--goal=0.2,0.9", url}, out), 0) << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "speed", "0.5", url}, out), 0) << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "pause", url}, out), 0) << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "pause", url}, out), 0)
      << "paused again: a no-op, accepted: " << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "speed", "1e6", url}, out), 1) << out;
  EXPECT_NE(
      out.find(
          "speed scale above limits.max_speed_scale: value = 1000000, limits.max_speed_scale = 2"),
      std::string::npos)
      << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "resume", url}, out), 0) << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "seek", "0.5", url}, out), 0) << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "jump", url}, out), 2) << out;

  EXPECT_EQ(run_command({ALDMP_CLI, "echo", "--count", "3", url}, out), 0) << out;
  std::istringstream lines(out);
  std::string line;
  int setpoints = 0;
  while (std::getline(lines, line)) {
    ++setpoints;
    for (const char* key : {"\"utime\":", "\"tick\":", "\"phase\":", "\"position\":[",
                            "\"velocity\":[", "\"acceleration\":[", "\"type\":\"lcmt_setpoint\""}) {
      EXPECT_NE(line.find(key), std::string::npos) << key << " in " << line;
    }
    EXPECT_EQ(line.front(), '{');
    EXPECT_EQ(line.back(), '}');
  }
  EXPECT_EQ(setpoints, 3);
  EXPECT_EQ(run_command({ALDMP_CLI, "echo", "--channel", "ALDMP_STATUS", "--count", "1", url}, out),
            0);
  for (const char* key : {"\"ticks\":", "\"deadline_misses\":", "\"decode_errors_target\":0",
                          "\"commands_rejected\":2", "\"realtime_scheduling\":", "\"acks\":[",
                          "\"velocity_limits_source\":\"derived: 1.5 x the primitives' peak |v| at "
                          "speed scale 2\""}) {
    EXPECT_NE(out.find(key), std::string::npos) << key << " in " << out;
  }
  EXPECT_EQ(
      run_command(
          {ALDMP_CLI, "echo", "--channel", "NOBODY", "--count", "1", "--timeout", "0.3", url}, out),
      1);
  const std::optional<int> code = run.stop(SIGINT);
  ASSERT_TRUE(code);
  EXPECT_EQ(*code, 0) << "SIGINT ends it cleanly too";
}

TEST(DaemonProcess, WithoutRealTimePermissionItRunsAndSaysSo) {
  REQUIRE_NETWORK();
  // As root, drop to nobody (no CAP_SYS_NICE, RLIMIT_RTPRIO 0, small RLIMIT_MEMLOCK); an
  // unprivileged test binary is in that situation already.
  std::string out;
  std::vector<std::string> prefix;
  if (geteuid() == 0 && run_command({"/usr/bin/setpriv", "--reuid=65534", "--regid=65534",
                                     "--clear-groups", "/bin/true"},
                                    out) == 0) {
    prefix = {"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"};
  }
  DaemonRun run("nort", "status_rate: 20\n", prefix);
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const bool fifo = run.last_status.realtime_scheduling != 0;
  if (!prefix.empty() || geteuid() != 0) {
    EXPECT_FALSE(fifo) << "SCHED_FIFO without permission?";
  }
  if (!fifo) {
    EXPECT_NE(run.last_status.realtime_note.find("SCHED_FIFO priority 80 refused"),
              std::string::npos)
        << run.last_status.realtime_note;
    EXPECT_NE(run.log().find("real time: SCHED_OTHER"), std::string::npos) << run.log();
  }
  const std::int64_t start = run.send_start("curve2d");
  const auto a = run.ack(start);
  ASSERT_TRUE(a && a->accepted);
  run.pump(0.3);
  EXPECT_GT(run.setpoints.size(), 200u) << "it runs";
  const std::optional<int> code = run.stop(SIGTERM);
  ASSERT_TRUE(code);
  EXPECT_EQ(*code, 0) << run.log();
}

TEST(DaemonProcess, RefusesBadStartsWithAMessage) {
  const std::string folder = temporary_folder("badconfig");
  save_primitive(fitted("curve2d.csv"), folder + "/curve2d.yaml");
  std::ofstream(folder + "/bad.yaml") << "rate: 1000\nrealtime:\n  priority: 150\n";
  std::ofstream(folder + "/limits.yaml") << "limits:\n  velocity: [1, 2, 3]\n";
  std::string out;
  EXPECT_EQ(
      run_command(
          {ALDMPD, "--config", folder + "/bad.yaml", "--primitive", folder + "/curve2d.yaml"}, out),
      1);
  EXPECT_NE(out.find("bad.yaml:3: realtime.priority: must be in 1..99, got 150"), std::string::npos)
      << out;
  EXPECT_EQ(run_command({ALDMPD, "--config", folder + "/limits.yaml", "--primitive",
                         folder + "/curve2d.yaml", "--check"},
                        out),
            1);
  EXPECT_NE(out.find("limits.yaml:2: limits.velocity has 3 values, the primitives have 2"),
            std::string::npos)
      << out;
  // Values that only loading can check still name the file, the line and the key.
  std::ofstream(folder + "/paths.yaml") << "rate: 1000\nprimitives:\n  - curve2d.yaml\n  - gone\n";
  EXPECT_EQ(run_command({ALDMPD, "--config", folder + "/paths.yaml", "--check"}, out), 1);
  EXPECT_NE(out.find("paths.yaml:4: primitives[1]: " + folder +
                     "/gone: no such primitive file or folder"),
            std::string::npos)
      << out;
  std::ofstream(folder + "/initial.yaml")
      << "primitives: curve2d.yaml\ninitial_position: [0, 0, 0]\n";
  EXPECT_EQ(run_command({ALDMPD, "--config", folder + "/initial.yaml", "--check"}, out), 1);
  EXPECT_NE(out.find("initial.yaml:2: initial_position: has 3 values, the primitives have 2"),
            std::string::npos)
      << out;
  std::ofstream(folder + "/outside.yaml")
      << "primitives: curve2d.yaml\nlimits: {position_min: [-1, -1], position_max: [1, 1]}\n"
         "initial_position: [50, 0]\n";
  EXPECT_EQ(run_command({ALDMPD, "--config", folder + "/outside.yaml", "--check"}, out), 1);
  EXPECT_NE(
      out.find(
          "outside.yaml:3: initial_position: executive: the initial position [0] = 50 is outside"),
      std::string::npos)
      << out;
  EXPECT_EQ(run_command({ALDMPD}, out), 1);
  EXPECT_NE(out.find("no primitives"), std::string::npos) << out;
  EXPECT_EQ(run_command({ALDMPD, "--primitive", folder + "/none.yaml"}, out), 1);
  EXPECT_NE(out.find("none.yaml: no such primitive file or folder"), std::string::npos) << out;
  EXPECT_EQ(
      run_command({ALDMPD, "--primitive", folder + "/curve2d.yaml", "--lcm-url", "bogus://x"}, out),
      1);
  EXPECT_NE(out.find("cannot open LCM at 'bogus://x'"), std::string::npos) << out;
  // tcpq: the cause is named (nothing listens at the address), not udpm's multicast route.
  EXPECT_EQ(run_command({ALDMPD, "--primitive", folder + "/curve2d.yaml", "--lcm-url",
                         "tcpq://127.0.0.1:1"},
                        out),
            1);
  EXPECT_NE(out.find("connecting to 127.0.0.1:1: Connection refused (tcpq needs LCM's TCP service"),
            std::string::npos)
      << out;
  EXPECT_EQ(run_command({ALDMPD, "--frobnicate"}, out), 2);
  EXPECT_NE(out.find("unknown argument '--frobnicate'"), std::string::npos) << out;
  EXPECT_EQ(run_command({ALDMPD, "--primitive", folder + "/curve2d.yaml", "--check"}, out), 0)
      << out;
  std::filesystem::remove_all(folder);
}

// Reads an LCM log with the C API and decodes its setpoints with the C++ types.
std::vector<std::pair<std::int64_t, std::vector<double>>> setpoints_in_log(
    const std::string& path) {
  std::vector<std::pair<std::int64_t, std::vector<double>>> out;
  lcm_eventlog_t* log = lcm_eventlog_create(path.c_str(), "r");
  if (log == nullptr) return out;
  while (lcm_eventlog_event_t* event = lcm_eventlog_read_next_event(log)) {
    lcmt_setpoint m;
    if (std::string(event->channel) == "ALDMP_SETPOINT" &&
        m.decode(event->data, 0, static_cast<int>(event->datalen)) >= 0) {
      out.emplace_back(m.tick, m.position);
    }
    lcm_eventlog_free_event(event);
  }
  lcm_eventlog_destroy(log);
  return out;
}

TEST(DaemonProcess, TheTypesJarDecodesItsLoggedTrafficLikeLcmSpy) {
  REQUIRE_NETWORK();
  DaemonRun run("spy");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const std::string log = run.folder() + "/traffic.lcm";
  Child logger = spawn({LCM_LOGGER, "--quiet", std::string("--lcm-url=") + kUdpmUrl, log},
                       run.folder() + "/logger.log");
  run.pump(0.5);
  const std::int64_t start = run.send_start("curve2d");
  ASSERT_TRUE(run.ack(start));
  run.send_phase(lcmt_phase_command::SPEED, 0.8);
  run.pump(0.5);
  kill(logger.pid, SIGINT);
  ASSERT_TRUE(wait_for(logger, 5.0)) << read_file(run.folder() + "/logger.log");
  ASSERT_EQ(run.stop(SIGTERM), 0);

  std::string out;
  const int code = run_command(
      {JAVA, "-cp", std::string(LCM_JAR) + ":" + LCMTYPES_JAR + ":" + DECODE_JAR, "DecodeLog", log},
      out, 60.0);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("undecodable 0"), std::string::npos) << out;
  for (const char* expected :
       {"channel ALDMP_SETPOINT aldmp.lcmt_setpoint", "channel ALDMP_STATUS aldmp.lcmt_status",
        "channel ALDMP_TARGET aldmp.lcmt_target_command",
        "channel ALDMP_PHASE aldmp.lcmt_phase_command"}) {
    EXPECT_NE(out.find(expected), std::string::npos) << expected << "\n" << out.substr(0, 2000);
  }
  // The same values as the C++ decoding of the same log, event by event.
  const auto expected = setpoints_in_log(log);
  ASSERT_GT(expected.size(), 500u);
  std::istringstream lines(out);
  std::string line;
  std::size_t i = 0;
  std::size_t mismatches = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("setpoint ", 0) != 0) continue;
    std::istringstream fields(line.substr(9));
    std::int64_t tick = 0;
    fields >> tick;
    std::vector<double> position;
    std::string number;
    while (fields >> number) position.push_back(std::strtod(number.c_str(), nullptr));
    if (i >= expected.size() || expected[i].first != tick || expected[i].second != position)
      ++mismatches;
    ++i;
  }
  EXPECT_EQ(i, expected.size());
  EXPECT_EQ(mismatches, 0u);
}

}  // namespace
}  // namespace aldmp::test
