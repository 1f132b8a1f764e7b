// Hex text of bytes and of device serials, the one implementation for the firmware's host boards, the daemon, the
// CLI and the tools: lower-case digits, two a byte, no separators; a serial is 16 digits with its leading zeros
// (state file names, socket names, the control API). No heap: the caller gives the buffer.
#pragma once

#include <cstddef>
#include <cstdint>

#include "legcal/util/span.hpp"

namespace legcal {

inline constexpr char kHexDigits[] = "0123456789abcdef";
/// Digits of a serial's text, without the terminating NUL.
inline constexpr std::size_t kSerialHexDigits = 16;

/// Writes the 2 * bytes.size() digits of `bytes` to out (no NUL); false, writing nothing, if out is too small.
[[nodiscard]] constexpr bool hex_encode(Span<const std::uint8_t> bytes, Span<char> out) noexcept {
  if (out.size() < 2 * bytes.size()) {
    return false;
  }
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    out[2 * i] = kHexDigits[static_cast<unsigned>(bytes[i]) >> 4U];
    out[2 * i + 1] = kHexDigits[static_cast<unsigned>(bytes[i]) & 0xFU];
  }
  return true;
}

/// The value of one hex digit (either case), or -1.
[[nodiscard]] constexpr int hex_digit_value(char c) noexcept {
  if (c >= '0' && c <= '9') {
    return c - '0';
  }
  if (c >= 'a' && c <= 'f') {
    return c - 'a' + 10;
  }
  if (c >= 'A' && c <= 'F') {
    return c - 'A' + 10;
  }
  return -1;
}

/// Parses text of an even number of hex digits into out; the number of bytes, or -1 if the length is odd, a
/// character is not a digit or out is too small.
[[nodiscard]] constexpr long hex_decode(Span<const char> text, Span<std::uint8_t> out) noexcept {
  if (text.size() % 2 != 0 || out.size() < text.size() / 2) {
    return -1;
  }
  for (std::size_t i = 0; i < text.size(); i += 2) {
    const int hi = hex_digit_value(text[i]);
    const int lo = hex_digit_value(text[i + 1]);
    if (hi < 0 || lo < 0) {
      return -1;
    }
    out[i / 2] = static_cast<std::uint8_t>((static_cast<unsigned>(hi) << 4U) | static_cast<unsigned>(lo));
  }
  return static_cast<long>(text.size() / 2);
}

/// A serial as 16 digits and a NUL.
[[nodiscard]] constexpr bool serial_hex(std::uint64_t serial, Span<char> out) noexcept {
  if (out.size() < kSerialHexDigits + 1) {
    return false;
  }
  for (std::size_t i = 0; i < kSerialHexDigits; ++i) {
    out[i] = kHexDigits[static_cast<unsigned>((serial >> (4U * (kSerialHexDigits - 1 - i))) & 0xFU)];
  }
  out[kSerialHexDigits] = '\0';
  return true;
}

}  // namespace legcal
