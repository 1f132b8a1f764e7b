#include "legcal/link/local_socket.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>

#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

namespace legcal::link {
namespace {

std::string errno_text(const char* what, const std::string& path) {
  return std::string(what) + " '" + path + "': " + std::strerror(errno);
}

bool make_address(const std::string& path, sockaddr_un* addr) {
  std::memset(addr, 0, sizeof(*addr));
  addr->sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr->sun_path)) {
    return false;
  }
  std::memcpy(addr->sun_path, path.c_str(), path.size() + 1);
  return true;
}

// poll() for one event, restarting on EINTR with the time that is left.
int wait_for(int fd, short events, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r >= 0) {
      return r == 0 ? 0 : (p.revents != 0 ? 1 : 0);
    }
    if (errno != EINTR) {
      return -1;
    }
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    timeout_ms = timeout_ms < 0 ? -1 : static_cast<int>(left.count() > 0 ? left.count() : 0);
  }
}

}  // namespace

Fd& Fd::operator=(Fd&& o) noexcept {
  if (this != &o) {
    reset();
    fd_ = o.release();
  }
  return *this;
}

void Fd::reset() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

Expected<Fd, LinkFailure> seqpacket_connect(const std::string& path) {
  sockaddr_un addr{};
  if (!make_address(path, &addr)) {
    return fail(LinkError::kOpenFailed, "socket path too long: '" + path + "'");
  }
  Fd fd(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0));
  if (!fd.valid()) {
    return fail(LinkError::kOpenFailed, errno_text("socket for", path));
  }
  if (::connect(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(LinkError::kOpenFailed, errno_text("connect", path));
  }
  return fd;
}

Expected<Fd, LinkFailure> seqpacket_listen(const std::string& path, unsigned mode) {
  // Bound and listening under a temporary name first, then renamed into place: a watcher that sees the name
  // appear can connect at once (a socket that exists but does not listen yet refuses connections).
  const std::string tmp = path + ".tmp";
  sockaddr_un addr{};
  if (!make_address(tmp, &addr)) {
    return fail(LinkError::kOpenFailed, "socket path too long: '" + path + "'");
  }
  Fd fd(::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0));
  if (!fd.valid()) {
    return fail(LinkError::kOpenFailed, errno_text("socket for", path));
  }
  ::unlink(tmp.c_str());
  if (::bind(fd.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(LinkError::kOpenFailed, errno_text("bind", tmp));
  }
  if (::chmod(tmp.c_str(), static_cast<mode_t>(mode)) != 0 || ::listen(fd.get(), 4) != 0 ||
      ::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string e = errno_text("listen", path);
    ::unlink(tmp.c_str());
    return fail(LinkError::kOpenFailed, e);
  }
  return fd;
}

Expected<Fd, LinkFailure> seqpacket_accept(const Fd& listener, int timeout_ms) {
  const int r = wait_for(listener.get(), POLLIN, timeout_ms);
  if (r < 0) {
    return fail(LinkError::kIo, std::string("poll: ") + std::strerror(errno));
  }
  if (r == 0) {
    return Fd();
  }
  Fd fd(::accept4(listener.get(), nullptr, nullptr, SOCK_CLOEXEC));
  if (!fd.valid()) {
    return fail(LinkError::kIo, std::string("accept: ") + std::strerror(errno));
  }
  return fd;
}

Expected<void, LinkFailure> datagram_send(const Fd& fd, Span<const std::uint8_t> data, int timeout_ms) {
  if (!fd.valid()) {
    return fail(LinkError::kNotOpen, "socket not open");
  }
  for (;;) {
    const ssize_t n = ::send(fd.get(), data.data(), data.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(data.size())) {
      return {};
    }
    if (n >= 0) {
      return fail(LinkError::kIo, "short datagram send");
    }
    if (errno == EINTR) {
      continue;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      const int r = wait_for(fd.get(), POLLOUT, timeout_ms);
      if (r > 0) {
        continue;
      }
      return fail(LinkError::kIo, "peer's queue full");
    }
    if (errno == EPIPE || errno == ECONNRESET || errno == ENOTCONN) {
      return fail(LinkError::kDisconnected, std::string("send: ") + std::strerror(errno));
    }
    return fail(LinkError::kIo, std::string("send: ") + std::strerror(errno));
  }
}

Expected<std::size_t, LinkFailure> datagram_recv(const Fd& fd, Span<std::uint8_t> buf, int timeout_ms) {
  if (!fd.valid()) {
    return fail(LinkError::kNotOpen, "socket not open");
  }
  const int r = wait_for(fd.get(), POLLIN, timeout_ms);
  if (r < 0) {
    return fail(LinkError::kIo, std::string("poll: ") + std::strerror(errno));
  }
  if (r == 0) {
    return std::size_t{0};
  }
  for (;;) {
    msghdr msg{};
    iovec iov{buf.data(), buf.size()};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    const ssize_t n = ::recvmsg(fd.get(), &msg, MSG_DONTWAIT);
    if (n > 0) {
      if ((msg.msg_flags & MSG_TRUNC) != 0) {
        return fail(LinkError::kIo, "datagram longer than " + std::to_string(buf.size()) + " bytes");
      }
      return static_cast<std::size_t>(n);
    }
    if (n == 0) {
      return fail(LinkError::kDisconnected, "peer closed the connection");
    }
    if (errno == EINTR) {
      continue;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      return std::size_t{0};
    }
    if (errno == ECONNRESET || errno == ENOTCONN) {
      return fail(LinkError::kDisconnected, std::string("recv: ") + std::strerror(errno));
    }
    return fail(LinkError::kIo, std::string("recv: ") + std::strerror(errno));
  }
}

}  // namespace legcal::link
