// The aldmpd configuration: the shipped example parses, and every bad value is refused with
// the file, the line and the key.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/executive/daemon_config.hpp"
#include "aldmp/primitive_io.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

std::string error_of(const std::string& yaml) {
  try {
    daemon_config_from_yaml(yaml, "test.yaml", "/configs");
  } catch (const Error& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(DaemonConfig, TheShippedExampleParses) {
  const DaemonConfig config =
      load_daemon_config(std::string(ALDMP_SOURCE_DIR) + "/config/aldmpd.yaml");
  EXPECT_EQ(config.executive.rate, 1000.0);
  EXPECT_EQ(config.status_rate, 10.0);
  EXPECT_EQ(config.lcm_url, "");
  EXPECT_EQ(config.channels.setpoint, "ALDMP_SETPOINT");
  EXPECT_EQ(config.channels.phase, "ALDMP_PHASE");
  EXPECT_TRUE(config.realtime.fifo);
  EXPECT_EQ(config.realtime.priority, 80);
  EXPECT_TRUE(config.realtime.lock_memory);
  EXPECT_FALSE(config.realtime.enforce);
  EXPECT_EQ(config.executive.stepper.integrator, Integrator::kErk);
  EXPECT_EQ(config.executive.stepper.goal_time_constant, StepperOptions{}.goal_time_constant);
  ASSERT_EQ(config.primitives.size(), 1u);
  // Relative to the configuration file's folder.
  EXPECT_EQ(config.primitives[0], std::string(ALDMP_SOURCE_DIR) + "/examples/primitives");
  // ... and loads as it is: the shipped example runs from the repository as shipped.
  EXPECT_EQ(load_primitives(config.primitives).front().name(), "curve2d");
  EXPECT_FALSE(config.executive.limits.has_position()) << "derived at start, not configured";
  EXPECT_EQ(config.executive.limits.max_speed_scale, 2.0);
  EXPECT_EQ(config.executive.limits.derived_factor, 1.5);
}

TEST(DaemonConfig, ReadsEveryKey) {
  const DaemonConfig c = daemon_config_from_yaml(
      "rate: 500\nstatus_rate: 4\nlcm_url: memq://\nprimitives: [a.yaml, /abs/b]\n"
      "initial_position: [0.5, -0.5]\nmax_catch_up_ticks: 7\ntiming_window: 99\n"
      "integrator: cvode\n"
      "channels: {setpoint: S, status: T, target: U, phase: V}\n"
      "stepper: {erk_order: 3, acceleration: fitted_profile, speed_ramp_time: 0.5,\n"
      "          start_ramp_time: 0, goal_time_constant: 0.1, finish_tolerance: 1e-5,\n"
      "          cvode_relative_tolerance: 1e-6, cvode_absolute_tolerance: 1e-9}\n"
      "realtime: {scheduling: other, priority: 10, cpu: 1, lock_memory: false, enforce: true}\n"
      "limits: {position_min: [-1, -2], position_max: [1, 2], velocity: [3, 4],\n"
      "         acceleration: [5, 6], jerk: [70, 80], margin: 0.9, max_speed_scale: 1.5, "
      "derived_factor: 2}\n",
      "test.yaml", "/configs");
  EXPECT_EQ(c.executive.rate, 500.0);
  EXPECT_EQ(c.status_rate, 4.0);
  EXPECT_EQ(c.lcm_url, "memq://");
  EXPECT_EQ(c.primitives, (std::vector<std::string>{"/configs/a.yaml", "/abs/b"}));
  EXPECT_EQ(c.executive.initial_position, Eigen::Vector2d(0.5, -0.5));
  EXPECT_EQ(c.executive.max_catch_up_ticks, 7);
  EXPECT_EQ(c.executive.timing_window, 99);
  EXPECT_EQ(c.executive.stepper.integrator, Integrator::kCvode);
  EXPECT_EQ(c.channels.setpoint, "S");
  EXPECT_EQ(c.channels.status, "T");
  EXPECT_EQ(c.channels.target, "U");
  EXPECT_EQ(c.channels.phase, "V");
  EXPECT_EQ(c.executive.stepper.erk_order, 3);
  EXPECT_EQ(c.executive.stepper.acceleration, AccelerationSource::kFittedProfile);
  EXPECT_EQ(c.executive.stepper.speed_ramp_time, 0.5);
  EXPECT_EQ(c.executive.stepper.start_ramp_time, 0.0);
  EXPECT_EQ(c.executive.stepper.goal_time_constant, 0.1);
  EXPECT_EQ(c.executive.stepper.finish_tolerance, 1e-5);
  EXPECT_EQ(c.executive.stepper.cvode_relative_tolerance, 1e-6);
  EXPECT_EQ(c.executive.stepper.cvode_absolute_tolerance, 1e-9);
  EXPECT_FALSE(c.realtime.fifo);
  EXPECT_EQ(c.realtime.priority, 10);
  EXPECT_EQ(c.realtime.cpu, 1);
  EXPECT_FALSE(c.realtime.lock_memory);
  EXPECT_TRUE(c.realtime.enforce);
  EXPECT_EQ(c.executive.limits.position_max, Eigen::Vector2d(1, 2));
  EXPECT_EQ(c.executive.limits.acceleration, Eigen::Vector2d(5, 6));
  EXPECT_EQ(c.executive.limits.jerk, Eigen::Vector2d(70, 80));
  EXPECT_EQ(c.executive.limits.margin, 0.9);
  EXPECT_EQ(c.executive.limits.max_speed_scale, 1.5);
  EXPECT_EQ(c.executive.limits.derived_factor, 2.0);
  // An empty document is the defaults.
  EXPECT_EQ(daemon_config_from_yaml("", "empty.yaml", "").executive.rate, 1000.0);
}

TEST(DaemonConfig, ErrorsNameTheFileLineAndKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"rate: -5", "test.yaml:1: rate: must be > 0, got -5"},
      {"rate: fast", "test.yaml:1: rate: 'fast' is not a number"},
      {"rate: 1000\nrealtim:\n  priority: 3", "test.yaml:2: realtim: unknown key"},
      {"realtime:\n  priority: 120", "test.yaml:2: realtime.priority: must be in 1..99, got 120"},
      {"realtime:\n  scheduling: rr", "realtime.scheduling: 'rr' is not one of fifo, other"},
      {"realtime:\n  lock_memory: maybe", "realtime.lock_memory: 'maybe' is not true or false"},
      {"realtime:\n  turbo: 1", "test.yaml:2: realtime.turbo: unknown key"},
      {"limits:\n  velocity: [1, .nan]", "test.yaml:2: limits.velocity[1]: '.nan' is not finite"},
      {"limits:\n  position_min: [0, 0]\n  position_max: [1, -1]",
       "test.yaml:2: limits.position_min[1] = 0 is not below limits.position_max[1] = -1"},
      {"limits:\n  position_min: [0, 0]",
       "limits.position_min and limits.position_max go together"},
      {"limits:\n  velocity: [1, 2]\n  acceleration: [1, 2, 3]",
       "test.yaml:3: limits.acceleration: has 3 values"},
      {"limits:\n  velocity: [1, 0]", "test.yaml:2: limits.velocity[1] must be > 0, got 0"},
      {"limits:\n  jerk: [1, -5]", "test.yaml:2: limits.jerk[1] must be > 0, got -5"},
      {"limits:\n  velocity: [1, 2]\n  jerk: [1]", "test.yaml:3: limits.jerk: has 1 values"},
      {"limits:\n  margin: 1.5", "limits.margin: must be in (0, 1], got 1.5"},
      {"limits: [1, 2]", "test.yaml:1: limits: expected a mapping"},
      {"limits:\n  max_speed_scale: 1e6",
       "test.yaml:2: limits.max_speed_scale: at most 100, got 1e6"},
      {"limits:\n  max_speed_scale: -1", "limits.max_speed_scale: must be > 0, got -1"},
      {"limits:\n  derived_factor: 0.5", "limits.derived_factor: must be in [1, 100], got 0.5"},
      {"status_rate: 1e9", "test.yaml:1: status_rate: at most 1000 Hz, got 1e9"},
      {"channels:\n  setpoint: 'A B'", "channels.setpoint: a channel name must be non-empty"},
      {"stepper:\n  erk_order: 9", "test.yaml:2: stepper.erk_order: must be in 2..8, got 9"},
      {"stepper:\n  speed_ramp_time: -1", "stepper.speed_ramp_time: must be >= 0, got -1"},
      {"integrator: rk4", "test.yaml:1: integrator: 'rk4' is not one of erk, cvode"},
      {"initial_position: 3", "initial_position: expected a list of numbers"},
      {"max_catch_up_ticks: 0", "max_catch_up_ticks: must be in 1..1000000, got 0"},
      {"rate: [1", "test.yaml:1: not valid YAML"},
      {"robot:\n  state: yes please",
       "test.yaml:2: robot.state: 'yes please' is not true or false"},
      {"robot:\n  state_timeout: -1", "test.yaml:2: robot.state_timeout: must be >= 0, got -1"},
      {"robot:\n  state_timeout: 60",
       "test.yaml:2: robot.state_timeout: must be in [0, 10], got 60"},
      {"robot:\n  tracking:\n    halt_at: 0.01",
       "robot.tracking.halt_at: must be above tracking.slow_from"},
      {"robot:\n  tracking:\n    stop_beyond: 0.06",
       "robot.tracking.stop_beyond: must be at least tracking.pause_beyond"},
      {"robot:\n  tracking:\n    brake: 1", "test.yaml:3: robot.tracking.brake: unknown key"},
      {"robot:\n  commander_timeout: .inf", "robot.commander_timeout: '.inf' is not finite"},
      {"channel_prefix: 'A B'",
       "test.yaml:1: channel_prefix: a prefix must be at most 64 characters"},
      {"joint_names: x", "test.yaml:1: joint_names: expected a list of names"},
      {"joint_names: ['']", "test.yaml:1: joint_names[0]: a name of 1 to 64 characters"},
      {"channels:\n  robot_state: ''", "channels.robot_state: a channel name must be non-empty"},
  };
  for (const auto& [yaml, expected] : cases) {
    EXPECT_NE(error_of(yaml).find(expected), std::string::npos)
        << "config:\n"
        << yaml << "\nerror: " << error_of(yaml) << "\nexpected: " << expected;
  }
}

