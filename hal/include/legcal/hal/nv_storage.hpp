// Non-volatile storage with NOR-flash semantics: erase sets a whole sector to 0xFF, programming only clears bits, in
// units of program_unit() bytes at aligned addresses. A power loss during erase or program leaves that sector or
// unit in an unknown state (the sim port can cut power at any step to prove the store above survives it).
#pragma once

#include <cstddef>
#include <cstdint>

#include "legcal/hal/error.hpp"
#include "legcal/util/span.hpp"

namespace legcal::hal {

class NvStorage : Interface {
 public:
  [[nodiscard]] virtual std::size_t size_bytes() const noexcept = 0;
  [[nodiscard]] virtual std::size_t sector_size() const noexcept = 0;   ///< erase granularity
  [[nodiscard]] virtual std::size_t program_unit() const noexcept = 0;  ///< program granularity and alignment
  /// Copies size bytes at address into the caller's buffer. kInvalidArgument: out of range. Thread context.
  [[nodiscard]] virtual Result<void> read(std::size_t address, Span<std::uint8_t> out) noexcept = 0;
  /// Erases the sector that starts at address (sector-aligned). Blocking (milliseconds on real flash). Thread
  /// context.
  [[nodiscard]] virtual Result<void> erase_sector(std::size_t address) noexcept = 0;
  /// Programs data at address (both aligned to program_unit()). The caller owns data; it is used during the call
  /// only. Blocking. Thread context.
  [[nodiscard]] virtual Result<void> program(std::size_t address, Span<const std::uint8_t> data) noexcept = 0;

 protected:
  ~NvStorage() = default;
};

}  // namespace legcal::hal
