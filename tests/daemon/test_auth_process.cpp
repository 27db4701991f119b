// Authenticated commands over real processes: the aldmpd binary with --auth-key, and commands
// over udpm inside the test binary's private network namespace. Unsigned, other-key, altered
// and replayed STARTs (in the session, and after a restart) are refused and change nothing; a
// signed one runs; an unsigned STOP stops under the default policy and is refused when halts
// need a MAC; a key file others can read stops aldmpd at start; aldmp keygen, send and echo.
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/executive/auth.hpp"
#include "daemon_run.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

// A key file of its own folder (mode 0600), removed with it.
class KeyFile {
 public:
  explicit KeyFile(std::int32_t id = 1)
      : folder_(temporary_folder("auth-key")), key_(generate_auth_key(id)) {
    write_auth_key_file(path(), key_, false);
  }
  ~KeyFile() { std::filesystem::remove_all(folder_); }
  KeyFile(const KeyFile&) = delete;
  KeyFile& operator=(const KeyFile&) = delete;
  std::string path() const { return folder_ + "/aldmp.key"; }
  const AuthKey& key() const { return key_; }
  const std::string& folder() const { return folder_; }

 private:
  std::string folder_;
  AuthKey key_;
};

// START curve2d as `run`'s sender with `sequence`; signed with `key` for `session` if given.
std::vector<std::uint8_t> start_bytes(const DaemonRun& run, std::int64_t sequence,
                                      const AuthKey* key, std::int64_t session) {
  lcmt_target_command m{};
  m.utime = epoch_microseconds();
  m.sender = run.sender();
  m.sequence = sequence;
  m.action = lcmt_target_command::START;
  m.primitive = "curve2d";
  std::vector<std::uint8_t> bytes = bytes_of(m);
  if (key != nullptr) sign_command(bytes.data(), bytes.size(), session, *key);
  return bytes;
}

std::vector<std::uint8_t> phase_bytes(const DaemonRun& run, std::int8_t action,
                                      std::int64_t sequence, const AuthKey* key,
                                      std::int64_t session) {
  lcmt_phase_command m{};
  m.utime = epoch_microseconds();
  m.sender = run.sender();
  m.sequence = sequence;
  m.action = action;
  std::vector<std::uint8_t> bytes = bytes_of(m);
  if (key != nullptr) sign_command(bytes.data(), bytes.size(), session, *key);
  return bytes;
}

// Publishes `bytes` on `channel` and waits for the acknowledgement of `sequence`.
std::optional<Ack> send(DaemonRun& run, const std::string& channel,
                        const std::vector<std::uint8_t>& bytes, std::int64_t sequence) {
  run.acks_.erase(sequence);
  run.publish_raw(channel, bytes);
  return run.ack(sequence);
}

std::string why(const std::optional<Ack>& ack) {
  return ack ? (ack->accepted ? "accepted" : ack->reason) : "no ack";
}

// Every setpoint since `from` idle and with no command applied (sequence 0).
bool untouched_since(const DaemonRun& run, std::size_t from) {
  for (std::size_t i = from; i < run.setpoints.size(); ++i) {
    const Sample& s = run.setpoints[i].sample;
    if (s.state != static_cast<int>(MotionState::kIdle) || s.sequence != 0) return false;
  }
  return true;
}

std::vector<std::string> auth_arguments(const KeyFile& key) { return {"--auth-key", key.path()}; }

