// The executive started with a query (issue 6): the LCM thread generalizes the library and
// installs the new primitive's Stepper outside the tick; the tick takes it wait-free.
#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/supervisor.hpp"
#include "aldmp/fit.hpp"
#include "aldmp/generalize.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

// 2-DOF rest-to-rest reaches whose shape depends on the query (a, b).
Demonstration reach(double a, double b) {
  Demonstration demo;
  demo.time = Eigen::VectorXd::LinSpaced(751, 0.0, 1.5);
  demo.positions.resize(751, 2);
  for (int k = 0; k < 751; ++k) {
    const double v = demo.time[k] / 1.5;
    const double u = v * v * v * (10 - 15 * v + 6 * v * v);
    demo.positions(k, 0) = u + a * std::sin(M_PI * u);
    demo.positions(k, 1) = b * std::sin(2 * M_PI * u) + 0.3 * u * u;
  }
  return demo;
}

lcmt_target_command start_query(std::int64_t sequence, const std::string& library,
                                std::vector<double> query) {
  lcmt_target_command m{};
  m.utime = 0;
  m.sequence = sequence;
  m.action = lcmt_target_command::START;
  m.primitive = library;
  m.num_start = 0;
  m.num_goal = 0;
  m.num_query = static_cast<std::int32_t>(query.size());
  m.query = std::move(query);
  return m;
}

// Four reaches at the corners of [0.1, 0.3] x [0.0, 0.2].
std::vector<LibraryEntry> reaches_library() {
  std::vector<LibraryEntry> entries;
  for (double a : {0.1, 0.3}) {
    for (double b : {0.0, 0.2})
      entries.push_back({fit(reach(a, b), {}), Eigen::Vector2d(a, b), ""});
  }
  return entries;
}

TEST(GeneralizedStart, QueriesAreGeneralizedOutsideTheTickAndRun) {
  const std::vector<LibraryEntry> entries = reaches_library();
  const Generalizer generalizer(entries);
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  const Channels channels;
  ExecutiveOptions options;
  options.max_catch_up_ticks = 1000;
  // A restart mid-motion into another generalized primitive accelerates beyond the limits
  // derived from the primitives for some ticks (docs/daemon.md, "Limitations"): the
  // supervisor then rightly brakes and holds. This test is about where the generalization
  // runs and what runs after it, so it runs without limits.
  options.derive_limits = false;
  LcmSetpointPublisher publisher(lcm, channels.setpoint, {entries[0].primitive.name()}, 2);
  Executive executive({entries[0].primitive}, options, publisher);
  RealtimeReport realtime;
  realtime.note = "not asked for in this test";
  ExecutiveNode node(lcm, executive, channels, 50.0, realtime);
  node.set_library(&generalizer, "reaches");

  MonotonicClock clock;
  std::atomic<bool> stop{false};
  executive.begin(clock.now(), epoch_microseconds());
  std::thread tick_thread([&] { executive.run(clock, stop); });
  const auto spin_for = [&](double seconds) {
    const auto until = std::chrono::steady_clock::now() +
                       std::chrono::milliseconds(static_cast<int>(1e3 * seconds));
    while (std::chrono::steady_clock::now() < until) node.spin_once(2);
  };
  const auto ack_of = [&](std::int64_t sequence) {
    for (const Ack& a : node.acks()) {
      if (a.sequence == sequence) return a;
    }
    return Ack{};
  };
  const auto send = [&](const lcmt_target_command& m) { lcm.publish(channels.target, &m); };

  spin_for(0.05);
  // Three generalized starts in a row (the two slots are reused), then out-of-span and wrong
  // library name queries, which are refused while the last motion goes on.
  send(start_query(1, "reaches", {0.2, 0.1}));
  spin_for(0.3);
  send(start_query(2, "reaches", {0.15, 0.05}));
  spin_for(0.3);
  send(start_query(3, "reaches", {0.25, 0.15}));
  spin_for(0.1);
  send(start_query(4, "reaches", {0.9, 0.1}));
  send(start_query(5, "elsewhere", {0.2, 0.1}));
  spin_for(2.5);
  // A restart mid-motion starts the new primitive translated to where the robot is and then
  // shapes its goal: allow for that before it has settled.
  for (int k = 0; k < 60 && executive.counters().state != MotionState::kFinished; ++k)
    spin_for(0.1);
  stop = true;
  tick_thread.join();

  for (std::int64_t sequence : {1, 2, 3}) {
    const Ack a = ack_of(sequence);
    EXPECT_TRUE(a.accepted) << sequence << ": " << a.reason;
    EXPECT_NE(a.command.find("start reaches"), std::string::npos) << a.command;
  }
  EXPECT_FALSE(ack_of(4).accepted);
  EXPECT_NE(ack_of(4).reason.find("outside the library's span"), std::string::npos)
      << ack_of(4).reason;
  EXPECT_FALSE(ack_of(5).accepted);
  EXPECT_NE(ack_of(5).reason.find("the library is 'reaches'"), std::string::npos)
      << ack_of(5).reason;
  // The last accepted motion ran to the goal of the primitive generalized at its query.
  const Primitive expected = generalizer.generalize(Eigen::Vector2d(0.25, 0.15));
  const ExecutiveCounters counters = executive.counters();
  EXPECT_EQ(counters.last_sequence, 3);
  EXPECT_EQ(executive.primitive(counters.primitive).name(), "reaches(0.25,0.15)");
  EXPECT_TRUE(executive.primitive(counters.primitive).data().weights == expected.data().weights);
  EXPECT_EQ(counters.state, MotionState::kFinished)
      << "supervisor: " << to_string(static_cast<SupervisorFault>(counters.supervisor_fault));
  EXPECT_EQ(node.make_status(false).primitive, "reaches(0.25,0.15)");
}

