// A hal::Clock whose time moves only when told to: delay_us() advances it (so a driver's datasheet waits take no
// wall time and can be asserted), and tests move it with advance_us() / set_us().
#pragma once

#include <cstdint>

#include "legcal/hal/clock.hpp"

namespace legcal::hal::sim {

class VirtualClock final : public hal::Clock {
 public:
  explicit VirtualClock(std::uint64_t start_us = 0) noexcept : now_us_(start_us) {}

  [[nodiscard]] std::uint64_t now_us() const noexcept override { return now_us_; }
  void delay_us(std::uint32_t us) noexcept override {
    now_us_ += us;
    delayed_us_ += us;
  }
  void advance_us(std::uint64_t us) noexcept { now_us_ += us; }
  /// Jumps to t_us; the Clock contract forbids going backwards, so an earlier t_us is refused (returns false).
  [[nodiscard]] bool set_us(std::uint64_t t_us) noexcept {
    if (t_us < now_us_) {
      return false;
    }
    now_us_ = t_us;
    return true;
  }
  /// Total time spent in delay_us() (not in advance_us() / set_us()): what the code under test waited.
  [[nodiscard]] std::uint64_t delayed_us() const noexcept { return delayed_us_; }

 private:
  std::uint64_t now_us_;
  std::uint64_t delayed_us_ = 0;
};

}  // namespace legcal::hal::sim
