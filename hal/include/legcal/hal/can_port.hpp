// One CAN controller (classic CAN or CAN FD; common/proto/can.hpp decides what goes in a frame). A port is an MCU's
// bxCAN/FDCAN, a Linux SocketCAN socket (the HIL guest's vcan0 or an emulated SJA1000), or a local socket in the sim.
#pragma once

#include "legcal/hal/error.hpp"
#include "legcal/proto/can.hpp"

namespace legcal::hal {

class CanPort : Interface {
 public:
  /// Queues a frame for transmission (copied before the call returns). Never blocks: kBusy when the TX mailbox or
  /// queue is full (the caller paces), kDisconnected when the controller is bus-off or the link is down.
  /// kInvalidArgument: an FD frame on a classic-only port, or a length that is not a valid DLC. Thread context.
  [[nodiscard]] virtual Result<void> send(const proto::CanFrame& frame) noexcept = 0;
  /// Takes the oldest received frame into *out; returns false when none is waiting. Never blocks. Thread context.
  [[nodiscard]] virtual Result<bool> receive(proto::CanFrame* out) noexcept = 0;
  /// Whether the port can carry FD frames (64 bytes of data).
  [[nodiscard]] virtual bool fd_capable() const noexcept = 0;

 protected:
  ~CanPort() = default;
};

}  // namespace legcal::hal
