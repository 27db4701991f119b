#include "aldmp/executive/auth.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <sodium.h>

#include "aldmp/error.hpp"

namespace aldmp {
namespace {

static_assert(crypto_auth_hmacsha256_BYTES == kAuthMacBytes, "HMAC-SHA-256 is 32 bytes");
static_assert(crypto_auth_hmacsha256_KEYBYTES == kAuthKeyBytes, "its key is 32 bytes");

void initialize_sodium() {
  if (sodium_init() < 0) throw Error("libsodium failed to initialize (sodium_init)");
}

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string mode_text(mode_t mode) {
  char text[8];
  std::snprintf(text, sizeof text, "%04o", static_cast<unsigned>(mode & 07777));
  return text;
}

// One "<id> <hex>" line into `key`; the error says what is wrong without quoting the line.
void parse_key_line(const std::string& line, const std::string& where, AuthKey& key) {
  std::istringstream words(line);
  std::string id_text, hex, extra;
  words >> id_text >> hex >> extra;
  if (hex.empty() || !extra.empty()) {
    throw Error(where + ": expected '<key id> <64 hex digits>' (aldmp keygen writes this format)");
  }
  char* end = nullptr;
  errno = 0;
  const long long id = std::strtoll(id_text.c_str(), &end, 10);
  if (end != id_text.c_str() + id_text.size() || errno == ERANGE || id < 1 || id > INT32_MAX) {
    throw Error(where + ": the key id must be an integer in [1, 2147483647]");
  }
  if (hex.size() != 2 * kAuthKeyBytes) {
    throw Error(where + ": the key must be " + std::to_string(2 * kAuthKeyBytes) +
                " hex digits, it has " + std::to_string(hex.size()) + " characters");
  }
  for (std::size_t i = 0; i < kAuthKeyBytes; ++i) {
    const int high = hex_value(hex[2 * i]), low = hex_value(hex[2 * i + 1]);
    if (high < 0 || low < 0) throw Error(where + ": the key has a character that is not hex");
    key.bytes[i] = static_cast<std::uint8_t>(high * 16 + low);
  }
  key.id = static_cast<std::int32_t>(id);
  sodium_memzero(hex.data(), hex.size());
}

void put_big_endian(std::uint8_t* out, std::uint64_t value, int bytes) noexcept {
  for (int i = 0; i < bytes; ++i) {
    out[i] = static_cast<std::uint8_t>(value >> (8 * (bytes - 1 - i)));
  }
}

std::uint64_t get_big_endian(const std::uint8_t* in, int bytes) noexcept {
  std::uint64_t value = 0;
  for (int i = 0; i < bytes; ++i) value = (value << 8) | in[i];
  return value;
}

}  // namespace

std::vector<AuthKey> parse_auth_keys(const std::string& text, const std::string& source) {
  std::vector<AuthKey> keys;
  std::istringstream lines(text);
  std::string line;
  int number = 0;
  while (std::getline(lines, line)) {
    ++number;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string where = source + ":" + std::to_string(number);
    if (keys.size() == kMaxAuthKeys) {
      throw Error(where + ": more than " + std::to_string(kMaxAuthKeys) + " keys");
    }
    AuthKey key;
    parse_key_line(line, where, key);
    for (const AuthKey& other : keys) {
      if (other.id == key.id) throw Error(where + ": key id " + std::to_string(key.id) + " twice");
    }
    keys.push_back(key);
    sodium_memzero(line.data(), line.size());
  }
  if (keys.empty()) throw Error(source + ": no key in the file (aldmp keygen -o FILE makes one)");
  return keys;
}

std::vector<AuthKey> load_auth_keys(const std::string& path) {
  initialize_sodium();
  struct stat info {};
  if (stat(path.c_str(), &info) != 0) {
    throw Error(path + ": cannot read the key file: " + std::strerror(errno));
  }
  if (!S_ISREG(info.st_mode)) throw Error(path + ": the key file is not a regular file");
  if ((info.st_mode & 077) != 0) {
    throw Error(path + ": the key file is readable or writable by group or others (mode " +
                mode_text(info.st_mode) + "); chmod 600 " + path);
  }
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the key file");
  std::stringstream text;
  text << in.rdbuf();
  std::string content = text.str();
  std::vector<AuthKey> keys;
  try {
    keys = parse_auth_keys(content, path);
  } catch (...) {
    sodium_memzero(content.data(), content.size());
    throw;
  }
  sodium_memzero(content.data(), content.size());
  return keys;
}

AuthKey generate_auth_key(std::int32_t id) {
  if (id < 1) throw Error("a key id must be >= 1, got " + std::to_string(id));
  initialize_sodium();
  AuthKey key;
  key.id = id;
  crypto_auth_hmacsha256_keygen(key.bytes.data());
  return key;
}

std::string format_auth_key(const AuthKey& key) {
  std::string line =
      "# aldmp command key (HMAC-SHA-256, docs/daemon.md \"Authenticated commands\"): keep it\n"
      "# secret, mode 0600. Lines: <key id> <64 hex digits>; a sender signs with the first.\n";
  line += std::to_string(key.id) + " ";
  static const char* const kDigits = "0123456789abcdef";
  for (const std::uint8_t byte : key.bytes) {
    line += kDigits[byte >> 4];
    line += kDigits[byte & 15];
  }
  return line + "\n";
}

void write_auth_key_file(const std::string& path, const AuthKey& key, bool overwrite) {
  struct stat info {};
  if (!overwrite && lstat(path.c_str(), &info) == 0) {
    throw Error(path + ": exists; refusing to overwrite a key (--force replaces it)");
  }
  std::string temporary = path + ".XXXXXX";
  const int fd = mkstemp(temporary.data());  // mode 0600
  if (fd < 0) throw Error(path + ": cannot create a file beside it: " + std::strerror(errno));
  std::string text = format_auth_key(key);
  const bool written = fchmod(fd, 0600) == 0 &&
                       write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size()) &&
                       fsync(fd) == 0;
  const int saved = errno;
  sodium_memzero(text.data(), text.size());
  close(fd);
  if (!written) {
    unlink(temporary.c_str());
    throw Error(path + ": cannot write the key: " + std::strerror(saved));
  }
  // link() fails if the name exists: no key is ever replaced without --force, even in a race.
  const bool placed = overwrite ? rename(temporary.c_str(), path.c_str()) == 0
                                : link(temporary.c_str(), path.c_str()) == 0;
  const int placed_errno = errno;
  if (!overwrite || !placed) unlink(temporary.c_str());
  if (!placed) {
    throw Error(path + ": cannot create the key file: " + std::strerror(placed_errno) +
                (placed_errno == EEXIST ? " (--force replaces it)" : ""));
  }
}

