// Framing: one message = one packet; on byte streams (USB-HID reports, serial, recording files) a packet is
// preceded by two sync bytes. CAN carries packets without the sync bytes (can.hpp).
//
//   packet: len u8 | msg_id u8 | version u8 | seq u8 | payload (len bytes) | crc16 u16 LE
//   frame:  0xA5 0x5A | packet
//
// The CRC-16/CCITT-FALSE covers len .. payload, so a corrupted length is caught like any other byte. seq is the
// sender's link sequence number (+1 per packet on that link, wrapping at 256): the receiver counts gaps and drops
// duplicates with it. A packet is 6..261 bytes, a frame 8..263.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "legcal/proto/crc.hpp"
#include "legcal/proto/error.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::proto {

inline constexpr std::uint8_t kSync0 = 0xA5;
inline constexpr std::uint8_t kSync1 = 0x5A;
inline constexpr std::size_t kPacketHeaderSize = 4;
inline constexpr std::size_t kCrcSize = 2;
inline constexpr std::size_t kPacketOverhead = kPacketHeaderSize + kCrcSize;
inline constexpr std::size_t kMaxPacketSize = kPacketOverhead + kMaxPayloadSize;  // 261
inline constexpr std::size_t kSyncSize = 2;
inline constexpr std::size_t kMaxFrameSize = kSyncSize + kMaxPacketSize;  // 263

/// A checked packet. payload points into the buffer it was parsed from.
struct PacketView {
  MsgId id = MsgId::kStartStream;  ///< may be an id this code does not know: decode_payload then says so
  std::uint8_t version = 0;
  std::uint8_t seq = 0;
  Span<const std::uint8_t> payload;
  std::size_t size = 0;  ///< bytes of the whole packet
  bool late = false;     ///< arrived after a newer packet of its sender (reordered); set by the link decoders
};

[[nodiscard]] constexpr std::size_t packet_size(std::size_t payload_size) noexcept {
  return kPacketOverhead + payload_size;
}

/// Writes one packet of a message; returns its size.
template <typename M>
[[nodiscard]] Expected<std::size_t, Error> encode_packet(const M& m, std::uint8_t seq,
                                                         Span<std::uint8_t> out) noexcept {
  if (out.size() < kPacketOverhead) {
    return make_unexpected(Error::kBufferTooSmall);
  }
  const std::size_t room = out.size() - kPacketOverhead;
  const auto n = encode_payload(m, out.subspan(kPacketHeaderSize, room < kMaxPayloadSize ? room : kMaxPayloadSize));
  if (!n) {
    return make_unexpected(n.error());
  }
  out[0] = static_cast<std::uint8_t>(*n);
  out[1] = static_cast<std::uint8_t>(MessageTraits<M>::kId);
  out[2] = MessageTraits<M>::kVersion;
  out[3] = seq;
  const std::size_t body = kPacketHeaderSize + *n;
  const std::uint16_t crc = crc16(Span<const std::uint8_t>(out.data(), body));
  out[body] = static_cast<std::uint8_t>(crc & 0xFFU);
  out[body + 1] = static_cast<std::uint8_t>(crc >> 8U);
  return body + kCrcSize;
}

/// Writes one frame (sync bytes + packet); returns its size.
template <typename M>
[[nodiscard]] Expected<std::size_t, Error> encode_frame(const M& m, std::uint8_t seq, Span<std::uint8_t> out) noexcept {
  if (out.size() < kSyncSize + kPacketOverhead) {
    return make_unexpected(Error::kBufferTooSmall);
  }
  out[0] = kSync0;
  out[1] = kSync1;
  const auto n = encode_packet(m, seq, out.subspan(kSyncSize, out.size() - kSyncSize));
  if (!n) {
    return make_unexpected(n.error());
  }
  return kSyncSize + *n;
}

/// Parses the packet at the start of bytes (bytes after it are not looked at).
[[nodiscard]] inline Expected<PacketView, Error> parse_packet(Span<const std::uint8_t> bytes) noexcept {
  if (bytes.size() < kPacketOverhead) {
    return make_unexpected(Error::kTruncated);
  }
  const std::size_t len = bytes[0];
  const std::size_t total = kPacketOverhead + len;
  if (bytes.size() < total) {
    return make_unexpected(Error::kTruncated);
  }
  const std::size_t body = kPacketHeaderSize + len;
  const auto crc = static_cast<std::uint16_t>(bytes[body] | (bytes[body + 1] << 8U));
  if (crc != crc16(bytes.subspan(0, body))) {
    return make_unexpected(Error::kBadCrc);
  }
  PacketView v;
  v.id = static_cast<MsgId>(bytes[1]);
  v.version = bytes[2];
  v.seq = bytes[3];
  v.payload = bytes.subspan(kPacketHeaderSize, len);
  v.size = total;
  return v;
}

/// Parses the frame at the start of bytes.
[[nodiscard]] inline Expected<PacketView, Error> parse_frame(Span<const std::uint8_t> bytes) noexcept {
  if (bytes.size() < kSyncSize) {
    return make_unexpected(Error::kTruncated);
  }
  if (bytes[0] != kSync0 || bytes[1] != kSync1) {
    return make_unexpected(Error::kBadMagic);
  }
  auto p = parse_packet(bytes.subspan(kSyncSize, bytes.size() - kSyncSize));
  if (p) {
    p->size += kSyncSize;
  }
  return p;
}

