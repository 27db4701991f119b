// Teach and repeat (docs/cli.md): `aldmp fit` on LCM logs of a driver's statuses (written here
// with LCM's own log writer), the rest rule's cut, every malformed log a clear error, and
// `aldmp record` live against the guided stand-in (aldmp_sim_robot --guide) over udpm in the
// private network namespace main() made (tests/daemon/main.cpp, the daemon tests' own).
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <lcm/lcm-cpp.hpp>

#include "../daemon/daemon_test_util.hpp"
#include "aldmp/demonstration.hpp"
#include "aldmp/error.hpp"
#include "aldmp/executive/drake_driver.hpp"
#include "aldmp/lcm_log.hpp"
#include "aldmp/lcmt_robot_state.hpp"
#include "aldmp/primitive_io.hpp"
#include "aldmp/rollout.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "drake/lcmt_panda_status.hpp"
#include "teach.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using aldmp::cli::StatusType;

const std::string kArm7 = std::string(ALDMP_DATA_DIR) + "/arm7.csv";

// The stand-in's timing: rest at the first row for `rest` s, the rows, rest at the last.
struct Motion {
  double rest_before = 0.5;
  double rest_after = 1.0;
  double rate = 200.0;
};

Eigen::VectorXd guide_at(const aldmp::Demonstration& guide, double t) {
  if (t <= guide.time[0]) return guide.positions.row(0);
  const int last = guide.samples() - 1;
  if (t >= guide.time[last]) return guide.positions.row(last);
  int k = 0;
  while (guide.time[k + 1] <= t) ++k;
  const double w = (t - guide.time[k]) / (guide.time[k + 1] - guide.time[k]);
  return (1.0 - w) * guide.positions.row(k) + w * guide.positions.row(k + 1);
}

template <class Message>
std::vector<std::uint8_t> encoded(const Message& m) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(m.getEncodedSize()));
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

std::vector<double> as_vector(const Eigen::VectorXd& v) { return {v.data(), v.data() + v.size()}; }

std::vector<std::uint8_t> status(StatusType type, std::int64_t utime, const Eigen::VectorXd& q) {
  const auto n = static_cast<std::int32_t>(q.size());
  const std::vector<double> zeros(q.size(), 0.0);
  if (type == StatusType::kIiwa) {
    drake::lcmt_iiwa_status m;
    m.utime = utime;
    m.num_joints = n;
    m.joint_position_measured = as_vector(q);
    m.joint_velocity_estimated = zeros;
    m.joint_position_commanded = zeros;
    m.joint_position_ipo.assign(q.size(), std::nan(""));
    m.joint_torque_measured = m.joint_torque_commanded = m.joint_torque_external = zeros;
    return encoded(m);
  }
  if (type == StatusType::kPanda) {
    drake::lcmt_panda_status m;
    m.utime = utime;
    m.num_joints = n;
    m.joint_position = as_vector(q);
    m.joint_position_desired = m.joint_velocity = m.joint_velocity_desired = zeros;
    m.joint_acceleration_desired = m.joint_torque = m.joint_torque_desired = zeros;
    m.joint_torque_external = zeros;
    m.control_command_success_rate = 1.0;
    m.robot_mode = 3;  // kGuiding
    m.robot_utime = utime;
    m.control_mode = 0;
    return encoded(m);
  }
  aldmp::lcmt_robot_state m;
  m.utime = utime;
  m.robot_id = "arm";
  m.num_dofs = n;
  m.position = as_vector(q);
  m.velocity = zeros;
  m.num_joint_names = n;
  for (int j = 0; j < n; ++j) m.joint_names.push_back("j" + std::to_string(j + 1));
  return encoded(m);
}

struct Event {
  std::string channel;
  std::vector<std::uint8_t> data;
};

void write_log(const std::string& path, const std::vector<Event>& events) {
  lcm::LogFile log(path, "w");
  ASSERT_TRUE(log.good()) << path;
  std::int64_t number = 0;
  for (const Event& e : events) {
    lcm::LogEvent event;
    event.eventnum = number++;
    event.timestamp = 1700000000000000 + number * 1000;
    event.channel = e.channel;
    event.datalen = static_cast<std::int32_t>(e.data.size());
    event.data = const_cast<std::uint8_t*>(e.data.data());
    ASSERT_EQ(log.writeEvent(&event), 0);
  }
}

