// The executive with its LCM side in one process over memq://: the real tick thread, the node
// spun by the test thread, commands and bad commands as a client sends them.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <thread>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/realtime.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::int64_t kSender = 4242;

struct Client {
  std::vector<Sample> setpoints;
  // Every acknowledgement seen in any status, by sequence (a duplicate sequence has two).
  std::map<std::int64_t, std::vector<Ack>> acks;
  lcmt_status last_status;
  int statuses = 0;
  bool final_seen = false;

  void on_setpoint(const lcm::ReceiveBuffer*, const std::string&, const lcmt_setpoint* m) {
    Sample s;
    s.tick = m->tick;
    s.state = m->state;
    s.sequence = m->sequence;
    s.phase = m->phase;
    s.position = Eigen::Map<const Eigen::VectorXd>(m->position.data(), m->num_dofs);
    s.velocity = Eigen::Map<const Eigen::VectorXd>(m->velocity.data(), m->num_dofs);
    s.acceleration = Eigen::Map<const Eigen::VectorXd>(m->acceleration.data(), m->num_dofs);
    setpoints.push_back(std::move(s));
  }
  void on_status(const lcm::ReceiveBuffer*, const std::string&, const lcmt_status* m) {
    for (const lcmt_ack& a : m->acks) {
      Ack ack;
      ack.sender = a.sender;
      ack.sequence = a.sequence;
      ack.accepted = a.accepted != 0;
      ack.tick = a.tick;
      ack.command = a.command;
      ack.reason = a.reason;
      EXPECT_EQ(a.sender, kSender) << "acknowledgements echo the sender";
      std::vector<Ack>& seen = acks[ack.sequence];
      const bool known = std::any_of(seen.begin(), seen.end(), [&](const Ack& other) {
        return other.reason == ack.reason && other.tick == ack.tick;
      });
      if (!known) seen.push_back(ack);
    }
    last_status = *m;
    ++statuses;
    final_seen = final_seen || m->shutting_down != 0;
  }
};

lcmt_target_command target(std::int64_t sequence, std::int8_t action, const std::string& primitive,
                           std::vector<double> goal) {
  lcmt_target_command m{};
  m.utime = 0;
  m.sender = kSender;
  m.sequence = sequence;
  m.action = action;
  m.primitive = primitive;
  m.num_start = 0;
  m.num_goal = static_cast<std::int32_t>(goal.size());
  m.num_query = 0;
  m.goal = std::move(goal);
  return m;
}

lcmt_phase_command phase(std::int64_t sequence, std::int8_t action, double value = 0.0) {
  lcmt_phase_command m{};
  m.utime = 0;
  m.sender = kSender;
  m.sequence = sequence;
  m.action = action;
  m.value = value;
  return m;
}

