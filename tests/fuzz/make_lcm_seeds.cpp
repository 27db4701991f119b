// Writes the seed corpora of the LCM intake fuzz targets, encoded with the generated types of
// lcmtypes/*.lcm (so they follow the wire contract as it changes):
//   make_lcm_seeds OUT  ->  OUT/target_command/*.bin, OUT/phase_command/*.bin,
//                           OUT/robot_state/*.bin, OUT/pose_target/*.bin,
//                           OUT/iiwa_status/*.bin, OUT/panda_status/*.bin (Drake's driver types)
//                           OUT/signed_command/*.bin (signed with fuzz_auth.hpp's key)
// Valid commands of every action, commands the intake must refuse (NaN, far goals, unknown
// names and actions, INT64_MAX sequences) and malformed messages: array counts of -1, 2^30 and
// 2^31-1 (patched into a valid encoding, found by a marker value in the array), truncations,
// a wrong fingerprint and trailing bytes. tests/fuzz/corpus holds a copy (run with
// OUT = tests/fuzz/corpus to refresh it); the replay tests run both.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <tuple>
#include <vector>

#include "aldmp/lcmt_phase_command.hpp"
#include "aldmp/lcmt_pose_target.hpp"
#include "aldmp/lcmt_robot_state.hpp"
#include "aldmp/lcmt_target_command.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "drake/lcmt_panda_status.hpp"
#include "fuzz_auth.hpp"

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

namespace {

constexpr double kMarker = 1234.5678125;  // exact in binary: found again in the encoding
constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();

template <typename Message>
Bytes encode(const Message& message) {
  Bytes bytes(static_cast<std::size_t>(message.getEncodedSize()));
  if (message.encode(bytes.data(), 0, static_cast<int>(bytes.size())) !=
      static_cast<int>(bytes.size())) {
    std::fprintf(stderr, "make_lcm_seeds: encode failed\n");
    std::exit(1);
  }
  return bytes;
}

void write(const fs::path& folder, const std::string& name, const Bytes& bytes) {
  std::ofstream file(folder / (name + ".bin"), std::ios::binary | std::ios::trunc);
  file.write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
  if (!file) {
    std::fprintf(stderr, "make_lcm_seeds: cannot write %s\n", (folder / name).string().c_str());
    std::exit(1);
  }
}

// The count field in front of the first array element equal to kMarker, set to `count`
// (big-endian, as LCM encodes): the bytes after it stay, so the message claims more than it has.
Bytes with_count(Bytes bytes, std::int32_t count) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &kMarker, sizeof bits);
  std::uint8_t marker[8];
  for (int i = 0; i < 8; ++i) marker[i] = static_cast<std::uint8_t>(bits >> (56 - 8 * i));
  for (std::size_t at = 12; at + 8 <= bytes.size(); ++at) {
    if (std::memcmp(bytes.data() + at, marker, 8) == 0) {
      const auto value = static_cast<std::uint32_t>(count);
      for (int i = 0; i < 4; ++i)
        bytes[at - 4 + i] = static_cast<std::uint8_t>(value >> (24 - 8 * i));
      return bytes;
    }
  }
  std::fprintf(stderr, "make_lcm_seeds: marker not found\n");
  std::exit(1);
}

void malformed(const fs::path& folder, const std::string& name, const Bytes& valid) {
  write(folder, name + "_truncated_empty", {});
  write(folder, name + "_truncated_hash", Bytes(valid.begin(), valid.begin() + 8));
  write(folder, name + "_truncated_half", Bytes(valid.begin(), valid.begin() + valid.size() / 2));
  write(folder, name + "_truncated_last", Bytes(valid.begin(), valid.end() - 1));
  Bytes wrong = valid;
  wrong[0] ^= 0x5a;
  write(folder, name + "_wrong_fingerprint", wrong);
  Bytes longer = valid;
  longer.insert(longer.end(), {0xde, 0xad, 0xbe, 0xef});
  write(folder, name + "_trailing_bytes", longer);
}

