// Register access to one sensor chip, independent of the wire (SPI, I2C, or an emulator behind it). Drivers are
// written against this; firmware/drivers/spi_imu_bus.hpp adapts an SpiBus + chip select to it.
#pragma once

#include <cstdint>

#include "legcal/hal/error.hpp"
#include "legcal/util/span.hpp"

namespace legcal::hal {

class ImuBus : Interface {
 public:
  /// Reads out.size() consecutive registers starting at reg into the caller's buffer (burst read; the chip's
  /// auto-increment decides what "consecutive" means). Thread context; blocking. kNak: the chip did not answer.
  [[nodiscard]] virtual Result<void> read_registers(std::uint8_t reg, Span<std::uint8_t> out) noexcept = 0;
  /// Writes one register. Thread context; blocking.
  [[nodiscard]] virtual Result<void> write_register(std::uint8_t reg, std::uint8_t value) noexcept = 0;

 protected:
  ~ImuBus() = default;
};

}  // namespace legcal::hal