TEST(DaemonConfig, ReadsTheRobotLoopKeys) {
  const DaemonConfig config = daemon_config_from_yaml(
      "channel_prefix: LEFT_\nrobot_id: left\njoint_names: [shoulder, elbow]\n"
      "channels:\n  robot_state: MEASURED\n"
      "robot:\n  state: true\n  state_timeout: 0.02\n  error_filter_time: 0.005\n"
      "  commander_timeout: 0.5\n"
      "  tracking: {slow_from: 0.01, halt_at: 0.03, pause_beyond: 0.04, stop_beyond: 0.08}\n",
      "test.yaml", "");
  const RobotLoopOptions& r = config.executive.robot;
  EXPECT_TRUE(r.enabled);
  EXPECT_EQ(r.state_timeout, 0.02);
  EXPECT_EQ(r.error_filter_time, 0.005);
  EXPECT_EQ(r.commander_timeout, 0.5);
  EXPECT_EQ(r.slow_from, 0.01);
  EXPECT_EQ(r.halt_at, 0.03);
  EXPECT_EQ(r.pause_beyond, 0.04);
  EXPECT_EQ(r.stop_beyond, 0.08);
  EXPECT_EQ(config.channel_prefix, "LEFT_");
  EXPECT_EQ(config.identity.robot_id, "left");
  EXPECT_EQ(config.identity.joint_names, (std::vector<std::string>{"shoulder", "elbow"}));
  EXPECT_EQ(config.channels.robot_state, "MEASURED") << "as named; aldmpd adds the prefix";
  const Channels prefixed = with_prefix(config.channels, config.channel_prefix);
  EXPECT_EQ(prefixed.robot_state, "LEFT_MEASURED");
  EXPECT_EQ(prefixed.setpoint, "LEFT_ALDMP_SETPOINT");
  EXPECT_EQ(prefixed.status, "LEFT_ALDMP_STATUS");
  EXPECT_EQ(prefixed.target, "LEFT_ALDMP_TARGET");
  EXPECT_EQ(prefixed.phase, "LEFT_ALDMP_PHASE");
  EXPECT_FALSE(daemon_config_from_yaml("rate: 500", "t", "").executive.robot.enabled)
      << "off by default";
}