void target_seeds(const fs::path& folder) {
  using aldmp::lcmt_target_command;
  const auto command = [](std::int64_t sequence, std::int8_t action, const std::string& primitive) {
    lcmt_target_command m{};
    m.utime = 1700000000000000;
    m.sender = 42;
    m.sequence = sequence;
    m.action = action;
    m.primitive = primitive;
    m.num_start = m.num_goal = m.num_query = 0;
    return m;
  };
  const auto set = [](std::int32_t& count, std::vector<double>& values, std::vector<double> given) {
    values = std::move(given);
    count = static_cast<std::int32_t>(values.size());
  };
  const auto start = lcmt_target_command::START;
  const auto set_goal = lcmt_target_command::SET_GOAL;

  write(folder, "start_line", encode(command(1, start, "line")));
  lcmt_target_command m = command(2, start, "arc");
  set(m.num_goal, m.goal, {0.2, 0.3});
  write(folder, "start_arc_goal", encode(m));
  m = command(3, start, "line");
  set(m.num_start, m.start_position, {0.0, 0.0});
  set(m.num_goal, m.goal, {0.5, -0.3});
  write(folder, "start_line_from_rest", encode(m));
  m = command(4, set_goal, "");
  set(m.num_goal, m.goal, {0.4, -0.2});
  write(folder, "set_goal", encode(m));
  m = command(5, start, "library");
  set(m.num_query, m.query, {0.5});
  write(folder, "start_query", encode(m));
  // Refused: non-finite, outside the limits, wrong sizes, unknown names and actions.
  m = command(6, set_goal, "line");
  set(m.num_goal, m.goal, {std::nan(""), 0.0});
  write(folder, "goal_nan", encode(m));
  m = command(kMax, set_goal, "");
  set(m.num_goal, m.goal, {std::nan(""), 0.0});
  write(folder, "goal_nan_sequence_max", encode(m));
  m = command(7, start, "line");
  set(m.num_goal, m.goal, {100.0, -100.0});
  write(folder, "goal_far", encode(m));
  m = command(8, start, "line");
  set(m.num_goal, m.goal, {1e308, std::numeric_limits<double>::infinity()});
  write(folder, "goal_huge", encode(m));
  m = command(9, start, "line");
  set(m.num_goal, m.goal, {0.1, 0.2, 0.3});
  write(folder, "goal_three_dofs", encode(m));
  write(folder, "start_unknown", encode(command(10, start, "no such primitive")));
  write(folder, "action_unknown", encode(command(11, 99, "line")));
  write(folder, "sequence_zero", encode(command(0, start, "line")));
  write(folder, "sequence_negative",
        encode(command(std::numeric_limits<std::int64_t>::min(), start, "line")));
  write(folder, "sequence_max", encode(command(kMax, start, "line")));
  // Malformed counts, one array at a time (the marker says which).
  const struct {
    const char* name;
    std::int32_t count;
  } counts[] = {{"minus_one", -1},
                {"2p30", 1 << 30},
                {"2p31_minus_1", std::numeric_limits<std::int32_t>::max()},
                {"3", 3}};
  for (const auto& c : counts) {
    m = command(12, start, "line");
    set(m.num_start, m.start_position, {kMarker, 0.0});
    write(folder, std::string("num_start_") + c.name, with_count(encode(m), c.count));
    m = command(12, start, "line");
    set(m.num_goal, m.goal, {kMarker, 0.0});
    write(folder, std::string("num_goal_") + c.name, with_count(encode(m), c.count));
    m = command(12, start, "library");
    set(m.num_query, m.query, {kMarker});
    write(folder, std::string("num_query_") + c.name, with_count(encode(m), c.count));
  }
  m = command(13, start, "arc");
  set(m.num_goal, m.goal, {0.2, 0.3});
  malformed(folder, "start_arc_goal", encode(m));
}