TEST(ExecutiveNodeMemq, ValidatesCommandsAcknowledgesThemAndKeepsTheMotion) {
  const Primitive& curve = fitted("curve2d.csv");
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  const Channels channels;
  ExecutiveOptions options;
  options.max_catch_up_ticks = 1000;  // a machine stall must not make it lose time (replay below)
  options.limits.position_min = Eigen::Vector2d(-2.0, -2.0);
  options.limits.position_max = Eigen::Vector2d(2.0, 2.0);
  LcmSetpointPublisher publisher(lcm, channels.setpoint, {curve.name()}, 2);
  Executive executive({curve}, options, publisher);
  RealtimeReport realtime;
  realtime.note = "not asked for in this test";
  ExecutiveNode node(lcm, executive, channels, 50.0, realtime);
  Client client;
  // Lambda subscriptions: LCM's member-function ones crash under GCC's -fsanitize=vptr.
  lcm.subscribe<lcmt_setpoint>(channels.setpoint,
                               [&client](const lcm::ReceiveBuffer* b, const std::string& c,
                                         const lcmt_setpoint* m) { client.on_setpoint(b, c, m); });
  lcm.subscribe<lcmt_status>(channels.status,
                             [&client](const lcm::ReceiveBuffer* b, const std::string& c,
                                       const lcmt_status* m) { client.on_status(b, c, m); });

  MonotonicClock clock;
  std::atomic<bool> stop{false};
  executive.begin(clock.now(), epoch_microseconds());
  std::thread tick_thread([&] { executive.run(clock, stop); });
  const auto spin_for = [&](double seconds) {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(seconds));
    while (Clock::now() < until) node.spin_once(2);
  };

  spin_for(0.1);
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(
                                   target(1, lcmt_target_command::START, "curve2d", {})));
  spin_for(0.3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(
                                   target(2, lcmt_target_command::SET_GOAL, "", {1.0, 0.2, 0.3})));
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(
                                   target(3, lcmt_target_command::SET_GOAL, "", {1.0, nan})));
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(
                                   target(4, lcmt_target_command::START, "nothere", {})));
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(
                                   target(5, lcmt_target_command::SET_GOAL, "", {1.0, 2.5})));
  // Out of sequence: 1 was accepted. The rejected 2 changed nothing: 2 is still fresh.
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(
                                   target(1, lcmt_target_command::SET_GOAL, "", {1.0, 0.5})));
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(
                                   target(2, lcmt_target_command::SET_GOAL, "", {1.0, 0.5})));
  const std::uint8_t garbage[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
  lcm.publish(channels.target, garbage, sizeof garbage);
  lcm.publish(channels.phase, &static_cast<const lcmt_phase_command&>(phase(6, 99)));
  lcm.publish(channels.phase,
              &static_cast<const lcmt_phase_command&>(phase(7, lcmt_phase_command::SPEED, -1.0)));
  lcm.publish(channels.phase,
              &static_cast<const lcmt_phase_command&>(phase(8, lcmt_phase_command::PAUSE)));
  spin_for(0.3);
  lcm.publish(channels.phase,
              &static_cast<const lcmt_phase_command&>(phase(9, lcmt_phase_command::RESUME)));
  lcm.publish(channels.target, &static_cast<const lcmt_target_command&>(target(
                                   10, lcmt_target_command::SET_GOAL, "curve2d", {0.5, 0.9})));
  spin_for(0.3);
  stop = true;
  tick_thread.join();
  node.publish_status(true);
  // memq delivers one message per handle: drain what is queued, up to the final status.
  const auto until = Clock::now() + std::chrono::seconds(5);
  while (!client.final_seen && Clock::now() < until) node.spin_once(2);

  // All reasons given for a sequence, joined.
  const auto reason = [&](std::int64_t sequence) {
    std::string all;
    for (const Ack& a : client.acks[sequence]) all += (all.empty() ? "" : " | ") + a.reason;
    return all;
  };
  const auto first = [&](std::int64_t sequence) { return client.acks[sequence].at(0); };
  const auto accepted_ack = [&](std::int64_t sequence) {
    for (const Ack& a : client.acks[sequence]) {
      if (a.accepted) return a;
    }
    return Ack{};
  };
  ASSERT_EQ(client.acks.size(), 10u) << "every command with a sequence is acknowledged";
  for (const std::int64_t accepted : {1, 2, 8, 9, 10}) {
    EXPECT_TRUE(accepted_ack(accepted).accepted) << accepted << ": " << reason(accepted);
  }
  EXPECT_EQ(first(1).command, "start curve2d");
  EXPECT_NE(reason(2).find("wrong number of degrees of freedom: goal has 3 values"),
            std::string::npos)
      << reason(2);
  EXPECT_NE(reason(3).find("NaN or Inf in the command: goal[1] = nan"), std::string::npos)
      << reason(3);
  EXPECT_NE(reason(4).find("unknown primitive: 'nothere' (loaded: curve2d)"), std::string::npos)
      << reason(4);
  EXPECT_NE(
      reason(5).find("outside the position limits: goal[1] = 2.5 is outside [-2, 2] (configured)"),
      std::string::npos)
      << reason(5);
  EXPECT_NE(reason(6).find("unknown action: action 99"), std::string::npos) << reason(6);
  EXPECT_NE(reason(7).find("value out of range: value = -1"), std::string::npos) << reason(7);
  EXPECT_NE(
      reason(1).find("out of sequence: sequence 1 is not above the last one from sender 4242 (1)"),
      std::string::npos)
      << reason(1);
  EXPECT_EQ(first(4).tick, -1) << "rejected on receipt, never reached the tick";

  ASSERT_TRUE(client.final_seen);
  const lcmt_status& s = client.last_status;
  EXPECT_TRUE(s.shutting_down);
  EXPECT_EQ(s.decode_errors_target, 1);
  EXPECT_EQ(s.decode_errors_phase, 0);
  EXPECT_EQ(s.commands_accepted, 5);
  EXPECT_EQ(s.commands_rejected, 7);
  EXPECT_EQ(s.acks_dropped, 0);
  EXPECT_EQ(s.limit_interventions, 0);
  EXPECT_EQ(s.position_limits_source, "configured");
  EXPECT_NE(s.velocity_limits_source.find("derived"), std::string::npos)
      << s.velocity_limits_source;
  EXPECT_EQ(s.num_primitives, 1);
  EXPECT_EQ(s.realtime_note, "not asked for in this test");
  EXPECT_GT(s.window_ticks, 0);
  EXPECT_GT(s.compute_max_us, 0.0);

  // Every tick arrived (memq loses nothing), and the motion is the offline one with only the
  // accepted commands.
  ASSERT_GT(client.setpoints.size(), 900u);
  for (std::size_t i = 1; i < client.setpoints.size(); ++i) {
    ASSERT_GT(client.setpoints[i].tick, client.setpoints[i - 1].tick);
  }
  std::vector<Applied> applied;
  applied.push_back({accepted_ack(1).tick, make_start(1, 0)});
  applied.push_back({accepted_ack(2).tick, make_goal(2, Eigen::Vector2d(1.0, 0.5))});
  applied.push_back({first(8).tick, make_command(CommandKind::kPause, 8)});
  applied.push_back({first(9).tick, make_command(CommandKind::kResume, 9)});
  Command goal = make_goal(10, Eigen::Vector2d(0.5, 0.9));
  goal.primitive = 0;
  applied.push_back({first(10).tick, goal});
  const std::vector<Sample> reference =
      replay({curve}, options, applied, client.setpoints.back().tick);
  double worst = 0.0;
  for (const Sample& got : client.setpoints) {
    const Sample& want = reference[static_cast<std::size_t>(got.tick - 1)];
    worst = std::max({worst, (got.position - want.position).cwiseAbs().maxCoeff(),
                      (got.velocity - want.velocity).cwiseAbs().maxCoeff(),
                      (got.acceleration - want.acceleration).cwiseAbs().maxCoeff()});
    ASSERT_TRUE(got.position.allFinite() && got.velocity.allFinite() &&
                got.acceleration.allFinite());
  }
  EXPECT_LE(worst, 1e-9);
}

}  // namespace
}  // namespace aldmp::test
