// No heap allocation on the tick path: the real loop (MonotonicClock, clock_nanosleep) for
// thousands of ticks, publishing every setpoint with lcm_publish over udpm (in this test's
// private network namespace), while another thread decodes and validates commands exactly as
// the LCM thread does and drains the outcomes. The counter sees every thread of the process.
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/executive/auth.hpp"
#include "aldmp/executive/driver_clock.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/pose_node.hpp"
#include "aldmp/executive/realtime.hpp"
#include "aldmp/pose.hpp"
#include "aldmp/quaternion.hpp"
#include "allocation_counter.hpp"
#include "daemon_test_util.hpp"
#include "drake/lcmt_iiwa_status.hpp"

namespace aldmp::test {
namespace {

struct Encoded {
  bool target = false;
  std::vector<std::uint8_t> bytes;
};

template <typename Message>
Encoded encode(const Message& message, bool target) {
  Encoded e;
  e.target = target;
  e.bytes.resize(static_cast<std::size_t>(message.getEncodedSize()));
  message.encode(e.bytes.data(), 0, static_cast<int>(e.bytes.size()));
  return e;
}

// Valid commands of every kind (some of which the tick itself rejects for the state, which is
// a tick path too), with increasing sequence numbers.
// Pops the tick's outcomes into `on` until `deadline` (clock ns) or until `done()`.
template <typename Executive, typename Done, typename On>
void drain_outcomes(Executive& executive, MonotonicClock& clock, std::int64_t deadline, Done done,
                    On on) {
  while (clock.now() < deadline && !done()) {
    CommandOutcome o;
    while (executive.outcomes().try_pop(o)) on(o);
    std::this_thread::yield();
  }
}
constexpr auto kNever = [] { return false; };

std::vector<Encoded> command_stream(const Primitive& primitive, int rounds) {
  std::vector<Encoded> stream;
  std::int64_t sequence = 0;
  const auto phase = [&](std::int8_t action, double value) {
    lcmt_phase_command m{};
    m.utime = 0;
    m.sequence = ++sequence;
    m.action = action;
    m.value = value;
    stream.push_back(encode(m, false));
  };
  for (int round = 0; round < rounds; ++round) {
    lcmt_target_command start{};
    start.utime = 0;
    start.sequence = ++sequence;
    start.action = lcmt_target_command::START;
    start.primitive = primitive.name();
    start.num_start = 0;
    start.num_goal = 2;
    start.num_query = 0;
    start.goal = {primitive.data().goal[0] + 0.01 * round, primitive.data().goal[1]};
    stream.push_back(encode(start, true));
    lcmt_target_command goal = start;
    goal.sequence = ++sequence;
    goal.action = lcmt_target_command::SET_GOAL;
    goal.primitive = "";
    goal.goal = {primitive.data().goal[0] - 0.05, primitive.data().goal[1] + 0.05};
    stream.push_back(encode(goal, true));
    phase(lcmt_phase_command::PAUSE, 0.0);
    phase(lcmt_phase_command::RESUME, 0.0);
    phase(lcmt_phase_command::RESUME, 0.0);  // not paused any more (unless the watchdog paused)
    phase(lcmt_phase_command::SPEED, 1.5);
    phase(lcmt_phase_command::SEEK_PHASE, 0.6);
    phase(lcmt_phase_command::STOP, 0.0);
    phase(lcmt_phase_command::RESUME, 0.0);  // stopped: nothing to resume, rejected by the tick
  }
  return stream;
}

// Robot states around the primitive's path, some far from it (phase stopping, pauses and the
// hard-fault brake all run on the tick), one per `stream` command and four in between.
std::vector<std::vector<std::uint8_t>> robot_states(const Primitive& primitive, std::size_t count) {
  std::vector<std::vector<std::uint8_t>> states;
  for (std::size_t i = 0; i < count; ++i) {
    lcmt_robot_state m{};
    m.utime = 0;
    m.robot_id = "arm";
    m.num_dofs = 2;
    const double offset = 0.3 * std::sin(0.05 * static_cast<double>(i));
    m.position = {primitive.data().start[0] + offset, primitive.data().start[1]};
    m.velocity = {0.0, 0.0};
    m.num_joint_names = 2;
    m.joint_names = {"x", "y"};
    states.push_back(encode(m, false).bytes);
  }
  return states;
}

// The same states as drake-iiwa-driver's statuses.
std::vector<std::vector<std::uint8_t>> iiwa_statuses(const Primitive& primitive,
                                                     std::size_t count) {
  std::vector<std::vector<std::uint8_t>> statuses;
  for (std::size_t i = 0; i < count; ++i) {
    drake::lcmt_iiwa_status m{};
    m.utime = i < 100 ? -1 : static_cast<std::int64_t>(1000 + i);  // synchronized after 100
    m.num_joints = 2;
    const double offset = 0.3 * std::sin(0.05 * static_cast<double>(i));
    m.joint_position_measured = {primitive.data().start[0] + offset, primitive.data().start[1]};
    m.joint_position_commanded = m.joint_position_measured;
    m.joint_velocity_estimated = {0.0, 0.0};
    m.joint_position_ipo = {std::nan(""), std::nan("")};
    m.joint_torque_measured = m.joint_torque_commanded = m.joint_torque_external = {0.0, 0.0};
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
    m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    statuses.push_back(std::move(bytes));
  }
  return statuses;
}

// `iiwa`: aldmpd --driver iiwa: the statuses through the intake's bounded decoder, the tick on
// the driver's clock (one per status), lcmt_iiwa_command encoded beside lcmt_setpoint.
// `signed_commands`: authentication on, every command signed (verified on the producer thread
// inside the counted scope too: no allocation there either).
// `scaling`: the primitive's spatial scaling (the command stream's goal changes then turn and
// scale the forcing term in every tick).
void count_tick_allocations(bool robot_loop, bool iiwa = false, bool signed_commands = false,
                            ForcingScaling scaling = ForcingScaling::kFixed) {
  if (!allocation_counter_available()) GTEST_SKIP() << "no allocation counter under ASan";
  if (!private_network_ready()) GTEST_SKIP() << "no private network: " << private_network_note();
  PrimitiveData data = fitted("curve2d.csv").data();
  data.scaling = scaling;
  const Primitive curve(data);
  lcm::LCM lcm(kUdpmUrl);
  ASSERT_TRUE(lcm.good());
  RobotIdentity identity;
  identity.robot_id = "arm";
  identity.joint_names = {"x", "y"};
  LcmSetpointPublisher publisher(lcm, "ALDMP_SETPOINT", {curve.name()}, 2, identity);
  DriverCommandPublisher driver(lcm, Driver::kIiwa, "IIWA_COMMAND", 2, publisher);
  DriverClock driver_clock;
  ExecutiveOptions options;
  options.rate = 5000.0;                                // thousands of ticks in about a second
  options.limits.velocity = Eigen::Vector2d(1.0, 1.0);  // the limit cap on the path too
  options.limits.acceleration = Eigen::Vector2d(20.0, 20.0);
  options.robot.enabled = robot_loop;
  options.robot.state_timeout = 0.05;
  options.robot.commander_timeout = 0.003;  // silences between commands pause the motion
  Executive executive(
      {curve}, options,
      iiwa ? static_cast<SetpointSink&>(driver) : static_cast<SetpointSink&>(publisher));
  CommandIntake intake(executive);
  intake.set_robot_id("arm");
  if (iiwa) intake.set_driver_clock(&driver_clock);
  std::vector<Encoded> stream = command_stream(curve, 40);
  if (signed_commands) {
    AuthOptions auth;
    auth.keys = {generate_auth_key(1)};
    auth.session = 77;
    intake.set_authentication(auth);
    for (Encoded& e : stream) sign_command(e.bytes.data(), e.bytes.size(), 77, auth.keys[0]);
  }
  const std::vector<std::vector<std::uint8_t>> states =
      iiwa ? iiwa_statuses(curve, 5 * stream.size()) : robot_states(curve, 5 * stream.size());
  const auto feed = [&](const std::vector<std::uint8_t>& bytes) {
    if (iiwa) {
      intake.on_iiwa_status(bytes.data(), bytes.size());
    } else {
      intake.on_robot_state(bytes.data(), bytes.size());
    }
  };
  if (robot_loop) feed(states[0]);
  std::vector<CommandOutcome> outcomes(stream.size() + 8);

  MonotonicClock clock;
  std::atomic<bool> stop{false};
  std::atomic<bool> armed{false};
  std::atomic<bool> producer_done{false};
  std::size_t outcome_count = 0;
  executive.begin(clock.now(), epoch_microseconds());
  std::thread tick_thread([&] {
    if (iiwa) {
      executive.run_on_driver(clock, driver_clock, stop);
    } else {
      executive.run(clock, stop);
    }
  });
  std::thread producer([&] {
    while (!armed.load()) std::this_thread::yield();
    const auto keep = [&](const CommandOutcome& o) {
      if (outcome_count < outcomes.size()) outcomes[outcome_count++] = o;
    };
    std::size_t state = 0;
    for (const Encoded& e : stream) {
      if (e.target) {
        intake.on_target(e.bytes.data(), e.bytes.size());
      } else {
        intake.on_phase(e.bytes.data(), e.bytes.size());
      }
      // About one command every 20 ticks, a robot state every 4; drain outcomes meanwhile.
      for (int part = 0; part < 5; ++part) {
        if (robot_loop) feed(states[state++ % states.size()]);
        drain_outcomes(executive, clock, clock.now() + 800'000, kNever, keep);
      }
    }
    // The last command's outcome, however late a loaded machine runs the tick (at most 2 s).
    drain_outcomes(
        executive, clock, clock.now() + 2'000'000'000,
        [&] { return outcome_count >= stream.size(); }, keep);
    producer_done = true;
  });

  // Warm up (first ticks, first publishes), then count over the rest of the run.
  while (executive.counters().ticks < (iiwa ? 1 : 200)) {
    if (iiwa) feed(states[0]);  // the driver's clock: a tick per status
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  const std::int64_t ticks_before = executive.counters().ticks;
  std::uint64_t allocations = 0;
  {
    CountAllocations count;
    armed = true;
    while (!producer_done.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    allocations = count.count();
  }
  stop = true;
  tick_thread.join();
  producer.join();
  const std::int64_t ticks = executive.counters().ticks - ticks_before;

  EXPECT_EQ(allocations, 0u) << "over " << ticks << " ticks";
  EXPECT_GT(ticks, iiwa ? 1500 : 3000);  // the driver's clock: one tick per status
  EXPECT_TRUE(intake.take_rejections().empty()) << "every command was valid on receipt";
  ASSERT_EQ(outcome_count, stream.size()) << "every command reached the tick";
  int accepted = 0;
  int refused = 0;
  for (std::size_t i = 0; i < outcome_count; ++i) {
    (outcomes[i].rejection == Rejection::kNone ? accepted : refused) += 1;
  }
  EXPECT_GT(accepted, robot_loop ? 40 : 200);  // robot loop: tracking faults refuse some
  EXPECT_GE(refused, 40) << "the tick's own rejections ran too";
  EXPECT_EQ(publisher.failures(), 0);
  if (iiwa) {
    EXPECT_EQ(driver.sender().failures(), 0);
    EXPECT_EQ(driver.sender().dropped(), 0);
  }
  if (signed_commands) {
    const AuthCounters& a = intake.auth_counters();
    EXPECT_EQ(a.no_mac + a.bad_mac + a.unknown_key + a.stale_session + a.sequence, 0);
  }
  if (robot_loop) {
    EXPECT_EQ(intake.robot_states_rejected(), 0) << intake.robot_state_error();
    EXPECT_GT(executive.robot_report().received, 100);
  }
}

TEST(TickAllocations, NoneOverThousandsOfTicksWithCommandsFlowing) {
  count_tick_allocations(false);
}

// With the robot in the loop: robot states through the intake's decoder and the wait-free
// mailbox, phase stopping, tracking pauses and stops, the commander watchdog.
TEST(TickAllocations, NoneWithTheRobotInTheLoop) { count_tick_allocations(true); }

TEST(TickAllocations, NoneUnderSimilarityScaling) {
  count_tick_allocations(false, false, false, ForcingScaling::kSimilarity);
}

// Beside drake-iiwa-driver: its statuses decoded, the tick on its clock, its commands encoded.
TEST(TickAllocations, NoneOnAnIiwaDriversClock) { count_tick_allocations(true, true); }

// Pose mode: PoseExecutive (PoseStepper, the speed cap on the norms, the output guard) and the
// lcmt_pose_setpoint publisher over udpm, with pose targets and phase commands decoded and
// validated on another thread as the LCM thread does.
// Authentication on: every command signed, verified on the LCM side (the producer thread here)
// before it reaches the tick; the tick is the same, and the whole process allocates nothing.
TEST(TickAllocations, NoneWithSignedCommands) { count_tick_allocations(false, false, true); }

TEST(TickAllocations, NoneInPoseMode) {
  if (!allocation_counter_available()) GTEST_SKIP() << "no allocation counter under ASan";
  if (!private_network_ready()) GTEST_SKIP() << "no private network: " << private_network_note();
  PoseFitOptions fit_options;
  fit_options.name = "reach";
  fit_options.basis_count = 20;
  const PosePrimitive reach = fit_pose(
      read_pose_csv(std::string(ALDMP_SOURCE_DIR) + "/examples/poses/reach.csv"), fit_options);
  lcm::LCM lcm(kUdpmUrl);
  ASSERT_TRUE(lcm.good());
  LcmPoseSetpointPublisher publisher(lcm, "ALDMP_POSE_SETPOINT", {reach.name()}, "arm",
                                     PoseFrames{});
  PoseExecutiveOptions options;
  options.executive.rate = 5000.0;
  options.limits.linear_velocity = 0.3;  // the cap and the guard bind
  options.limits.angular_velocity = 1.0;
  PoseExecutive executive({reach}, options, publisher);
  CommandIntake intake(executive);

  std::vector<Encoded> stream;
  std::int64_t sequence = 0;
  const auto phase = [&](std::int8_t action, double value) {
    lcmt_phase_command m{};
    m.sequence = ++sequence;
    m.action = action;
    m.value = value;
    stream.push_back(encode(m, false));
  };
  const PosePrimitiveData& d = reach.data();
  for (int round = 0; round < 40; ++round) {
    lcmt_pose_target start{};
    start.sequence = ++sequence;
    start.action = lcmt_pose_target::START;
    start.primitive = reach.name();
    start.has_start = false;
    start.start_orientation[0] = 1.0;
    start.has_goal = false;
    stream.push_back(encode(start, true));
    lcmt_pose_target goal = start;
    goal.sequence = ++sequence;
    goal.action = lcmt_pose_target::SET_GOAL;
    goal.primitive = "";
    goal.has_goal = true;
    const Eigen::Quaterniond q =
        (quaternion_exp(Eigen::Vector3d(0.01 * round, 0.2, 0.0)) * d.goal.orientation).normalized();
    for (int i = 0; i < 3; ++i) goal.goal_position[i] = d.goal.position[i] + 0.01 * (i - 1);
    goal.goal_orientation[0] = q.w();
    goal.goal_orientation[1] = q.x();
    goal.goal_orientation[2] = q.y();
    goal.goal_orientation[3] = q.z();
    stream.push_back(encode(goal, true));
    phase(lcmt_phase_command::PAUSE, 0.0);
    phase(lcmt_phase_command::RESUME, 0.0);
    phase(lcmt_phase_command::RESUME, 0.0);  // not paused any more (unless the watchdog paused)
    phase(lcmt_phase_command::SPEED, 1.5);
    phase(lcmt_phase_command::SEEK_PHASE, 0.6);
    phase(lcmt_phase_command::STOP, 0.0);
    phase(lcmt_phase_command::RESUME, 0.0);  // stopped: nothing to resume, rejected by the tick
  }

  MonotonicClock clock;
  std::atomic<bool> stop{false}, armed{false}, producer_done{false};
  std::size_t outcome_count = 0;
  std::size_t refused = 0;
  executive.begin(clock.now(), epoch_microseconds());
  std::thread tick_thread([&] { executive.run(clock, stop); });
  std::thread producer([&] {
    while (!armed.load()) std::this_thread::yield();
    const auto count_outcome = [&](const CommandOutcome& o) {
      ++outcome_count;
      if (o.rejection != Rejection::kNone) ++refused;
    };
    for (const Encoded& e : stream) {
      if (e.target) {
        intake.on_pose_target(e.bytes.data(), e.bytes.size());
      } else {
        intake.on_phase(e.bytes.data(), e.bytes.size());
      }
      drain_outcomes(executive, clock, clock.now() + 4'000'000, kNever,
                     count_outcome);  // a command every 20 ticks
    }
    // The last command's outcome, however late a loaded machine runs the tick (at most 2 s).
    drain_outcomes(
        executive, clock, clock.now() + 2'000'000'000,
        [&] { return outcome_count >= stream.size(); }, count_outcome);
    producer_done = true;
  });
  while (executive.counters().ticks < 200) std::this_thread::yield();
  const std::int64_t ticks_before = executive.counters().ticks;
  std::uint64_t allocations = 0;
  {
    CountAllocations count;
    armed = true;
    while (!producer_done.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    allocations = count.count();
  }
  stop = true;
  tick_thread.join();
  producer.join();
  const std::int64_t ticks = executive.counters().ticks - ticks_before;
  EXPECT_EQ(allocations, 0u) << "over " << ticks << " ticks";
  EXPECT_GT(ticks, 3000);
  EXPECT_TRUE(intake.take_rejections().empty()) << "every command was valid on receipt";
  EXPECT_EQ(outcome_count, stream.size()) << "every command reached the tick";
  EXPECT_GE(refused, 40u) << "the tick's own rejections ran too";
  EXPECT_LT(refused, stream.size() / 2);
  EXPECT_EQ(publisher.failures(), 0);
}

// The counter is live in this binary and sees the LCM thread's kind of work: a typed publish
// allocates its buffer.
TEST(TickAllocations, TheCounterSeesATypedPublish) {
  if (!allocation_counter_available()) GTEST_SKIP() << "no allocation counter under ASan";
  lcm::LCM lcm("memq://");
  lcmt_phase_command m{};
  m.utime = 0;
  m.sequence = 1;
  m.action = lcmt_phase_command::PAUSE;
  m.value = 0.0;
  CountAllocations count;
  lcm.publish("ALDMP_PHASE", &m);
  EXPECT_GT(count.count(), 0u);
}

}  // namespace
}  // namespace aldmp::test
