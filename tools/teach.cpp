#include "teach.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "aldmp/error.hpp"
#include "aldmp/executive/drake_driver.hpp"
#include "aldmp/lcm_log.hpp"
#include "aldmp/lcmt_robot_state.hpp"
#include "drake/lcmt_iiwa_status.hpp"
#include "drake/lcmt_panda_status.hpp"

namespace aldmp::cli {
namespace {

// A bound on one recording's samples: an hour at 1 kHz (a log beyond it is refused before the
// memory is taken, naming the offset).
constexpr std::size_t kMaxSamples = 3600 * 1000;

// One status as a sample: utime, joints, positions (and the names of lcmt_robot_state).
struct Sample {
  std::int64_t utime = 0;
  bool stamped = true;
  std::int32_t joints = 0;
  const double* position = nullptr;
};

[[noreturn]] void refuse(const std::string& where, StatusType type,
                         const drake_driver::Refusal& why) {
  throw Error(where + ": " + type_name(type) + ": " + drake_driver::to_string(why));
}

std::int64_t fingerprint(const std::uint8_t* data, std::size_t size) {
  if (size < 8) return 0;
  std::uint64_t value = 0;
  for (int i = 0; i < 8; ++i) value = (value << 8) | data[i];
  return static_cast<std::int64_t>(value);
}

}  // namespace

const char* type_name(StatusType type) {
  switch (type) {
    case StatusType::kIiwa: return "drake.lcmt_iiwa_status";
    case StatusType::kPanda: return "drake.lcmt_panda_status";
    case StatusType::kRobotState: return "aldmp.lcmt_robot_state";
  }
  return "?";
}

std::optional<StatusType> status_type(const std::uint8_t* data, std::size_t size) {
  const std::int64_t hash = fingerprint(data, size);
  if (size < 8) return std::nullopt;
  if (hash == ::drake::lcmt_iiwa_status::getHash()) return StatusType::kIiwa;
  if (hash == ::drake::lcmt_panda_status::getHash()) return StatusType::kPanda;
  if (hash == ::aldmp::lcmt_robot_state::getHash()) return StatusType::kRobotState;
  return std::nullopt;
}

void StatusRecording::add(const std::uint8_t* data, std::size_t size, const std::string& where) {
  drake_driver::Refusal why;
  Sample sample;
  // Decoded into buffers of this thread (2 to 9 KB each; a batch fits logs in parallel).
  thread_local drake_driver::IiwaStatus iiwa;
  thread_local drake_driver::PandaStatus panda;
  thread_local drake_driver::RobotStateMessage state;
  switch (type_) {
    case StatusType::kIiwa:
      if (!drake_driver::decode(data, size, iiwa, why)) refuse(where, type_, why);
      sample = {iiwa.utime, iiwa.stamped(), iiwa.num_joints, iiwa.joint_position_measured.data()};
      break;
    case StatusType::kPanda:
      if (!drake_driver::decode(data, size, panda, why)) refuse(where, type_, why);
      sample = {panda.utime, panda.stamped(), panda.num_joints, panda.joint_position.data()};
      break;
    case StatusType::kRobotState:
      if (!drake_driver::decode(data, size, state, why)) refuse(where, type_, why);
      sample = {state.utime, state.utime > 0, state.num_dofs, state.position.data()};
      break;
  }
  if (!sample.stamped) {
    // The iiwa's clock synchronization; lcmt_robot_state with utime <= 0 has no time either.
    ++unstamped_;
    return;
  }
  if (dofs_ == 0) {
    dofs_ = sample.joints;
    names_.clear();
    for (int j = 0; j < dofs_; ++j) {
      const bool named = type_ == StatusType::kRobotState && state.num_joint_names == dofs_;
      names_.push_back(named ? std::string(state.joint_names[static_cast<std::size_t>(j)].data())
                             : "joint" + std::to_string(j + 1));
    }
  } else if (sample.joints != dofs_) {
    throw Error(where + ": " + type_name(type_) + ": " + std::to_string(sample.joints) +
                " joints, the statuses before had " + std::to_string(dofs_));
  }
  if (!utimes_.empty()) {
    if (sample.utime == utimes_.back()) {
      ++repeated_;
      return;
    }
    if (sample.utime < utimes_.back()) {
      throw Error(where + ": " + type_name(type_) + ": utime " + std::to_string(sample.utime) +
                  " is before the status before it (" + std::to_string(utimes_.back()) +
                  "): time going back");
    }
  }
  if (utimes_.size() >= kMaxSamples) {
    throw Error(where + ": more than " + std::to_string(kMaxSamples) +
                " statuses (an hour at 1 kHz): too long for one demonstration");
  }
  utimes_.push_back(sample.utime);
  positions_.insert(positions_.end(), sample.position, sample.position + dofs_);
}

double StatusRecording::time(int sample) const {
  return 1e-6 * static_cast<double>(utimes_[static_cast<std::size_t>(sample)] - utimes_.front());
}

Demonstration StatusRecording::demonstration(const std::string& source) const {
  Demonstration demo;
  demo.source = source;
  demo.names = names_;
  const int rows = samples();
  demo.time.resize(rows);
  demo.positions.resize(rows, dofs_);
  for (int k = 0; k < rows; ++k) {
    demo.time[k] = time(k);
    for (int j = 0; j < dofs_; ++j)
      demo.positions(k, j) = positions_[static_cast<std::size_t>(k) * dofs_ + j];
  }
  return demo;
}

namespace {

// The first sample of the window that ends at sample k: the latest at least kSpeedWindow
// before it, or the one before it.
int window_start(const Demonstration& demo, int k) {
  int from = std::max(0, k - 1);
  while (from > 0 && demo.time[k] - demo.time[from] < kSpeedWindow) --from;
  return from;
}

// The speed at each sample over the window before it (0 at the first).
Eigen::VectorXd window_speeds(const Demonstration& demo) {
  const int samples = demo.samples();
  Eigen::VectorXd speed = Eigen::VectorXd::Zero(samples);
  int from = 0;
  for (int k = 1; k < samples; ++k) {
    while (from + 1 < k && demo.time[k] - demo.time[from + 1] >= kSpeedWindow) ++from;
    const double span = demo.time[k] - demo.time[from];
    speed[k] = span > 0.0 ? (demo.positions.row(k) - demo.positions.row(from)).norm() / span : 0.0;
  }
  return speed;
}

// Below it the arm is at rest: kRestFraction of the peak, or above the noise of the measured
// positions (kNoiseFactor times the speed of the samples' kNoiseQuantile, the arm at rest when
// that much of the recording rests), whichever is higher; at most kMaxRestFraction of the peak
// (a recording that hardly rests).
double rest_speed(const Eigen::VectorXd& speed, double peak) {
  std::vector<double> sorted(speed.data() + 1, speed.data() + speed.size());
  const auto at = sorted.begin() +
                  static_cast<std::ptrdiff_t>(kNoiseQuantile * static_cast<double>(sorted.size()));
  std::nth_element(sorted.begin(), at, sorted.end());
  return std::clamp(kNoiseFactor * *at, kRestFraction * peak, kMaxRestFraction * peak);
}

}  // namespace

std::optional<MotionCut> find_motion(const Demonstration& demo) {
  const int samples = demo.samples();
  if (samples < 2) return std::nullopt;
  const Eigen::VectorXd speed = window_speeds(demo);
  MotionCut cut;
  cut.peak_speed = speed.maxCoeff();
  if (!(cut.peak_speed >= kMinPeakSpeed)) return std::nullopt;
  const double moving = kMovingFraction * cut.peak_speed;
  const double rest = rest_speed(speed, cut.peak_speed);
  int first = 0;
  while (speed[first] < moving) ++first;
  int last = samples - 1;
  while (speed[last] < moving) --last;
  // Out to where the speed falls below `rest`. The speed at k is over the window before k: it
  // rises at the first sample that moved (the one before it is the last at rest) and falls a
  // window after the last that moved (the window's start).
  while (first > 0 && speed[first - 1] >= rest) --first;
  first = std::max(0, first - 1);
  while (last + 1 < samples && speed[last + 1] >= rest) ++last;
  last = std::max(first, window_start(demo, last));
  cut.first_moving = first;
  cut.last_moving = last;
  cut.begin = first;
  while (cut.begin > 0 && demo.time[first] - demo.time[cut.begin - 1] <= kRestMargin) --cut.begin;
  cut.end = last;
  while (cut.end + 1 < samples && demo.time[cut.end + 1] - demo.time[last] <= kRestMargin)
    ++cut.end;
  return cut;
}

bool came_to_rest(const Demonstration& demo, double rest_hold) {
  const int samples = demo.samples();
  if (samples < 2 || demo.time[samples - 1] - demo.time[0] < rest_hold) return false;
  const Eigen::VectorXd speed = window_speeds(demo);
  const double peak = speed.maxCoeff();
  if (!(peak >= kMinPeakSpeed)) return false;
  int last = samples - 1;
  while (speed[last] < kMovingFraction * peak) --last;
  return demo.time[samples - 1] - demo.time[last] >= rest_hold;
}

Demonstration cut(const Demonstration& demo, int begin, int end) {
  Demonstration out;
  out.source = demo.source;
  out.names = demo.names;
  const int rows = end - begin + 1;
  out.time = demo.time.segment(begin, rows).array() - demo.time[begin];
  out.positions = demo.positions.middleRows(begin, rows);
  return out;
}

namespace {

struct ChannelCount {
  long messages = 0;
  std::optional<StatusType> type;  // of the first message
  std::int64_t fingerprint = 0;
};

std::string channel_list(const std::map<std::string, ChannelCount>& channels) {
  std::string text;
  for (const auto& [name, count] : channels) {
    char hash[40];
    std::snprintf(hash, sizeof hash, "fingerprint 0x%016llx",
                  static_cast<unsigned long long>(count.fingerprint));
    text += (text.empty() ? "" : ", ") + name + " (" +
            (count.type ? std::string(type_name(*count.type)) : std::string(hash)) + ", " +
            std::to_string(count.messages) + (count.messages == 1 ? " message)" : " messages)");
  }
  return text.empty() ? "no events" : text;
}

// The channel to take: `wanted`, or the only one of a known type.
std::string pick_channel(const std::string& path, const std::string& wanted,
                         const std::map<std::string, ChannelCount>& channels) {
  if (!wanted.empty()) {
    const auto found = channels.find(wanted);
    if (found == channels.end()) {
      throw Error(path + ": no channel '" + wanted + "' in the log; it has " +
                  channel_list(channels));
    }
    if (!found->second.type) {
      throw Error(path + ": channel '" + wanted + "' is of no known type (" +
                  channel_list({*found}) +
                  "); known: drake.lcmt_iiwa_status, drake.lcmt_panda_status, "
                  "aldmp.lcmt_robot_state");
    }
    return wanted;
  }
  std::vector<std::string> known;
  for (const auto& [name, count] : channels) {
    if (count.type) known.push_back(name);
  }
  if (known.size() != 1) {
    throw Error(path + ": " + (known.empty() ? "no channel" : "several channels") +
                " of a known status type: give --channel; the log has " + channel_list(channels));
  }
  return known.front();
}

std::map<std::string, ChannelCount> count_channels(const std::string& path) {
  std::map<std::string, ChannelCount> channels;
  LcmLogReader log(path);
  LcmLogEvent event;
  while (log.next(event)) {
    ChannelCount& count = channels[event.channel];
    if (count.messages++ == 0) {
      count.type = status_type(event.data.data(), event.data.size());
      count.fingerprint = fingerprint(event.data.data(), event.data.size());
    }
  }
  return channels;
}

StatusRecording read_channel(const std::string& path, const std::string& channel, StatusType type) {
  StatusRecording recording(type, channel);
  LcmLogReader log(path);
  LcmLogEvent event;
  while (log.next(event)) {
    if (event.channel != channel) continue;
    const std::string where = path + ": byte " + std::to_string(event.offset);
    const auto found = status_type(event.data.data(), event.data.size());
    if (found != type) {
      throw Error(where + ": channel " + channel + ": a message that is not " + type_name(type) +
                  " (another fingerprint)");
    }
    recording.add(event.data.data(), event.data.size(), where);
  }
  return recording;
}

Demonstration pick_columns(const Demonstration& demo, const std::vector<std::string>& columns) {
  if (columns.empty()) return demo;
  Demonstration out;
  out.source = demo.source;
  out.time = demo.time;
  out.positions.resize(demo.samples(), static_cast<Eigen::Index>(columns.size()));
  for (std::size_t c = 0; c < columns.size(); ++c) {
    const auto at = std::find(demo.names.begin(), demo.names.end(), columns[c]);
    if (at == demo.names.end()) {
      std::string names;
      for (const auto& name : demo.names) names += (names.empty() ? "" : ",") + name;
      throw Error(demo.source + ": --columns: no joint '" + columns[c] + "' (the joints: " + names +
                  ")");
    }
    out.positions.col(static_cast<Eigen::Index>(c)) =
        demo.positions.col(static_cast<Eigen::Index>(at - demo.names.begin()));
    out.names.push_back(columns[c]);
  }
  return out;
}

// [from, to] seconds as samples of `demo` (the first at or after from, the last at or before to).
MotionCut given_cut(const Demonstration& demo, const LogInput& input) {
  const double duration = demo.time[demo.samples() - 1];
  const double from = input.from.value_or(0.0);
  const double to = input.to.value_or(duration);
  if (!(from >= 0.0 && from < to && to <= duration)) {
    throw Error(demo.source + ": --from " + seconds_text(from) + " --to " + seconds_text(to) +
                ": not a span within the statuses' 0-" + seconds_text(duration) + " s");
  }
  MotionCut cut;
  while (cut.begin + 1 < demo.samples() && demo.time[cut.begin] < from) ++cut.begin;
  cut.end = demo.samples() - 1;
  while (cut.end > 0 && demo.time[cut.end] > to) --cut.end;
  cut.first_moving = cut.begin;
  cut.last_moving = cut.end;
  return cut;
}

}  // namespace

Demonstration read_status_log(const std::string& path, const LogInput& input,
                              std::string& summary) {
  const std::map<std::string, ChannelCount> channels = count_channels(path);
  const std::string channel = pick_channel(path, input.channel, channels);
  const StatusType type = *channels.at(channel).type;
  const StatusRecording recording = read_channel(path, channel, type);
  summary = "log " + path + ", channel " + channel + " (" + type_name(type) +
            "): " + std::to_string(recording.samples()) + " statuses";
  if (recording.unstamped() > 0)
    summary += " (and " + std::to_string(recording.unstamped()) + " not stamped yet, skipped)";
  if (recording.repeated() > 0)
    summary += " (" + std::to_string(recording.repeated()) + " repeated stamps dropped)";
  if (recording.samples() < 3) {
    throw Error(path + ": channel " + channel + ": " + std::to_string(recording.samples()) +
                " stamped statuses; at least 3 are needed");
  }
  const Demonstration all = pick_columns(recording.demonstration(path), input.columns);
  summary += ", " + seconds_text(recording.duration()) + " s; ";
  MotionCut motion;
  if (input.from || input.to) {
    motion = given_cut(all, input);
    summary += "--from/--to: " + seconds_text(all.time[motion.begin]) + "-" +
               seconds_text(all.time[motion.end]) + " s kept";
  } else {
    const auto found = find_motion(all);
    if (!found) {
      char speeds[96];
      std::snprintf(speeds, sizeof speeds, "the peak speed is %.3g per s, below %g",
                    window_speeds(all).maxCoeff(), kMinPeakSpeed);
      throw Error(path + ": channel " + channel + ": no motion (" + speeds +
                  "); --from and --to take a span anyway");
    }
    motion = *found;
    summary += "motion " + seconds_text(all.time[motion.first_moving]) + "-" +
               seconds_text(all.time[motion.last_moving]) + " s, kept " +
               seconds_text(all.time[motion.begin]) + "-" + seconds_text(all.time[motion.end]) +
               " s";
  }
  if (motion.end - motion.begin + 1 < 3) {
    throw Error(path + ": the span kept has " + std::to_string(motion.end - motion.begin + 1) +
                " statuses; at least 3 are needed");
  }
  return cut(all, motion.begin, motion.end);
}

std::string seconds_text(double seconds) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f", seconds);
  return text;
}

}  // namespace aldmp::cli