// Defect 12: generalizing on the LCM thread took longer than the robot state timeout. The
// handler now hands the query to a worker and returns; one query at a time; a STOP while it
// is generalized supersedes it.
TEST(GeneralizedStart, QueriesAreGeneralizedOnAWorkerNotOnTheLcmThread) {
  const std::vector<LibraryEntry> entries = reaches_library();
  const Generalizer generalizer(entries);
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  LcmSetpointPublisher publisher(lcm, "ALDMP_SETPOINT", {entries[0].primitive.name()}, 2);
  Executive executive({entries[0].primitive}, ExecutiveOptions{}, publisher);
  CommandIntake intake(executive);
  intake.set_library(&generalizer, "reaches");
  using Clock = std::chrono::steady_clock;
  const auto seconds = [](Clock::time_point from) {
    return std::chrono::duration<double>(Clock::now() - from).count();
  };
  // What the LCM thread did for a query: the regression and the new Stepper (install()).
  auto from = Clock::now();
  const int slot = executive.install(generalizer.generalize(Eigen::Vector2d(0.2, 0.1)));
  const double generalizing = seconds(from);
  executive.abandon(slot);
  const auto query = [](std::int64_t sequence, double a) {
    RawTarget m;
    m.sender = 3;
    m.sequence = sequence;
    m.primitive = "reaches";
    m.num_query = 2;
    m.query = {a, 0.1};
    return encode(m);
  };
  const auto collected = [&] {
    const auto until = Clock::now() + std::chrono::seconds(5);
    while (intake.generalizing() && Clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
      intake.collect_generalization();
    }
    return !intake.generalizing();
  };

  // The handler's time, the shortest of three (a 2-core machine shared with builds can stall
  // any one call).
  double handled = 1.0;
  const auto handle = [&](const std::vector<std::uint8_t>& bytes) {
    from = Clock::now();
    intake.on_target(bytes.data(), bytes.size());
    handled = std::min(handled, seconds(from));
  };
  const std::vector<std::uint8_t> first = query(1, 0.2);
  handle(first);
  EXPECT_TRUE(intake.generalizing());
  const std::vector<std::uint8_t> second = query(2, 0.25);
  intake.on_target(second.data(), second.size());  // one at a time
  ASSERT_TRUE(collected());
  std::vector<Ack> rejections = intake.take_rejections();
  ASSERT_EQ(rejections.size(), 1u);
  EXPECT_EQ(rejections[0].sequence, 2);
  EXPECT_EQ(rejections[0].reason,
            "command queue full: a generalization is running (one at a time): START again once it "
            "is acknowledged");
  Command queued;
  ASSERT_TRUE(executive.inbox().pop(queued)) << "the first one was queued for the tick";
  EXPECT_EQ(queued.sequence, 1);
  EXPECT_EQ(queued.primitive, executive.primitive_count());  // the first installed slot
  EXPECT_EQ(executive.primitive(queued.primitive).name(), "reaches(0.2,0.1)");

  // A STOP handed to the tick while a START is generalized supersedes that START.
  const std::vector<std::uint8_t> third = query(3, 0.15);
  handle(third);
  const std::vector<std::uint8_t> stop = encode_phase(4, 1, lcmt_phase_command::STOP, 0.0);
  intake.on_phase(stop.data(), stop.size());
  ASSERT_TRUE(collected());
  rejections = intake.take_rejections();
  ASSERT_EQ(rejections.size(), 1u);
  EXPECT_EQ(rejections[0].sequence, 3);
  EXPECT_EQ(rejections[0].code, Rejection::kSuperseded);
  EXPECT_NE(rejections[0].reason.find("a stop or pause arrived while it was generalized"),
            std::string::npos)
      << rejections[0].reason;
  EXPECT_FALSE(executive.inbox().pop(queued));
  // Out of the span: refused with the library's reason, after the worker tried.
  const std::vector<std::uint8_t> outside = query(5, 0.9);
  handle(outside);
  ASSERT_TRUE(collected());
  rejections = intake.take_rejections();
  ASSERT_EQ(rejections.size(), 1u);
  EXPECT_NE(rejections[0].reason.find("outside the library's span"), std::string::npos)
      << rejections[0].reason;
  std::printf("generalizing and installing take %.3f ms, the handler of a query START %.3f ms\n",
              1e3 * generalizing, 1e3 * handled);
  EXPECT_LT(handled, 0.25 * generalizing) << "the LCM thread generalized";
}

}  // namespace
}  // namespace aldmp::test
