#include "legcal/hal/sim/socket_ports.hpp"

#include <cerrno>
#include <cstring>

#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

namespace legcal::hal::sim {

SeqpacketServer::~SeqpacketServer() {
  unlisten();
}

void SeqpacketServer::unlisten() noexcept {
  // The socket file goes before the peer: a host that sees its connection end must not find the old file and
  // connect into a backlog that is about to be closed.
  if (listen_fd_ >= 0) {
    ::unlink(path_.c_str());
    ::close(listen_fd_);
    listen_fd_ = -1;
  }
  drop_peer();
}

Result<void> SeqpacketServer::listen(const std::string& path) noexcept {
  sockaddr_un addr{};
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return make_unexpected(Error::kInvalidArgument);
  }
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    return make_unexpected(Error::kIo);
  }
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  ::unlink(path.c_str());  // a socket file left by a killed hub would make bind fail
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(fd, 4) != 0) {
    ::close(fd);
    return make_unexpected(Error::kIo);
  }
  ::chmod(path.c_str(), 0660);
  listen_fd_ = fd;
  path_ = path;
  return {};
}

bool SeqpacketServer::poll_accept() noexcept {
  if (listen_fd_ < 0) {
    return false;
  }
  const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd >= 0) {
    drop_peer();
    peer_ = fd;
    ++connections_;
  }
  return connected();
}

void SeqpacketServer::drop_peer() noexcept {
  if (peer_ >= 0) {
    ::close(peer_);
    peer_ = -1;
  }
}

Result<void> SeqpacketServer::send(const std::uint8_t* data, std::size_t size) noexcept {
  if (peer_ < 0) {
    return make_unexpected(Error::kDisconnected);
  }
  const ssize_t n = ::send(peer_, data, size, MSG_NOSIGNAL | MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(size)) {
    return {};
  }
  if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
    return make_unexpected(Error::kBusy);
  }
  drop_peer();  // EPIPE, ECONNRESET: the host went away
  return make_unexpected(Error::kDisconnected);
}

Result<std::size_t> SeqpacketServer::receive(std::uint8_t* out, std::size_t capacity) noexcept {
  if (peer_ < 0) {
    return std::size_t{0};
  }
  const ssize_t n = ::recv(peer_, out, capacity, MSG_DONTWAIT | MSG_TRUNC);
  if (n < 0) {
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      return std::size_t{0};
    }
    drop_peer();
    return std::size_t{0};
  }
  if (n == 0) {
    drop_peer();  // orderly shutdown by the host
    return std::size_t{0};
  }
  if (static_cast<std::size_t>(n) > capacity) {
    return make_unexpected(Error::kInvalidArgument);  // truncated by MSG_TRUNC: dropped
  }
  return static_cast<std::size_t>(n);
}

Result<void> SocketHidEndpoint::send_report(Span<const std::uint8_t> report) noexcept {
  if (report.empty() || report.size() > 64) {
    return make_unexpected(Error::kInvalidArgument);
  }
  return server_.send(report.data(), report.size());
}

Result<std::size_t> SocketHidEndpoint::receive_report(Span<std::uint8_t> out) noexcept {
  return server_.receive(out.data(), out.size());
}

Result<void> SocketCanPort::send(const proto::CanFrame& frame) noexcept {
  const std::size_t max = frame.format == proto::CanFormat::kFd ? proto::kCanFdMax : proto::kCanClassicMax;
  if (frame.len > max || (frame.format == proto::CanFormat::kFd && !fd_)) {
    return make_unexpected(Error::kInvalidArgument);
  }
  std::uint8_t buf[kCanDatagramHeader + proto::kCanFdMax];
  const std::size_t n = encode_can_datagram(frame, buf);
  return server_.send(buf, n);
}

Result<bool> SocketCanPort::receive(proto::CanFrame* out) noexcept {
  std::uint8_t buf[kCanDatagramHeader + proto::kCanFdMax];
  for (;;) {
    const auto n = server_.receive(buf, sizeof(buf));
    if (!n) {
      continue;  // an oversized datagram is not a CAN frame: skip it
    }
    if (*n == 0) {
      return false;
    }
    if (decode_can_datagram(buf, *n, out)) {
      return true;
    }
  }
}

}  // namespace legcal::hal::sim
