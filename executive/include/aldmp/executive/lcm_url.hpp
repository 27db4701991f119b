#pragma once
// Which LCM URL a program opens, and why opening it failed: for the messages of aldmpd and
// `aldmp send/echo` (docs/daemon.md, "Transports").
#include <string>

namespace aldmp {

// LCM's own default, used when no URL is given and env LCM_DEFAULT_URL is unset.
inline constexpr const char* kLcmDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";

// `configured` if not empty, else what LCM opens for "": env LCM_DEFAULT_URL, else the default.
std::string effective_lcm_url(const std::string& configured);

// "cannot open LCM at '<url>': <the cause, as far as it can be told>". For tcpq it tries the
// address itself (LCM's TCP service must be listening there) and names the connect error; for
// udpm it names the multicast route LCM needs.
std::string lcm_open_failure(const std::string& configured);

}  // namespace aldmp
