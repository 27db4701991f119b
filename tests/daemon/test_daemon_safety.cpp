// The daemon's side of issue 21 (a safety layer the robot can trust): halts outside the
// sequence checks, what feeds the commander watchdog, lost outcomes in the status and the
// setpoint sender in process over memq://; LCM's channel-name limit, a stalled tcpq hub and
// the shutdown that brakes to rest with the real aldmpd.
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <thread>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/daemon_config.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/setpoint_sender.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

// The executive and its LCM side in one process: the real tick thread, the node spun here.
class MemqRig {
 public:
  explicit MemqRig(const ExecutiveOptions& options)
      : lcm_("memq://"),
        publisher_(lcm_, channels_.setpoint, {fitted("curve2d.csv").name()}, 2),
        executive_({fitted("curve2d.csv")}, options, publisher_),
        node_(lcm_, executive_, channels_, 50.0, RealtimeReport{}) {
    executive_.begin(clock_.now(), epoch_microseconds());
    tick_thread_ = std::thread([this] { executive_.run(clock_, stop_); });
  }
  ~MemqRig() {
    stop_ = true;
    tick_thread_.join();
  }
  void spin_for(double seconds) {
    const auto until =
        Clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(1e6 * seconds));
    while (Clock::now() < until) node_.spin_once(2);
  }
  void target(const RawTarget& m) {
    const std::vector<std::uint8_t> bytes = encode(m);
    lcm_.publish(channels_.target, bytes.data(), static_cast<unsigned>(bytes.size()));
  }
  void start(std::int64_t sender, std::int64_t sequence) {
    RawTarget m;
    m.sender = sender;
    m.sequence = sequence;
    target(m);
  }
  void phase(std::int64_t sender, std::int64_t sequence, std::int8_t action, double value = 0.0) {
    const std::vector<std::uint8_t> bytes = encode_phase(sender, sequence, action, value);
    lcm_.publish(channels_.phase, bytes.data(), static_cast<unsigned>(bytes.size()));
  }
  // The newest acknowledgement of (sender, sequence), after spinning for it up to 2 s.
  std::optional<Ack> ack(std::int64_t sender, std::int64_t sequence) {
    const auto until = Clock::now() + std::chrono::seconds(2);
    while (Clock::now() < until) {
      for (const Ack& a : node_.acks()) {
        if (a.sender == sender && a.sequence == sequence) return a;
      }
      node_.spin_once(2);
    }
    return std::nullopt;
  }
  double commander_age() const { return executive_.robot_report().commander_age; }
  Executive& executive() { return executive_; }
  ExecutiveNode& node() { return node_; }

 private:
  lcm::LCM lcm_;
  Channels channels_;
  LcmSetpointPublisher publisher_;
  Executive executive_;
  ExecutiveNode node_;
  MonotonicClock clock_;
  std::atomic<bool> stop_{false};
  std::thread tick_thread_;
};

// Defect 8: a STOP with sequence INT64_MAX locked its sender out ("out of sequence").
TEST(DaemonSafety, HaltsNeitherCheckNorMoveTheSendersSequence) {
  MemqRig rig(ExecutiveOptions{});
  rig.start(5, 1);
  const auto started = rig.ack(5, 1);
  ASSERT_TRUE(started && started->accepted) << (started ? started->reason : "no ack");
  rig.phase(5, std::numeric_limits<std::int64_t>::max(), lcmt_phase_command::STOP);
  const auto stopped = rig.ack(5, std::numeric_limits<std::int64_t>::max());
  ASSERT_TRUE(stopped && stopped->accepted) << (stopped ? stopped->reason : "no ack");
  rig.phase(5, 0, lcmt_phase_command::PAUSE);  // a halt at an old sequence: accepted too
  const auto paused = rig.ack(5, 0);
  ASSERT_TRUE(paused && paused->command == "pause") << (paused ? paused->command : "no ack");
  EXPECT_TRUE(paused->accepted) << paused->reason;
  EXPECT_EQ(rig.node().intake().senders().last(5), 1) << "the halts moved the sequence";
  rig.start(5, 2);
  const auto again = rig.ack(5, 2);
  ASSERT_TRUE(again.has_value());
  EXPECT_TRUE(again->accepted) << again->reason;
  // A sender that only ever halted is not known: its halts took no sequence.
  rig.phase(6, 1000, lcmt_phase_command::STOP);
  ASSERT_TRUE(rig.ack(6, 1000).has_value());
  EXPECT_FALSE(rig.node().intake().senders().known(6));
  rig.start(6, 1);
  const auto first = rig.ack(6, 1);
  ASSERT_TRUE(first.has_value());
  EXPECT_TRUE(first->accepted) << first->reason;
}

