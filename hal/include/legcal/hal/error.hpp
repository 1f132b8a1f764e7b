// One error enum for every HAL interface (errors as values, like libcyphal's media errors). A driver maps these to
// its own errors; nothing here is fatal by itself.
#pragma once

#include <cstdint>

#include "legcal/util/expected.hpp"

namespace legcal::hal {

enum class Error : std::uint8_t {
  kNak,              ///< the device did not acknowledge (bus error, chip absent or held in reset)
  kTimeout,          ///< the transfer did not complete in time
  kBusy,             ///< the resource is in use or its queue is full; try again later
  kInvalidArgument,  ///< out-of-range address, length or chip select
  kIo,               ///< a lower layer failed (e.g. a Linux syscall); see the port's own log for errno
  kDisconnected,     ///< the link is down (USB not configured, CAN bus-off, peer gone)
  kVerifyFailed,     ///< storage read back different bytes than were programmed
};

[[nodiscard]] constexpr const char* to_string(Error e) noexcept {
  switch (e) {
    case Error::kNak: return "nak";
    case Error::kTimeout: return "timeout";
    case Error::kBusy: return "busy";
    case Error::kInvalidArgument: return "invalid_argument";
    case Error::kIo: return "io";
    case Error::kDisconnected: return "disconnected";
    case Error::kVerifyFailed: return "verify_failed";
  }
  return "unknown";
}

template <typename T>
using Result = Expected<T, Error>;

/// Base of every HAL interface: an interface object stands for one piece of hardware, so it is never copied.
class Interface {
 public:
  Interface(const Interface&) = delete;
  Interface& operator=(const Interface&) = delete;
  Interface(Interface&&) = delete;
  Interface& operator=(Interface&&) = delete;

 protected:
  Interface() noexcept = default;
  ~Interface() = default;
};

}  // namespace legcal::hal
