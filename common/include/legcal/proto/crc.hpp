// Checksums of the wire protocol and of the non-volatile records.
//
// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, no final xor; check value 0x29B1 for "123456789")
// guards every message frame and CAN packet: frames are at most 263 bytes, where a 16-bit CRC detects every burst
// up to 16 bits and every error of up to 3 bits (Hamming distance 4). It is Python's binascii.crc_hqx(data, 0xFFFF),
// so a tool on the host can check frames without this code.
// CRC-32C (Castagnoli, reflected poly 0x82F63B78, init and final xor 0xFFFFFFFF; check 0xE3069283) guards records
// that live long (the lever-arm record in NV memory, recording files): better distance on longer data, and the
// same polynomial as iSCSI/ext4, so independent implementations abound.
// Both are table-driven with tables built at compile time (512 B + 1 KiB of flash).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "legcal/util/span.hpp"

namespace legcal::proto {

namespace detail {
constexpr std::array<std::uint16_t, 256> make_crc16_table() noexcept {
  std::array<std::uint16_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i << 8U;
    for (int b = 0; b < 8; ++b) {
      c = (c & 0x8000U) != 0 ? ((c << 1U) ^ 0x1021U) : (c << 1U);
    }
    t[i] = static_cast<std::uint16_t>(c & 0xFFFFU);
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> make_crc32c_table() noexcept {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int b = 0; b < 8; ++b) {
      c = (c & 1U) != 0 ? ((c >> 1U) ^ 0x82F63B78U) : (c >> 1U);
    }
    t[i] = c;
  }
  return t;
}
inline constexpr std::array<std::uint16_t, 256> kCrc16Table = make_crc16_table();
inline constexpr std::array<std::uint32_t, 256> kCrc32cTable = make_crc32c_table();
}  // namespace detail

inline constexpr std::uint16_t kCrc16Init = 0xFFFF;
inline constexpr std::uint32_t kCrc32cInit = 0xFFFFFFFFU;

/// Continues a CRC-16/CCITT-FALSE over more bytes (start from kCrc16Init).
[[nodiscard]] constexpr std::uint16_t crc16_update(std::uint16_t crc, Span<const std::uint8_t> bytes) noexcept {
  for (const std::uint8_t b : bytes) {
    const auto idx = static_cast<std::uint8_t>((crc >> 8U) ^ b);
    crc = static_cast<std::uint16_t>((crc << 8U) ^ detail::kCrc16Table[idx]);
  }
  return crc;
}
[[nodiscard]] constexpr std::uint16_t crc16(Span<const std::uint8_t> bytes) noexcept {
  return crc16_update(kCrc16Init, bytes);
}

/// CRC-32C state before the final xor; finish with crc32c_final (start from kCrc32cInit).
[[nodiscard]] constexpr std::uint32_t crc32c_update(std::uint32_t state, Span<const std::uint8_t> bytes) noexcept {
  for (const std::uint8_t b : bytes) {
    state = (state >> 8U) ^ detail::kCrc32cTable[(state ^ b) & 0xFFU];
  }
  return state;
}
[[nodiscard]] constexpr std::uint32_t crc32c_final(std::uint32_t state) noexcept {
  return state ^ 0xFFFFFFFFU;
}
[[nodiscard]] constexpr std::uint32_t crc32c(Span<const std::uint8_t> bytes) noexcept {
  return crc32c_final(crc32c_update(kCrc32cInit, bytes));
}

}  // namespace legcal::proto
