#include "aldmp/executive/lcm_url.hpp"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace aldmp {
namespace {

// The connect error for host:port ("" when something accepted the connection).
std::string connect_error(const std::string& host, const std::string& port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  if (const int failed = getaddrinfo(host.c_str(), port.c_str(), &hints, &found); failed != 0) {
    return std::string("cannot resolve '") + host + "': " + gai_strerror(failed);
  }
  std::string error = "no address";
  for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
    const int fd = socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) continue;
    int code = connect(fd, a->ai_addr, a->ai_addrlen) == 0 ? 0 : errno;
    if (code == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      socklen_t size = sizeof code;
      code = poll(&p, 1, 2000) == 1 && getsockopt(fd, SOL_SOCKET, SO_ERROR, &code, &size) == 0
                 ? code
                 : ETIMEDOUT;
    }
    close(fd);
    if (code == 0) {
      error.clear();
      break;
    }
    error = std::strerror(code);
  }
  freeaddrinfo(found);
  return error;
}

}  // namespace

std::string effective_lcm_url(const std::string& configured) {
  if (!configured.empty()) return configured;
  const char* environment = std::getenv("LCM_DEFAULT_URL");
  return environment != nullptr && *environment != '\0' ? environment : kLcmDefaultUrl;
}

std::string lcm_open_failure(const std::string& configured) {
  const std::string url = effective_lcm_url(configured);
  std::string message = "cannot open LCM at '" + url + "'";
  if (configured.empty()) message += " (LCM's default)";
  const std::string provider = url.substr(0, url.find("://"));
  if (provider == "tcpq") {
    // tcpq://host[:port][?options]; LCM's default port is 7700.
    std::string address = url.substr(url.find("://") + 3);
    address = address.substr(0, address.find_first_of("?/"));
    const std::size_t colon = address.rfind(':');
    const std::string host = colon == std::string::npos ? address : address.substr(0, colon);
    const std::string port = colon == std::string::npos ? "7700" : address.substr(colon + 1);
    const std::string error = connect_error(host.empty() ? "127.0.0.1" : host, port);
    message += error.empty() ? ": the TCP service accepts connections, but LCM refused it"
                             : ": connecting to " + host + ":" + port + ": " + error;
    message +=
        " (tcpq needs LCM's TCP service listening there: java -cp <lcm.jar> "
        "lcm.lcm.TCPService " +
        port + "; docs/daemon.md, \"Transports\")";
  } else if (provider == "udpm") {
    message +=
        ": udpm needs a multicast route (e.g. ip route add 224.0.0.0/4 dev lo; "
        "docs/daemon.md, \"Transports\")";
  }
  return message;
}

}  // namespace aldmp
