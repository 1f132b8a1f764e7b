// NOR flash in RAM, and power-cut injection over any NvStorage, so the NV record store can be proven to survive a
// power loss at every step of a write.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "legcal/hal/nv_storage.hpp"

namespace legcal::hal::sim {

struct FlashGeometry {
  std::size_t size_bytes = 4096;
  std::size_t sector_size = 1024;
  std::size_t program_unit = 8;
};

/// NOR semantics enforced: erase sets a sector to 0xFF; program may only clear bits (a 1 over a 0 is
/// kInvalidArgument, nothing written); addresses and lengths aligned. Starts erased.
class RamNor final : public NvStorage {
 public:
  /// The geometry must be consistent (sector and size multiples of a power-of-two program unit); traps otherwise,
  /// since a test with an impossible flash proves nothing.
  explicit RamNor(FlashGeometry geometry);

  [[nodiscard]] std::size_t size_bytes() const noexcept override { return bytes_.size(); }
  [[nodiscard]] std::size_t sector_size() const noexcept override { return geometry_.sector_size; }
  [[nodiscard]] std::size_t program_unit() const noexcept override { return geometry_.program_unit; }
  [[nodiscard]] Result<void> read(std::size_t address, Span<std::uint8_t> out) noexcept override;
  [[nodiscard]] Result<void> erase_sector(std::size_t address) noexcept override;
  [[nodiscard]] Result<void> program(std::size_t address, Span<const std::uint8_t> data) noexcept override;

  /// Test access that bypasses NOR rules (bit flips, snapshots).
  [[nodiscard]] std::vector<std::uint8_t>& bytes() noexcept { return bytes_; }
  /// A worn cell: programming never clears its bits any more (the store's read-back must catch it).
  void wear_out(std::size_t address) { worn_.push_back(address); }
  [[nodiscard]] std::uint32_t erase_count(std::size_t sector_index) const { return erase_counts_.at(sector_index); }

 private:
  FlashGeometry geometry_;
  std::vector<std::uint8_t> bytes_;
  std::vector<std::size_t> worn_;
  std::vector<std::uint32_t> erase_counts_;
};

/// How the step that loses power ends.
enum class Tear : std::uint8_t {
  kRandomBits,  ///< an erase leaves a random part erased and the rest old, partly set or random bits; a program
                ///< unit gets a random mix of old and new bits
  kNone,        ///< the step completes, then power is gone
};

/// Wraps a storage and counts steps: one per erase, one per program unit. After cut_after_steps(n), the n-th step
/// from then is the last: it is torn as asked, its call returns kIo, and so does every call until power_on().
class PowerCutStorage final : public NvStorage {
 public:
  explicit PowerCutStorage(NvStorage& inner, std::uint64_t seed = 1) noexcept : inner_(&inner), rng_(seed) {}

  [[nodiscard]] std::size_t size_bytes() const noexcept override { return inner_->size_bytes(); }
  [[nodiscard]] std::size_t sector_size() const noexcept override { return inner_->sector_size(); }
  [[nodiscard]] std::size_t program_unit() const noexcept override { return inner_->program_unit(); }
  [[nodiscard]] Result<void> read(std::size_t address, Span<std::uint8_t> out) noexcept override;
  [[nodiscard]] Result<void> erase_sector(std::size_t address) noexcept override;
  [[nodiscard]] Result<void> program(std::size_t address, Span<const std::uint8_t> data) noexcept override;

  /// n >= 1. Replaces any pending cut.
  void cut_after_steps(std::uint64_t n, Tear tear = Tear::kRandomBits) noexcept;
  /// Restores power and cancels a pending cut.
  void power_on() noexcept;
  void reseed(std::uint64_t seed) noexcept { rng_ = seed; }
  [[nodiscard]] bool powered() const noexcept { return powered_; }
  /// Steps taken since construction, the torn one included.
  [[nodiscard]] std::uint64_t steps() const noexcept { return steps_; }
  [[nodiscard]] NvStorage& inner() noexcept { return *inner_; }

 private:
  /// True when this step is the one that loses power.
  [[nodiscard]] bool step_is_last() noexcept;
  [[nodiscard]] std::uint64_t next_random() noexcept;
  [[nodiscard]] Result<void> torn_erase(std::size_t address) noexcept;

  NvStorage* inner_;
  std::uint64_t rng_;
  std::uint64_t steps_ = 0;
  std::uint64_t steps_left_ = 0;  ///< 0: no cut pending
  Tear tear_ = Tear::kRandomBits;
  bool powered_ = true;
};

/// The flash the firmware tests use: RamNor behind a PowerCutStorage.
class FlashEmulator final : public NvStorage {
 public:
  explicit FlashEmulator(FlashGeometry geometry = {}, std::uint64_t seed = 1) : ram_(geometry), cut_(ram_, seed) {}

  [[nodiscard]] std::size_t size_bytes() const noexcept override { return cut_.size_bytes(); }
  [[nodiscard]] std::size_t sector_size() const noexcept override { return cut_.sector_size(); }
  [[nodiscard]] std::size_t program_unit() const noexcept override { return cut_.program_unit(); }
  [[nodiscard]] Result<void> read(std::size_t address, Span<std::uint8_t> out) noexcept override {
    return cut_.read(address, out);
  }
  [[nodiscard]] Result<void> erase_sector(std::size_t address) noexcept override { return cut_.erase_sector(address); }
  [[nodiscard]] Result<void> program(std::size_t address, Span<const std::uint8_t> data) noexcept override {
    return cut_.program(address, data);
  }

  void cut_after_steps(std::uint64_t n, Tear tear = Tear::kRandomBits) noexcept { cut_.cut_after_steps(n, tear); }
  void power_on() noexcept { cut_.power_on(); }
  [[nodiscard]] std::uint64_t steps() const noexcept { return cut_.steps(); }
  void flip_bit(std::size_t address, unsigned bit) {
    ram_.bytes().at(address) = static_cast<std::uint8_t>(ram_.bytes().at(address) ^ (1U << bit));
  }
  [[nodiscard]] RamNor& ram() noexcept { return ram_; }
  [[nodiscard]] PowerCutStorage& power() noexcept { return cut_; }

 private:
  RamNor ram_;
  PowerCutStorage cut_;
};

}  // namespace legcal::hal::sim
