// Drake's driver types (lcmtypes/drake/) and aldmp's bounded codec of them
// (aldmp/executive/drake_driver.hpp): the fingerprints pinned to Drake's definitions, round
// trips against the lcm-gen types, commands byte for byte as lcm-gen encodes them, hostile
// bytes refused with the field and the value, no allocation.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aldmp/executive/drake_driver.hpp"
#include "allocation_counter.hpp"
#include "daemon_test_util.hpp"
#include "drake/lcmt_iiwa_command.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "drake/lcmt_panda_command.hpp"
#include "drake/lcmt_panda_status.hpp"

namespace aldmp::test {
namespace {

namespace dd = aldmp::drake_driver;
using Bytes = std::vector<std::uint8_t>;

// The LCM fingerprints of Drake's own definitions, RobotLocomotion/drake lcmtypes/*.lcm at
// commit be259df724b3b1e206dea95055f0537eae6ad8b9, obtained twice, agreeing: lcm-gen 1.5.3 (the
// project's wheel, .venv/bin/lcm-gen --python) run on the files from Drake's repository, each
// type's _get_packed_fingerprint(); and LCM's algorithm by hand (lcmgen.c: hash_update over the
// member names, primitive type names and dimensions, then the generated rotate-left by one).
constexpr std::uint64_t kIiwaCommandFingerprint = 0xddc7c7738c815334;
constexpr std::uint64_t kIiwaStatusFingerprint = 0xf16fb804284abca3;
constexpr std::uint64_t kPandaCommandFingerprint = 0xe68df777004d59d0;
constexpr std::uint64_t kPandaStatusFingerprint = 0x19571cdf4d82fae6;

template <typename Message>
Bytes encode(const Message& message) {
  Bytes bytes(static_cast<std::size_t>(message.getEncodedSize()));
  EXPECT_EQ(message.encode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  return bytes;
}

std::vector<double> values(std::mt19937& random, int count) {
  std::uniform_real_distribution<double> uniform(-3.0, 3.0);
  std::vector<double> out(static_cast<std::size_t>(count));
  for (double& v : out) v = uniform(random);
  return out;
}

drake::lcmt_iiwa_status iiwa_status(std::mt19937& random, int joints) {
  drake::lcmt_iiwa_status m{};
  m.utime = 1700000000123456;
  m.num_joints = joints;
  m.joint_position_measured = values(random, joints);
  m.joint_velocity_estimated = values(random, joints);
  m.joint_position_commanded = values(random, joints);
  m.joint_position_ipo = values(random, joints);
  m.joint_torque_measured = values(random, joints);
  m.joint_torque_commanded = values(random, joints);
  m.joint_torque_external = values(random, joints);
  return m;
}

drake::lcmt_panda_status panda_status(std::mt19937& random, int joints) {
  drake::lcmt_panda_status m{};
  m.utime = 1700000000654321;
  m.num_joints = joints;
  m.joint_position = values(random, joints);
  m.joint_position_desired = values(random, joints);
  m.joint_velocity = values(random, joints);
  m.joint_velocity_desired = values(random, joints);
  m.joint_acceleration_desired = values(random, joints);
  m.joint_torque = values(random, joints);
  m.joint_torque_desired = values(random, joints);
  m.joint_torque_external = values(random, joints);
  m.control_command_success_rate = 0.97;
  m.robot_mode = drake::lcmt_panda_status::kMove;
  m.robot_utime = 123456000;
  m.control_mode = drake::lcmt_panda_status::CONTROL_MODE_POSITION;
  return m;
}

// Bit for bit (NaN compares equal to the same NaN).
bool same(const std::vector<double>& expected, const dd::JointArray& actual) {
  return expected.size() <= actual.size() &&
         std::memcmp(expected.data(), actual.data(), expected.size() * sizeof(double)) == 0;
}

std::string reason(const dd::Refusal& why) { return dd::to_string(why); }

// The big-endian int32 at `at`, set to `value`.
Bytes with_int32(Bytes bytes, std::size_t at, std::int32_t value) {
  const auto bits = static_cast<std::uint32_t>(value);
  if (at + 4 > bytes.size()) {
    ADD_FAILURE() << "no int32 at " << at << " in " << bytes.size() << " bytes";
    return bytes;
  }
  for (std::size_t i = 0; i < 4; ++i) {
    bytes.at(at + i) = static_cast<std::uint8_t>(bits >> (24 - 8 * i));
  }
  return bytes;
}

// The double at `at`, set to `value`.
Bytes with_double(Bytes bytes, std::size_t at, double value) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &value, sizeof bits);
  for (std::size_t i = 0; i < 8; ++i) {
    bytes.at(at + i) = static_cast<std::uint8_t>(bits >> (56 - 8 * i));
  }
  return bytes;
}

constexpr std::size_t kCountAt = 16;   // fingerprint, utime
constexpr std::size_t kArraysAt = 20;  // then the arrays, num_joints doubles each

TEST(DrakeWire, FingerprintsAreDrakes) {
  EXPECT_EQ(static_cast<std::uint64_t>(drake::lcmt_iiwa_command::getHash()),
            kIiwaCommandFingerprint);
  EXPECT_EQ(static_cast<std::uint64_t>(drake::lcmt_iiwa_status::getHash()), kIiwaStatusFingerprint);
  EXPECT_EQ(static_cast<std::uint64_t>(drake::lcmt_panda_command::getHash()),
            kPandaCommandFingerprint);
  EXPECT_EQ(static_cast<std::uint64_t>(drake::lcmt_panda_status::getHash()),
            kPandaStatusFingerprint);
  // Drake's constants (which the fingerprint does not cover).
  EXPECT_EQ(+drake::lcmt_panda_status::CONTROL_MODE_POSITION, dd::kControlModePosition);
  EXPECT_EQ(+drake::lcmt_panda_status::CONTROL_MODE_VELOCITY, dd::kControlModeVelocity);
  EXPECT_EQ(+drake::lcmt_panda_status::CONTROL_MODE_TORQUE, dd::kControlModeTorque);
  // (+: a copy; the generated constants have no definition to bind a reference to)
  EXPECT_EQ(+drake::lcmt_panda_status::kOther, 0);
  EXPECT_EQ(+drake::lcmt_panda_status::kIdle, 1);
  EXPECT_EQ(+drake::lcmt_panda_status::kMove, 2);
  EXPECT_EQ(+drake::lcmt_panda_status::kGuiding, 3);
  EXPECT_EQ(+drake::lcmt_panda_status::kReflex, 4);
  EXPECT_EQ(+drake::lcmt_panda_status::kUserStopped, 5);
  EXPECT_EQ(+drake::lcmt_panda_status::kAutomaticErrorRecovery, 6);
}

// The Java classes of the project's jar (what lcm-spy loads): the same fingerprints, and
// lcm.spy.LCMTypeDatabase finds each class by it (tests/daemon/java/DecodeLog.java).
TEST(DrakeWire, JavaFingerprintsAreDrakesAndLcmSpyFindsThem) {
  std::string out;
  const int code =
      run_command({JAVA, "-cp", std::string(LCM_JAR) + ":" + LCMTYPES_JAR + ":" + DECODE_JAR,
                   "DecodeLog", "--fingerprints", "drake.lcmt_iiwa_command",
                   "drake.lcmt_iiwa_status", "drake.lcmt_panda_command", "drake.lcmt_panda_status"},
                  out, 60.0);
  ASSERT_EQ(code, 0) << out;
  const auto line = [](const char* type, std::uint64_t fingerprint) {
    char text[128];
    std::snprintf(text, sizeof text, "%s 0x%016llx found", type,
                  static_cast<unsigned long long>(fingerprint));
    return std::string(text);
  };
  EXPECT_NE(out.find(line("drake.lcmt_iiwa_command", kIiwaCommandFingerprint)), std::string::npos)
      << out;
  EXPECT_NE(out.find(line("drake.lcmt_iiwa_status", kIiwaStatusFingerprint)), std::string::npos)
      << out;
  EXPECT_NE(out.find(line("drake.lcmt_panda_command", kPandaCommandFingerprint)), std::string::npos)
      << out;
  EXPECT_NE(out.find(line("drake.lcmt_panda_status", kPandaStatusFingerprint)), std::string::npos)
      << out;
}

TEST(DrakeWire, IiwaStatusRoundTripsFromLcmGen) {
  std::mt19937 random(23);
  for (const int joints : {1, 7, 14, kMaxCommandDofs}) {
    drake::lcmt_iiwa_status m = iiwa_status(random, joints);
    m.joint_position_ipo[0] = std::numeric_limits<double>::quiet_NaN();  // FRI monitoring mode
    const Bytes bytes = encode(m);
    dd::IiwaStatus s;
    dd::Refusal why;
    ASSERT_TRUE(dd::decode(bytes.data(), bytes.size(), s, why)) << joints << ": " << reason(why);
    EXPECT_EQ(why.error, dd::DecodeError::kNone);
    EXPECT_EQ(s.utime, m.utime);
    EXPECT_EQ(s.num_joints, joints);
    EXPECT_TRUE(same(m.joint_position_measured, s.joint_position_measured));
    EXPECT_TRUE(same(m.joint_velocity_estimated, s.joint_velocity_estimated));
    EXPECT_TRUE(same(m.joint_position_commanded, s.joint_position_commanded));
    EXPECT_TRUE(same(m.joint_position_ipo, s.joint_position_ipo));
    EXPECT_TRUE(same(m.joint_torque_measured, s.joint_torque_measured));
    EXPECT_TRUE(same(m.joint_torque_commanded, s.joint_torque_commanded));
    EXPECT_TRUE(same(m.joint_torque_external, s.joint_torque_external));

    const RobotState state = dd::to_robot_state(s, 42);
    EXPECT_EQ(state.received_ns, 42);
    EXPECT_EQ(state.utime, m.utime);
    EXPECT_TRUE(state.has_commanded) << "the first setpoint holds at the iiwa's commanded position";
    for (int j = 0; j < kMaxCommandDofs; ++j) {
      const auto i = static_cast<std::size_t>(j);
      EXPECT_EQ(state.position[i], j < joints ? m.joint_position_measured[i] : 0.0);
      EXPECT_EQ(state.velocity[i], j < joints ? m.joint_velocity_estimated[i] : 0.0);
      EXPECT_EQ(state.commanded[i], j < joints ? m.joint_position_commanded[i] : 0.0);
    }
  }
}

TEST(DrakeWire, PandaStatusRoundTripsFromLcmGen) {
  std::mt19937 random(1906);
  for (const int joints : {1, 7, 14, kMaxCommandDofs}) {
    const drake::lcmt_panda_status m = panda_status(random, joints);
    const Bytes bytes = encode(m);
    dd::PandaStatus s;
    dd::Refusal why;
    ASSERT_TRUE(dd::decode(bytes.data(), bytes.size(), s, why)) << joints << ": " << reason(why);
    EXPECT_EQ(s.utime, m.utime);
    EXPECT_EQ(s.num_joints, joints);
    EXPECT_TRUE(same(m.joint_position, s.joint_position));
    EXPECT_TRUE(same(m.joint_position_desired, s.joint_position_desired));
    EXPECT_TRUE(same(m.joint_velocity, s.joint_velocity));
    EXPECT_TRUE(same(m.joint_velocity_desired, s.joint_velocity_desired));
    EXPECT_TRUE(same(m.joint_acceleration_desired, s.joint_acceleration_desired));
    EXPECT_TRUE(same(m.joint_torque, s.joint_torque));
    EXPECT_TRUE(same(m.joint_torque_desired, s.joint_torque_desired));
    EXPECT_TRUE(same(m.joint_torque_external, s.joint_torque_external));
    EXPECT_EQ(s.control_command_success_rate, m.control_command_success_rate);
    EXPECT_EQ(s.robot_mode, m.robot_mode);
    EXPECT_EQ(s.robot_utime, m.robot_utime);
    EXPECT_EQ(s.control_mode, m.control_mode);

    const RobotState state = dd::to_robot_state(s, 7);
    EXPECT_EQ(state.utime, m.utime);
    EXPECT_FALSE(state.has_commanded) << "the Panda's first setpoint holds at the measured one";
    for (int j = 0; j < joints; ++j) {
      const auto i = static_cast<std::size_t>(j);
      EXPECT_EQ(state.position[i], m.joint_position[i]);
      EXPECT_EQ(state.velocity[i], m.joint_velocity[i]);
    }
  }
}

// The iiwa driver stamps -1 until its clock is synchronized: "not stamped" (0) for the robot
// loop, which orders only stamps > 0.
TEST(DrakeWire, UnsynchronizedIiwaStatusIsNotStamped) {
  std::mt19937 random(5);
  drake::lcmt_iiwa_status m = iiwa_status(random, 7);
  m.utime = -1;
  const Bytes bytes = encode(m);
  dd::IiwaStatus s;
  dd::Refusal why;
  ASSERT_TRUE(dd::decode(bytes.data(), bytes.size(), s, why)) << reason(why);
  EXPECT_EQ(s.utime, -1);
  EXPECT_FALSE(s.stamped());
  EXPECT_EQ(dd::to_robot_state(s, 1).utime, 0);
  s.utime = 0;
  EXPECT_EQ(dd::to_robot_state(s, 1).utime, 0);
  s.utime = std::numeric_limits<std::int64_t>::min();
  EXPECT_EQ(dd::to_robot_state(s, 1).utime, 0);
  s.utime = 1;
  EXPECT_TRUE(s.stamped());
  EXPECT_EQ(dd::to_robot_state(s, 1).utime, 1);
}

TEST(DrakeWire, IiwaCommandIsLcmGensBytes) {
  std::mt19937 random(17);
  for (const int joints : {0, 1, 6, 7, 14, kMaxCommandDofs}) {
    drake::lcmt_iiwa_command reference{};
    reference.utime = 1700000000000000 + joints;
    reference.num_joints = joints;
    reference.joint_position = values(random, joints);
    reference.num_torques = 0;
    dd::IiwaCommand command;
    command.utime = reference.utime;
    command.num_joints = joints;
    std::copy(reference.joint_position.begin(), reference.joint_position.end(),
              command.joint_position.begin());
    const Bytes expected = encode(reference);
    ASSERT_EQ(command.getEncodedSize(), static_cast<int>(expected.size()));
    // At an offset, as lcm-gen's encode(buffer, offset, maxlen) takes it.
    Bytes buffer(expected.size() + 5, 0xcc);
    ASSERT_EQ(command.encode(buffer.data(), 3, static_cast<int>(expected.size())),
              static_cast<int>(expected.size()));
    EXPECT_EQ(Bytes(buffer.begin() + 3, buffer.end() - 2), expected) << joints << " joints";
    EXPECT_EQ(buffer[2], 0xcc);
    EXPECT_EQ(buffer[buffer.size() - 2], 0xcc);
    // Too small by one byte: nothing written.
    Bytes small(expected.size() - 1, 0xcc);
    EXPECT_EQ(command.encode(small.data(), 0, static_cast<int>(small.size())), -1);
    EXPECT_EQ(small, Bytes(expected.size() - 1, 0xcc));
  }
}

TEST(DrakeWire, PandaCommandIsLcmGensBytesInPositionMode) {
  std::mt19937 random(19);
  for (const int joints : {0, 1, 6, 7, 14, kMaxCommandDofs}) {
    drake::lcmt_panda_command reference{};
    reference.utime = 1700000000000000 - joints;
    reference.num_joint_position = joints;
    reference.joint_position = values(random, joints);
    reference.num_joint_velocity = 0;
    reference.num_joint_torque = 0;
    reference.control_mode_expected = drake::lcmt_panda_status::CONTROL_MODE_POSITION;
    dd::PandaCommand command;
    command.utime = reference.utime;
    command.num_joints = joints;
    std::copy(reference.joint_position.begin(), reference.joint_position.end(),
              command.joint_position.begin());
    const Bytes expected = encode(reference);
    ASSERT_EQ(command.getEncodedSize(), static_cast<int>(expected.size()));
    EXPECT_EQ(encode(command), expected) << joints << " joints";
    // And lcm-gen's decoder reads it back.
    drake::lcmt_panda_command decoded{};
    const Bytes bytes = encode(command);
    ASSERT_EQ(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())),
              static_cast<int>(bytes.size()));
    EXPECT_EQ(decoded.joint_position, reference.joint_position);
    EXPECT_EQ(decoded.control_mode_expected, dd::kControlModePosition);
    Bytes small(expected.size() - 1);
    EXPECT_EQ(command.encode(small.data(), 0, static_cast<int>(small.size())), -1);
  }
}

