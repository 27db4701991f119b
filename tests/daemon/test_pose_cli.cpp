// The shell tool's LCM verbs in pose mode, end to end: the real aldmpd with a pose primitive
// fitted by `aldmp fit` from examples/poses/reach.csv, over udpm inside the test binary's
// private network namespace, prefixed channels. `aldmp send --pose` starts it and moves its goal
// pose; `aldmp echo` (JSON) records the lcmt_pose_setpoints: unit quaternions, and the moved goal
// reached. Bad poses are refused by `aldmp send` naming the option and the value, and nothing
// reaches the pose target channel; a malformed pose setpoint is reported by `aldmp echo`.
#include <signal.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include "aldmp/lcmt_pose_setpoint.hpp"
#include "aldmp/pose_io.hpp"
#include "aldmp/quaternion.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

constexpr const char* kPrefix = "R2_";

std::string channel(const char* name) { return std::string(kPrefix) + name; }

// The N numbers of the JSON array after "key":[ in `line` (empty if the key is missing).
std::vector<double> json_numbers(const std::string& line, const std::string& key) {
  const std::string marker = "\"" + key + "\":[";
  const std::size_t at = line.find(marker);
  std::vector<double> values;
  if (at == std::string::npos) return values;
  const char* cursor = line.c_str() + at + marker.size();
  while (*cursor != ']' && *cursor != '\0') {
    char* end = nullptr;
    values.push_back(std::strtod(cursor, &end));
    if (end == cursor) return {};  // null (a non-finite value) or garbage
    cursor = *end == ',' ? end + 1 : end;
  }
  return values;
}

std::string pose_text(const Pose& pose) {
  std::ostringstream text;
  text.precision(17);
  const Eigen::Quaterniond& q = pose.orientation;
  text << pose.position.x() << "," << pose.position.y() << "," << pose.position.z() << "," << q.w()
       << "," << q.x() << "," << q.y() << "," << q.z();
  return text.str();
}

class PoseCli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!private_network_ready()) GTEST_SKIP() << private_network_note();
    folder_ = temporary_folder("posecli");
    std::filesystem::permissions(folder_, std::filesystem::perms::all);
    std::string out;
    ASSERT_EQ(
        run_command({ALDMP_CLI, "fit", std::string(ALDMP_SOURCE_DIR) + "/examples/poses/reach.csv",
                     "-o", folder_ + "/reach.yaml", "-q"},
                    out),
        0)
        << out;
    std::ofstream(folder_ + "/aldmpd.yaml")
        << "status_rate: 20\nmax_catch_up_ticks: 1000\nchannel_prefix: " << kPrefix
        << "\nframe_id: base\n";
    daemon_ = spawn({ALDMPD, "--config", folder_ + "/aldmpd.yaml", "--primitive",
                     folder_ + "/reach.yaml", "--lcm-url", kUdpmUrl},
                    folder_ + "/aldmpd.log");
    ASSERT_EQ(echo(channel("ALDMP_STATUS"), 1, 10.0, out), 0)
        << "aldmpd is not up: " << out << log();
  }
  void TearDown() override {
    if (daemon_.pid > 0) {
      kill(daemon_.pid, SIGTERM);
      EXPECT_EQ(wait_for(daemon_, 5.0), 0) << log();
    }
    if (!folder_.empty()) std::filesystem::remove_all(folder_);
  }
  std::string log() const { return read_file(folder_ + "/aldmpd.log"); }

  // aldmp send ACTION... with the prefixed channels.
  int send(std::vector<std::string> words, std::string& out) {
    std::vector<std::string> argv{ALDMP_CLI, "send"};
    argv.insert(argv.end(), words.begin(), words.end());
    for (const std::string& option :
         {"--lcm-url=" + std::string(kUdpmUrl), "--status-channel=" + channel("ALDMP_STATUS"),
          "--phase-channel=" + channel("ALDMP_PHASE"),
          "--pose-channel=" + channel("ALDMP_POSE_TARGET"), std::string("--timeout=5")}) {
      argv.push_back(option);
    }
    return run_command(argv, out);
  }
  std::vector<std::string> echo_argv(const std::string& name, int count, double timeout) const {
    return {ALDMP_CLI,
            "echo",
            "--channel",
            name,
            "--count",
            std::to_string(count),
            "--timeout",
            std::to_string(timeout),
            std::string("--lcm-url=") + kUdpmUrl};
  }
  int echo(const std::string& name, int count, double timeout, std::string& out) {
    return run_command(echo_argv(name, count, timeout), out, timeout + 10.0);
  }
  std::vector<std::string> lines(const std::string& file) const {
    std::istringstream in(read_file(file));
    std::vector<std::string> result;
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line.front() == '{') result.push_back(line);
    }
    return result;
  }

  std::string folder_;
  Child daemon_;
};

