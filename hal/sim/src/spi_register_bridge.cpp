#include "legcal/hal/sim/spi_register_bridge.hpp"

#include <cstddef>

namespace legcal::hal::sim {

hal::Result<void> SpiRegisterBridge::transfer(std::uint8_t cs, Span<const std::uint8_t> tx,
                                              Span<std::uint8_t> rx) noexcept {
  if (cs != cs_ || tx.size() != rx.size() || tx.empty()) {
    return make_unexpected(hal::Error::kInvalidArgument);
  }
  ++transfers_;
  const auto address = static_cast<std::uint8_t>(tx[0] & 0x7FU);
  rx[0] = 0;
  if ((tx[0] & 0x80U) != 0) {
    if (tx.size() == 1) {
      return {};
    }
    return device_.read_registers(address, rx.subspan(1, rx.size() - 1));
  }
  for (std::size_t i = 1; i < tx.size(); ++i) {
    if (auto r = device_.write_register(static_cast<std::uint8_t>(address + i - 1), tx[i]); !r) {
      return r;
    }
    rx[i] = 0;
  }
  return {};
}

}  // namespace legcal::hal::sim