/// Decodes a checked packet into the message type its id names.
template <typename M>
[[nodiscard]] Expected<M, Error> decode(const PacketView& p) noexcept {
  if (p.id != MessageTraits<M>::kId) {
    return make_unexpected(Error::kUnknownMessage);
  }
  return decode_payload<M>(p.version, p.payload);
}

// ---------------------------------------------------------------------------------------------------------------

struct SeqStats {
  std::uint32_t received = 0;    ///< packets accepted (in order, after a gap, or late)
  std::uint32_t lost = 0;        ///< sequence numbers skipped
  std::uint32_t duplicates = 0;  ///< packets repeating the last sequence number (dropped)
  std::uint32_t late = 0;        ///< packets older than the newest seen (reordered; delivered, marked late)
};
enum class SeqVerdict : std::uint8_t { kFirst, kInOrder, kGap, kDuplicate, kLate };

/// Counts gaps of a wrapping sequence number. A step of more than half the range backwards is "late", not a
/// gap of nearly a whole wrap; after kReanchorAfter late packets in a row the sender is taken to have restarted.
template <typename T>
class SeqTracker {
 public:
  static constexpr std::uint32_t kReanchorAfter = 3;

  SeqVerdict push(T seq) noexcept {
    if (!have_) {
      have_ = true;
      last_ = seq;
      ++stats_.received;
      return SeqVerdict::kFirst;
    }
    const auto d = static_cast<T>(seq - last_);
    constexpr T kHalf = static_cast<T>(static_cast<T>(~T{0}) / 2U);
    if (d == 0) {
      ++stats_.duplicates;
      return SeqVerdict::kDuplicate;
    }
    if (d <= kHalf) {
      stats_.lost += static_cast<std::uint32_t>(d - 1U);
      last_ = seq;
      late_run_ = 0;
      ++stats_.received;
      return d == 1 ? SeqVerdict::kInOrder : SeqVerdict::kGap;
    }
    ++stats_.received;
    if (++late_run_ >= kReanchorAfter) {
      last_ = seq;
      late_run_ = 0;
    }
    ++stats_.late;
    return SeqVerdict::kLate;
  }
  void reset() noexcept { *this = SeqTracker{}; }
  [[nodiscard]] const SeqStats& stats() const noexcept { return stats_; }

 private:
  SeqStats stats_{};
  T last_{};
  std::uint32_t late_run_ = 0;
  bool have_ = false;
};

struct StreamStats {
  std::uint32_t packets = 0;        ///< good frames delivered
  std::uint32_t bytes_skipped = 0;  ///< bytes dropped while looking for a frame (garbage, broken frames)
  std::uint32_t bad_crc = 0;        ///< candidate frames whose CRC failed
  SeqStats seq{};
};

/// Byte-stream decoder: finds frames anywhere in a stream, resynchronises after garbage or a broken frame by
/// rescanning from the byte after the failed sync, drops duplicates and marks late packets. Holds one frame's
/// worth of bytes (263); never reads outside it. A corrupted length byte can hold back delivery until up to 263
/// bytes have arrived; the frames inside those bytes are then found by the rescan, not lost.
class StreamDecoder {
 public:
  /// Calls on_packet(const PacketView&) for every good frame; the view is valid during the call only.
  template <typename F>
  void feed(Span<const std::uint8_t> bytes, F&& on_packet) noexcept {
    for (const std::uint8_t b : bytes) {
      buf_[n_++] = b;
      process(on_packet);
    }
  }
  void reset() noexcept { *this = StreamDecoder{}; }
  [[nodiscard]] const StreamStats& stats() const noexcept { return stats_; }
  [[nodiscard]] std::size_t buffered() const noexcept { return n_; }

 private:
  void drop(std::size_t k) noexcept {
    std::memmove(buf_.data(), buf_.data() + k, n_ - k);
    n_ -= k;
  }
  template <typename F>
  void process(F& on_packet) noexcept {
    while (n_ > 0) {
      if (buf_[0] != kSync0 || (n_ >= 2 && buf_[1] != kSync1)) {
        drop(1);
        ++stats_.bytes_skipped;
        continue;
      }
      if (n_ < kSyncSize + 1) {
        return;
      }
      const std::size_t total = kSyncSize + kPacketOverhead + buf_[2];
      if (n_ < total) {
        return;
      }
      auto p = parse_frame(Span<const std::uint8_t>(buf_.data(), total));
      if (!p) {
        ++stats_.bad_crc;
        drop(1);
        ++stats_.bytes_skipped;
        continue;
      }
      const SeqVerdict v = seq_.push(p->seq);
      stats_.seq = seq_.stats();
      if (v != SeqVerdict::kDuplicate) {
        p->late = v == SeqVerdict::kLate;
        ++stats_.packets;
        on_packet(static_cast<const PacketView&>(*p));
      }
      drop(total);
    }
  }

  std::array<std::uint8_t, kMaxFrameSize> buf_{};
  std::size_t n_ = 0;
  SeqTracker<std::uint8_t> seq_{};
  StreamStats stats_{};
};

}  // namespace legcal::proto