TEST_F(PoseCli, SendMovesThePoseGoalAndEchoShowsUnitSetpointsReachingIt) {
  const PosePrimitive primitive = load_pose_primitive(folder_ + "/reach.yaml");
  const PosePrimitiveData& d = primitive.data();
  // The goal moved by (0.04, -0.03, 0.02) and turned 20 degrees further about z.
  Pose moved;
  moved.position = d.goal.position + Eigen::Vector3d(0.04, -0.03, 0.02);
  moved.orientation =
      (quaternion_exp(Eigen::Vector3d(0.0, 0.0, 0.5 * 0.3490658503988659)) * d.goal.orientation)
          .normalized();

  // Every setpoint from before the start to well after the motion's end (1 kHz).
  const int expected = static_cast<int>(1000.0 * (d.duration + 6.0));
  Child recorder =
      spawn(echo_argv(channel("ALDMP_POSE_SETPOINT"), expected, 60.0), folder_ + "/setpoints.json");
  std::string out;
  ASSERT_EQ(echo(channel("ALDMP_STATUS"), 4, 5.0, out), 0)
      << out;  // the recorder listens too by now
  ASSERT_EQ(send({"start", "reach", "--pose"}, out), 0) << out << log();
  EXPECT_NE(out.find("accepted #1 start reach"), std::string::npos) << out;
  ASSERT_EQ(send({"goal", pose_text(moved), "--pose"}, out), 0) << out << log();
  EXPECT_NE(out.find("accepted #1 goal"), std::string::npos) << out;
  const auto code = wait_for(recorder, 70.0);
  ASSERT_EQ(code, 0) << read_file(folder_ + "/setpoints.json").substr(0, 2000);

  const std::vector<std::string> got = lines(folder_ + "/setpoints.json");
  ASSERT_EQ(got.size(), static_cast<std::size_t>(expected));
  double worst_norm = 0.0;
  int running = 0;
  for (const std::string& line : got) {
    ASSERT_NE(line.find("\"type\":\"lcmt_pose_setpoint\""), std::string::npos) << line;
    ASSERT_NE(line.find("\"frame_id\":\"base\""), std::string::npos) << line;
    const std::vector<double> q = json_numbers(line, "orientation");
    ASSERT_EQ(q.size(), 4u) << line;
    for (const char* key : {"position", "linear_velocity", "angular_velocity",
                            "linear_acceleration", "angular_acceleration"}) {
      ASSERT_EQ(json_numbers(line, key).size(), 3u) << key << " in " << line;
    }
    worst_norm =
        std::max(worst_norm,
                 std::abs(std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0));
    if (line.find("\"state\":\"running\"") != std::string::npos) ++running;
  }
  std::printf("echoed pose setpoints: %zu (%d running); max ||q| - 1| %.2e\n", got.size(), running,
              worst_norm);
  // %.17g keeps the published doubles; the daemon's are unit within 1e-12 (PoseDaemonProcess).
  EXPECT_LE(worst_norm, 1e-12);
  EXPECT_GT(running, 500) << "the motion ran while echo listened";
  const std::string& last = got.back();
  EXPECT_NE(last.find("\"state\":\"finished\""), std::string::npos) << last;
  const std::vector<double> p = json_numbers(last, "position"),
                            q = json_numbers(last, "orientation");
  const double position_error = (Eigen::Vector3d(p[0], p[1], p[2]) - moved.position).norm();
  const double angle_error =
      angle_between(Eigen::Quaterniond(q[0], q[1], q[2], q[3]), moved.orientation);
  std::printf("at the end: position error %.2e m, angle error %.2e rad\n", position_error,
              angle_error);
  EXPECT_LE(position_error, 1e-3);
  EXPECT_LE(angle_error, 2e-3);
}

