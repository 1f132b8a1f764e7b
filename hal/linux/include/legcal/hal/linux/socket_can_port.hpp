// A raw SocketCAN socket as the hub's CAN port (the Linux hub; in the HIL guest vcan0 or an emulated SJA1000).
#pragma once

#include <cstdint>
#include <memory>

#include "legcal/hal/can_port.hpp"

namespace legcal::hal::linux_port {

class SocketCanPort final : public CanPort {
 public:
  /// Opens a non-blocking raw socket bound to interface (e.g. "vcan0"). CAN FD frames are enabled when the
  /// interface's MTU is CANFD_MTU (72). kInvalidArgument: empty or too long a name; kDisconnected: no such
  /// interface; kIo: the kernel has no CAN (EAFNOSUPPORT, as on hosts without the can module) or another syscall
  /// failed (*errno_out says which when given).
  [[nodiscard]] static Expected<std::unique_ptr<SocketCanPort>, Error> open(const char* interface,
                                                                            int* errno_out = nullptr) noexcept;
  ~SocketCanPort();

  /// kBusy when the socket's send queue is full (ENOBUFS/EAGAIN): the caller paces, as on a real bus.
  [[nodiscard]] Result<void> send(const proto::CanFrame& frame) noexcept override;
  /// Skips frames this port cannot represent (remote frames, 29-bit ids, error frames).
  [[nodiscard]] Result<bool> receive(proto::CanFrame* out) noexcept override;
  [[nodiscard]] bool fd_capable() const noexcept override { return fd_capable_; }

  [[nodiscard]] int last_errno() const noexcept { return last_errno_; }
  /// Frames the kernel dropped because this socket's receive queue was full (SO_RXQ_OVFL; a reader that fell
  /// behind), as of the last frame received. Wraps at 2^32.
  [[nodiscard]] std::uint32_t dropped_frames() const noexcept { return dropped_frames_; }

 private:
  SocketCanPort(int fd, bool fd_capable) noexcept : fd_(fd), fd_capable_(fd_capable) {}

  int fd_;
  bool fd_capable_;
  int last_errno_ = 0;
  std::uint32_t dropped_frames_ = 0;
};

}  // namespace legcal::hal::linux_port
