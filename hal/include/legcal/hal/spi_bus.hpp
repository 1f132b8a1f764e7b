// A full-duplex SPI master with chip selects. One transfer is one chip-select assertion.
#pragma once

#include <cstdint>

#include "legcal/hal/error.hpp"
#include "legcal/util/span.hpp"

namespace legcal::hal {

class SpiBus : Interface {
 public:
  /// Asserts chip select cs, clocks tx out while clocking rx in (same length: rx.size() == tx.size()), releases
  /// cs. Both buffers belong to the caller and are only used during the call. Thread context; blocking.
  /// kInvalidArgument: sizes differ or cs does not exist; kTimeout: the controller did not finish.
  [[nodiscard]] virtual Result<void> transfer(std::uint8_t cs, Span<const std::uint8_t> tx,
                                              Span<std::uint8_t> rx) noexcept = 0;

 protected:
  ~SpiBus() = default;
};

}  // namespace legcal::hal
