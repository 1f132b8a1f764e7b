// SocketCAN raw sockets with CAN FD. Tested against the kernel only in the QEMU guest (tests/hil): the build
// machine's kernel has no vcan. The frame handling above it (CanLink) is the one the local transport tests run.
#include "legcal/link/socketcan.hpp"

#include <array>
#include <cerrno>
#include <cstring>

#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include "legcal/link/links.hpp"
#include "legcal/link/local_socket.hpp"

namespace legcal::link {

Expected<Fd, LinkFailure> open_can_socket(const std::string& ifname, bool fd_frames, std::uint8_t node_id) {
  Fd s(::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW));
  if (!s.valid()) {
    return fail(errno == EAFNOSUPPORT ? LinkError::kUnavailable : LinkError::kOpenFailed,
                std::string("CAN socket: ") + std::strerror(errno));
  }
  if (fd_frames) {
    const int on = 1;
    if (::setsockopt(s.get(), SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) != 0) {
      return fail(LinkError::kUnavailable, std::string("CAN_RAW_FD_FRAMES: ") + std::strerror(errno));
    }
  }
  // Kernel-side filter: standard data frames hub -> host (direction bit 1 set, reserved bit 0 clear), of one
  // node (bits 7..2) or of every node; so a busy bus does not wake this socket for other traffic.
  can_filter filter{};
  filter.can_id = (static_cast<canid_t>(node_id) << 2U) | 0x2U;
  filter.can_mask = CAN_EFF_FLAG | CAN_RTR_FLAG | (node_id != 0 ? 0xFFU : 0x3U);
  if (::setsockopt(s.get(), SOL_CAN_RAW, CAN_RAW_FILTER, &filter, sizeof(filter)) != 0) {
    return fail(LinkError::kOpenFailed, std::string("CAN_RAW_FILTER: ") + std::strerror(errno));
  }
  // The kernel's count of frames dropped because this socket's receive queue was full (a reader that fell behind),
  // handed to recvmsg as a control message: without it such losses only show as link sequence gaps.
  const int ovfl = 1;
  (void)::setsockopt(s.get(), SOL_SOCKET, SO_RXQ_OVFL, &ovfl, sizeof(ovfl));
  const unsigned index = ::if_nametoindex(ifname.c_str());
  if (index == 0) {
    return fail(LinkError::kOpenFailed, "no CAN interface '" + ifname + "'");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(s.get(), reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    return fail(LinkError::kOpenFailed, "bind " + ifname + ": " + std::strerror(errno));
  }
  return s;
}

Expected<void, LinkFailure> can_socket_write(const Fd& s, const proto::CanFrame& f) {
  canfd_frame cf{};
  cf.can_id = f.id;
  cf.len = f.len;
  std::memcpy(cf.data, f.data.data(), f.len);
  std::size_t size = CAN_MTU;
  if (f.format == proto::CanFormat::kFd) {
    cf.flags = CANFD_BRS;
    size = CANFD_MTU;
  }
  for (int attempt = 0; attempt < 50; ++attempt) {
    const ssize_t n = ::write(s.get(), &cf, size);
    if (n == static_cast<ssize_t>(size)) {
      return {};
    }
    if (n < 0 && errno == ENOBUFS) {
      // The interface's tx queue is full: wait for room like a driver would, briefly.
      pollfd p{s.get(), POLLOUT, 0};
      (void)::poll(&p, 1, 2);
      continue;
    }
    if (n < 0 && (errno == ENETDOWN || errno == ENODEV || errno == ENXIO)) {
      return fail(LinkError::kDisconnected, std::string("CAN write: ") + std::strerror(errno));
    }
    return fail(LinkError::kIo, std::string("CAN write: ") + (n < 0 ? std::strerror(errno) : "short"));
  }
  return fail(LinkError::kIo, "CAN tx queue full");
}

Expected<bool, LinkFailure> can_socket_read(const Fd& s, proto::CanFrame* f, int timeout_ms,
                                            std::uint32_t* kernel_dropped) {
  for (;;) {
    pollfd p{s.get(), POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r < 0 && errno == EINTR) {
      continue;
    }
    if (r < 0) {
      return fail(LinkError::kIo, std::string("poll: ") + std::strerror(errno));
    }
    if (r == 0) {
      return false;
    }
    canfd_frame cf{};
    iovec iov{&cf, sizeof(cf)};
    alignas(cmsghdr) std::array<char, CMSG_SPACE(sizeof(std::uint32_t))> control{};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.data();
    msg.msg_controllen = control.size();
    const ssize_t n = ::recvmsg(s.get(), &msg, 0);
    if (n >= 0 && kernel_dropped != nullptr) {
      for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
          std::memcpy(kernel_dropped, CMSG_DATA(c), sizeof(*kernel_dropped));
        }
      }
    }
    if (n < 0 && (errno == ENETDOWN || errno == ENODEV || errno == ENXIO)) {
      return fail(LinkError::kDisconnected, std::string("CAN read: ") + std::strerror(errno));
    }
    if (n < 0) {
      return fail(LinkError::kIo, std::string("CAN read: ") + std::strerror(errno));
    }
    if ((cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0 ||
        (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU))) {
      timeout_ms = 0;
      continue;
    }
    f->id = static_cast<std::uint16_t>(cf.can_id & CAN_SFF_MASK);
    f->format = n == static_cast<ssize_t>(CANFD_MTU) ? proto::CanFormat::kFd : proto::CanFormat::kClassic;
    f->len = cf.len <= proto::kCanFdMax ? cf.len : static_cast<std::uint8_t>(proto::kCanFdMax);
    f->data = {};
    std::memcpy(f->data.data(), cf.data, f->len);
    return true;
  }
}

namespace {

class SocketCanTransport final : public FrameTransport {
 public:
  SocketCanTransport(std::string ifname, std::uint8_t node, bool fd)
      : ifname_(std::move(ifname)), node_(node), fd_(fd) {}
  Expected<void, LinkFailure> open() override {
    auto s = open_can_socket(ifname_, fd_, node_);
    if (!s) {
      return make_unexpected(s.error());
    }
    sock_ = std::move(*s);
    return {};
  }
  void close() noexcept override { sock_.reset(); }
  bool is_open() const noexcept override { return sock_.valid(); }
  Expected<void, LinkFailure> write(const proto::CanFrame& f) override { return can_socket_write(sock_, f); }
  Expected<bool, LinkFailure> read(proto::CanFrame* f, int timeout_ms) override {
    return can_socket_read(sock_, f, timeout_ms, &kernel_dropped_);
  }
  std::uint64_t kernel_drops() const noexcept override { return kernel_dropped_; }
  std::string describe() const override { return "socketcan:" + ifname_; }

 private:
  std::string ifname_;
  std::uint8_t node_;
  bool fd_;
  Fd sock_;
  std::uint32_t kernel_dropped_ = 0;
};

}  // namespace

std::unique_ptr<Link> make_socketcan_link(const std::string& ifname, std::uint8_t node_id, bool fd) {
  CanLinkOptions o;
  o.node_id = node_id;
  o.tx_format = fd ? proto::CanFormat::kFd : proto::CanFormat::kClassic;
  return std::make_unique<CanLink>(std::make_unique<SocketCanTransport>(ifname, node_id, fd), o);
}

}  // namespace legcal::link