void phase_seeds(const fs::path& folder) {
  using aldmp::lcmt_phase_command;
  const auto command = [](std::int64_t sequence, std::int8_t action, double value) {
    lcmt_phase_command m{};
    m.utime = 1700000000000000;
    m.sender = 42;
    m.sequence = sequence;
    m.action = action;
    m.value = value;
    return m;
  };
  write(folder, "pause", encode(command(1, lcmt_phase_command::PAUSE, 0.0)));
  write(folder, "resume", encode(command(2, lcmt_phase_command::RESUME, 0.0)));
  write(folder, "stop", encode(command(3, lcmt_phase_command::STOP, 0.0)));
  write(folder, "speed_half", encode(command(4, lcmt_phase_command::SPEED, 0.5)));
  write(folder, "seek_phase", encode(command(5, lcmt_phase_command::SEEK_PHASE, 0.5)));
  write(folder, "seek_arc_length", encode(command(6, lcmt_phase_command::SEEK_ARC_LENGTH, 0.1)));
  write(folder, "speed_1e6", encode(command(7, lcmt_phase_command::SPEED, 1e6)));
  write(folder, "speed_1e308", encode(command(8, lcmt_phase_command::SPEED, 1e308)));
  write(folder, "speed_nan", encode(command(9, lcmt_phase_command::SPEED, std::nan(""))));
  write(folder, "speed_negative", encode(command(10, lcmt_phase_command::SPEED, -1.0)));
  write(
      folder, "seek_phase_inf",
      encode(command(11, lcmt_phase_command::SEEK_PHASE, std::numeric_limits<double>::infinity())));
  write(folder, "action_unknown", encode(command(12, 99, 0.0)));
  write(folder, "stop_sequence_max", encode(command(kMax, lcmt_phase_command::STOP, 0.0)));
  write(folder, "pause_sequence_negative",
        encode(command(std::numeric_limits<std::int64_t>::min(), lcmt_phase_command::PAUSE, 0.0)));
  malformed(folder, "speed_half", encode(command(13, lcmt_phase_command::SPEED, 0.5)));
}

void robot_state_seeds(const fs::path& folder) {
  using aldmp::lcmt_robot_state;
  const auto state = [](std::vector<double> position, std::vector<double> velocity) {
    lcmt_robot_state m{};
    m.utime = 1700000000000000;
    m.robot_id = "";
    m.num_dofs = static_cast<std::int32_t>(position.size());
    m.position = std::move(position);
    m.velocity = std::move(velocity);
    m.num_joint_names = 0;
    return m;
  };
  write(folder, "valid", encode(state({0.1, -0.2}, {0.0, 0.0})));
  lcmt_robot_state named = state({0.1, -0.2}, {0.5, 0.0});
  named.robot_id = "arm";
  named.num_joint_names = 2;
  named.joint_names = {"x", "y"};
  write(folder, "named", encode(named));
  write(folder, "three_dofs", encode(state({0.1, 0.2, 0.3}, {0.0, 0.0, 0.0})));
  write(folder, "nan", encode(state({std::nan(""), 0.0}, {0.0, 0.0})));
  write(folder, "huge", encode(state({1e300, 0.0}, {0.0, -1e300})));
  write(folder, "inf_velocity",
        encode(state({0.0, 0.0}, {std::numeric_limits<double>::infinity(), 0.0})));
  const Bytes marked = encode(state({kMarker, 0.0}, {0.0, 0.0}));
  write(folder, "count_negative", with_count(marked, -1));
  write(folder, "count_huge", with_count(marked, 1 << 30));
  write(folder, "count_max", with_count(marked, std::numeric_limits<std::int32_t>::max()));
  malformed(folder, "valid", encode(state({0.1, -0.2}, {0.0, 0.0})));
}