// Defect 7 (the feed): any decodable message from any sender, rejected ones too, fed
// robot.commander_timeout. Only accepted commands and HEARTBEATs of known senders do now.
TEST(DaemonSafety, OnlyAcceptedCommandsAndKnownHeartbeatsFeedTheCommanderWatchdog) {
  ExecutiveOptions options;
  options.robot.commander_timeout = 60.0;  // watched (the age is reported), never trips here
  MemqRig rig(options);
  rig.spin_for(0.3);
  ASSERT_GE(rig.commander_age(), 0.25);
  // Rejected on receipt, or from a stranger: none of them says a commander is alive.
  RawTarget unknown;
  unknown.sender = 8;
  unknown.primitive = "no-such-primitive";
  rig.target(unknown);
  rig.phase(7, 1, lcmt_phase_command::HEARTBEAT);    // nobody knows sender 7
  rig.phase(7, 2, lcmt_phase_command::SPEED, -1.0);  // out of range
  const auto refused = rig.ack(8, 1);
  ASSERT_TRUE(refused && !refused->accepted);
  const auto out_of_range = rig.ack(7, 2);
  ASSERT_TRUE(out_of_range && !out_of_range->accepted);
  EXPECT_GE(rig.commander_age(), 0.25)
      << "a rejected command or a stranger's heartbeat fed the watchdog";
  rig.start(9, 1);
  const auto accepted = rig.ack(9, 1);
  ASSERT_TRUE(accepted && accepted->accepted);
  EXPECT_LT(rig.commander_age(), 0.1) << "an accepted command feeds it";
  rig.spin_for(0.3);
  const double before = rig.commander_age();
  ASSERT_GE(before, 0.25);
  rig.phase(9, 0, lcmt_phase_command::SPEED, 0.5);  // out of sequence
  const auto late = rig.ack(9, 0);
  ASSERT_TRUE(late && !late->accepted);
  EXPECT_EQ(late->code, Rejection::kOutOfSequence);
  rig.phase(7, 3, lcmt_phase_command::HEARTBEAT);  // still a stranger
  rig.spin_for(0.05);
  EXPECT_GE(rig.commander_age(), before)
      << "a rejected command or a stranger's heartbeat fed the watchdog";
  rig.phase(9, 7, lcmt_phase_command::HEARTBEAT);  // the commander is alive
  rig.spin_for(0.05);
  EXPECT_LT(rig.commander_age(), 0.1) << "a known sender's heartbeat feeds it";
}

