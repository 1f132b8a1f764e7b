// Recording file codec: a header, then one record per frame as the host received it. Append-only: a writer only
// ever adds records at the end, so a crash leaves at worst a truncated last record, which the scanner reports.
//
//   header: magic "LEGCALRC" | format_version u16 | header_size u16 | start_unix_us u64 |
//           device_info_version u8 | device_info_len u8 | DeviceInfo payload | crc32c u32 (over all before it)
//   record: 0x52 0xEC | frame_len u16 | host_rx_us u64 | frame (frame_len bytes, sync to CRC-16, as received) |
//           crc32c u32 (over frame_len .. frame)
//
// host_rx_us counts from start_unix_us on the host's monotonic clock; the frame keeps the hub's own sample time,
// so both clocks are in the file. The file CRC-32C is separate from the frame's CRC-16: it also covers the host
// timestamp, and tells a torn write from a corrupted frame.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "legcal/proto/crc.hpp"
#include "legcal/proto/error.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/proto/wire.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::proto {

inline constexpr std::array<std::uint8_t, 8> kRecMagic = {'L', 'E', 'G', 'C', 'A', 'L', 'R', 'C'};
inline constexpr std::uint16_t kRecFormatVersion = 1;
inline constexpr std::uint8_t kRecSync0 = 0x52;
inline constexpr std::uint8_t kRecSync1 = 0xEC;
inline constexpr std::size_t kRecHeaderFixed = 22;  ///< header bytes before the DeviceInfo payload
inline constexpr std::size_t kMaxRecHeaderSize = kRecHeaderFixed + kMaxPayloadSize + 4;
inline constexpr std::size_t kRecordOverhead = 16;
inline constexpr std::size_t kMaxRecordSize = kRecordOverhead + kMaxFrameSize;

struct RecordingHeader {
  std::uint16_t format_version = kRecFormatVersion;
  std::uint64_t start_unix_us = 0;  ///< host wall clock when recording started
  DeviceInfo device{};
  std::size_t size = 0;  ///< bytes of the header in the file (set by encode and parse)
};

[[nodiscard]] inline Expected<std::size_t, Error> encode_recording_header(const RecordingHeader& h,
                                                                          Span<std::uint8_t> out) noexcept {
  std::array<std::uint8_t, kMaxPayloadSize> info{};
  const auto n = encode_payload(h.device, Span<std::uint8_t>(info));
  if (!n) {
    return make_unexpected(n.error());
  }
  const std::size_t total = kRecHeaderFixed + *n + 4;
  ByteWriter w(out);
  w.bytes(Span<const std::uint8_t>(kRecMagic.data(), kRecMagic.size()));
  w.u16(h.format_version);
  w.u16(static_cast<std::uint16_t>(total));
  w.u64(h.start_unix_us);
  w.u8(MessageTraits<DeviceInfo>::kVersion);
  w.u8(static_cast<std::uint8_t>(*n));
  w.bytes(Span<const std::uint8_t>(info.data(), *n));
  if (!w.ok() || out.size() < total) {
    return make_unexpected(Error::kBufferTooSmall);
  }
  w.u32(crc32c(Span<const std::uint8_t>(out.data(), total - 4)));
  return total;
}

/// Parses the header at the start of a file (kTruncated when the file is shorter than the header says).
[[nodiscard]] inline Expected<RecordingHeader, Error> parse_recording_header(Span<const std::uint8_t> file) noexcept {
  if (file.size() < kRecHeaderFixed + 4) {
    return make_unexpected(Error::kTruncated);
  }
  for (std::size_t i = 0; i < kRecMagic.size(); ++i) {
    if (file[i] != kRecMagic[i]) {
      return make_unexpected(Error::kBadMagic);
    }
  }
  ByteReader r(file.subspan(kRecMagic.size(), kRecHeaderFixed - kRecMagic.size()));
  RecordingHeader h;
  h.format_version = r.u16();
  const std::size_t size = r.u16();
  h.start_unix_us = r.u64();
  const std::uint8_t info_version = r.u8();
  const std::size_t info_len = r.u8();
  if (size != kRecHeaderFixed + info_len + 4) {
    return make_unexpected(Error::kBadLength);
  }
  if (file.size() < size) {
    return make_unexpected(Error::kTruncated);
  }
  ByteReader crc_r(file.subspan(size - 4, 4));
  if (crc_r.u32() != crc32c(file.subspan(0, size - 4))) {
    return make_unexpected(Error::kBadCrc);
  }
  if (h.format_version == 0) {
    return make_unexpected(Error::kUnsupportedVersion);
  }
  auto info = decode_payload<DeviceInfo>(info_version, file.subspan(kRecHeaderFixed, info_len));
  if (!info) {
    return make_unexpected(info.error());
  }
  h.device = *info;
  h.size = size;
  return h;
}

