#pragma once
// Authenticated commands (docs/daemon.md, "Authenticated commands"): keys, their files, and the
// MAC of a command message. A signed command ends in a trailer (lcmtypes/lcmt_*_command.lcm,
// lcmt_pose_target.lcm): session (int64), key_id (int32), mac (32 bytes), where mac is
// HMAC-SHA-256 (libsodium's crypto_auth_hmacsha256) with key key_id over every byte before it,
// the fingerprint included. key_id 0 means unsigned. The verifier reads the trailer from the end
// of the bytes, so it needs nothing decoded first; it runs on the LCM thread, never on the tick.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace aldmp {

inline constexpr std::size_t kAuthKeyBytes = 32;
inline constexpr std::size_t kAuthMacBytes = 32;
// session (8) + key_id (4) + mac (32), the last bytes of every command message.
inline constexpr std::size_t kAuthTrailerBytes = 8 + 4 + kAuthMacBytes;
// Keys one file may hold (rotation: the old and the new, and a few more).
inline constexpr std::size_t kMaxAuthKeys = 16;

struct AuthKey {
  std::int32_t id = 0;  // >= 1
  std::array<std::uint8_t, kAuthKeyBytes> bytes{};
};

// A key file: lines "<key id> <64 hex digits>", '#' comments and blank lines allowed, at most
// kMaxAuthKeys keys with distinct ids >= 1. A sender signs with the first. Throws aldmp::Error
// naming the file (and line) and what is wrong: missing, not a regular file, readable or
// writable by group or others, malformed. The message never contains key material.
std::vector<AuthKey> load_auth_keys(const std::string& path);
// Parses the text of a key file (`source` names it in errors).
std::vector<AuthKey> parse_auth_keys(const std::string& text, const std::string& source);
// A new random key (the OS CSPRNG through libsodium).
AuthKey generate_auth_key(std::int32_t id);
// The line of a key file for `key`, with its header comment.
std::string format_auth_key(const AuthKey& key);
// Writes `key` to `path` with mode 0600, atomically (a temporary file beside it, then a link or
// rename): an existing file stays untouched unless `overwrite`. Throws aldmp::Error.
void write_auth_key_file(const std::string& path, const AuthKey& key, bool overwrite);

// 63 random bits from the OS CSPRNG, never 0: a daemon run's session id.
std::int64_t random_session_id();

// Stamps the trailer of an encoded command message: session and key id at their place, then the
// MAC over the bytes before it. `size` must hold at least the trailer (else false, unchanged).
bool sign_command(std::uint8_t* data, std::size_t size, std::int64_t session,
                  const AuthKey& key) noexcept;

// What the trailer of a command message says, verified against the loaded keys.
enum class AuthCheck : std::uint8_t {
  kUnsigned,    // key_id 0
  kVerified,    // the MAC verifies under key key_id
  kUnknownKey,  // key_id names no loaded key
  kBadMac,      // the MAC does not verify
  kTooShort,    // fewer bytes than a fingerprint and the trailer
};
const char* to_string(AuthCheck check) noexcept;

struct AuthTrailer {
  std::int64_t session = 0;
  std::int32_t key_id = 0;
};

// The loaded keys; verification in constant time (crypto_auth_hmacsha256_verify), no
// allocation, no exception.
class CommandVerifier {
 public:
  CommandVerifier() = default;
  explicit CommandVerifier(const std::vector<AuthKey>& keys);
  bool enabled() const noexcept { return count_ > 0; }
  std::size_t key_count() const noexcept { return count_; }
  AuthCheck check(const void* data, std::size_t size, AuthTrailer& trailer) const noexcept;

 private:
  std::array<AuthKey, kMaxAuthKeys> keys_{};
  std::size_t count_ = 0;
};

// The highest authenticated sequence of each sender in this session, in storage reserved up
// front: a signed command is fresh only above it (a replay never is). Nothing is evicted: a
// table full of senders refuses new ones until the daemon restarts (and the session changes).
class ReplayWindow {
 public:
  static constexpr std::size_t kCapacity = 4096;
  ReplayWindow();
  enum class Verdict : std::uint8_t { kFresh, kReplayed, kFull };
  // kFresh: `sequence` is above the sender's last, which it now is.
  Verdict admit(std::int64_t sender, std::int64_t sequence) noexcept;
  std::int64_t last(std::int64_t sender) const noexcept;  // 0 if none
  std::size_t size() const noexcept { return entries_.size(); }

 private:
  struct Entry {
    std::int64_t sender = 0;
    std::int64_t sequence = 0;
  };
  std::vector<Entry> entries_;
};

}  // namespace aldmp
