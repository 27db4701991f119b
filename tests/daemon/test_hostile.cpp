// aldmpd under hostile and mistaken traffic, with the real daemon over udpm in the test's
// private network namespace: malformed counts, a lockout by a huge sequence, concurrent
// senders, absurd values, a far goal, an explicit start away from the setpoint, an
// implausible primitive and a short flood. In every case the daemon stays up and commandable
// and every setpoint it publishes stays finite and within the limits it reports in force.
#include <signal.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/primitive_io.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

constexpr std::int64_t kInt64Max = std::numeric_limits<std::int64_t>::max();

// The exit code of a child that has ended, or nullopt while it runs (it is not killed).
std::optional<int> poll_exit(Child& child) {
  int status = 0;
  if (child.pid <= 0 || waitpid(child.pid, &status, WNOHANG) != child.pid) return std::nullopt;
  child.pid = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

// Setpoints received in the last `seconds` of the run.
// How far the setpoint stream went on after `tick`: the tick span of the setpoints received
// since (the daemon's ticks follow the wall clock, so this holds however late this loaded test
// process reads them) and how many arrived.
struct StreamAfter {
  std::int64_t span = 0;
  std::size_t received = 0;
};
StreamAfter stream_after(const DaemonRun& run, std::int64_t tick) {
  StreamAfter s;
  for (const auto& r : run.setpoints) {
    if (r.sample.tick <= tick) continue;
    ++s.received;
    s.span = std::max(s.span, r.sample.tick - tick);
  }
  return s;
}

// The deviation of the run from the executive replayed offline with `applied`.
double deviation_from_replay(const std::vector<Sample>& samples,
                             const std::vector<Applied>& applied) {
  return deviation(
      samples, replay({fitted("curve2d.csv")}, ExecutiveOptions{}, applied, samples.back().tick));
}

TEST(HostileTraffic, MalformedCountsNeitherKillNorGrowIt) {
  REQUIRE_NETWORK();
  DaemonRun run("malformed");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const std::int64_t start = run.send_start("curve2d");
  const auto started = run.ack(start);
  ASSERT_TRUE(started && started->accepted);
  run.pump(0.2);
  ASSERT_FALSE(run.setpoints.empty());
  const std::int64_t tick_before = run.setpoints.back().sample.tick;
  const long rss_before = resident_kb(run.pid());
  int sent = 0;
  for (const std::int32_t count : {-1, 1 << 30, std::numeric_limits<std::int32_t>::max()}) {
    RawTarget a;
    a.sender = 9;
    a.num_start = count;
    RawTarget b;
    b.sender = 9;
    b.action = 2;
    b.primitive = "";
    b.num_goal = count;
    b.goal = {0.1, 0.2};
    RawTarget c;
    c.sender = 9;
    c.num_query = count;
    for (const RawTarget& m : {a, b, c}) {
      run.publish_raw("ALDMP_TARGET", encode(m));
      ++sent;
    }
  }
  RawTarget truncated;
  truncated.drop_last = 5;
  run.publish_raw("ALDMP_TARGET", encode(truncated));
  RawTarget fingerprint;
  fingerprint.wrong_fingerprint = true;
  run.publish_raw("ALDMP_TARGET", encode(fingerprint));
  run.publish_raw("ALDMP_PHASE", encode_phase(9, 1, 1, 0.0, false, 4));
  run.publish_raw("ALDMP_PHASE", std::vector<std::uint8_t>(3, 0xff));
  run.pump(0.5);
  ASSERT_TRUE(run.alive()) << run.log();
  const StreamAfter after_hostile = stream_after(run, tick_before);
  EXPECT_GE(after_hostile.span, 400) << "the setpoint stream goes on";
  EXPECT_GE(after_hostile.received, 200u) << "the setpoint stream goes on";
  const long rss_after = resident_kb(run.pid());
  EXPECT_LT(rss_after - rss_before, 4096) << "RSS " << rss_before << " -> " << rss_after << " kB";
  // Still commandable, by the same client.
  const std::int64_t pause = run.send_phase(lcmt_phase_command::PAUSE);
  const auto paused = run.ack(pause);
  ASSERT_TRUE(paused && paused->accepted) << (paused ? paused->reason : "no ack");
  run.pump(0.3);
  EXPECT_EQ(run.last_status.decode_errors_target, sent + 2);
  EXPECT_EQ(run.last_status.decode_errors_phase, 2);
  const std::vector<Sample> samples = run.samples();
  EXPECT_EQ(check_bounded(samples, run.last_status), "");
  // The malformed messages changed nothing.
  EXPECT_LE(
      deviation_from_replay(samples, {{started->tick, make_start(start, 0)},
                                      {paused->tick, make_command(CommandKind::kPause, pause)}}),
      1e-9);
  const std::optional<int> code = run.stop(SIGTERM);
  ASSERT_TRUE(code);
  EXPECT_EQ(*code, 0) << "SIGTERM after the attack exits cleanly: " << run.log();
}

TEST(HostileTraffic, AHugeSequenceLocksNobodyOut) {
  REQUIRE_NETWORK();
  DaemonRun run("lockout");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  // Rejected with INT64_MAX: it changes nothing, the next command with sequence 1 is fresh.
  run.set_next_sequence(kInt64Max);
  const std::int64_t bad = run.send_goal({std::numeric_limits<double>::quiet_NaN(), 0.0});
  EXPECT_EQ(bad, kInt64Max);
  const auto refused = run.ack(bad);
  ASSERT_TRUE(refused && !refused->accepted);
  run.set_next_sequence(1);
  const std::int64_t start = run.send_start("curve2d");
  const auto started = run.ack(start);
  ASSERT_TRUE(started && started->accepted) << (started ? started->reason : "no ack");
  // Accepted with INT64_MAX: this sender can send nothing later ...
  run.set_next_sequence(kInt64Max);
  const auto speed = run.ack(run.send_phase(lcmt_phase_command::SPEED, 0.8));
  ASSERT_TRUE(speed && speed->accepted) << (speed ? speed->reason : "no ack");
  run.set_next_sequence(2);
  const auto resume = run.ack(run.send_phase(lcmt_phase_command::RESUME));
  ASSERT_TRUE(resume);
  EXPECT_NE(resume->reason.find("out of sequence"), std::string::npos) << resume->reason;
  // ... but pause and stop, which are honored whatever the sequence, ...
  const auto pause = run.ack(run.send_phase(lcmt_phase_command::PAUSE));
  ASSERT_TRUE(pause && pause->accepted) << (pause ? pause->reason : "no ack");
  // ... and every other sender, which has its own sequence.
  run.set_sender(78);
  const auto other = run.ack(run.send_phase(lcmt_phase_command::RESUME));
  ASSERT_TRUE(other && other->accepted) << (other ? other->reason : "no ack");
  run.pump(0.3);
  // The command-line client (a new sender each run) stops it.
  std::string out;
  EXPECT_EQ(run_command({ALDMP_CLI, "send", "stop", std::string("--lcm-url=") + kUdpmUrl}, out), 0)
      << out;
  EXPECT_NE(out.find("accepted #1 stop"), std::string::npos) << out;
  ASSERT_TRUE(run.pump_until([&] { return run.last_status.state == lcmt_setpoint::IDLE; }, 3.0));
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
}

TEST(HostileTraffic, ConcurrentSendersGetTheirOwnAcknowledgements) {
  REQUIRE_NETWORK();
  DaemonRun run("concurrent");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  const std::string url = std::string("--lcm-url=") + kUdpmUrl;
  for (int round = 0; round < 5; ++round) {
    std::vector<Child> children;
    for (const char* speed : {"0.9", "1.1"}) {
      const std::string log = run.folder() + "/send" + std::to_string(round) + speed + ".log";
      children.push_back(spawn({ALDMP_CLI, "send", "speed", speed, url}, log));
    }
    for (Child& child : children) {
      run.pump(0.01);
      std::optional<int> code;
      for (int k = 0; k < 1000 && !code; ++k) {  // keep receiving while waiting
        code = poll_exit(child);
        run.pump(0.005);
      }
      if (!code) wait_for(child, 0.1);
      ASSERT_TRUE(code) << "aldmp send hung";
      const std::string out = read_file(child.log);
      EXPECT_EQ(*code, 0) << out;
      EXPECT_NE(out.find("accepted #1 speed"), std::string::npos) << out;
    }
  }
}

TEST(HostileTraffic, AbsurdValuesAreRefusedAndTheSetpointsStayBounded) {
  REQUIRE_NETWORK();
  DaemonRun run("absurd");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  run.pump(0.2);
  const auto reason = [&](std::int64_t sequence) {
    const auto a = run.ack(sequence);
    return !a ? std::string("no ack") : a->accepted ? std::string("accepted") : a->reason;
  };
  EXPECT_NE(
      reason(run.send_phase(lcmt_phase_command::SPEED, 1e6)).find("above limits.max_speed_scale"),
      std::string::npos);
  EXPECT_NE(
      reason(run.send_phase(lcmt_phase_command::SPEED, 1e308)).find("above limits.max_speed_scale"),
      std::string::npos);
  EXPECT_NE(reason(run.send_goal({1e308, 0.0})).find("outside the position limits"),
            std::string::npos);
  EXPECT_NE(
      reason(run.send_goal({100.0, -100.0})).find("outside the position limits: goal[0] = 100"),
      std::string::npos);
  EXPECT_NE(reason(run.send_phase(lcmt_phase_command::SEEK_PHASE, 1e308)).find("out of range"),
            std::string::npos);
  EXPECT_NE(reason(run.send_phase(lcmt_phase_command::SEEK_ARC_LENGTH, -5.0)).find("out of range"),
            std::string::npos);
  EXPECT_EQ(reason(run.send_phase(lcmt_phase_command::SPEED, 2.0)), "accepted") << "the top speed";
  ASSERT_TRUE(run.pump_until(
      [&] {
        return !run.setpoints.empty() &&
               run.setpoints.back().sample.state == lcmt_setpoint::FINISHED;
      },
      10.0));
  run.pump(0.1);
  EXPECT_EQ(check_bounded(run.samples(), run.last_status), "");
  EXPECT_EQ(run.last_status.limit_interventions, 0) << "bounded by design, not by the guard";
  EXPECT_NE(run.last_status.position_limits_source.find("derived"), std::string::npos);
}

TEST(HostileTraffic, AFarGoalKeepsTheAccelerationLimit) {
  REQUIRE_NETWORK();
  DaemonRun run("fargoal");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  run.pump(0.3);
  // The far corner of the position range in force.
  const lcmt_status limits = run.last_status;
  std::vector<double> far;
  for (std::size_t j = 0; j < 2; ++j) {
    far.push_back(limits.position_max[j] -
                  0.01 * (limits.position_max[j] - limits.position_min[j]));
  }
  const auto moved = run.ack(run.send_goal(far));
  ASSERT_TRUE(moved && moved->accepted) << (moved ? moved->reason : "no ack");
  ASSERT_TRUE(run.pump_until(
      [&] {
        return !run.setpoints.empty() &&
               run.setpoints.back().sample.state == lcmt_setpoint::FINISHED;
      },
      20.0))
      << "did not arrive";
  run.pump(0.1);
  const std::vector<Sample> samples = run.samples();
  EXPECT_EQ(check_bounded(samples, run.last_status), "");
  EXPECT_EQ(run.last_status.limit_interventions, 0);
  EXPECT_LE((samples.back().position - Eigen::Map<const Eigen::VectorXd>(far.data(), 2)).norm(),
            1e-4);
}

TEST(HostileTraffic, AStartAwayFromTheSetpointApproachesFirst) {
  REQUIRE_NETWORK();
  DaemonRun run("approach");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const Primitive& curve = fitted("curve2d.csv");
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  ASSERT_TRUE(run.pump_until(
      [&] {
        return !run.setpoints.empty() &&
               run.setpoints.back().sample.state == lcmt_setpoint::FINISHED;
      },
      10.0));
  // From the goal, start again at the primitive's own start: an approach move, then the motion.
  lcmt_target_command m{};
  m.sender = run.sender();
  m.sequence = 100;
  m.action = lcmt_target_command::START;
  m.primitive = "curve2d";
  m.start_position = {curve.data().start[0], curve.data().start[1]};
  m.num_start = 2;
  run.lcm().publish("ALDMP_TARGET", &m);
  const auto again = run.ack(100, 3.0);
  ASSERT_TRUE(again && again->accepted) << (again ? again->reason : "no ack");
  ASSERT_TRUE(run.pump_until(
      [&] {
        return run.setpoints.back().sample.tick > again->tick + 50 &&
               run.setpoints.back().sample.state == lcmt_setpoint::FINISHED;
      },
      20.0));
  const std::vector<Sample> samples = run.samples();
  EXPECT_EQ(check_bounded(samples, run.last_status), "");
  const Continuity c = continuity(samples, 1e-3);
  EXPECT_LE(c.position, 0.02 * c.position_step);
  bool approached = false;
  bool ran_after = false;
  for (const Sample& s : samples) {
    if (s.tick <= again->tick) continue;
    approached = approached || s.state == lcmt_setpoint::APPROACHING;
    ran_after = ran_after || (approached && s.state == lcmt_setpoint::RUNNING);
  }
  EXPECT_TRUE(approached);
  EXPECT_TRUE(ran_after);
  EXPECT_EQ(run.last_status.limit_interventions, 0);
}

TEST(HostileTraffic, AnImplausiblePrimitiveIsRefusedAtLoad) {
  const std::string folder = temporary_folder("implausible");
  PrimitiveData data = fitted("curve2d.csv").data();
  data.name = "wild";
  data.weights *= 1e300;
  save_primitive(Primitive(data), folder + "/wild.yaml");
  std::string out;
  EXPECT_EQ(run_command({ALDMPD, "--check", "--primitive", folder + "/wild.yaml"}, out), 1) << out;
  EXPECT_NE(out.find("wild.yaml"), std::string::npos) << out;
  EXPECT_EQ(run_command({ALDMP_CLI, "inspect", folder + "/wild.yaml"}, out), 1) << out;
  std::filesystem::remove_all(folder);
}

// The flood of issue 9: rejectable messages at 10,000/s (2,000/s under the sanitizers) while a
// legitimate sender keeps restarting the motion. The same length of time without the flood
// comes first, for the deadline misses to compare with. ALDMP_FLOOD_SECONDS sets the length
// (default 4; daemon/scripts/flood.sh runs 60 and prints the figures).
TEST(HostileTraffic, AFloodChangesNothing) {
  REQUIRE_NETWORK();
  const char* env = std::getenv("ALDMP_FLOOD_SECONDS");
  const double seconds = env != nullptr ? std::strtod(env, nullptr) : 4.0;
  ASSERT_TRUE(seconds >= 1.0 && seconds <= 600.0);
  DaemonRun run("flood");
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  std::vector<Applied> applied;
  int legitimate = 0;
  int answered = 0;
  // Restarts the motion whenever it has finished, alternating the goal, and checks each ack.
  const auto keep_moving = [&](double for_seconds) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(for_seconds));
    while (Clock::now() < until) {
      const bool resting =
          applied.empty() ||
          (!run.setpoints.empty() && run.setpoints.back().sample.state == lcmt_setpoint::FINISHED);
      if (resting) {
        const std::int64_t sequence = run.send_start("curve2d");
        ++legitimate;
        const auto a = run.ack(sequence, 2.0);
        if (a && a->accepted) {
          ++answered;
          applied.push_back({a->tick, make_start(sequence, 0)});
        }
      }
      run.pump(0.02);
    }
  };
  keep_moving(seconds);
  const lcmt_status quiet = run.last_status;
  const long rss_before = resident_kb(run.pid());
  const auto flood_began = Clock::now();