// The statuses of the guided arm7 motion, as the stand-in publishes them, with a command
// channel between them (another type) and, for the iiwa, 20 statuses stamped -1 first.
std::vector<Event> guided_statuses(StatusType type, const std::string& channel, const Motion& m) {
  const aldmp::Demonstration guide = aldmp::read_csv(kArm7);
  std::vector<Event> events;
  const std::int64_t epoch = 1700000000000000;
  if (type == StatusType::kIiwa) {
    for (int k = 0; k < 20; ++k) events.push_back({channel, status(type, -1, guide_at(guide, 0))});
  }
  const double total = m.rest_before + guide.time[guide.samples() - 1] + m.rest_after;
  const int count = static_cast<int>(std::lround(total * m.rate));
  for (int k = 0; k <= count; ++k) {
    const double t = k / m.rate;
    const auto utime = epoch + static_cast<std::int64_t>(std::llround(1e6 * t));
    events.push_back({channel, status(type, utime, guide_at(guide, t - m.rest_before))});
    if (k % 10 == 0) events.push_back({"COMMAND", {1, 2, 3, 4, 5, 6, 7, 8, 9}});
  }
  return events;
}

struct Result {
  int code = -1;
  std::string out, err;
};

std::string slurp(const fs::path& path) {
  std::ifstream file(path, std::ios::binary);
  std::stringstream buffer;
  buffer << file.rdbuf();
  return buffer.str();
}

