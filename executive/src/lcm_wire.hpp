#pragma once
// Bounded decoding of the command messages of aldmpd (lcmtypes/lcmt_target_command.lcm,
// lcmt_phase_command.lcm) straight from the bytes: every count is checked against the
// configured bound and the bytes that are left before anything is read, nothing allocates, and
// nothing throws. (lcm-gen's decode resizes its vectors to whatever count arrives: a count of
// -1 throws out of the handler, 2^30 allocates gigabytes.)
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace aldmp::detail {

enum class WireError : std::uint8_t {
  kNone,
  kTruncated,      // fewer bytes than the fields need
  kFingerprint,    // not this type (or another version of it)
  kBadString,      // string length < 1, beyond the bound, or without its terminating NUL
  kBadCount,       // array count < 0 or above the bound
  kTrailingBytes,  // bytes after the last field
};

inline const char* to_string(WireError e) noexcept {
  switch (e) {
    case WireError::kNone: return "";
    case WireError::kTruncated: return "truncated";
    case WireError::kFingerprint: return "wrong fingerprint";
    case WireError::kBadString: return "bad string";
    case WireError::kBadCount: return "bad array count";
    case WireError::kTrailingBytes: return "trailing bytes";
  }
  return "unknown";
}

// Big-endian reads over [data, data + size), each checked against what is left.
class WireReader {
 public:
  WireReader(const void* data, std::size_t size) noexcept
      : data_(static_cast<const std::uint8_t*>(data)), size_(data == nullptr ? 0 : size) {}

  bool u64(std::uint64_t& out) noexcept {
    if (!have(8)) return fail(WireError::kTruncated);
    out = 0;
    for (int i = 0; i < 8; ++i) out = (out << 8) | data_[at_ + static_cast<std::size_t>(i)];
    at_ += 8;
    return true;
  }
  bool i64(std::int64_t& out) noexcept {
    std::uint64_t u = 0;
    if (!u64(u)) return false;
    std::memcpy(&out, &u, sizeof out);
    return true;
  }
  bool i32(std::int32_t& out) noexcept {
    if (!have(4)) return fail(WireError::kTruncated);
    std::uint32_t u = 0;
    for (int i = 0; i < 4; ++i) u = (u << 8) | data_[at_ + static_cast<std::size_t>(i)];
    at_ += 4;
    std::memcpy(&out, &u, sizeof out);
    return true;
  }
  bool i8(std::int8_t& out) noexcept {
    if (!have(1)) return fail(WireError::kTruncated);
    const std::uint8_t u = data_[at_++];
    std::memcpy(&out, &u, 1);
    return true;
  }
  bool f64(double& out) noexcept {
    std::uint64_t u = 0;
    if (!u64(u)) return false;
    std::memcpy(&out, &u, sizeof out);
    return true;
  }
  // An LCM string: int32 length including the NUL, the bytes, the NUL. At most `capacity`
  // bytes before the NUL; `out` gets them NUL-terminated, `length` their number.
  template <std::size_t N>
  bool string(std::array<char, N>& out, std::size_t& length) noexcept {
    std::int32_t n = 0;
    if (!i32(n)) return false;
    if (n < 1 || static_cast<std::size_t>(n) > N) return fail(WireError::kBadString);
    if (!have(static_cast<std::size_t>(n))) return fail(WireError::kTruncated);
    const std::size_t count = static_cast<std::size_t>(n) - 1;
    if (data_[at_ + count] != 0) return fail(WireError::kBadString);
    std::memcpy(out.data(), data_ + at_, count);
    out[count] = '\0';
    length = std::strlen(out.data());  // an embedded NUL ends the name
    at_ += static_cast<std::size_t>(n);
    return true;
  }
  // An int32 count in [0, bound] followed by that many doubles (which must all be there).
  template <std::size_t N>
  bool doubles(std::int32_t& count, std::array<double, N>& out, std::int32_t bound) noexcept {
    if (!i32(count)) return false;
    if (count < 0 || count > bound || static_cast<std::size_t>(count) > N) {
      return fail(WireError::kBadCount);
    }
    if (!have(8 * static_cast<std::size_t>(count))) return fail(WireError::kTruncated);
    for (std::int32_t k = 0; k < count; ++k) f64(out[static_cast<std::size_t>(k)]);
    return true;
  }
  // `n` bytes passed over (they must be there): the MAC of a signed command, checked before.
  bool skip(std::size_t n) noexcept {
    if (!have(n)) return fail(WireError::kTruncated);
    at_ += n;
    return true;
  }
  // The header every command type starts with: the fingerprint (`expected`, else kFingerprint),
  // utime, sender and sequence.
  bool command_header(std::int64_t expected, std::int64_t& utime, std::int64_t& sender,
                      std::int64_t& sequence) noexcept {
    std::int64_t hash = 0;
    return i64(hash) && (hash == expected || fail(WireError::kFingerprint)) && i64(utime) &&
           i64(sender) && i64(sequence);
  }
  // The authentication trailer of a command (auth.hpp): session, key id, MAC.
  bool auth_trailer(std::int64_t& session, std::int32_t& key_id) noexcept {
    return i64(session) && i32(key_id) && skip(32);
  }
  bool finish() noexcept { return at_ == size_ ? true : fail(WireError::kTrailingBytes); }
  bool fail(WireError e) noexcept {
    if (error_ == WireError::kNone) error_ = e;
    return false;
  }
  WireError error() const noexcept { return error_; }

 private:
  bool have(std::size_t n) const noexcept { return n <= size_ - at_; }
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t at_ = 0;
  WireError error_ = WireError::kNone;
};

}  // namespace aldmp::detail