TEST(AuthProcess, RefusesUnsignedOtherKeyAlteredAndReplayedStartsAndRunsASignedOne) {
  REQUIRE_NETWORK();
  const KeyFile key;
  DaemonRun run("auth-refuse", "status_rate: 20\n", {}, auth_arguments(key));
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  EXPECT_NE(run.log().find("commands authenticated (HMAC-SHA-256): 1 key(s), id(s) 1"),
            std::string::npos)
      << run.log();
  const std::int64_t session = run.last_status.session;
  ASSERT_NE(session, 0);
  ASSERT_TRUE(run.last_status.auth_enabled);
  const AuthKey other = generate_auth_key(1);  // the same id, another key
  const AuthKey unknown = generate_auth_key(9);
  const std::size_t before = run.setpoints.size();

  auto ack = send(run, "ALDMP_TARGET", start_bytes(run, 1, nullptr, 0), 1);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kNotSigned) << why(ack);
  ack = send(run, "ALDMP_TARGET", start_bytes(run, 2, &other, session), 2);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kBadMac) << why(ack);
  ack = send(run, "ALDMP_TARGET", start_bytes(run, 3, &unknown, session), 3);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kUnknownKey) << why(ack);
  // One byte changed, in the utime (the command would still be valid) and in the name.
  std::vector<std::uint8_t> altered = start_bytes(run, 4, &key.key(), session);
  altered[15] ^= 0x01;
  ack = send(run, "ALDMP_TARGET", altered, 4);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kBadMac) << why(ack);
  altered = start_bytes(run, 5, &key.key(), session);
  altered[8 + 24 + 1 + 4] ^= 0x20;  // 'c' of curve2d -> 'C'
  ack = send(run, "ALDMP_TARGET", altered, 5);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kBadMac) << why(ack);
  run.pump(0.3);
  EXPECT_TRUE(untouched_since(run, before)) << "a refused command changed the setpoints";
  EXPECT_EQ(run.last_status.auth_no_mac, 1);
  EXPECT_EQ(run.last_status.auth_bad_mac, 3);
  EXPECT_EQ(run.last_status.auth_unknown_key, 1);

  const std::vector<std::uint8_t> good = start_bytes(run, 6, &key.key(), session);
  ack = send(run, "ALDMP_TARGET", good, 6);
  ASSERT_TRUE(ack && ack->accepted) << why(ack);
  run.pump(0.3);
  const std::size_t after_start = run.setpoints.size();
  ack = send(run, "ALDMP_TARGET", good, 6);  // the same bytes again
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kReplayed) << why(ack);
  run.pump(0.3);
  ASSERT_GT(run.setpoints.size(), after_start);
  for (std::size_t i = after_start; i < run.setpoints.size(); ++i) {
    ASSERT_EQ(run.setpoints[i].sample.sequence, 6) << "the replay restarted the motion";
    ASSERT_NE(run.setpoints[i].sample.state, static_cast<int>(MotionState::kIdle));
  }
  EXPECT_EQ(run.last_status.auth_sequence, 1);
  EXPECT_EQ(run.last_status.commands_accepted, 1);
}

TEST(AuthProcess, AStartRecordedBeforeARestartIsRefusedAfterIt) {
  REQUIRE_NETWORK();
  const KeyFile key;
  std::vector<std::uint8_t> recorded;
  std::int64_t first_session = 0;
  {
    DaemonRun run("auth-before", "status_rate: 20\n", {}, auth_arguments(key));
    ASSERT_TRUE(run.wait_until_up()) << run.log();
    first_session = run.last_status.session;
    recorded = start_bytes(run, 1, &key.key(), first_session);
    const auto ack = send(run, "ALDMP_TARGET", recorded, 1);
    ASSERT_TRUE(ack && ack->accepted) << why(ack);
    EXPECT_EQ(run.stop(), 0);
  }
  DaemonRun run("auth-after", "status_rate: 20\n", {}, auth_arguments(key));
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  EXPECT_NE(run.last_status.session, first_session);
  const std::size_t before = run.setpoints.size();
  const auto ack = send(run, "ALDMP_TARGET", recorded, 1);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kStaleSession) << why(ack);
  run.pump(0.3);
  EXPECT_TRUE(untouched_since(run, before));
  EXPECT_EQ(run.last_status.auth_stale_session, 1);
}

