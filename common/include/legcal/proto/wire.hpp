// Explicit little-endian serialisation over caller-provided buffers. Every field is written and read byte by byte,
// never by casting a struct, so the wire format does not depend on the compiler's padding or the CPU's byte order.
// Both cursors keep a sticky failure flag instead of checking each field: a message is written or read in full,
// then the flag tells whether any field went past the end (nothing is ever read or written past it).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "legcal/util/span.hpp"

namespace legcal::proto {

class ByteWriter {
 public:
  explicit constexpr ByteWriter(Span<std::uint8_t> out) noexcept : out_(out) {}

  void u8(std::uint8_t v) noexcept {
    if (pos_ >= out_.size()) {
      overflow_ = true;
      return;
    }
    out_[pos_++] = v;
  }
  void u16(std::uint16_t v) noexcept {
    u8(static_cast<std::uint8_t>(v & 0xFFU));
    u8(static_cast<std::uint8_t>(v >> 8U));
  }
  void u32(std::uint32_t v) noexcept {
    u16(static_cast<std::uint16_t>(v & 0xFFFFU));
    u16(static_cast<std::uint16_t>(v >> 16U));
  }
  void u64(std::uint64_t v) noexcept {
    u32(static_cast<std::uint32_t>(v & 0xFFFFFFFFU));
    u32(static_cast<std::uint32_t>(v >> 32U));
  }
  void i16(std::int16_t v) noexcept { u16(static_cast<std::uint16_t>(v)); }
  void i32(std::int32_t v) noexcept { u32(static_cast<std::uint32_t>(v)); }
  /// IEEE-754 binary32, little-endian (memcpy is the defined way to reach a float's bits in C++17).
  void f32(float v) noexcept {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    u32(bits);
  }
  void bytes(Span<const std::uint8_t> b) noexcept {
    for (const std::uint8_t x : b) {
      u8(x);
    }
  }

  [[nodiscard]] std::size_t size() const noexcept { return pos_; }
  [[nodiscard]] bool ok() const noexcept { return !overflow_; }

 private:
  Span<std::uint8_t> out_;
  std::size_t pos_ = 0;
  bool overflow_ = false;
};

class ByteReader {
 public:
  explicit constexpr ByteReader(Span<const std::uint8_t> in) noexcept : in_(in) {}

  /// Reads past the end return 0 and mark the reader failed.
  [[nodiscard]] std::uint8_t u8() noexcept {
    if (pos_ >= in_.size()) {
      underflow_ = true;
      return 0;
    }
    return in_[pos_++];
  }
  [[nodiscard]] std::uint16_t u16() noexcept {
    const std::uint16_t lo = u8();
    const std::uint16_t hi = u8();
    return static_cast<std::uint16_t>(lo | static_cast<std::uint16_t>(hi << 8U));
  }
  [[nodiscard]] std::uint32_t u32() noexcept {
    const std::uint32_t lo = u16();
    const std::uint32_t hi = u16();
    return lo | (hi << 16U);
  }
  [[nodiscard]] std::uint64_t u64() noexcept {
    const std::uint64_t lo = u32();
    const std::uint64_t hi = u32();
    return lo | (hi << 32U);
  }
  [[nodiscard]] std::int16_t i16() noexcept { return static_cast<std::int16_t>(u16()); }
  [[nodiscard]] std::int32_t i32() noexcept { return static_cast<std::int32_t>(u32()); }
  [[nodiscard]] float f32() noexcept {
    const std::uint32_t bits = u32();
    float v = 0.0F;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  void skip(std::size_t n) noexcept {
    if (n > in_.size() - pos_) {
      pos_ = in_.size();
      underflow_ = true;
      return;
    }
    pos_ += n;
  }

  [[nodiscard]] std::size_t position() const noexcept { return pos_; }
  [[nodiscard]] std::size_t remaining() const noexcept { return in_.size() - pos_; }
  [[nodiscard]] bool ok() const noexcept { return !underflow_; }

 private:
  Span<const std::uint8_t> in_;
  std::size_t pos_ = 0;
  bool underflow_ = false;
};

}  // namespace legcal::proto
