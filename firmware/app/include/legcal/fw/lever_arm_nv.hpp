// The hub's LeverArmStorage on any hal::NvStorage: firmware/storage's A/B slot store in the first two sectors.
#pragma once

#include <cstdint>

#include "legcal/fw/hub.hpp"
#include "legcal/fw/lever_arm_store.hpp"

namespace legcal::fw {

class LeverArmNv final : public LeverArmStorage {
 public:
  explicit LeverArmNv(hal::NvStorage& nv) noexcept : store_(LeverArmStore::make(nv, 0, nv.sector_size())) {}

  /// False when the storage's geometry cannot hold two slots (then every call fails with kIo).
  [[nodiscard]] bool usable() const noexcept { return store_.has_value(); }

  [[nodiscard]] Expected<proto::LeverArms, StorageError> load() noexcept override {
    invalid_ = 0;
    if (!store_) {
      return make_unexpected(StorageError::kIo);
    }
    const auto r = store_->load();
    if (!r) {
      return make_unexpected(StorageError::kIo);
    }
    for (std::size_t i = 0; i < kSlotCount; ++i) {
      if (r->slots[i] == SlotState::kInvalid) {
        invalid_ = static_cast<std::uint8_t>(invalid_ | (1U << i));
      }
    }
    if (!r->found) {
      return make_unexpected(StorageError::kEmpty);
    }
    return r->record;
  }
  [[nodiscard]] Expected<void, StorageError> store(const proto::LeverArms& record) noexcept override {
    if (!store_) {
      return make_unexpected(StorageError::kIo);
    }
    const auto r = store_->store(record);
    if (!r) {
      return make_unexpected(r.error() == hal::Error::kVerifyFailed ? StorageError::kVerify : StorageError::kIo);
    }
    return {};
  }
  [[nodiscard]] Expected<void, StorageError> erase_all() noexcept override {
    if (!store_ || !store_->erase_all()) {
      return make_unexpected(StorageError::kIo);
    }
    return {};
  }
  [[nodiscard]] std::uint8_t invalid_slots() const noexcept override { return invalid_; }

 private:
  Expected<LeverArmStore, hal::Error> store_;
  std::uint8_t invalid_ = 0;
};

}  // namespace legcal::fw
