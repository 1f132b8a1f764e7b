// Monotonic time and busy waits. The firmware's only notion of time: the sim port's virtual clock advances on
// delay_us(), so datasheet delays can be asserted in tests.
#pragma once

#include <cstdint>

#include "legcal/hal/error.hpp"

namespace legcal::hal {

class Clock : Interface {
 public:
  /// Microseconds since an arbitrary epoch (power-up on the hub); never goes backwards. Any context.
  [[nodiscard]] virtual std::uint64_t now_us() const noexcept = 0;
  /// Waits at least us microseconds. Thread context only (never from an interrupt handler).
  virtual void delay_us(std::uint32_t us) noexcept = 0;

 protected:
  ~Clock() = default;
};

}  // namespace legcal::hal