TEST(DaemonConfig, LoadsPrimitiveFilesAndFolders) {
  const std::string folder = temporary_folder("config");
  save_primitive(fitted("curve2d.csv"), folder + "/b_curve.yaml");
  save_primitive(fitted("pause2d.csv"), folder + "/a_pause.yaml");
  { std::ofstream(folder + "/notes.txt") << "not a primitive"; }
  const std::vector<Primitive> all = load_primitives({folder});
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].name(), "pause2d") << "name order of the files";
  EXPECT_EQ(all[1], fitted("curve2d.csv"));
  EXPECT_EQ(load_primitives({folder + "/b_curve.yaml"}).size(), 1u);

  const auto error = [](const std::vector<std::string>& paths) {
    try {
      load_primitives(paths);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(error({folder + "/missing.yaml"}).find("missing.yaml: no such primitive file"),
            std::string::npos);
  const std::string empty = temporary_folder("config-empty");
  EXPECT_NE(error({empty}).find("no primitive files (*.yaml) in this folder"), std::string::npos);
  { std::ofstream(folder + "/c_bad.yaml") << "format: aldmp-primitive/1\nname: [\n"; }
  EXPECT_NE(error({folder}).find("c_bad.yaml"), std::string::npos);
  std::filesystem::remove_all(folder);
  std::filesystem::remove_all(empty);
}

}  // namespace
}  // namespace aldmp::test