[[nodiscard]] inline Expected<std::size_t, Error> encode_record(std::uint64_t host_rx_us,
                                                                Span<const std::uint8_t> frame,
                                                                Span<std::uint8_t> out) noexcept {
  if (frame.size() > kMaxFrameSize) {
    return make_unexpected(Error::kBadLength);
  }
  const std::size_t total = kRecordOverhead + frame.size();
  if (out.size() < total) {
    return make_unexpected(Error::kBufferTooSmall);
  }
  ByteWriter w(out);
  w.u8(kRecSync0);
  w.u8(kRecSync1);
  w.u16(static_cast<std::uint16_t>(frame.size()));
  w.u64(host_rx_us);
  w.bytes(frame);
  w.u32(crc32c(Span<const std::uint8_t>(out.data() + 2, total - 6)));
  return total;
}

struct RecordView {
  std::uint64_t host_rx_us = 0;
  Span<const std::uint8_t> frame;
  std::size_t size = 0;  ///< bytes of the whole record
};

/// Parses the record at the start of bytes. kTruncated: the bytes end inside the record.
[[nodiscard]] inline Expected<RecordView, Error> parse_record(Span<const std::uint8_t> bytes) noexcept {
  if (bytes.size() < 4) {
    return make_unexpected(Error::kTruncated);
  }
  if (bytes[0] != kRecSync0 || bytes[1] != kRecSync1) {
    return make_unexpected(Error::kBadMagic);
  }
  const std::size_t len = static_cast<std::size_t>(bytes[2]) | (static_cast<std::size_t>(bytes[3]) << 8U);
  if (len > kMaxFrameSize) {
    return make_unexpected(Error::kBadLength);
  }
  const std::size_t total = kRecordOverhead + len;
  if (bytes.size() < total) {
    return make_unexpected(Error::kTruncated);
  }
  ByteReader r(bytes.subspan(4, total - 4));
  RecordView v;
  v.host_rx_us = r.u64();
  r.skip(len);
  const std::uint32_t crc = r.u32();
  if (crc != crc32c(bytes.subspan(2, total - 6))) {
    return make_unexpected(Error::kBadCrc);
  }
  v.frame = bytes.subspan(12, len);
  v.size = total;
  return v;
}

struct ScanStats {
  std::size_t records = 0;
  std::size_t corrupt_regions = 0;       ///< stretches of bytes between good records that were not records
  std::size_t bytes_skipped = 0;         ///< bytes in those stretches
  std::size_t truncated_tail_bytes = 0;  ///< bytes of an unfinished last record (a crash while writing)
};

/// Walks the records after the header. A bad record is skipped up to the next good one (counted as corrupt);
/// bytes at the end that start a record but end too early, with no good record after them, are the truncated
/// tail. on_record(const RecordView&) sees every good record; the views point into bytes.
template <typename F>
ScanStats scan_records(Span<const std::uint8_t> bytes, F&& on_record) noexcept {
  ScanStats st;
  std::size_t pos = 0;
  auto next_good = [&](std::size_t from) {
    for (std::size_t p = from; p + kRecordOverhead <= bytes.size(); ++p) {
      if (bytes[p] == kRecSync0 && bytes[p + 1] == kRecSync1 && parse_record(bytes.subspan(p, bytes.size() - p))) {
        return p;
      }
    }
    return bytes.size();
  };
  while (pos < bytes.size()) {
    const Span<const std::uint8_t> rest = bytes.subspan(pos, bytes.size() - pos);
    const auto r = parse_record(rest);
    if (r) {
      ++st.records;
      on_record(*r);
      pos += r->size;
      continue;
    }
    const std::size_t next = next_good(pos + 1);
    if (next == bytes.size() && r.error() == Error::kTruncated) {
      st.truncated_tail_bytes = rest.size();
      break;
    }
    ++st.corrupt_regions;
    st.bytes_skipped += next - pos;
    pos = next;
  }
  return st;
}

}  // namespace legcal::proto