void pose_target_seeds(const fs::path& folder) {
  using aldmp::lcmt_pose_target;
  // The pose primitive of fuzz_pose_target.cpp: "reach", (0.4, 0, 0.3) identity ->
  // (0.6, 0.1, 0.4) 90 degrees about z.
  const auto command = [](std::int64_t sequence, std::int8_t action, const std::string& primitive) {
    lcmt_pose_target m{};
    m.utime = 1700000000000000;
    m.sender = 42;
    m.sequence = sequence;
    m.action = action;
    m.primitive = primitive;
    m.has_start = false;
    m.has_goal = false;
    const double identity[4] = {1.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < 4; ++i) m.start_orientation[i] = m.goal_orientation[i] = identity[i];
    return m;
  };
  const auto goal = [](lcmt_pose_target& m, double x, double y, double z, double qw, double qx,
                       double qy, double qz) {
    m.has_goal = true;
    m.goal_position[0] = x;
    m.goal_position[1] = y;
    m.goal_position[2] = z;
    m.goal_orientation[0] = qw;
    m.goal_orientation[1] = qx;
    m.goal_orientation[2] = qy;
    m.goal_orientation[3] = qz;
  };
  const auto start = lcmt_pose_target::START;
  const auto set_goal = lcmt_pose_target::SET_GOAL;
  const double h = std::sqrt(0.5);
  write(folder, "start_reach", encode(command(1, start, "reach")));
  lcmt_pose_target m = command(2, start, "reach");
  goal(m, 0.55, 0.15, 0.35, h, 0.0, 0.0, h);
  write(folder, "start_reach_goal", encode(m));
  m = command(3, start, "reach");
  m.has_start = true;
  m.start_position[0] = 0.4;
  m.start_position[2] = 0.3;
  write(folder, "start_reach_from_rest", encode(m));
  m = command(4, set_goal, "");
  goal(m, 0.5, 0.0, 0.4, 0.0, 0.0, 0.0, 1.0);
  write(folder, "set_goal_180", encode(m));
  m = command(5, set_goal, "reach");
  goal(m, 0.5, 0.0, 0.4, -h, 0.0, 0.0, -h);
  write(folder, "set_goal_negative_w", encode(m));
  m = command(6, set_goal, "reach");
  goal(m, 0.5, 0.0, 0.4, 1.0005, 0.0, 0.0, 0.0);
  write(folder, "set_goal_nearly_unit", encode(m));
  // Refused: not unit, zero, non-finite, unknown names and actions, sequences, no goal.
  m = command(7, set_goal, "");
  goal(m, 0.5, 0.0, 0.4, 2.0, 0.0, 0.0, 0.0);
  write(folder, "goal_not_unit", encode(m));
  m = command(8, set_goal, "");
  goal(m, 0.5, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0);
  write(folder, "goal_zero_quaternion", encode(m));
  m = command(9, set_goal, "");
  goal(m, std::nan(""), 0.0, 0.4, 1.0, 0.0, 0.0, 0.0);
  write(folder, "goal_nan", encode(m));
  m = command(kMax, set_goal, "");
  goal(m, 0.5, 0.0, 0.4, std::numeric_limits<double>::infinity(), 0.0, 0.0, 0.0);
  write(folder, "goal_inf_sequence_max", encode(m));
  m = command(10, start, "reach");
  goal(m, 1e308, -1e308, 0.0, 1.0, 0.0, 0.0, 0.0);
  write(folder, "goal_huge", encode(m));
  write(folder, "set_goal_without_goal", encode(command(11, set_goal, "")));
  write(folder, "start_unknown", encode(command(12, start, "no such primitive")));
  write(folder, "action_unknown", encode(command(13, 99, "reach")));
  write(folder, "sequence_zero", encode(command(0, start, "reach")));
  write(folder, "sequence_negative",
        encode(command(std::numeric_limits<std::int64_t>::min(), start, "reach")));
  m = command(14, start, "reach");
  m.has_start = true;
  m.start_position[0] = 0.1;
  write(folder, "start_elsewhere", encode(m));
  m = command(15, start, "reach");
  goal(m, 0.55, 0.15, 0.35, h, 0.0, 0.0, h);
  malformed(folder, "start_reach_goal", encode(m));
}

// Joint arrays of `joints` values, the first one `first` (kMarker: found by with_count).
std::vector<double> joint_values(int joints, double first, double step) {
  std::vector<double> out(static_cast<std::size_t>(joints));
  for (int j = 0; j < joints; ++j) out[static_cast<std::size_t>(j)] = step * (j + 1);
  if (joints > 0) out[0] = first;
  return out;
}

// A status of 7 joints (the first array starting with kMarker) that claims other counts.
void lying_joint_counts(const fs::path& folder, const Bytes& marked) {
  write(folder, "count_negative", with_count(marked, -1));
  write(folder, "count_eight", with_count(marked, 8));
  write(folder, "count_1000", with_count(marked, 1000));
  write(folder, "count_huge", with_count(marked, 1 << 30));
  write(folder, "count_max", with_count(marked, std::numeric_limits<std::int32_t>::max()));
}

