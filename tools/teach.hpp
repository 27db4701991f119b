#pragma once
// Teach and repeat (docs/cli.md, "Teach and repeat"): a robot driver's statuses, recorded in an
// LCM log (lcm-logger) or live (`aldmp record`), to a demonstration. One conversion of a status
// to a sample and one rest rule for both.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "aldmp/demonstration.hpp"

namespace aldmp::cli {

// The status types a demonstration is taken from, found by their fingerprint.
enum class StatusType : std::uint8_t { kIiwa, kPanda, kRobotState };
const char* type_name(StatusType type);  // "drake.lcmt_iiwa_status", ...
// The type of an LCM message by its first 8 bytes, or nullopt for any other.
std::optional<StatusType> status_type(const std::uint8_t* data, std::size_t size);

// The statuses of one channel as samples: time from the messages' utime (iiwa: the statuses
// stamped -1 before its clock synchronization are skipped), the measured positions (iiwa
// joint_position_measured, panda joint_position, lcmt_robot_state position), the joint names
// of lcmt_robot_state or joint1..N.
class StatusRecording {
 public:
  StatusRecording(StatusType type, std::string channel)
      : type_(type), channel_(std::move(channel)) {}

  // Decodes and adds one message. `where` names it in errors ("run.lcmlog: byte 1234"). Throws
  // aldmp::Error for a message that does not decode (the field and value), another number of
  // joints than the first, or time going back. A status stamped like the one before is dropped
  // (counted: repeated()); one not stamped yet is skipped (unstamped()).
  void add(const std::uint8_t* data, std::size_t size, const std::string& where);

  StatusType type() const { return type_; }
  const std::string& channel() const { return channel_; }
  int samples() const { return static_cast<int>(utimes_.size()); }
  int dofs() const { return dofs_; }
  long unstamped() const { return unstamped_; }
  long repeated() const { return repeated_; }
  // Seconds since the first sample.
  double time(int sample) const;
  double duration() const { return samples() > 0 ? time(samples() - 1) : 0.0; }
  const std::vector<std::string>& names() const { return names_; }
  // All samples, time from 0 (Demonstration::source = `source`).
  Demonstration demonstration(const std::string& source) const;

 private:
  StatusType type_;
  std::string channel_;
  int dofs_ = 0;
  std::vector<std::string> names_;
  std::vector<std::int64_t> utimes_;
  std::vector<double> positions_;  // row by row
  long unstamped_ = 0;
  long repeated_ = 0;
};

// The rest rule: the speed |dq/dt| (Euclidean, over a window of kSpeedWindow seconds) against
// its peak. The motion runs from the first movement (the first sample above kMovingFraction of
// the peak, back to where the speed falls to rest) to the final rest (the last sample above
// kMovingFraction, on to rest); kRestMargin seconds of rest are kept at both ends (the fit
// expects a start and a stop at rest, and keeps the dwell it sees). At rest: below
// kRestFraction of the peak, and below kNoiseFactor times the speed of the recording's
// kNoiseQuantile (its noise at rest, if a tenth of it rests), within kRestFraction and
// kMaxRestFraction of the peak.
inline constexpr double kSpeedWindow = 0.02;      // s
inline constexpr double kMovingFraction = 0.05;   // of the peak speed
inline constexpr double kRestFraction = 1e-4;     // of the peak speed
inline constexpr double kMaxRestFraction = 0.01;  // of the peak speed
inline constexpr double kNoiseQuantile = 0.1;
inline constexpr double kNoiseFactor = 4.0;
inline constexpr double kRestMargin = 0.1;     // s
inline constexpr double kMinPeakSpeed = 1e-3;  // units/s: below it nothing moved

struct MotionCut {
  int first_moving = 0;  // samples: the motion's first and last
  int last_moving = 0;
  int begin = 0;  // the samples kept, [begin, end]
  int end = 0;
  double peak_speed = 0.0;
};
// The cut of `demo`, or nullopt if its peak speed is below kMinPeakSpeed.
std::optional<MotionCut> find_motion(const Demonstration& demo);
// Live recording: true once the motion has started and the speed has stayed below
// kMovingFraction of the peak so far for `rest_hold` seconds.
bool came_to_rest(const Demonstration& demo, double rest_hold);

// Samples [begin, end] of `demo`, time from 0.
Demonstration cut(const Demonstration& demo, int begin, int end);

// An LCM log file to a demonstration: the statuses on `channel` (empty: the only channel of a
// known type, else an error listing the channels with their types and counts), cut to the
// motion by the rest rule or to [from, to] seconds from the first status. `summary` gets
// "log F, channel C (type): N statuses, T s; motion A-B s, kept C-D s".
struct LogInput {
  std::string channel;
  std::optional<double> from, to;
  std::vector<std::string> columns;  // --columns: the joints to take, by name
};
Demonstration read_status_log(const std::string& path, const LogInput& input, std::string& summary);

// aldmp record (record_command.cpp); argv[0] is "record".
int aldmp_record_main(int argc, char** argv);
// aldmp compare (compare_command.cpp); argv[0] is "compare".
int aldmp_compare_main(int argc, char** argv);

// "0.52" (two decimals, seconds in summaries)
std::string seconds_text(double seconds);

}  // namespace aldmp::cli