// Outcomes the tick could not hand back were counted, never published.
TEST(DaemonSafety, LostOutcomesArePublished) {
  MemqRig rig(ExecutiveOptions{});
  // 300 commands the tick answers, with nobody draining the answers (128 fit).
  for (int k = 0; k < 300; ++k) {
    Command command = make_command(CommandKind::kSpeed, k + 1, 0.5);
    while (!rig.executive().submit(command))
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  const auto until = Clock::now() + std::chrono::seconds(3);
  while (rig.executive().counters().lost_outcomes < 300 - 128 && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const std::int64_t lost = rig.executive().counters().lost_outcomes;
  EXPECT_EQ(lost, 300 - 128);
  EXPECT_EQ(rig.node().make_status(false).lost_outcomes, lost);
}

// The tick's side of the setpoint sender: wait-free, counts what a stalled transport costs.
TEST(DaemonSafety, SetpointSenderDropsTheNewestWhenFullAndCountsFailures) {
  REQUIRE_NETWORK();
  lcm::LCM lcm(kUdpmUrl);  // udpm checks channel names (memq does not)
  ASSERT_TRUE(lcm.good());
  lcmt_phase_command message{};
  // A channel name LCM refuses: every publish fails, on the sender thread.
  SetpointSender sender(lcm.getUnderlyingLCM(), std::string(70, 'C'),
                        static_cast<std::size_t>(message.getEncodedSize()));
  for (int k = 0; k < 100; ++k) sender.send(message);
  EXPECT_TRUE(sender.flush(std::chrono::seconds(2)));
  EXPECT_EQ(sender.failures(), 100);
  EXPECT_EQ(sender.dropped(), 0);
  // Faster than any sender thread can empty it: drops, never a wait.
  const auto start = Clock::now();
  for (std::size_t k = 0; k < 20 * SetpointSender::kSlots; ++k) sender.send(message);
  EXPECT_LT(seconds_since(start), 0.05);
  EXPECT_TRUE(sender.flush(std::chrono::seconds(2)));
  EXPECT_EQ(sender.failures() + sender.dropped(),
            100 + 20 * static_cast<std::int64_t>(SetpointSender::kSlots));
}

// Defect 9: a prefix that made a channel name longer than LCM's 63 bytes was accepted (the
// daemon then waited for ever, or printed LCM's error from the tick thread).
TEST(DaemonSafety, ChannelNamesBeyondLcmsLimitAreRefusedBeforeLcmIsOpened) {
  const std::string folder = temporary_folder("channels");
  save_primitive(fitted("curve2d.csv"), folder + "/curve2d.yaml");
  const std::string prefix(47, 'P');  // + ALDMP_ROBOT_STATE = 64 bytes
  std::string out;
  // Nothing listens at tcpq://127.0.0.1:1: opening LCM would fail with status 1.
  const std::vector<std::string> argv = {
      ALDMPD, "--primitive", folder + "/curve2d.yaml", "--channel-prefix",
      prefix, "--lcm-url",   "tcpq://127.0.0.1:1"};
  EXPECT_EQ(run_command(argv, out), 2) << out;
  EXPECT_NE(out.find("channels.robot_state: the channel name '" + prefix +
                     "ALDMP_ROBOT_STATE' is 64 bytes with "
                     "channel_prefix '" +
                     prefix + "' (47 bytes); LCM allows at most 63 bytes"),
            std::string::npos)
      << out;
  EXPECT_EQ(out.find("cannot open LCM"), std::string::npos) << out;
  std::vector<std::string> check = argv;
  check.push_back("--check");
  EXPECT_EQ(run_command(check, out), 2) << out;
  EXPECT_NE(out.find("channels.robot_state"), std::string::npos) << out;
  // A channel named in the configuration: its line. 63 bytes are within the limit.
  const auto check_status_channel = [&](std::size_t length) {
    std::ofstream(folder + "/aldmpd.yaml")
        << "channels:\n  status: " << std::string(length, 'S') << "\n";
    const int code = run_command({ALDMPD, "--config", folder + "/aldmpd.yaml", "--primitive",
                                  folder + "/curve2d.yaml", "--channel-prefix", "R1_", "--check"},
                                 out);
    return code;
  };
  EXPECT_EQ(check_status_channel(60), 0) << out;
  EXPECT_EQ(check_status_channel(61), 2) << out;
  EXPECT_NE(
      out.find("aldmpd.yaml:2: channels.status: the channel name 'R1_" + std::string(61, 'S') +
               "' is 64 bytes with channel_prefix 'R1_' (3 bytes); LCM allows at most 63 bytes"),
      std::string::npos)
      << out;
  std::filesystem::remove_all(folder);
}

// Defect 10: a SIGSTOPped tcpq hub held the tick in a blocking send (compute max 25 s). Small
// TCP buffers in this test's own network namespace make a 1.5 s stall fill them at once.
TEST(DaemonSafety, AStalledTcpqHubCostsSetpointsNeverTicks) {
  REQUIRE_NETWORK();
  for (const char* key : {"/proc/sys/net/ipv4/tcp_wmem", "/proc/sys/net/ipv4/tcp_rmem"}) {
    std::ofstream(key) << "4096 8192 16384\n";
  }
  ASSERT_EQ(read_file("/proc/sys/net/ipv4/tcp_wmem"), "4096\t8192\t16384\n");
  const TcpHub hub("stall");
  ASSERT_TRUE(hub.listening()) << hub.log();
  {
    DaemonRun run("stall", "status_rate: 20\ntiming_window: 10000\n", {}, {}, hub.url());
    ASSERT_TRUE(run.wait_until_up()) << run.log();
    const auto started = run.ack(run.send_start("curve2d"));
    ASSERT_TRUE(started && started->accepted);
    run.pump(0.3);
    kill(hub.pid(), SIGSTOP);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    kill(hub.pid(), SIGCONT);
    // The statuses stalled too: wait for those made after the stall.
    ASSERT_TRUE(run.pump_until([&] { return run.last_status.ticks > 2300; }, 10.0)) << run.log();
    const lcmt_status& s = run.last_status;
    std::printf(
        "after a 1.5 s hub stall: compute max %.0f us, %lld deadline misses, %lld skipped ticks, "
        "%lld setpoints dropped, %lld publish failures\n",
        s.compute_max_us, static_cast<long long>(s.deadline_misses),
        static_cast<long long>(s.skipped_ticks), static_cast<long long>(s.dropped_setpoints),
        static_cast<long long>(s.publish_failures));
    EXPECT_LT(s.compute_max_us, 20'000.0) << "the tick waited on the socket";
    EXPECT_LT(s.skipped_ticks, 200);
    EXPECT_GT(s.dropped_setpoints, 500) << "the stall cost setpoints, counted";
    const auto code = run.stop(SIGTERM);
    EXPECT_TRUE(code && *code == 0) << run.log();
    EXPECT_NE(run.log().find(" dropped (the transport is behind)"), std::string::npos)
        << "logged" << run.log();
  }
}

// Defect 6: SIGTERM mid-motion cut the stream at |v| 1.48. Now it brakes along the path
// within the limits, statuses go on, and the last status says it is shutting down.
TEST(DaemonSafety, SigtermMidMotionBrakesToRestWithinTheLimits) {
  REQUIRE_NETWORK();
  DaemonRun run("sigterm", "status_rate: 50\nmax_catch_up_ticks: 1000\n");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  std::string echo;
  EXPECT_EQ(run_command({ALDMP_CLI, "echo", "--channel", "ALDMP_STATUS", "--count", "1",
                         "--timeout", "5", std::string("--lcm-url=") + kUdpmUrl},
                        echo),
            0)
      << echo;
  EXPECT_NE(echo.find("\"lost_outcomes\":0"), std::string::npos) << echo;
  EXPECT_NE(echo.find("\"dropped_setpoints\":0"), std::string::npos) << echo;
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  ASSERT_TRUE(run.pump_until(
      [&] { return !run.setpoints.empty() && run.setpoints.back().sample.velocity.norm() > 1.0; },
      5.0))
      << "at speed";
  const std::size_t at_signal = run.setpoints.size();
  const double speed = run.setpoints.back().sample.velocity.norm();
  const auto code = run.stop(SIGTERM);
  ASSERT_TRUE(code.has_value()) << run.log();
  EXPECT_EQ(*code, 0) << run.log();
  ASSERT_GT(run.setpoints.size(), at_signal);
  const Sample& last = run.setpoints.back().sample;
  std::printf("SIGTERM at |v| %.3f: %zu setpoints after it, the last at |v| %.2e, state %d\n",
              speed, run.setpoints.size() - at_signal, last.velocity.norm(), last.state);
  EXPECT_LT(last.velocity.norm(), 1e-3) << "the stream ended at speed";
  EXPECT_NE(last.state, static_cast<int>(MotionState::kRunning));
  EXPECT_TRUE(run.final_status);
  EXPECT_NE(run.last_status.reason.find("shutting down"), std::string::npos)
      << run.last_status.reason;
  EXPECT_NE(run.last_status.state_text, "running");
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
  const std::string log = run.log();
  EXPECT_NE(log.find("SIGTERM: braking to rest along the path"), std::string::npos) << log;
  EXPECT_NE(log.find("at rest"), std::string::npos) << log;
}

// While it brakes for a shutdown, nothing but STOP and PAUSE is taken: a commander's START
// after the signal is refused and the stream still ends at rest.
TEST(DaemonSafety, CommandsDuringTheShutdownBrakeAreRefused) {
  REQUIRE_NETWORK();
  DaemonRun run("shutdown-start", "status_rate: 50\nmax_catch_up_ticks: 1000\n");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  ASSERT_TRUE(run.pump_until(
      [&] { return !run.setpoints.empty() && run.setpoints.back().sample.velocity.norm() > 1.0; },
      5.0))
      << "at speed";
  kill(run.pid(), SIGTERM);
  run.pump(0.02);
  const auto restart = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(restart.has_value()) << "every command is answered, also while shutting down\n"
                                   << run.log();
  EXPECT_FALSE(restart->accepted);
  EXPECT_NE(restart->reason.find("shutting down"), std::string::npos) << restart->reason;
  const auto code = run.stop(0);
  ASSERT_TRUE(code.has_value()) << run.log();
  EXPECT_EQ(*code, 0);
  EXPECT_LT(run.setpoints.back().sample.velocity.norm(), 1e-3) << "the stream ended at speed";
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
}

TEST(DaemonSafety, ASecondSignalExitsAtOnceWithAFinalStatus) {
  REQUIRE_NETWORK();
  DaemonRun run("sigint2", "status_rate: 50\n");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  run.pump(0.3);
  kill(run.pid(), SIGINT);
  const auto signalled = Clock::now();
  run.pump(0.02);  // two signals at once would be one
  const auto code = run.stop(SIGINT);
  EXPECT_LT(seconds_since(signalled), 1.5);
  ASSERT_TRUE(code.has_value()) << run.log();
  EXPECT_EQ(*code, 0) << run.log();
  EXPECT_TRUE(run.final_status);
  EXPECT_NE(run.last_status.reason.find("shutting down"), std::string::npos)
      << run.last_status.reason;
  EXPECT_NE(run.log().find("SIGINT again: exiting at once"), std::string::npos) << run.log();
}

}  // namespace
}  // namespace aldmp::test