TEST(AuthProcess, AnUnsignedStopStopsTheRobotUnderTheDefaultPolicy) {
  REQUIRE_NETWORK();
  const KeyFile key;
  DaemonRun run("auth-stop", "status_rate: 20\n", {}, auth_arguments(key));
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const std::int64_t session = run.last_status.session;
  EXPECT_FALSE(run.last_status.auth_halts);
  auto ack = send(run, "ALDMP_TARGET", start_bytes(run, 1, &key.key(), session), 1);
  ASSERT_TRUE(ack && ack->accepted) << why(ack);
  run.pump(0.2);
  ack = send(run, "ALDMP_PHASE", phase_bytes(run, lcmt_phase_command::STOP, 2, nullptr, 0), 2);
  ASSERT_TRUE(ack && ack->accepted) << why(ack);
  ASSERT_TRUE(run.pump_until(
      [&] {
        return !run.setpoints.empty() &&
               run.setpoints.back().sample.state == static_cast<int>(MotionState::kIdle);
      },
      3.0));
  // A resume is a command that moves the robot: unsigned, refused.
  ack = send(run, "ALDMP_PHASE", phase_bytes(run, lcmt_phase_command::RESUME, 3, nullptr, 0), 3);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kNotSigned);
}

TEST(AuthProcess, AnUnsignedStopIsRefusedWhenHaltsNeedAMac) {
  REQUIRE_NETWORK();
  const KeyFile key;
  DaemonRun run("auth-strict", "status_rate: 20\nauth:\n  require_for_halts: true\n", {},
                auth_arguments(key));
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const std::int64_t session = run.last_status.session;
  EXPECT_TRUE(run.last_status.auth_halts);
  auto ack = send(run, "ALDMP_TARGET", start_bytes(run, 1, &key.key(), session), 1);
  ASSERT_TRUE(ack && ack->accepted) << why(ack);
  ack = send(run, "ALDMP_PHASE", phase_bytes(run, lcmt_phase_command::STOP, 2, nullptr, 0), 2);
  ASSERT_TRUE(ack && !ack->accepted) << why(ack);
  EXPECT_EQ(ack->code, Rejection::kNotSigned) << why(ack);
  run.pump(0.3);
  ASSERT_FALSE(run.setpoints.empty());
  EXPECT_EQ(run.setpoints.back().sample.state, static_cast<int>(MotionState::kRunning))
      << "the refused STOP stopped the motion";
  ack = send(run, "ALDMP_PHASE", phase_bytes(run, lcmt_phase_command::STOP, 3, &key.key(), session),
             3);
  ASSERT_TRUE(ack && ack->accepted) << why(ack);
}

// aldmpd's start with `arguments` (no network needed: it exits before opening LCM), its exit
// code and output.
int start_daemon(const std::vector<std::string>& arguments, std::string& output) {
  std::vector<std::string> argv = {ALDMPD, "--primitive",
                                   std::string(ALDMP_SOURCE_DIR) + "/examples/primitives"};
  argv.insert(argv.end(), arguments.begin(), arguments.end());
  return run_command(argv, output);
}

TEST(AuthProcess, AKeyFileOthersCanReadOrAMalformedOneStopsTheDaemonAtStart) {
  const KeyFile key;
  std::string output;
  ASSERT_EQ(start_daemon({"--auth-key", key.path(), "--check"}, output), 0) << output;
  EXPECT_NE(output.find("commands authenticated (HMAC-SHA-256): 1 key(s), id(s) 1, from " +
                        key.path() + "; STOP and PAUSE accepted unsigned"),
            std::string::npos)
      << output;
  std::string hex;
  for (const std::uint8_t byte : key.key().bytes) {
    char two[3];
    std::snprintf(two, sizeof two, "%02x", byte);
    hex += two;
  }
  EXPECT_EQ(output.find(hex), std::string::npos) << "the key was logged";

  chmod(key.path().c_str(), 0644);
  EXPECT_EQ(start_daemon({"--auth-key", key.path()}, output), 1) << output;
  EXPECT_NE(output.find("aldmpd: " + key.path() +
                        ": the key file is readable or writable by group or others (mode 0644); "
                        "chmod 600 " +
                        key.path()),
            std::string::npos)
      << output;
  EXPECT_EQ(output.find(hex), std::string::npos);

  const std::string malformed = key.folder() + "/malformed.key";
  std::ofstream(malformed) << "1 not-a-key\n";
  chmod(malformed.c_str(), 0600);
  // From the configuration: the error names its line too.
  const std::string config = key.folder() + "/aldmpd.yaml";
  std::ofstream(config) << "status_rate: 20\nauth:\n  key_file: malformed.key\n";
  EXPECT_EQ(start_daemon({"--config", config}, output), 1) << output;
  EXPECT_NE(
      output.find(config + ":3: auth.key_file: " + malformed + ":1: the key must be 64 hex digits"),
      std::string::npos)
      << output;

  EXPECT_EQ(start_daemon({"--check"}, output), 0) << output;
  EXPECT_NE(output.find("commands are not authenticated"), std::string::npos) << output;
}

