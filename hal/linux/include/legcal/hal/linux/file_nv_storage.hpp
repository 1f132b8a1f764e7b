// A file that behaves as NOR flash, for the Linux hub: the same record store as on an MCU runs over it, and every
// erase or program reaches the disk (pwrite + fdatasync) before the call returns, so the store's ordering (record
// before commit marker) holds on the disk too.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "legcal/hal/nv_storage.hpp"

namespace legcal::hal::linux_port {

struct FileNvGeometry {
  std::size_t size_bytes = std::size_t{64} * 1024;
  std::size_t sector_size = 4096;
  std::size_t program_unit = 8;
};

class FileNvStorage final : public NvStorage {
 public:
  /// Opens path, creating it erased (all 0xFF) when missing or empty. kInvalidArgument: inconsistent geometry or an
  /// existing file of another size; kIo: a syscall failed (errno in last_errno() is lost with the object, so open
  /// reports it through *errno_out when given).
  [[nodiscard]] static Expected<std::unique_ptr<FileNvStorage>, Error> open(const char* path, FileNvGeometry geometry,
                                                                            int* errno_out = nullptr) noexcept;
  ~FileNvStorage();

  [[nodiscard]] std::size_t size_bytes() const noexcept override { return geometry_.size_bytes; }
  [[nodiscard]] std::size_t sector_size() const noexcept override { return geometry_.sector_size; }
  [[nodiscard]] std::size_t program_unit() const noexcept override { return geometry_.program_unit; }
  [[nodiscard]] Result<void> read(std::size_t address, Span<std::uint8_t> out) noexcept override;
  [[nodiscard]] Result<void> erase_sector(std::size_t address) noexcept override;
  /// Rejects (kInvalidArgument, nothing written) a program that would turn a 0 bit into 1, as NOR flash cannot.
  [[nodiscard]] Result<void> program(std::size_t address, Span<const std::uint8_t> data) noexcept override;

  /// errno of the last failed syscall (0 when none failed).
  [[nodiscard]] int last_errno() const noexcept { return last_errno_; }

 private:
  FileNvStorage(int fd, FileNvGeometry geometry) noexcept : fd_(fd), geometry_(geometry) {}
  [[nodiscard]] Result<void> write_synced(std::size_t address, const std::uint8_t* data, std::size_t size) noexcept;

  int fd_;
  FileNvGeometry geometry_;
  int last_errno_ = 0;
};

}  // namespace legcal::hal::linux_port