#if defined(ALDMP_SANITIZED)
  const std::string rate = "2000";
#else
  const std::string rate = "10000";
#endif
  Child flood = spawn(
      {ALDMP_FLOOD, "--lcm-url", kUdpmUrl, "--rate", rate, "--seconds", std::to_string(seconds)},
      run.folder() + "/flood.log");
  keep_moving(seconds);
  std::optional<int> code;
  for (int k = 0; k < 2000 && !code; ++k) {
    code = poll_exit(flood);
    run.pump(0.005);
  }
  if (!code) wait_for(flood, 0.1);
  const double flood_seconds = seconds_since(flood_began);
  run.pump(0.2);
  ASSERT_TRUE(code && *code == 0) << read_file(flood.log);
  ASSERT_TRUE(run.alive()) << run.log();
  const lcmt_status after = run.last_status;
  const long rss_after = resident_kb(run.pid());
  std::size_t statuses = 0;
  for (const auto& t : run.status_times) statuses += (t >= flood_began) ? 1 : 0;
  const long long sent = std::strtoll(read_file(flood.log).c_str(), nullptr, 10);
  const std::int64_t quiet_misses = quiet.deadline_misses;
  const std::int64_t flood_misses = after.deadline_misses - quiet.deadline_misses;
  const std::vector<Sample> samples = run.samples();
  const double deviation = deviation_from_replay(samples, applied);
  std::cout << "flood: " << sent << " hostile messages in " << flood_seconds << " s ("
            << static_cast<double>(sent) / flood_seconds << "/s); statuses "
            << static_cast<double>(statuses) / flood_seconds << "/s; decode errors "
            << after.decode_errors_target + after.decode_errors_phase << ", rejected "
            << after.commands_rejected << ", acks dropped " << after.acks_dropped
            << "; legitimate commands " << answered << "/" << legitimate
            << " acknowledged; deadline misses " << quiet_misses << " quiet vs " << flood_misses
            << " flooded; RSS " << rss_before << " -> " << rss_after << " kB; deviation from the "
            << "undisturbed motion " << deviation << "; setpoints " << samples.size() << "\n";
  EXPECT_EQ(answered, legitimate) << "a legitimate sender always learns the fate of its command";
  EXPECT_GE(legitimate, static_cast<int>(seconds / 3.0));  // a motion takes ~2.2 s
  EXPECT_LE(static_cast<double>(statuses) / flood_seconds, 230.0)
      << "bounded by the 5 ms acknowledgement interval + the status rate";
  EXPECT_GT(after.decode_errors_target + after.decode_errors_phase,
            static_cast<std::int64_t>(sent / 3));
