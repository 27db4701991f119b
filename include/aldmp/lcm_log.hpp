#pragma once
// Reading LCM log files (what lcm-logger writes) without LCM: a bounded reader of the event
// format. Every length in the file is untrusted: the channel length and the data length are
// checked against their bounds and against the bytes left in the file before anything is
// allocated, and a truncated or corrupt file is an aldmp::Error naming the file, the byte offset
// of the event and what is wrong there (never a crash, never an allocation the file chose).
//
// The format (lcm/eventlog.c): each event is, big-endian,
//   uint32 sync word 0xEDA1DA01, int64 event number, int64 timestamp [us],
//   int32 channel length, int32 data length, the channel's bytes, the data bytes.
#include <cstddef>
#include <cstdint>
#include <istream>
#include <memory>
#include <string>
#include <vector>

namespace aldmp {

inline constexpr std::uint32_t kLcmLogSyncWord = 0xEDA1DA01u;
// Bounds on one event: LCM's own channel names are at most 63 bytes (LCM_MAX_CHANNEL_NAME_LENGTH);
// a message is at most kMaxLcmLogData bytes (a robot status is a few hundred).
inline constexpr std::int32_t kMaxLcmLogChannel = 255;
inline constexpr std::int32_t kMaxLcmLogData = 16 * 1024 * 1024;
inline constexpr std::size_t kLcmLogHeaderBytes = 4 + 8 + 8 + 4 + 4;

// True if the file starts with the sync word of an LCM log event (false if it cannot be read).
bool is_lcm_log(const std::string& path);

struct LcmLogEvent {
  std::uint64_t offset = 0;  // byte offset of the event's sync word in the file
  std::int64_t number = 0;
  std::int64_t timestamp = 0;  // when the logger received it [us since the epoch]
  std::string channel;
  std::vector<std::uint8_t> data;
};

class LcmLogReader {
 public:
  // Throws aldmp::Error if the file cannot be opened.
  explicit LcmLogReader(const std::string& path);
  // The log in `bytes`, named `name` in messages (tests, the fuzz target).
  LcmLogReader(const std::string& name, const std::string& bytes);

  // The next event into `event` (its buffers reused); false at the clean end of the file.
  // Throws aldmp::Error "<path>: byte <offset>: <what>" for a bad sync word, a channel or data
  // length out of bounds or beyond the end of the file, or an event cut short.
  bool next(LcmLogEvent& event);

  const std::string& path() const { return path_; }
  std::uint64_t size() const { return size_; }

 private:
  [[noreturn]] void fail(std::uint64_t offset, const std::string& what) const;

  std::string path_;
  std::unique_ptr<std::istream> in_;
  std::uint64_t size_ = 0;
  std::uint64_t at_ = 0;
};

}  // namespace aldmp