TEST(DrakeWire, CommandsRefuseJointCountsOutsideTheBound) {
  Bytes buffer(4096);
  for (const int joints : {-1, kMaxCommandDofs + 1, 1000}) {
    dd::IiwaCommand iiwa;
    iiwa.num_joints = joints;
    EXPECT_EQ(iiwa.encode(buffer.data(), 0, static_cast<int>(buffer.size())), -1) << joints;
    dd::PandaCommand panda;
    panda.num_joints = joints;
    EXPECT_EQ(panda.encode(buffer.data(), 0, static_cast<int>(buffer.size())), -1) << joints;
  }
  dd::IiwaCommand iiwa;
  iiwa.num_joints = 7;
  EXPECT_EQ(iiwa.encode(nullptr, 0, 4096), -1);
  EXPECT_EQ(iiwa.encode(buffer.data(), -1, 4096), -1);
}

template <typename Status>
void expect_refused(const Bytes& bytes, dd::DecodeError error, const std::string& text,
                    const std::string& what) {
  Status s;
  dd::Refusal why;
  EXPECT_FALSE(dd::decode(bytes.data(), bytes.size(), s, why)) << what;
  EXPECT_EQ(why.error, error) << what << ": " << reason(why);
  EXPECT_EQ(reason(why), text) << what;
}