#if !defined(ALDMP_SANITIZED)
  // (Under ASan freed memory sits in its quarantine, so RSS grows with every rejection string
  // the LCM thread makes and frees; the release build asserts it.)
  EXPECT_LT(rss_after - rss_before, 8192) << "RSS " << rss_before << " -> " << rss_after << " kB";
#endif
  // A tick thread the flood starved would miss most deadlines of the flood; what this shared
  // VM's own stalls add (tens of ms, a few per minute, docs/daemon.md) is allowed for by the
  // quiet period's count and 2 % of the flood's ticks.
  const double flood_ticks = 1000.0 * flood_seconds;
  EXPECT_LE(static_cast<double>(flood_misses),
            10.0 + 5.0 * static_cast<double>(quiet_misses) + 0.02 * flood_ticks)
      << "deadline misses: the factor docs/daemon.md gives";
  EXPECT_EQ(check_bounded(samples, after), "");
  EXPECT_EQ(after.limit_interventions, 0);
  EXPECT_LE(deviation, 1e-9) << "the flood changed the motion";
}

// The tick publishes alone (its own LCM instance): with statuses at 500 Hz on the other one,
// every setpoint arrives intact and in order, over tcpq (LCM's TCP service, whose single
// connection two threads' frames would interleave on) and over udpm.
void expect_every_setpoint(DaemonRun& run) {
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const auto started = run.ack(run.send_start("curve2d"));
  ASSERT_TRUE(started && started->accepted);
  run.pump(2.0);
  const std::int64_t statuses_before = static_cast<std::int64_t>(run.status_times.size());
  run.pump(1.0);
  const auto code = run.stop(SIGTERM);
  ASSERT_TRUE(code && *code == 0) << run.log();
  const std::vector<Sample> samples = run.samples();
  ASSERT_GT(samples.size(), 2500u);
  // Ticks missing between received setpoints can only be ticks the daemon skipped (late
  // wake-ups on this shared VM), never setpoints lost on the way.
  std::int64_t missing = 0;
  for (std::size_t i = 1; i < samples.size(); ++i) {
    ASSERT_GT(samples[i].tick, samples[i - 1].tick) << "in order";
    missing += samples[i].tick - samples[i - 1].tick - 1;
  }
  EXPECT_LE(missing, run.last_status.skipped_ticks) << "setpoints were lost";
  EXPECT_GE(static_cast<std::int64_t>(run.status_times.size()) - statuses_before, 300)
      << "statuses at a high rate meanwhile";
  EXPECT_EQ(run.last_status.publish_failures, 0);
  EXPECT_EQ(check_bounded(samples, run.last_status), "");
}

TEST(TickPublishing, EverySetpointArrivesOverUdpmWithStatusesAt500Hz) {
  REQUIRE_NETWORK();
  DaemonRun run("udpm500", "status_rate: 500\nmax_catch_up_ticks: 1000\n");
  expect_every_setpoint(run);
}

TEST(TickPublishing, EverySetpointArrivesOverTcpqWithStatusesAt500Hz) {
  REQUIRE_NETWORK();
  const TcpHub hub("tcpq");
  ASSERT_TRUE(hub.listening()) << hub.log();
  DaemonRun run("tcpq500", "status_rate: 500\nmax_catch_up_ticks: 1000\n", {}, {}, hub.url());
  expect_every_setpoint(run);
}

}  // namespace
}  // namespace aldmp::test
