// The local transport between the host and a simulated hub: an AF_UNIX SOCK_SEQPACKET socket, one datagram per
// HID report or CAN frame (host/daemon/README.md, "Local transport"). Both ends use these helpers: the links on
// the host, the fake hub of the tests and the firmware's sim board on the device side.
//
//   HID flavour (*.hid.sock): a datagram is one 64-byte report, report id in byte 0 (1 hub->host, 2 host->hub).
//   CAN flavour (*.can.sock): byte 0..1 identifier (LE, 11 bit), byte 2 flags (bit 0 = FD), byte 3 len, then len
//   data bytes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "legcal/link/link.hpp"
#include "legcal/proto/can.hpp"
#include "legcal/proto/can_datagram.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::link {

// The CAN datagram of the local transport is common/proto's (legcal/proto/can_datagram.hpp), shared with the sim
// board's port.
using proto::decode_can_datagram;
using proto::encode_can_datagram;
using proto::kCanDatagramFd;
using proto::kCanDatagramHeader;
using proto::kMaxCanDatagram;

/// Owns a file descriptor; closes it on destruction.
class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) noexcept : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd(Fd&& o) noexcept : fd_(o.release()) {}
  Fd& operator=(Fd&& o) noexcept;
  ~Fd() { reset(); }
  [[nodiscard]] int get() const noexcept { return fd_; }
  [[nodiscard]] bool valid() const noexcept { return fd_ >= 0; }
  int release() noexcept {
    const int f = fd_;
    fd_ = -1;
    return f;
  }
  void reset() noexcept;

 private:
  int fd_ = -1;
};

/// Connects to a listening seqpacket socket (kOpenFailed if absent or refused).
[[nodiscard]] Expected<Fd, LinkFailure> seqpacket_connect(const std::string& path);
/// Creates a listening socket at path (removing a stale socket file first); mode as for chmod.
[[nodiscard]] Expected<Fd, LinkFailure> seqpacket_listen(const std::string& path, unsigned mode);
/// Waits up to timeout_ms for a connection; an invalid Fd on timeout.
[[nodiscard]] Expected<Fd, LinkFailure> seqpacket_accept(const Fd& listener, int timeout_ms);
/// Sends one datagram; waits up to timeout_ms for room in the peer's queue.
[[nodiscard]] Expected<void, LinkFailure> datagram_send(const Fd& fd, Span<const std::uint8_t> data, int timeout_ms);
/// Receives one datagram into buf: its size, 0 on timeout, kDisconnected when the peer closed. A datagram longer
/// than buf is an error (kIo), never silently cut.
[[nodiscard]] Expected<std::size_t, LinkFailure> datagram_recv(const Fd& fd, Span<std::uint8_t> buf, int timeout_ms);

}  // namespace legcal::link
