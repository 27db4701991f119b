#include "aldmp/lcm_log.hpp"

#include <fstream>
#include <sstream>

#include "aldmp/error.hpp"

namespace aldmp {
namespace {

std::uint64_t big_endian(const unsigned char* bytes, int count) {
  std::uint64_t value = 0;
  for (int i = 0; i < count; ++i) value = (value << 8) | bytes[i];
  return value;
}

}  // namespace

bool is_lcm_log(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char sync[4] = {};
  if (!in.read(reinterpret_cast<char*>(sync), sizeof sync)) return false;
  return big_endian(sync, 4) == kLcmLogSyncWord;
}

LcmLogReader::LcmLogReader(const std::string& path)
    : path_(path), in_(std::make_unique<std::ifstream>(path, std::ios::binary)) {
  if (!*in_) throw Error(path + ": cannot open the log file");
  in_->seekg(0, std::ios::end);
  const std::streamoff end = in_->tellg();
  if (end < 0) throw Error(path + ": cannot read the log file's size");
  size_ = static_cast<std::uint64_t>(end);
  in_->seekg(0, std::ios::beg);
}

LcmLogReader::LcmLogReader(const std::string& name, const std::string& bytes)
    : path_(name), in_(std::make_unique<std::istringstream>(bytes)), size_(bytes.size()) {}

void LcmLogReader::fail(std::uint64_t offset, const std::string& what) const {
  throw Error(path_ + ": byte " + std::to_string(offset) + ": " + what);
}

bool LcmLogReader::next(LcmLogEvent& event) {
  if (at_ == size_) return false;
  const std::uint64_t start = at_;
  const std::uint64_t left = size_ - at_;
  if (left < kLcmLogHeaderBytes) {
    fail(start, "an event header cut short (" + std::to_string(left) + " of " +
                    std::to_string(kLcmLogHeaderBytes) + " bytes): the log is truncated");
  }
  unsigned char header[kLcmLogHeaderBytes];
  if (!in_->read(reinterpret_cast<char*>(header), sizeof header)) fail(start, "read error");
  const std::uint64_t sync = big_endian(header, 4);
  if (sync != kLcmLogSyncWord) {
    std::ostringstream text;
    text << "sync word 0x" << std::hex << sync << ", not 0xeda1da01: not an LCM log event "
         << "(a corrupt log)";
    fail(start, text.str());
  }
  const auto as_int32 = [](std::uint64_t raw) {
    return static_cast<std::int64_t>(static_cast<std::int32_t>(static_cast<std::uint32_t>(raw)));
  };
  const std::int64_t channel_length = as_int32(big_endian(header + 20, 4));
  const std::int64_t data_length = as_int32(big_endian(header + 24, 4));
  if (channel_length < 1 || channel_length > kMaxLcmLogChannel) {
    fail(start, "channel length " + std::to_string(channel_length) + " is outside [1, " +
                    std::to_string(kMaxLcmLogChannel) + "] (a corrupt log)");
  }
  if (data_length < 0 || data_length > kMaxLcmLogData) {
    fail(start, "data length " + std::to_string(data_length) + " is outside [0, " +
                    std::to_string(kMaxLcmLogData) + "] (a corrupt log)");
  }
  const auto body = static_cast<std::uint64_t>(channel_length + data_length);
  if (body > left - kLcmLogHeaderBytes) {
    fail(start, "an event of " + std::to_string(kLcmLogHeaderBytes + body) + " bytes, " +
                    std::to_string(left) + " left in the file: the log is truncated");
  }
  event.offset = start;
  event.number = static_cast<std::int64_t>(big_endian(header + 4, 8));
  event.timestamp = static_cast<std::int64_t>(big_endian(header + 12, 8));
  event.channel.resize(static_cast<std::size_t>(channel_length));
  event.data.resize(static_cast<std::size_t>(data_length));
  if (!in_->read(event.channel.data(), channel_length) ||
      !in_->read(reinterpret_cast<char*>(event.data.data()), data_length)) {
    fail(start, "read error");
  }
  at_ += kLcmLogHeaderBytes + body;
  return true;
}

}  // namespace aldmp
