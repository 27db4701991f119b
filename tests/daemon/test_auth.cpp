// Authenticated commands without processes: key files (format, mode, atomic writing), the MAC of
// a command (every single-byte change refused), and the intake's policy over an Executive
// (unsigned, another key, unknown key id, stale session, replays, halts, heartbeats).
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/error.hpp"
#include "aldmp/executive/auth.hpp"
#include "aldmp/executive/daemon_config.hpp"
#include "aldmp/executive/executive.hpp"
#include "aldmp/executive/executive_node.hpp"
#include "aldmp/executive/pose_executive.hpp"
#include "daemon_test_util.hpp"

namespace aldmp::test {
namespace {

constexpr std::int64_t kSession = 0x1234567890abcdef;

AuthKey fixed_key(std::int32_t id, std::uint8_t fill) {
  AuthKey key;
  key.id = id;
  key.bytes.fill(fill);
  return key;
}

lcmt_target_command start_message(std::int64_t sender, std::int64_t sequence) {
  lcmt_target_command m{};
  m.sender = sender;
  m.sequence = sequence;
  m.action = lcmt_target_command::START;
  m.primitive = "curve2d";
  return m;
}

std::vector<std::uint8_t> signed_start(std::int64_t sequence, const AuthKey& key,
                                       std::int64_t session = kSession) {
  std::vector<std::uint8_t> bytes = bytes_of(start_message(5, sequence));
  EXPECT_TRUE(sign_command(bytes.data(), bytes.size(), session, key));
  return bytes;
}

std::vector<std::uint8_t> phase_bytes(std::int8_t action, std::int64_t sequence,
                                      const AuthKey* key) {
  lcmt_phase_command m{};
  m.sender = 5;
  m.sequence = sequence;
  m.action = action;
  std::vector<std::uint8_t> bytes = bytes_of(m);
  if (key != nullptr) sign_command(bytes.data(), bytes.size(), kSession, *key);
  return bytes;
}

std::string write_text(const std::string& folder, const std::string& name, const std::string& text,
                       mode_t mode) {
  const std::string path = folder + "/" + name;
  std::ofstream(path) << text;
  chmod(path.c_str(), mode);
  return path;
}

std::string error_of(const std::string& path) {
  try {
    load_auth_keys(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(AuthKeys, KeygenWritesMode0600AtomicallyAndNeverOverwritesWithoutForce) {
  const std::string folder = temporary_folder("auth-keygen");
  const std::string path = folder + "/aldmp.key";
  const AuthKey key = generate_auth_key(3);
  write_auth_key_file(path, key, false);
  struct stat info {};
  ASSERT_EQ(stat(path.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  const std::vector<AuthKey> loaded = load_auth_keys(path);
  ASSERT_EQ(loaded.size(), 1u);
  EXPECT_EQ(loaded[0].id, 3);
  EXPECT_EQ(loaded[0].bytes, key.bytes);
  EXPECT_THROW(write_auth_key_file(path, generate_auth_key(3), false), Error);
  EXPECT_EQ(load_auth_keys(path)[0].bytes, key.bytes) << "the existing key stays";
  write_auth_key_file(path, generate_auth_key(4), true);
  EXPECT_EQ(load_auth_keys(path)[0].id, 4);
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(folder)) ++files;
  EXPECT_EQ(files, 1u) << "no temporary file left beside it";
  EXPECT_NE(generate_auth_key(1).bytes, generate_auth_key(1).bytes);
  std::filesystem::remove_all(folder);
}

TEST(AuthKeys, RefusesFilesOthersCanReadAndMalformedOnesNamingTheFileNotTheKey) {
  const std::string folder = temporary_folder("auth-files");
  const std::string hex(64, 'a');
  const std::string good = "# comment\n\n2 " + hex + "\n7 " + std::string(64, 'B') + "\n";
  const std::vector<AuthKey> keys = load_auth_keys(write_text(folder, "good", good, 0600));
  ASSERT_EQ(keys.size(), 2u);
  EXPECT_EQ(keys[0].id, 2);
  EXPECT_EQ(keys[0].bytes[0], 0xaa);
  EXPECT_EQ(keys[1].bytes[31], 0xbb);
  EXPECT_EQ(load_auth_keys(write_text(folder, "owner-only", good, 0400)).size(), 2u);

  const std::string readable = write_text(folder, "readable", good, 0644);
  EXPECT_NE(error_of(readable).find(readable + ": the key file is readable or writable by group "
                                               "or others (mode 0644)"),
            std::string::npos)
      << error_of(readable);
  EXPECT_NE(error_of(write_text(folder, "group", good, 0640)).find("mode 0640"), std::string::npos);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"", "no key in the file"},
      {"1\n", ":1: expected '<key id> <64 hex digits>'"},
      {"0 " + hex + "\n", ":1: the key id must be an integer in [1, 2147483647]"},
      {"x " + hex + "\n", "key id must be an integer"},
      {"1 " + hex.substr(2) + "\n", ":1: the key must be 64 hex digits, it has 62"},
      {"#\n1 " + hex.substr(1) + "g\n", ":2: the key has a character that is not hex"},
      {"1 " + hex + "\n1 " + hex + "\n", ":2: key id 1 twice"},
      {"1 " + hex + " extra\n", ":1: expected"},
  };
  for (std::size_t i = 0; i < bad.size(); ++i) {
    const std::string path = write_text(folder, "bad" + std::to_string(i), bad[i].first, 0600);
    const std::string error = error_of(path);
    EXPECT_NE(error.find(path), std::string::npos) << error;
    EXPECT_NE(error.find(bad[i].second), std::string::npos) << i << ": " << error;
    EXPECT_EQ(error.find(hex.substr(0, 16)), std::string::npos) << "key material in: " << error;
  }
  EXPECT_NE(error_of(folder + "/missing").find("cannot read the key file"), std::string::npos);
  EXPECT_NE(error_of(folder).find("not a regular file"), std::string::npos);
  std::filesystem::remove_all(folder);
}

TEST(AuthMac, VerifiesTheSignedBytesAndRefusesEverySingleByteChange) {
  const AuthKey key = fixed_key(1, 0x11);
  const CommandVerifier verifier({key});
  const std::vector<std::uint8_t> bytes = signed_start(1, key);
  AuthTrailer trailer;
  ASSERT_EQ(verifier.check(bytes.data(), bytes.size(), trailer), AuthCheck::kVerified);
  EXPECT_EQ(trailer.session, kSession);
  EXPECT_EQ(trailer.key_id, 1);
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    for (const int flip : {0x01, 0x80, 0xff}) {
      std::vector<std::uint8_t> changed = bytes;
      changed[i] = static_cast<std::uint8_t>(changed[i] ^ flip);
      const AuthCheck check = verifier.check(changed.data(), changed.size(), trailer);
      // A change of the key id names another key (or none).
      EXPECT_TRUE(check == AuthCheck::kBadMac || check == AuthCheck::kUnknownKey ||
                  check == AuthCheck::kUnsigned)
          << "byte " << i << " ^ " << flip << ": " << to_string(check);
    }
  }
  std::vector<std::uint8_t> shorter(bytes.begin(), bytes.end() - 1);
  EXPECT_NE(verifier.check(shorter.data(), shorter.size(), trailer), AuthCheck::kVerified);
  EXPECT_EQ(verifier.check(bytes.data(), 51, trailer), AuthCheck::kTooShort);
  EXPECT_EQ(verifier.check(nullptr, 0, trailer), AuthCheck::kTooShort);
  EXPECT_EQ(CommandVerifier({fixed_key(1, 0x22)}).check(bytes.data(), bytes.size(), trailer),
            AuthCheck::kBadMac);
  EXPECT_EQ(CommandVerifier({fixed_key(2, 0x11)}).check(bytes.data(), bytes.size(), trailer),
            AuthCheck::kUnknownKey);
  const std::vector<std::uint8_t> plain = bytes_of(start_message(5, 1));
  EXPECT_EQ(verifier.check(plain.data(), plain.size(), trailer), AuthCheck::kUnsigned);
}

TEST(AuthMac, IsStandardHmacSha256OverTheBytesBeforeTheMac) {
  // RFC 4231's key "Jefe" (HMAC zero-pads a short key to the block: padding it to 32 bytes
  // changes nothing) over its text, here followed by the trailer's session 0 and key id 0 that
  // sign_command writes before the MAC. Reference, from Python's standard library:
  // hmac.new(b"Jefe", b"what do ya want for nothing?" + bytes(12), hashlib.sha256).hexdigest()
  AuthKey key;
  key.id = 0;
  const std::string jefe = "Jefe";
  std::copy(jefe.begin(), jefe.end(), key.bytes.begin());
  const std::string text = "what do ya want for nothing?";
  std::vector<std::uint8_t> message(text.begin(), text.end());
  message.resize(message.size() + kAuthTrailerBytes, 0);
  ASSERT_TRUE(sign_command(message.data(), message.size(), 0, key));
  std::string mac;
  char hex[3];
  for (std::size_t i = message.size() - kAuthMacBytes; i < message.size(); ++i) {
    std::snprintf(hex, sizeof hex, "%02x", message[i]);
    mac += hex;
  }
  EXPECT_EQ(mac, "57027e5df29b16fcb6021c0d8220054089d5d7ad21e11e8f91eeca5dfd0fed05");
}

TEST(AuthReplayWindow, AdmitsOnlyAboveEachSendersLastAndRefusesNewSendersWhenFull) {
  ReplayWindow window;
  EXPECT_EQ(window.admit(1, 1), ReplayWindow::Verdict::kFresh);
  EXPECT_EQ(window.admit(1, 1), ReplayWindow::Verdict::kReplayed);
  EXPECT_EQ(window.admit(1, 0), ReplayWindow::Verdict::kReplayed);
  EXPECT_EQ(window.admit(2, 1), ReplayWindow::Verdict::kFresh);
  EXPECT_EQ(window.admit(1, 5), ReplayWindow::Verdict::kFresh);
  EXPECT_EQ(window.admit(1, 4), ReplayWindow::Verdict::kReplayed);
  EXPECT_EQ(window.last(1), 5);
  EXPECT_EQ(window.admit(3, 0), ReplayWindow::Verdict::kReplayed);
  for (std::int64_t s = 10; window.size() < ReplayWindow::kCapacity; ++s) window.admit(s, 1);
  EXPECT_EQ(window.admit(-7, 1), ReplayWindow::Verdict::kFull);
  EXPECT_EQ(window.admit(1, 6), ReplayWindow::Verdict::kFresh) << "known senders go on";
}

class NullSink final : public SetpointSink {
 public:
  void publish(const Setpoint&, const SetpointInfo&) noexcept override {}
};

// An intake over an Executive of curve2d whose tick never runs: what it queues is what the
// authentication let through.
struct Intake {
  explicit Intake(bool require_for_halts = false)
      : executive({fitted("curve2d.csv")}, ExecutiveOptions{}, sink), intake(executive) {
    AuthOptions options;
    options.keys = {fixed_key(1, 0x11), fixed_key(2, 0x22)};
    options.require_for_halts = require_for_halts;
    options.session = kSession;
    intake.set_authentication(options);
  }
  // The code of the last rejection made, kNone if the command was queued.
  Rejection feed_target(const std::vector<std::uint8_t>& bytes) {
    intake.on_target(bytes.data(), bytes.size());
    return last();
  }
  Rejection feed_phase(const std::vector<std::uint8_t>& bytes) {
    intake.on_phase(bytes.data(), bytes.size());
    return last();
  }
  Rejection last() {
    const std::vector<Ack> acks = intake.take_rejections();
    const int queued = drain();
    if (!acks.empty()) return acks.back().code;
    return queued > 0 ? Rejection::kNone : Rejection::kUnknownAction;  // neither: ignored
  }
  int drain() {
    Command command;
    int count = 0;
    std::uint64_t halt = 0, stop = 0;
    (void)executive.inbox().take_halts(halt, stop);
    while (executive.inbox().pop_halt(command)) ++count;
    while (executive.inbox().pop(command)) ++count;
    return count;
  }
  NullSink sink;
  Executive executive;
  CommandIntake intake;
};

TEST(AuthIntake, QueuesOnlyCommandsSignedForThisSessionAndFresh) {
  Intake in;
  const AuthKey key = fixed_key(1, 0x11);
  EXPECT_EQ(in.intake.session(), kSession);
  EXPECT_TRUE(in.intake.authentication());
  EXPECT_EQ(in.feed_target(bytes_of(start_message(5, 1))), Rejection::kNotSigned);
  EXPECT_EQ(in.feed_target(signed_start(2, fixed_key(1, 0x33))), Rejection::kBadMac);
  EXPECT_EQ(in.feed_target(signed_start(3, fixed_key(9, 0x11))), Rejection::kUnknownKey);
  EXPECT_EQ(in.feed_target(signed_start(4, key, kSession + 1)), Rejection::kStaleSession);
  std::vector<std::uint8_t> altered = signed_start(5, key);
  altered[9] ^= 0x40;  // utime
  EXPECT_EQ(in.feed_target(altered), Rejection::kBadMac);
  const std::vector<std::uint8_t> good = signed_start(6, key);
  EXPECT_EQ(in.feed_target(good), Rejection::kNone);
  EXPECT_EQ(in.feed_target(good), Rejection::kReplayed);
  EXPECT_EQ(in.feed_target(signed_start(6, fixed_key(2, 0x22))), Rejection::kReplayed)
      << "another key, the same sequence";
  EXPECT_EQ(in.feed_target(signed_start(7, fixed_key(2, 0x22))), Rejection::kNone);
  const AuthCounters& c = in.intake.auth_counters();
  EXPECT_EQ(c.no_mac, 1);
  EXPECT_EQ(c.bad_mac, 2);
  EXPECT_EQ(c.unknown_key, 1);
  EXPECT_EQ(c.stale_session, 1);
  EXPECT_EQ(c.sequence, 2);
}

TEST(AuthIntake, HaltsNeedNoKeyByDefaultAndOneWhenConfigured) {
  const AuthKey key = fixed_key(1, 0x11);
  Intake open;
  EXPECT_EQ(open.feed_phase(phase_bytes(lcmt_phase_command::STOP, 1, nullptr)), Rejection::kNone);
  EXPECT_EQ(open.feed_phase(phase_bytes(lcmt_phase_command::PAUSE, 1, nullptr)), Rejection::kNone);
  lcmt_phase_command forged{};
  forged.action = lcmt_phase_command::STOP;
  forged.key_id = 1;  // a MAC of zeros: a halt needs none, whatever it carries
  EXPECT_EQ(open.feed_phase(bytes_of(forged)), Rejection::kNone);
  EXPECT_EQ(open.feed_phase(phase_bytes(lcmt_phase_command::RESUME, 2, nullptr)),
            Rejection::kNotSigned);
  EXPECT_EQ(open.feed_phase(phase_bytes(lcmt_phase_command::SPEED, 3, nullptr)),
            Rejection::kNotSigned);
  EXPECT_EQ(open.feed_phase(phase_bytes(lcmt_phase_command::RESUME, 4, &key)),
            Rejection::kNone);  // queued (the tick decides whether it applies)
  EXPECT_FALSE(open.intake.halts_authenticated());

  Intake strict(true);
  EXPECT_TRUE(strict.intake.halts_authenticated());
  EXPECT_EQ(strict.feed_phase(phase_bytes(lcmt_phase_command::STOP, 1, nullptr)),
            Rejection::kNotSigned);
  EXPECT_EQ(strict.feed_phase(phase_bytes(lcmt_phase_command::PAUSE, 2, nullptr)),
            Rejection::kNotSigned);
  EXPECT_EQ(strict.feed_phase(phase_bytes(lcmt_phase_command::STOP, 3, &key)), Rejection::kNone);
  EXPECT_EQ(strict.feed_phase(phase_bytes(lcmt_phase_command::STOP, 3, &key)),
            Rejection::kReplayed);
  EXPECT_EQ(strict.intake.auth_counters().no_mac, 2);
}

TEST(AuthIntake, HeartbeatsCountOnlySignedAndFreshOnes) {
  const AuthKey key = fixed_key(1, 0x11);
  Intake in;
  ASSERT_EQ(in.feed_target(signed_start(1, key)), Rejection::kNone);  // sender 5 a commander
  EXPECT_EQ(in.feed_phase(phase_bytes(lcmt_phase_command::HEARTBEAT, 2, nullptr)),
            Rejection::kUnknownAction)
      << "ignored, not acknowledged";
  EXPECT_EQ(in.intake.auth_counters().no_mac, 1);
  const std::vector<std::uint8_t> beat = phase_bytes(lcmt_phase_command::HEARTBEAT, 3, &key);
  in.feed_phase(beat);
  in.feed_phase(beat);  // replayed
  EXPECT_EQ(in.intake.auth_counters().sequence, 1);
  EXPECT_EQ(in.intake.auth_counters().no_mac, 1);
}

TEST(AuthIntake, PoseTargetsNeedAMacToo) {
  RecordingPoseSink sink;
  PoseExecutive executive({fitted_pose("reach")}, PoseExecutiveOptions{}, sink);
  CommandIntake intake(executive);
  AuthOptions options;
  options.keys = {fixed_key(1, 0x11)};
  options.session = kSession;
  intake.set_authentication(options);
  lcmt_pose_target m{};
  m.sender = 5;
  m.sequence = 1;
  m.action = lcmt_pose_target::START;
  m.primitive = "reach";
  m.start_orientation[0] = m.goal_orientation[0] = 1.0;
  std::vector<std::uint8_t> bytes = bytes_of(m);
  intake.on_pose_target(bytes.data(), bytes.size());
  std::vector<Ack> acks = intake.take_rejections();
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0].code, Rejection::kNotSigned);
  sign_command(bytes.data(), bytes.size(), kSession, options.keys[0]);
  intake.on_pose_target(bytes.data(), bytes.size());
  EXPECT_TRUE(intake.take_rejections().empty());
  Command command;
  EXPECT_TRUE(executive.inbox().pop(command));
  intake.on_pose_target(bytes.data(), bytes.size());  // replayed
  acks = intake.take_rejections();
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0].code, Rejection::kReplayed);
  EXPECT_FALSE(executive.inbox().pop(command));
}