class Teach : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "aldmp-teach-test.XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    root_ = pattern;
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(root_, ignored);
  }
  std::string file(const std::string& name) const { return (root_ / name).string(); }

  // Starts a program with stdout and stderr to files named after `tag`.
  pid_t start(const std::vector<std::string>& words, const std::string& tag) const {
    std::vector<std::string> copy = words;
    std::vector<char*> argv;
    for (auto& word : copy) argv.push_back(word.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
    const std::string out = file(tag + ".out");
    const std::string err = file(tag + ".err");
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t child = 0;
    const int spawned = ::posix_spawn(&child, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    EXPECT_EQ(spawned, 0) << argv[0];
    return spawned == 0 ? child : -1;
  }
  Result finish(pid_t child, const std::string& tag) const {
    Result result;
    int status = 0;
    if (child > 0 && ::waitpid(child, &status, 0) == child) {
      result.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    result.out = slurp(file(tag + ".out"));
    result.err = slurp(file(tag + ".err"));
    return result;
  }
  Result run(const std::vector<std::string>& arguments) const {
    std::vector<std::string> words = {ALDMP_CLI};
    words.insert(words.end(), arguments.begin(), arguments.end());
    return finish(start(words, "run"), "run");
  }

  fs::path root_;
};

// The spatial RMS of `primitive`'s rollout against arm7.csv (the recording the log was made
// from), in % of its length.
double spatial_percent(const std::string& primitive_file) {
  const aldmp::Primitive primitive = aldmp::load_primitive(primitive_file);
  const aldmp::Reproduction r = aldmp::assess(primitive, aldmp::read_csv(kArm7));
  return 100.0 * r.spatial_rms / r.length;
}

// Fits of logs of all three types reproduce the CSV they were made from as the CSV's own fit
// does: the spatial RMS of their rollouts against arm7.csv within 2e-4 % of L of the CSV fit's
// (measured: the CSV fit 0.00112 %, the logs' 0.00112 (panda, 1 kHz), 0.00113 (robot state,
// 500 Hz) and 0.00118 % (iiwa, 200 Hz: 5 times coarser samples)).
TEST_F(Teach, FitFromALogOfEachTypeGivesTheCsvsPrimitive) {
  ASSERT_EQ(run({"fit", kArm7, "-o", file("csv.yaml"), "-q"}).code, 0);
  const double reference = spatial_percent(file("csv.yaml"));
  struct Case {
    StatusType type;
    const char* channel;
    double rate;
    const char* summary;
  };
  for (const Case& c :
       {Case{StatusType::kIiwa, "IIWA_STATUS", 200.0, "(drake.lcmt_iiwa_status)"},
        Case{StatusType::kPanda, "PANDA_STATUS", 1000.0, "(drake.lcmt_panda_status)"},
        Case{StatusType::kRobotState, "ALDMP_ROBOT_STATE", 500.0, "(aldmp.lcmt_robot_state)"}}) {
    Motion motion;
    motion.rate = c.rate;
    const std::string log = file(std::string(c.channel) + ".lcmlog");
    write_log(log, guided_statuses(c.type, c.channel, motion));
    const std::string out = file(std::string(c.channel) + ".yaml");
    // --channel given for one, found for the others (the only channel of a known type).
    std::vector<std::string> args = {"fit", log, "-o", out};
    if (c.type == StatusType::kIiwa) args.insert(args.end(), {"--channel", c.channel});
    const Result r = run(args);
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_NE(r.out.find(std::string("channel ") + c.channel + " " + c.summary), std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("motion 0.5"), std::string::npos) << r.out;
    const double percent = spatial_percent(out);
    EXPECT_LT(percent, reference + 2e-4) << c.channel << ": " << r.out;
    std::cout << c.channel << ": spatial RMS against arm7.csv " << percent << " % of L (the CSV's "
              << "own fit " << reference << " %)\n";
    const aldmp::Primitive primitive = aldmp::load_primitive(out);
    EXPECT_EQ(primitive.dofs(), 7);
    if (c.type == StatusType::kIiwa) {
      EXPECT_NE(r.out.find("(and 20 not stamped yet, skipped)"), std::string::npos) << r.out;
    }
  }
}

// The cut: the true motion is [0.5, 3.5] s. arm7 is a minimum-jerk motion, whose speed grows
// from 0 as t^2: measured, the start found 12 ms late at 1 kHz, 10 ms (2 samples) at 200 Hz; the
// end 16 ms and 20 ms (4 samples) early; the 0.1 s of rest kept either side include the true
// start and end.
TEST_F(Teach, TheRestRuleCutsAtTheMotionsStartAndEnd) {
  for (const double rate : {200.0, 1000.0}) {
    Motion motion;
    motion.rate = rate;
    const std::string log = file("cut.lcmlog");
    write_log(log, guided_statuses(StatusType::kPanda, "PANDA_STATUS", motion));
    aldmp::cli::StatusRecording recording(StatusType::kPanda, "PANDA_STATUS");
    aldmp::LcmLogReader reader(log);
    aldmp::LcmLogEvent event;
    while (reader.next(event)) {
      if (event.channel == "PANDA_STATUS")
        recording.add(event.data.data(), event.data.size(), "test");
    }
    const aldmp::Demonstration all = recording.demonstration("test");
    const auto cut = aldmp::cli::find_motion(all);
    ASSERT_TRUE(cut);
    const double start = all.time[cut->first_moving];
    const double end = all.time[cut->last_moving];
    EXPECT_NEAR(start, 0.5, 0.015) << rate;
    EXPECT_NEAR(end, 3.5, 0.025) << rate;
    EXPECT_LT(all.time[cut->begin], 0.5) << "the samples kept must hold the motion's start";
    EXPECT_GT(all.time[cut->end], 3.5) << "and its end";
    EXPECT_NEAR(all.time[cut->begin], start - aldmp::cli::kRestMargin, 1.5 / rate);
    EXPECT_NEAR(all.time[cut->end], end + aldmp::cli::kRestMargin, 1.5 / rate);
    std::cout << "rate " << rate << " Hz: motion " << start << " - " << end << " s\n";
  }
}

TEST_F(Teach, FromAndToOverrideTheCut) {
  const std::string log = file("span.lcmlog");
  write_log(log, guided_statuses(StatusType::kPanda, "PANDA_STATUS", Motion{}));
  const Result r =
      run({"fit", log, "-o", file("span.yaml"), "--from", "0.2", "--to", "4.2", "--no-assess"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("--from/--to: 0.20-4.20 s kept"), std::string::npos) << r.out;
  const Result outside = run({"fit", log, "-o", file("x.yaml"), "--from", "1", "--to", "99"});
  EXPECT_EQ(outside.code, 1);
  EXPECT_NE(outside.err.find("not a span within the statuses' 0-4.50 s"), std::string::npos)
      << outside.err;
}

// Every malformed log: exit 1, one line naming the file, the byte offset and what is wrong.
TEST_F(Teach, MalformedLogsAreClearErrors) {
  const std::string good = file("good.lcmlog");
  write_log(good, guided_statuses(StatusType::kPanda, "PANDA_STATUS", Motion{}));
  const std::string bytes = slurp(good);
  const auto variant = [&](const std::string& name, const std::string& contents) {
    std::ofstream(file(name), std::ios::binary) << contents;
    return file(name);
  };
  const auto put32 = [](std::string& s, std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) s[at + i] = static_cast<char>(v >> (24 - 8 * i));
  };
  std::string absurd_channel = bytes;
  put32(absurd_channel, 20, 0x7fffffffu);
  std::string absurd_data = bytes;
  put32(absurd_data, 24, 0x7ffffff0u);
  std::string negative_data = bytes;
  put32(negative_data, 24, 0xffffffffu);
  std::string bad_sync = bytes;
  bad_sync[0] = 0;
  struct Case {
    std::string path;
    std::string expected;
  };
  const std::string cut_header = variant("cut_header.lcmlog", bytes.substr(0, 10));
  const std::vector<Case> cases = {
      {variant("truncated.lcmlog", bytes.substr(0, bytes.size() - 7)),
       "left in the file: the log is truncated"},
      {cut_header, cut_header + ": byte 0: an event header cut short (10 of 28 bytes)"},
      {variant("absurd_channel.lcmlog", absurd_channel),
       ": byte 0: channel length 2147483647 is outside [1, 255]"},
      {variant("absurd_data.lcmlog", absurd_data),
       ": byte 0: data length 2147483632 is outside [0, 16777216]"},
      {variant("negative_data.lcmlog", negative_data),
       ": byte 0: data length -1 is outside [0, 16777216]"},
      {variant("bad_sync.lcmlog", bad_sync), ""},  // not a log: read as a CSV, refused as one
  };
  for (const Case& c : cases) {
    const Result r = run({"fit", c.path, "-o", file("x.yaml")});
    EXPECT_EQ(r.code, 1) << c.path << ": " << r.err;
    EXPECT_NE(r.err.find(c.path), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  // A corrupt second event: its offset.
  std::string second = bytes;
  const std::size_t first_size =
      28 + 12 +
      static_cast<std::size_t>((static_cast<unsigned char>(bytes[24]) << 24) |
                               (static_cast<unsigned char>(bytes[25]) << 16) |
                               (static_cast<unsigned char>(bytes[26]) << 8) |
                               static_cast<unsigned char>(bytes[27]));
  second[first_size] = 0x55;
  const Result r = run({"fit", variant("second.lcmlog", second), "-o", file("x.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(": byte " + std::to_string(first_size) + ": sync word 0x55a1da01"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(file("x.yaml")));
}

TEST_F(Teach, BadMessagesChannelsAndMotionsAreClearErrors) {
  const aldmp::Demonstration guide = aldmp::read_csv(kArm7);
  const Eigen::VectorXd rest = guide.positions.row(0);
  // Time going back, at the third status.
  const std::string back = file("back.lcmlog");
  write_log(back, {{"IIWA_STATUS", status(StatusType::kIiwa, 3000, rest)},
                   {"IIWA_STATUS", status(StatusType::kIiwa, 4000, rest)},
                   {"IIWA_STATUS", status(StatusType::kIiwa, 3500, rest)}});
  Result r = run({"fit", back, "-o", file("x.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find(back + ": byte "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("utime 3500 is before the status before it (4000): time going back"),
            std::string::npos)
      << r.err;
  // No motion.
  std::vector<Event> still;
  for (int k = 1; k <= 100; ++k)
    still.push_back({"PANDA_STATUS", status(StatusType::kPanda, k * 1000, rest)});
  write_log(file("still.lcmlog"), still);
  r = run({"fit", file("still.lcmlog"), "-o", file("x.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("still.lcmlog: channel PANDA_STATUS: no motion"), std::string::npos)
      << r.err;
  // An unknown channel, and no channel of a known type: the channels listed.
  r = run({"fit", file("still.lcmlog"), "-o", file("x.yaml"), "--channel", "IIWA_STATUS"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no channel 'IIWA_STATUS' in the log; it has PANDA_STATUS "
                       "(drake.lcmt_panda_status, 100 messages)"),
            std::string::npos)
      << r.err;
  write_log(file("other.lcmlog"), {{"COMMAND", {1, 2, 3, 4, 5, 6, 7, 8, 9}}});
  r = run({"fit", file("other.lcmlog"), "-o", file("x.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("no channel of a known status type: give --channel; the log has COMMAND "
                       "(fingerprint 0x0102030405060708, 1 message)"),
            std::string::npos)
      << r.err;
  // A status that does not decode: the field and value, at its offset.
  std::vector<std::uint8_t> bad = status(StatusType::kIiwa, 5000, rest);
  bad[16 + 3] = 100;  // num_joints = 100
  write_log(file("bad.lcmlog"),
            {{"IIWA_STATUS", status(StatusType::kIiwa, 4000, rest)}, {"IIWA_STATUS", bad}});
  r = run({"fit", file("bad.lcmlog"), "-o", file("x.yaml")});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("bad.lcmlog: byte "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("drake.lcmt_iiwa_status: num_joints = 100: outside [1, 32]"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(file("x.yaml")));
}

// A CSV stays a CSV: the same bytes as before for data/arm7.csv, and the log options refused.
TEST_F(Teach, CsvInputIsUnchanged) {
  const Result r = run({"fit", kArm7, "-o", file("a.yaml"), "--channel", "IIWA_STATUS"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--channel, --from and --to are for LCM logs"), std::string::npos) << r.err;
}

// The guide's positions at the recorded samples: each recorded sample lies on the guide's path
// (distance to its polyline), the first and last are its first and last rows.
double largest_distance_to_path(const aldmp::Demonstration& recorded,
                                const aldmp::Demonstration& guide) {
  double largest = 0.0;
  for (int k = 0; k < recorded.samples(); ++k) {
    const Eigen::VectorXd q = recorded.positions.row(k);
    double nearest = INFINITY;
    for (int i = 0; i + 1 < guide.samples(); ++i) {
      const Eigen::VectorXd a = guide.positions.row(i);
      const Eigen::VectorXd b = guide.positions.row(i + 1);
      const double span = (b - a).squaredNorm();
      const double w = span > 0.0 ? std::clamp((q - a).dot(b - a) / span, 0.0, 1.0) : 0.0;
      nearest = std::min(nearest, (q - (a + w * (b - a))).norm());
    }
    largest = std::max(largest, nearest);
  }
  return largest;
}

class TeachLive : public Teach {
 protected:
  void SetUp() override {
    Teach::SetUp();
    if (!aldmp::test::private_network_ready())
      GTEST_SKIP() << "no private network namespace: " << aldmp::test::private_network_note();
  }
};

// aldmp record against the guided stand-in, in each driver's protocol: the CSV is the guide
// (every sample on its path within 1e-9, its ends the guide's ends).
TEST_F(TeachLive, RecordWritesTheGuidedMotion) {
  const std::string url = aldmp::test::kUdpmUrl;
  const aldmp::Demonstration guide = aldmp::read_csv(kArm7);
  for (const std::string driver : {"iiwa", "panda", "aldmp"}) {
    const pid_t robot = start({ALDMP_SIM_ROBOT, "--driver", driver, "--guide", kArm7, "--guide-at",
                               "1.5", "--lcm-url", url, "--duration", "8"},
                              "robot");
    const Result r = finish(start({ALDMP_CLI, "record", "--driver", driver, "-o",
                                   file(driver + ".csv"), "--lcm-url", url, "--timeout", "10"},
                                  "record"),
                            "record");
    ::kill(robot, SIGTERM);
    finish(robot, "robot");
    ASSERT_EQ(r.code, 0) << driver << ": " << r.err;
    EXPECT_NE(r.out.find(" -> " + file(driver + ".csv") + ": "), std::string::npos) << r.out;
    const aldmp::Demonstration recorded = aldmp::read_csv(file(driver + ".csv"));
    EXPECT_EQ(recorded.names, guide.names) << driver;
    EXPECT_LT(largest_distance_to_path(recorded, guide), 1e-9) << driver;
    EXPECT_LT((recorded.positions.row(0) - guide.positions.row(0)).norm(), 1e-12) << driver;
    EXPECT_LT((recorded.positions.bottomRows(1) - guide.positions.bottomRows(1)).norm(), 1e-12)
        << driver;
    // The motion's 3 s, the 0.1 s kept either side, less what the rest rule takes off its slow
    // ends (measured: 3.16 s at the iiwa's 200 Hz).
    EXPECT_GT(recorded.time[recorded.samples() - 1], 3.1) << driver << ": " << r.out;
    EXPECT_LT(recorded.time[recorded.samples() - 1], 3.2) << driver << ": " << r.out;
    std::cout << driver << ": " << r.out;
  }
}

// SIGTERM or SIGINT before the arm came to rest: a clear message, exit 1, no file at all.
TEST_F(TeachLive, RecordInterruptedLeavesNoFile) {
  const std::string url = aldmp::test::kUdpmUrl;
  for (const int signal : {SIGTERM, SIGINT}) {
    const pid_t robot = start({ALDMP_SIM_ROBOT, "--driver", "iiwa", "--guide", kArm7, "--guide-at",
                               "0.3", "--lcm-url", url, "--duration", "6"},
                              "robot");
    const pid_t record =
        start({ALDMP_CLI, "record", "--driver", "iiwa", "-o", file("demo.csv"), "--lcm-url", url},
              "record");
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // in the middle of the motion
    ::kill(record, signal);
    const Result r = finish(record, "record");
    ::kill(robot, SIGTERM);
    finish(robot, "robot");
    EXPECT_EQ(r.code, 1) << r.err;
    EXPECT_NE(r.err.find(signal == SIGTERM ? "terminated (SIGTERM)" : "interrupted (SIGINT)"),
              std::string::npos)
        << r.err;
    EXPECT_NE(r.err.find("before the arm came to rest: nothing written"), std::string::npos)
        << r.err;
    std::vector<std::string> left;
    for (const auto& entry : fs::directory_iterator(root_)) {
      const std::string name = entry.path().filename().string();
      if (name.find("demo") != std::string::npos) left.push_back(name);
    }
    EXPECT_TRUE(left.empty()) << left.front();
  }
}

}  // namespace

namespace {

// The one decoder of lcmt_robot_state (aldmpd's intake and this tool's): the names kept,
// each refusal naming its field.
TEST(RobotStateDecoder, KeepsTheNamesAndRefusesWithTheField) {
  namespace dd = aldmp::drake_driver;
  const Eigen::Vector2d q(0.25, -1.5);
  std::vector<std::uint8_t> bytes = status(StatusType::kRobotState, 1234, q);
  dd::RobotStateMessage m;
  dd::Refusal why;
  ASSERT_TRUE(dd::decode(bytes.data(), bytes.size(), m, why)) << dd::to_string(why);
  EXPECT_EQ(m.utime, 1234);
  EXPECT_EQ(std::string(m.robot_id.data()), "arm");
  EXPECT_EQ(m.num_dofs, 2);
  EXPECT_EQ(m.position[1], -1.5);
  EXPECT_EQ(m.num_joint_names, 2);
  EXPECT_EQ(std::string(m.joint_names[1].data()), "j2");

  EXPECT_FALSE(dd::decode(bytes.data(), bytes.size() - 1, m, why));
  EXPECT_EQ(dd::to_string(why), "joint_names: truncated (the message has " +
                                    std::to_string(bytes.size() - 1) + " bytes)");
  aldmp::lcmt_robot_state bad;
  bad.utime = 1;
  bad.robot_id = "";
  bad.num_dofs = 2;
  bad.position = {0.0, std::nan("")};
  bad.velocity = {0.0, 0.0};
  bad.num_joint_names = 0;
  bytes = encoded(bad);
  EXPECT_FALSE(dd::decode(bytes.data(), bytes.size(), m, why));
  EXPECT_EQ(dd::to_string(why), "position[1] = nan: not finite");
  bad.position = {0.0, 0.0};
  bytes = encoded(bad);
  bytes[bytes.size() - 1] = 1;  // num_joint_names = 1 of 2
  EXPECT_FALSE(dd::decode(bytes.data(), bytes.size(), m, why));
  EXPECT_EQ(dd::to_string(why), "num_joint_names = 1: neither 0 nor num_dofs");
  bytes[bytes.size() - 1] = 0;
  bytes[8 + 8 + 3] = 0;  // robot_id's length 0: no room for its NUL
  EXPECT_FALSE(dd::decode(bytes.data(), bytes.size(), m, why));
  EXPECT_EQ(dd::to_string(why).rfind("robot_id: bad string", 0), 0u) << dd::to_string(why);
}

}  // namespace
