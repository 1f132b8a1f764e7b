#include "legcal/daemon/client.hpp"

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

namespace legcal::daemon {

std::string default_runtime_dir() {
  const char* xdg = std::getenv("XDG_RUNTIME_DIR");
  return xdg != nullptr && *xdg != '\0' ? std::string(xdg) + "/legcal" : std::string("/run/legcal");
}

std::string default_socket_path() {
  const char* env = std::getenv("LEGCAL_SOCKET");
  if (env != nullptr && *env != '\0') {
    return env;
  }
  // A user's own legcald (in $XDG_RUNTIME_DIR) first; else the system service's, which a logged-in user in group
  // legcal reaches although their session has an XDG_RUNTIME_DIR.
  std::string own = default_runtime_dir() + "/legcald.sock";
  const std::string system = "/run/legcal/legcald.sock";
  struct stat st {};
  if (own != system && ::stat(own.c_str(), &st) != 0 && ::stat(system.c_str(), &st) == 0) {
    return system;
  }
  return own;
}

Client& Client::operator=(Client&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) {
      ::close(fd_);
    }
    fd_ = o.fd_;
    buf_ = std::move(o.buf_);
    o.fd_ = -1;
  }
  return *this;
}

Client::~Client() {
  if (fd_ >= 0) {
    ::close(fd_);
  }
}

Expected<Client, std::string> Client::connect(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr.sun_path)) {
    return make_unexpected("socket path too long: '" + path + "'");
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  Client c;
  c.fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (c.fd_ < 0) {
    return make_unexpected(std::string("socket: ") + std::strerror(errno));
  }
  if (::connect(c.fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return make_unexpected("cannot connect to legcald at '" + path + "': " + std::strerror(errno) +
                           " (is legcald running? --socket or LEGCAL_SOCKET select another socket)");
  }
  return c;
}

Expected<void, std::string> Client::send(const nlohmann::ordered_json& request) {
  const std::string line = request.dump() + "\n";
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::send(fd_, line.data() + done, line.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      return make_unexpected(std::string("send to legcald: ") + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  return {};
}

Expected<nlohmann::ordered_json, std::string> Client::read(int timeout_ms) {
  for (;;) {
    const auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      const std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      auto j = nlohmann::ordered_json::parse(line, nullptr, false);
      if (j.is_discarded() || !j.is_object()) {
        return make_unexpected("legcald sent a line that is not a JSON object: " + line.substr(0, 200));
      }
      return j;
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r < 0 && errno == EINTR) {
      continue;
    }
    if (r == 0) {
      return make_unexpected(std::string("no answer from legcald in time"));
    }
    char chunk[65536];
    const ssize_t n = r < 0 ? -1 : ::recv(fd_, chunk, sizeof(chunk), 0);
    if (n <= 0) {
      return make_unexpected(std::string("legcald closed the connection"));
    }
    buf_.append(chunk, static_cast<std::size_t>(n));
  }
}

}  // namespace legcal::daemon
