// The local transport's CAN datagram: one CAN frame per SOCK_SEQPACKET datagram on a sim board's *.can.sock, as the
// sim port (hal/sim) sends and legcald's local link (host/link) reads, and the other way round:
//   id low byte | id high 3 bits | flags (bit 0: CAN FD) | len | len data bytes
// One implementation for both sides: a frame either side would not put on a real bus (an identifier over 11 bits,
// more data than its format carries) is neither written nor accepted.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "legcal/proto/can.hpp"
#include "legcal/util/span.hpp"

namespace legcal::proto {

inline constexpr std::size_t kCanDatagramHeader = 4;
inline constexpr std::size_t kMaxCanDatagram = kCanDatagramHeader + kCanFdMax;
inline constexpr std::uint8_t kCanDatagramFd = 1U << 0U;

/// Bytes of f's datagram written into out; 0 (nothing written) when out is too small or f is not a valid frame.
[[nodiscard]] inline std::size_t encode_can_datagram(const CanFrame& f, Span<std::uint8_t> out) noexcept {
  const std::size_t max = f.format == CanFormat::kFd ? kCanFdMax : kCanClassicMax;
  if (f.id > 0x7FFU || f.len > max || out.size() < kCanDatagramHeader + f.len) {
    return 0;
  }
  out[0] = static_cast<std::uint8_t>(f.id & 0xFFU);
  out[1] = static_cast<std::uint8_t>(f.id >> 8U);
  out[2] = f.format == CanFormat::kFd ? kCanDatagramFd : std::uint8_t{0};
  out[3] = f.len;
  std::memcpy(out.data() + kCanDatagramHeader, f.data.data(), f.len);
  return kCanDatagramHeader + f.len;
}

/// One datagram as a frame; false (f untouched) unless it is exactly one valid frame.
[[nodiscard]] inline bool decode_can_datagram(Span<const std::uint8_t> d, CanFrame* f) noexcept {
  if (d.size() < kCanDatagramHeader) {
    return false;
  }
  const auto id = static_cast<std::uint16_t>(d[0] | (d[1] << 8U));
  const bool fd = (d[2] & kCanDatagramFd) != 0;
  const std::size_t len = d[3];
  if (id > 0x7FFU || len > (fd ? kCanFdMax : kCanClassicMax) || d.size() != kCanDatagramHeader + len) {
    return false;
  }
  f->id = id;
  f->format = fd ? CanFormat::kFd : CanFormat::kClassic;
  f->len = static_cast<std::uint8_t>(len);
  f->data = {};
  std::memcpy(f->data.data(), d.data() + kCanDatagramHeader, len);
  return true;
}

}  // namespace legcal::proto