TEST(AuthCli, KeygenSendAndEchoWorkWithAKey) {
  REQUIRE_NETWORK();
  const std::string folder = temporary_folder("auth-cli");
  const std::string path = folder + "/cli.key";
  std::string output;
  ASSERT_EQ(run_command({ALDMP_CLI, "keygen", "-o", path, "--key-id", "4"}, output), 0) << output;
  EXPECT_NE(output.find("wrote key id 4 to " + path + " (mode 0600)"), std::string::npos);
  struct stat info {};
  ASSERT_EQ(stat(path.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  const std::vector<AuthKey> written = load_auth_keys(path);
  EXPECT_EQ(run_command({ALDMP_CLI, "keygen", "-o", path}, output), 1);
  EXPECT_NE(output.find("exists; refusing to overwrite a key (--force replaces it)"),
            std::string::npos)
      << output;
  EXPECT_EQ(load_auth_keys(path)[0].bytes, written[0].bytes);

  DaemonRun run("auth-cli-daemon", "status_rate: 20\n", {}, {"--auth-key", path});
  ASSERT_TRUE(run.wait_until_up()) << run.log();
  const std::vector<std::string> send = {ALDMP_CLI, "send", "--lcm-url", kUdpmUrl};
  const auto with = [&](std::vector<std::string> head, std::vector<std::string> tail) {
    head.insert(head.end(), tail.begin(), tail.end());
    return head;
  };
  EXPECT_EQ(run_command(with(send, {"start", "curve2d"}), output), 1);
  EXPECT_NE(output.find("rejected #1 start curve2d: not authenticated: a MAC is needed"),
            std::string::npos)
      << output;
  EXPECT_EQ(run_command(with(send, {"start", "curve2d", "--auth-key", path}), output), 0) << output;
  EXPECT_NE(output.find("accepted #1 start curve2d"), std::string::npos) << output;
  EXPECT_EQ(
      run_command(with({"/usr/bin/env", "ALDMP_AUTH_KEY_FILE=" + path}, with(send, {"pause"})),
                  output),
      0)
      << output;
  EXPECT_EQ(run_command(
                with({"/usr/bin/env", "ALDMP_AUTH_KEY_FILE=" + path}, with(send, {"speed", "0.5"})),
                output),
            0)
      << output;
  EXPECT_EQ(run_command({ALDMP_CLI, "echo", "--lcm-url", kUdpmUrl, "-c", "ALDMP_STATUS", "-n", "1",
                         "--timeout", "3"},
                        output),
            0)
      << output;
  EXPECT_NE(output.find("\"session\":" + std::to_string(run.last_status.session)),
            std::string::npos)
      << output;
  EXPECT_NE(output.find("\"auth_enabled\":true"), std::string::npos) << output;
  EXPECT_NE(output.find("\"auth_no_mac\":1"), std::string::npos) << output;
  chmod(path.c_str(), 0604);
  EXPECT_EQ(run_command(with(send, {"stop", "--auth-key", path}), output), 1);
  EXPECT_NE(output.find("readable or writable by group or others (mode 0604)"), std::string::npos)
      << output;
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace aldmp::test
