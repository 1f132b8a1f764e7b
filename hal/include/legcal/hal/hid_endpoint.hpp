// The hub's USB-HID interface (vendor page 0xFF00, 64-byte input and output reports; common/proto/hid.hpp). A port
// is a TinyUSB-style device stack on the MCU, /dev/hidgN of a Linux USB gadget, or a local socket in the sim.
#pragma once

#include <cstddef>
#include <cstdint>

#include "legcal/hal/error.hpp"
#include "legcal/util/span.hpp"

namespace legcal::hal {

class HidEndpoint : Interface {
 public:
  /// Queues one input report (report id in byte 0, at most 64 bytes). The bytes are copied before the call
  /// returns. Never blocks: kBusy when the IN queue is full (the caller counts the drop), kDisconnected when no
  /// host has configured the device. Thread context.
  [[nodiscard]] virtual Result<void> send_report(Span<const std::uint8_t> report) noexcept = 0;
  /// Takes the oldest received output report into the caller's buffer (report id in byte 0) and returns its
  /// length, or 0 when none is waiting. Never blocks. kInvalidArgument: out is smaller than the report (which is
  /// then dropped). Thread context.
  [[nodiscard]] virtual Result<std::size_t> receive_report(Span<std::uint8_t> out) noexcept = 0;
  /// True while a host has the device configured (USB enumerated, socket peer connected).
  [[nodiscard]] virtual bool connected() const noexcept = 0;

 protected:
  ~HidEndpoint() = default;
};

}  // namespace legcal::hal
