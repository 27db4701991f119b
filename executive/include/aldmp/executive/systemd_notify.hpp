#pragma once
// The systemd notification protocol (sd_notify(3)) without libsystemd: READY=1 once the tick
// runs, WATCHDOG=1 while it advances, STOPPING=1 on the way out. Without $NOTIFY_SOCKET (not
// started by systemd with Type=notify) every call does nothing.
#include <cstdint>
#include <string>

namespace aldmp {

class SystemdNotifier {
 public:
  SystemdNotifier();  // reads $NOTIFY_SOCKET, $WATCHDOG_USEC and $WATCHDOG_PID
  ~SystemdNotifier();
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  bool enabled() const noexcept { return socket_ >= 0; }
  // The watchdog interval systemd asked for [us], 0 if none.
  std::int64_t watchdog_usec() const noexcept { return watchdog_usec_; }
  // Sends `state` ("READY=1", "WATCHDOG=1", "STATUS=...", ...); false if it could not.
  bool notify(const std::string& state) noexcept;

 private:
  int socket_ = -1;
  std::string address_;
  std::int64_t watchdog_usec_ = 0;
};

}  // namespace aldmp