TEST(DrakeWire, HostileIiwaStatusesAreRefusedWithTheFieldAndTheValue) {
  std::mt19937 random(29);
  const Bytes valid = encode(iiwa_status(random, 7));
  using S = dd::IiwaStatus;
  using E = dd::DecodeError;
  const std::string size = std::to_string(valid.size());
  for (const auto& [count, text] : std::vector<std::pair<std::int32_t, std::string>>{
           {0, "num_joints = 0: outside [1, 32]"},
           {-1, "num_joints = -1: outside [1, 32]"},
           {33, "num_joints = 33: outside [1, 32]"},
           {1000, "num_joints = 1000: outside [1, 32]"},
           {std::numeric_limits<std::int32_t>::max(), "num_joints = 2147483647: outside [1, 32]"},
           {std::numeric_limits<std::int32_t>::min(),
            "num_joints = -2147483648: outside [1, 32]"}}) {
    expect_refused<S>(with_int32(valid, kCountAt, count), E::kBadCount, text, text);
  }
  // A count that claims one joint more than the bytes hold, or one fewer.
  expect_refused<S>(with_int32(valid, kCountAt, 8), E::kTruncated,
                    "joint_torque_external: truncated (the message has " + size + " bytes)",
                    "8 joints claimed");
  expect_refused<S>(
      with_int32(valid, kCountAt, 6), E::kTrailingBytes,
      "trailing bytes after joint_torque_external (the message has " + size + " bytes)",
      "6 joints claimed");
  const auto nth = [](int field, int joint) {
    return kArraysAt + 8 * static_cast<std::size_t>(7 * field + joint);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  expect_refused<S>(with_double(valid, nth(0, 2), nan), E::kNotFinite,
                    "joint_position_measured[2] = nan: not finite", "NaN position");
  expect_refused<S>(with_double(valid, nth(1, 6), -inf), E::kNotFinite,
                    "joint_velocity_estimated[6] = -inf: not finite", "Inf velocity");
  expect_refused<S>(with_double(valid, nth(2, 0), nan), E::kNotFinite,
                    "joint_position_commanded[0] = nan: not finite", "NaN commanded");
  expect_refused<S>(with_double(valid, nth(6, 3), 1e300), E::kTooLarge,
                    "joint_torque_external[3] = 1e+300: beyond 1e+06", "huge torque");
  // NaN in the fields aldmp does not use is carried (the driver sends ipo NaN when monitoring).
  S s;
  dd::Refusal why;
  for (int field : {3, 4, 5}) {
    const Bytes carried = with_double(valid, nth(field, 1), nan);
    EXPECT_TRUE(dd::decode(carried.data(), carried.size(), s, why)) << field << reason(why);
  }
  EXPECT_TRUE(std::isnan(s.joint_torque_commanded[1]));
  // Another type: the Panda's status, and one bit off.
  const Bytes panda = encode(panda_status(random, 7));
  expect_refused<S>(panda, E::kFingerprint,
                    "fingerprint = 0x19571cdf4d82fae6: another type (or another version of it)",
                    "a panda status");
  Bytes flipped = valid;
  flipped[7] ^= 1;
  expect_refused<S>(flipped, E::kFingerprint,
                    "fingerprint = 0xf16fb804284abca2: another type (or another version of it)",
                    "one bit off");
  Bytes longer = valid;
  longer.push_back(0);
  expect_refused<S>(longer, E::kTrailingBytes,
                    "trailing bytes after joint_torque_external (the message has " +
                        std::to_string(longer.size()) + " bytes)",
                    "one byte more");
  EXPECT_FALSE(dd::decode(nullptr, 100, s, why));
  EXPECT_EQ(reason(why), "fingerprint: truncated (the message has 0 bytes)");
}

// Every prefix of a valid message is refused as truncated, naming the field it ends in.
TEST(DrakeWire, EveryTruncationIsRefused) {
  std::mt19937 random(31);
  const Bytes iiwa = encode(iiwa_status(random, 7));
  const Bytes panda = encode(panda_status(random, 7));
  dd::IiwaStatus is;
  dd::PandaStatus ps;
  dd::Refusal why;
  for (std::size_t n = 0; n < iiwa.size(); ++n) {
    ASSERT_FALSE(dd::decode(iiwa.data(), n, is, why)) << n;
    ASSERT_EQ(why.error, dd::DecodeError::kTruncated) << n << ": " << reason(why);
  }
  for (std::size_t n = 0; n < panda.size(); ++n) {
    ASSERT_FALSE(dd::decode(panda.data(), n, ps, why)) << n;
    ASSERT_EQ(why.error, dd::DecodeError::kTruncated) << n << ": " << reason(why);
  }
  EXPECT_EQ(reason(why), "control_mode: truncated (the message has " +
                             std::to_string(panda.size() - 1) + " bytes)");
  ASSERT_FALSE(dd::decode(iiwa.data(), 8, is, why));
  EXPECT_EQ(reason(why), "utime: truncated (the message has 8 bytes)");
  ASSERT_FALSE(dd::decode(iiwa.data(), 30, is, why));
  EXPECT_EQ(reason(why), "joint_position_measured: truncated (the message has 30 bytes)");
}

TEST(DrakeWire, HostilePandaStatusesAreRefusedWithTheFieldAndTheValue) {
  std::mt19937 random(37);
  const Bytes valid = encode(panda_status(random, 7));
  using S = dd::PandaStatus;
  using E = dd::DecodeError;
  for (const std::int32_t count : {0, -7, 33, 1000}) {
    expect_refused<S>(with_int32(valid, kCountAt, count), E::kBadCount,
                      "num_joints = " + std::to_string(count) + ": outside [1, 32]",
                      std::to_string(count));
  }
  const auto nth = [](int field, int joint) {
    return kArraysAt + 8 * static_cast<std::size_t>(7 * field + joint);
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  expect_refused<S>(with_double(valid, nth(0, 4), nan), E::kNotFinite,
                    "joint_position[4] = nan: not finite", "NaN position");
  expect_refused<S>(with_double(valid, nth(2, 0), -1e7), E::kTooLarge,
                    "joint_velocity[0] = -1e+07: beyond 1e+06", "huge velocity");
  expect_refused<S>(with_double(valid, nth(7, 6), nan), E::kNotFinite,
                    "joint_torque_external[6] = nan: not finite", "NaN external torque");
  const Bytes iiwa = encode(iiwa_status(random, 7));
  expect_refused<S>(iiwa, E::kFingerprint,
                    "fingerprint = 0xf16fb804284abca3: another type (or another version of it)",
                    "an iiwa status");
  expect_refused<S>(with_int32(valid, kCountAt, 8), E::kTruncated,
                    "joint_torque_external: truncated (the message has " +
                        std::to_string(valid.size()) + " bytes)",
                    "8 joints claimed");
}

TEST(DrakeWire, DecodingAndEncodingAllocateNothing) {
  if (!allocation_counter_available()) GTEST_SKIP() << "no allocation counter (sanitizers)";
  std::mt19937 random(41);
  const Bytes iiwa = encode(iiwa_status(random, 7));
  const Bytes panda = encode(panda_status(random, 7));
  const Bytes lying = with_int32(iiwa, kCountAt, 1 << 30);
  Bytes slot(1024);
  dd::IiwaStatus is;
  dd::PandaStatus ps;
  dd::Refusal why;
  dd::IiwaCommand ic;
  ic.num_joints = 7;
  dd::PandaCommand pc;
  pc.num_joints = 7;
  std::array<char, 160> text{};
  bool ok = true;
  std::uint64_t allocations = 0;
  {
    CountAllocations count;
    for (int k = 0; k < 1000; ++k) {
      ok = dd::decode(iiwa.data(), iiwa.size(), is, why) && ok;
      ok = dd::decode(panda.data(), panda.size(), ps, why) && ok;
      ok = !dd::decode(lying.data(), lying.size(), is, why) && ok;
      ok = dd::describe(why, text.data(), text.size()) > 0 && ok;
      ok = ic.encode(slot.data(), 0, static_cast<int>(slot.size())) > 0 && ok;
      ok = pc.encode(slot.data(), 0, static_cast<int>(slot.size())) > 0 && ok;
      ok = dd::to_robot_state(is, k).utime > 0 && ok;
    }
    allocations = count.count();
  }
  EXPECT_TRUE(ok);
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace aldmp::test