std::int64_t random_session_id() {
  initialize_sodium();
  std::uint64_t bits = 0;
  while (bits == 0) {
    randombytes_buf(&bits, sizeof bits);
    bits >>= 1;
  }
  return static_cast<std::int64_t>(bits);
}

bool sign_command(std::uint8_t* data, std::size_t size, std::int64_t session,
                  const AuthKey& key) noexcept {
  if (data == nullptr || size < 8 + kAuthTrailerBytes) return false;
  std::uint8_t* trailer = data + size - kAuthTrailerBytes;
  put_big_endian(trailer, static_cast<std::uint64_t>(session), 8);
  put_big_endian(trailer + 8, static_cast<std::uint32_t>(key.id), 4);
  const std::size_t covered = size - kAuthMacBytes;
  crypto_auth_hmacsha256(data + covered, data, covered, key.bytes.data());
  return true;
}

const char* to_string(AuthCheck check) noexcept {
  switch (check) {
    case AuthCheck::kUnsigned: return "no MAC";
    case AuthCheck::kVerified: return "verified";
    case AuthCheck::kUnknownKey: return "unknown key id";
    case AuthCheck::kBadMac: return "bad MAC";
    case AuthCheck::kTooShort: return "too short for a MAC";
  }
  return "unknown";
}

CommandVerifier::CommandVerifier(const std::vector<AuthKey>& keys) {
  if (keys.size() > kMaxAuthKeys) {
    throw Error("at most " + std::to_string(kMaxAuthKeys) + " keys, got " +
                std::to_string(keys.size()));
  }
  initialize_sodium();
  for (const AuthKey& key : keys) {
    if (key.id < 1) throw Error("a key id must be >= 1");
    keys_[count_++] = key;
  }
}

AuthCheck CommandVerifier::check(const void* data, std::size_t size,
                                 AuthTrailer& trailer) const noexcept {
  trailer = {};
  if (data == nullptr || size < 8 + kAuthTrailerBytes) return AuthCheck::kTooShort;
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  const std::uint8_t* end = bytes + size - kAuthTrailerBytes;
  trailer.session = static_cast<std::int64_t>(get_big_endian(end, 8));
  trailer.key_id =
      static_cast<std::int32_t>(static_cast<std::uint32_t>(get_big_endian(end + 8, 4)));
  if (trailer.key_id == 0) return AuthCheck::kUnsigned;
  for (std::size_t i = 0; i < count_; ++i) {
    if (keys_[i].id != trailer.key_id) continue;
    const std::size_t covered = size - kAuthMacBytes;
    return crypto_auth_hmacsha256_verify(bytes + covered, bytes, covered, keys_[i].bytes.data()) ==
                   0
               ? AuthCheck::kVerified
               : AuthCheck::kBadMac;
  }
  return AuthCheck::kUnknownKey;
}

ReplayWindow::ReplayWindow() { entries_.reserve(kCapacity); }

std::int64_t ReplayWindow::last(std::int64_t sender) const noexcept {
  for (const Entry& e : entries_) {
    if (e.sender == sender) return e.sequence;
  }
  return 0;
}

ReplayWindow::Verdict ReplayWindow::admit(std::int64_t sender, std::int64_t sequence) noexcept {
  for (Entry& e : entries_) {
    if (e.sender != sender) continue;
    if (sequence <= e.sequence) return Verdict::kReplayed;
    e.sequence = sequence;
    return Verdict::kFresh;
  }
  if (sequence <= 0) return Verdict::kReplayed;
  if (entries_.size() >= kCapacity) return Verdict::kFull;
  entries_.push_back({sender, sequence});  // within the reserved capacity: no allocation
  return Verdict::kFresh;
}

}  // namespace aldmp