TEST_F(PoseCli, BadPosesAreRefusedBeforeSendingAndMalformedSetpointsReported) {
  const std::string file = folder_ + "/targets.json";
  Child watcher = spawn(echo_argv(channel("ALDMP_POSE_TARGET"), 1, 20.0), file);
  std::string out;
  ASSERT_EQ(echo(channel("ALDMP_STATUS"), 4, 5.0, out), 0) << out;  // the watcher listens by now

  struct Bad {
    std::vector<std::string> words;
    std::string message;
  };
  const std::vector<Bad> bad{
      {{"goal", "0.1,0.2,0.3,2,0,0,0", "--pose"},
       "goal: '0.1,0.2,0.3,2,0,0,0': the quaternion qw,qx,qy,qz has |q| = 2 (a unit quaternion "
       "within 0.001 is needed)"},
      {{"start", "reach", "--pose", "--goal=0.1,0.2,0.3,1,0,0"},
       "--goal: '0.1,0.2,0.3,1,0,0' has 6 value(s); a pose is 7: x,y,z,qw,qx,qy,qz"},
      {{"start", "reach", "--pose", "--start=0,0,0,0.9,0,0,0"},
       "--start: '0,0,0,0.9,0,0,0': the quaternion qw,qx,qy,qz has |q| = 0.9"},
      {{"goal", "--pose", "--goal=0,0,nan,1,0,0,0"}, "--goal: 'nan' is not a finite number"},
      {{"goal", "--pose", "--goal=0,0,0,1,0,0,0,1"}, "--goal: '0,0,0,1,0,0,0,1' has 8 value(s)"},
      {{"start", "reach", "--pose", "--query=0.5"}, "--query does not apply with --pose"},
  };
  for (const Bad& b : bad) {
    EXPECT_EQ(send(b.words, out), 2) << out;
    EXPECT_NE(out.find(b.message), std::string::npos)
        << "expected: " << b.message << "\ngot: " << out;
  }
  // The one good goal the watcher may see (refused by the daemon: nothing runs; --no-wait).
  ASSERT_EQ(send({"goal", "0.5,0.25,0.125,0,1,0,0", "--pose", "--no-wait", "--sequence=7"}, out), 0)
      << out;
  ASSERT_EQ(wait_for(watcher, 25.0), 0) << read_file(file);
  const std::vector<std::string> seen = lines(file);
  ASSERT_EQ(seen.size(), 1u) << read_file(file);
  EXPECT_NE(seen[0].find("\"type\":\"lcmt_pose_target\""), std::string::npos) << seen[0];
  EXPECT_NE(seen[0].find("\"sequence\":7,\"action\":\"goal\""), std::string::npos) << seen[0];
  EXPECT_EQ(json_numbers(seen[0], "goal_position"), (std::vector<double>{0.5, 0.25, 0.125}))
      << seen[0];
  EXPECT_EQ(json_numbers(seen[0], "goal_orientation"), (std::vector<double>{0.0, 1.0, 0.0, 0.0}))
      << seen[0];

  // A pose setpoint cut short: its fingerprint, then half its fields.
  lcmt_pose_setpoint whole{};
  whole.orientation[0] = 1.0;
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(whole.getEncodedSize()));
  ASSERT_EQ(whole.encode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  bytes.resize(bytes.size() / 2);
  Child reporter = spawn(echo_argv(channel("TORN"), 1, 20.0), folder_ + "/torn.json");
  ASSERT_EQ(echo(channel("ALDMP_STATUS"), 4, 5.0, out), 0) << out;
  lcm::LCM lcm(kUdpmUrl);
  ASSERT_TRUE(lcm.good());
  ASSERT_EQ(lcm.publish(channel("TORN"), bytes.data(), static_cast<unsigned int>(bytes.size())), 0);
  ASSERT_EQ(wait_for(reporter, 25.0), 0) << read_file(folder_ + "/torn.json");
  EXPECT_NE(read_file(folder_ + "/torn.json")
                .find("\"type\":\"lcmt_pose_setpoint\",\"error\":\"malformed: does not decode as "
                      "lcmt_pose_setpoint\""),
            std::string::npos)
      << read_file(folder_ + "/torn.json");
}

}  // namespace
}  // namespace aldmp::test