drake::lcmt_iiwa_status iiwa_status(int joints, std::int64_t utime, double first) {
  drake::lcmt_iiwa_status m{};
  m.utime = utime;
  m.num_joints = joints;
  m.joint_position_measured = joint_values(joints, first, 0.1);
  m.joint_velocity_estimated = joint_values(joints, 0.0, 0.01);
  m.joint_position_commanded = joint_values(joints, first, 0.1);
  m.joint_position_ipo = joint_values(joints, std::nan(""), std::nan(""));  // FRI monitoring
  m.joint_torque_measured = joint_values(joints, 1.0, 2.0);
  m.joint_torque_commanded = joint_values(joints, 1.0, 2.0);
  m.joint_torque_external = joint_values(joints, 0.0, 0.5);
  return m;
}

void iiwa_status_seeds(const fs::path& folder) {
  write(folder, "seven", encode(iiwa_status(7, 1700000000000000, 0.1)));
  write(folder, "seven_unsynchronized", encode(iiwa_status(7, -1, 0.1)));
  write(folder, "fourteen", encode(iiwa_status(14, 1700000000000000, 0.1)));
  write(folder, "one", encode(iiwa_status(1, 1, 0.1)));
  write(folder, "thirty_two", encode(iiwa_status(32, 1700000000000000, 0.1)));
  write(folder, "thirty_three", encode(iiwa_status(33, 1700000000000000, 0.1)));
  write(folder, "zero", encode(iiwa_status(0, 1700000000000000, 0.1)));
  write(folder, "nan_measured", encode(iiwa_status(7, 1700000000000000, std::nan(""))));
  write(folder, "inf_measured",
        encode(iiwa_status(7, 1700000000000000, std::numeric_limits<double>::infinity())));
  drake::lcmt_iiwa_status m = iiwa_status(7, 1700000000000000, 0.1);
  m.joint_torque_external[3] = 1e300;
  write(folder, "huge_external_torque", encode(m));
  lying_joint_counts(folder, encode(iiwa_status(7, 1700000000000000, kMarker)));
  malformed(folder, "seven", encode(iiwa_status(7, 1700000000000000, 0.1)));
}

drake::lcmt_panda_status panda_status(int joints, std::int64_t utime, double first) {
  drake::lcmt_panda_status m{};
  m.utime = utime;
  m.num_joints = joints;
  m.joint_position = joint_values(joints, first, 0.1);
  m.joint_position_desired = joint_values(joints, first, 0.1);
  m.joint_velocity = joint_values(joints, 0.0, 0.01);
  m.joint_velocity_desired = joint_values(joints, 0.0, 0.01);
  m.joint_acceleration_desired = joint_values(joints, 0.0, 0.0);
  m.joint_torque = joint_values(joints, 1.0, 2.0);
  m.joint_torque_desired = joint_values(joints, 1.0, 2.0);
  m.joint_torque_external = joint_values(joints, 0.0, -0.5);
  m.control_command_success_rate = 1.0;
  m.robot_mode = drake::lcmt_panda_status::kMove;
  m.robot_utime = 12345000;
  m.control_mode = 0;  // drake-franka-driver leaves it unset
  return m;
}

void panda_status_seeds(const fs::path& folder) {
  write(folder, "seven", encode(panda_status(7, 1700000000000000, 0.1)));
  write(folder, "seven_unstamped", encode(panda_status(7, 0, 0.1)));
  write(folder, "one", encode(panda_status(1, 1, 0.1)));
  write(folder, "thirty_two", encode(panda_status(32, 1700000000000000, 0.1)));
  write(folder, "thirty_three", encode(panda_status(33, 1700000000000000, 0.1)));
  write(folder, "zero", encode(panda_status(0, 1700000000000000, 0.1)));
  write(folder, "nan_position", encode(panda_status(7, 1700000000000000, std::nan(""))));
  drake::lcmt_panda_status m = panda_status(7, 1700000000000000, 0.1);
  m.joint_velocity[6] = -std::numeric_limits<double>::infinity();
  write(folder, "inf_velocity", encode(m));
  m = panda_status(7, 1700000000000000, 0.1);
  m.control_command_success_rate = std::nan("");
  m.robot_mode = -1;
  m.control_mode = 7;
  write(folder, "odd_modes", encode(m));
  lying_joint_counts(folder, encode(panda_status(7, 1700000000000000, kMarker)));
  malformed(folder, "seven", encode(panda_status(7, 1700000000000000, 0.1)));
}