TEST(AuthIntake, OffIsTodaysBehaviourAndTheSessionIsRandom) {
  NullSink sink;
  Executive executive({fitted("curve2d.csv")}, ExecutiveOptions{}, sink);
  CommandIntake intake(executive);
  const CommandIntake other(executive);
  EXPECT_FALSE(intake.authentication());
  EXPECT_NE(intake.session(), 0);
  EXPECT_NE(intake.session(), other.session());
  const std::vector<std::uint8_t> plain = bytes_of(start_message(5, 1));
  intake.on_target(plain.data(), plain.size());
  EXPECT_TRUE(intake.take_rejections().empty());
  std::vector<std::uint8_t> junk_mac = bytes_of(start_message(5, 2));
  junk_mac[junk_mac.size() - 40] = 7;  // a key id, and a MAC of zeros: ignored when off
  intake.on_target(junk_mac.data(), junk_mac.size());
  EXPECT_TRUE(intake.take_rejections().empty());
  Command command;
  int queued = 0;
  while (executive.inbox().pop(command)) ++queued;
  EXPECT_EQ(queued, 2);
}

}  // namespace
}  // namespace aldmp::test

namespace aldmp::test {
namespace {

TEST(AuthConfig, ReadsTheKeyFileRelativeToTheConfigurationAndThePolicy) {
  const DaemonConfig config = daemon_config_from_yaml(
      "auth:\n  key_file: keys/aldmp.key\n  require_for_halts: true\n", "cell.yaml", "/etc/aldmp");
  EXPECT_EQ(config.auth.key_file, "/etc/aldmp/keys/aldmp.key");
  EXPECT_TRUE(config.auth.require_for_halts);
  const DaemonConfig none = daemon_config_from_yaml("status_rate: 20\n", "cell.yaml", "/etc");
  EXPECT_TRUE(none.auth.key_file.empty());
  EXPECT_FALSE(none.auth.require_for_halts);
  try {
    daemon_config_from_yaml("auth:\n  key: x\n", "cell.yaml", "/etc");
    ADD_FAILURE() << "an unknown key was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cell.yaml:2: auth.key: unknown key"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace aldmp::test