// The signed_command target's seeds (fuzz_auth.hpp): an options byte, then a command signed
// with the fuzz key for the fuzz session, or unsigned, signed by another key, for another
// session, with an unknown key id, or altered in one byte.
void signed_seeds(const fs::path& folder) {
  using aldmp::lcmt_phase_command;
  using aldmp::lcmt_target_command;
  const aldmp::AuthKey key = aldmp::fuzz::fuzz_key();
  aldmp::AuthKey other = key;
  other.bytes.fill(0x33);
  aldmp::AuthKey unknown = key;
  unknown.id = 7;
  const auto seed = [&](const std::string& name, std::uint8_t options, Bytes bytes,
                        const aldmp::AuthKey* signer, std::int64_t session) {
    if (signer != nullptr) aldmp::sign_command(bytes.data(), bytes.size(), session, *signer);
    bytes.insert(bytes.begin(), options);
    write(folder, name, bytes);
  };
  lcmt_target_command start{};
  start.utime = 1700000000000000;
  start.sender = 42;
  start.sequence = 1;
  start.action = lcmt_target_command::START;
  start.primitive = "line";
  const Bytes start_bytes = encode(start);
  const std::int64_t session = aldmp::fuzz::kFuzzSession;
  seed("start_signed", 0, start_bytes, &key, session);
  seed("start_unsigned", 0, start_bytes, nullptr, 0);
  seed("start_other_key", 0, start_bytes, &other, session);
  seed("start_unknown_key", 0, start_bytes, &unknown, session);
  seed("start_stale_session", 0, start_bytes, &key, session + 1);
  Bytes altered = start_bytes;
  aldmp::sign_command(altered.data(), altered.size(), session, key);
  altered[20] ^= 0x01;
  seed("start_altered", 0, altered, nullptr, 0);
  start.action = lcmt_target_command::SET_GOAL;
  start.primitive = "";
  start.goal = {0.4, -0.2};
  start.num_goal = 2;
  seed("set_goal_signed", 0, encode(start), &key, session);
  lcmt_phase_command phase{};
  phase.sender = 42;
  phase.sequence = 2;
  for (const auto& [name, action, value] :
       {std::tuple{"speed", std::int8_t{lcmt_phase_command::SPEED}, 0.5},
        std::tuple{"resume", std::int8_t{lcmt_phase_command::RESUME}, 0.0},
        std::tuple{"seek", std::int8_t{lcmt_phase_command::SEEK_PHASE}, 0.5},
        std::tuple{"heartbeat", std::int8_t{lcmt_phase_command::HEARTBEAT}, 0.0},
        std::tuple{"stop", std::int8_t{lcmt_phase_command::STOP}, 0.0}}) {
    phase.action = action;
    phase.value = value;
    seed(std::string(name) + "_signed", aldmp::fuzz::kPhaseChannel, encode(phase), &key, session);
    seed(std::string(name) + "_unsigned", aldmp::fuzz::kPhaseChannel, encode(phase), nullptr, 0);
    seed(std::string(name) + "_unsigned_strict",
         aldmp::fuzz::kPhaseChannel | aldmp::fuzz::kRequireForHalts, encode(phase), nullptr, 0);
    seed(std::string(name) + "_signed_strict",
         aldmp::fuzz::kPhaseChannel | aldmp::fuzz::kRequireForHalts, encode(phase), &key, session);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_lcm_seeds OUT\n");
    return 2;
  }
  const fs::path out(argv[1]);
  for (const char* kind : {"target_command", "phase_command", "robot_state", "pose_target",
                           "iiwa_status", "panda_status", "signed_command"}) {
    fs::create_directories(out / kind);
  }
  target_seeds(out / "target_command");
  phase_seeds(out / "phase_command");
  robot_state_seeds(out / "robot_state");
  pose_target_seeds(out / "pose_target");
  iiwa_status_seeds(out / "iiwa_status");
  panda_status_seeds(out / "panda_status");
  signed_seeds(out / "signed_command");
  std::printf(
      "make_lcm_seeds: wrote %s/{target_command,phase_command,robot_state,pose_target,iiwa_status,"
      "panda_status,signed_command}\n",
      out.string().c_str());
  return 0;
}
