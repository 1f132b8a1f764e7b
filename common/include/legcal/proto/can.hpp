// CAN mapping: classic CAN (8-byte frames) and CAN FD (up to 64), 11-bit identifiers, several hubs on one bus.
//
// Identifier plan (lower id wins arbitration, so the priority class is in the top bits):
//   bits 10..8  priority class: 1 commands, 2 Ack/Nack, 3 events, 4 samples, 5 device info / lever arms, 6 logs
//               (0 and 7 are reserved: frames with them are not ours and are ignored)
//   bits  7..2  node id of the hub, 1..63 (the hub a command is for, or the hub that sends)
//   bit      1  direction: 0 host -> hub, 1 hub -> host
//   bit      0  reserved, 0 (frames with it set are ignored)
// So every command and ack on the bus beats every sample of every hub, and the host needs no node id.
//
// Segmentation: each CAN frame is a tail byte and a chunk of one packet (frame.hpp: len, id, version, seq,
// payload, CRC-16; no sync bytes).
//   tail byte: bit 7 start of packet, bit 6 end of packet, bits 5..0 segment index (0, 1, 2, ...)
// Segments other than the last fill the frame (8 or 64 bytes); a CAN FD last segment is padded with 0 up to the
// next length a DLC can express (12, 16, 20, 24, 32, 48, 64). The longest packet (261 bytes) is 38 classic
// segments, so the 6-bit index never wraps within a packet: a missing, repeated or reordered segment is seen at
// once. The packet's own CRC-16 catches what the per-frame CAN CRC cannot (a segment of another packet, a
// reassembly bug). The receiver reassembles per identifier (priority, node, direction), so frames of several hubs
// and of several priority classes may interleave freely; a sender never interleaves two packets on one identifier.
// On CAN a sender keeps one packet seq counter per identifier (each priority class of each hub is a stream of its
// own, as its frames queue separately), so gaps and duplicates are counted per identifier.
//
// Bus load of a SampleFrame (112-byte packet) for 3 IMUs, arithmetic below (frame_bits_*):
//   classic CAN 1 Mbit/s: 16 frames of 8 bytes, 111 bits each without stuffing, 135 worst-case stuffed:
//     100 Hz 17.8 % (21.6 % worst), 200 Hz 35.5 % (43.2 %), 400 Hz 71.0 % (86.4 %: does not fit)
//   CAN FD, 1 Mbit/s arbitration: 2 frames of 64 bytes, 34 nominal bits + 678 data-phase bits worst case each:
//     data 2 Mbit/s: 746 us per sample:  100 Hz 7.5 %, 200 Hz 14.9 %, 400 Hz 29.8 %
//     data 5 Mbit/s: 339 us per sample:  100 Hz 3.4 %, 200 Hz 6.8 %,  400 Hz 13.6 %
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "legcal/proto/error.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::proto {

enum class CanFormat : std::uint8_t { kClassic = 0, kFd = 1 };
enum class Direction : std::uint8_t { kToHub = 0, kToHost = 1 };
enum class CanPriority : std::uint8_t { kCommand = 1, kAck = 2, kEvent = 3, kSample = 4, kBulk = 5, kLog = 6 };

inline constexpr std::uint8_t kMinNodeId = 1;
inline constexpr std::uint8_t kMaxNodeId = 63;
inline constexpr std::size_t kCanClassicMax = 8;
inline constexpr std::size_t kCanFdMax = 64;
inline constexpr std::uint8_t kTailStart = 0x80;
inline constexpr std::uint8_t kTailEnd = 0x40;
inline constexpr std::uint8_t kTailIndexMask = 0x3F;

struct CanFrame {
  std::uint16_t id = 0;  ///< 11-bit identifier
  std::uint8_t len = 0;  ///< data bytes (0..8 classic; a DLC length up to 64 for FD)
  CanFormat format = CanFormat::kClassic;
  std::array<std::uint8_t, kCanFdMax> data{};
};

struct CanIdParts {
  CanPriority priority = CanPriority::kSample;
  std::uint8_t node_id = 0;
  Direction direction = Direction::kToHost;
};

[[nodiscard]] constexpr CanPriority priority_of(MsgId id) noexcept {
  switch (id) {
    case MsgId::kAck:
    case MsgId::kNack: return CanPriority::kAck;
    case MsgId::kEvent: return CanPriority::kEvent;
    case MsgId::kSampleFrame: return CanPriority::kSample;
    case MsgId::kDeviceInfo:
    case MsgId::kLeverArms: return CanPriority::kBulk;
    case MsgId::kLog: return CanPriority::kLog;
    default: return CanPriority::kCommand;
  }
}

[[nodiscard]] constexpr std::uint16_t make_can_id(CanPriority p, std::uint8_t node_id, Direction d) noexcept {
  return static_cast<std::uint16_t>((static_cast<unsigned>(p) << 8U) | ((node_id & 0x3FU) << 2U) |
                                    (static_cast<unsigned>(d) << 1U));
}

/// Splits an identifier; kBadMagic for identifiers outside the plan (another protocol's frames).
[[nodiscard]] inline Expected<CanIdParts, Error> parse_can_id(std::uint16_t id) noexcept {
  const unsigned prio = (id >> 8U) & 0x7U;
  const auto node = static_cast<std::uint8_t>((id >> 2U) & 0x3FU);
  if (id > 0x7FFU || (id & 1U) != 0 || prio == 0 || prio == 7 || node < kMinNodeId) {
    return make_unexpected(Error::kBadMagic);
  }
  CanIdParts p;
  p.priority = static_cast<CanPriority>(prio);
  p.node_id = node;
  p.direction = static_cast<Direction>((id >> 1U) & 1U);
  return p;
}

/// Smallest CAN FD data length (one a DLC can express) holding n bytes; 0 when n > 64.
[[nodiscard]] constexpr std::size_t fd_length_for(std::size_t n) noexcept {
  constexpr std::size_t kLengths[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
  for (const std::size_t l : kLengths) {
    if (l >= n) {
      return l;
    }
  }
  return 0;
}
[[nodiscard]] constexpr bool is_fd_length(std::size_t n) noexcept {
  return n <= kCanFdMax && fd_length_for(n) == n;
}
[[nodiscard]] constexpr std::size_t can_max_data(CanFormat f) noexcept {
  return f == CanFormat::kFd ? kCanFdMax : kCanClassicMax;
}
[[nodiscard]] constexpr std::size_t can_frames_for(std::size_t packet_size, CanFormat f) noexcept {
  const std::size_t chunk = can_max_data(f) - 1;
  return (packet_size + chunk - 1) / chunk;
}

// Bit counts of one data frame with an 11-bit identifier (ISO 11898-1). Worst-case stuffing: one stuff bit per 4
// bits after the first of the stuffed region, the classic bound (Davis et al., Real-Time Systems 2007).
/// Classic CAN: 47 bits of overhead (SOF, id, RTR, IDE, r0, DLC, CRC 15, delimiters, ACK, EOF 7, IFS 3) + data.
[[nodiscard]] constexpr std::uint32_t classic_frame_bits(std::size_t data_bytes, bool worst_stuffing) noexcept {
  const auto data_bits = static_cast<std::uint32_t>(8U * data_bytes);
  const std::uint32_t stuff = worst_stuffing ? (34U + data_bits - 1U) / 4U : 0U;  // SOF .. CRC is stuffed
  return 47U + data_bits + stuff;
}
struct FdBits {
  std::uint32_t nominal = 0;  ///< bits at the arbitration rate
  std::uint32_t data = 0;     ///< bits at the data rate (BRS set)
};
/// CAN FD with bit-rate switch, worst-case stuffing. Arbitration phase: SOF, id 11, RRS, IDE, FDF, res, BRS (17)
/// with up to 4 stuff bits, then CRC delimiter, ACK, ACK delimiter, EOF 7, IFS 3 (13). Data phase: ESI, DLC 4,
/// data, the dynamic stuff bits of the data, stuff count 4, CRC 17 (<= 16 bytes) or 21, and the fixed stuff bits
/// of the CRC field (one before the stuff count and one after every 4 bits: 6 or 7).
[[nodiscard]] constexpr FdBits fd_frame_bits(std::size_t data_bytes) noexcept {
  const auto data_bits = static_cast<std::uint32_t>(8U * data_bytes);
  const std::uint32_t dynamic_total = (17U + 5U + data_bits - 1U) / 4U;  // SOF .. end of data
  const std::uint32_t dynamic_arbitration = (17U - 1U) / 4U;
  const bool long_crc = data_bytes > 16;
  FdBits b;
  b.nominal = 17U + dynamic_arbitration + 13U;
  b.data = 5U + data_bits + (dynamic_total - dynamic_arbitration) + 4U + (long_crc ? 21U : 17U) + (long_crc ? 7U : 6U);
  return b;
}

/// Cuts one packet into CAN frames, one at a time (no buffer for the whole train). The packet must outlive it.
class CanSegmenter {
 public:
  [[nodiscard]] static Expected<CanSegmenter, Error> make(Span<const std::uint8_t> packet, std::uint16_t can_id,
                                                          CanFormat format) noexcept {
    if (packet.size() < kPacketOverhead || packet.size() > kMaxPacketSize) {
      return make_unexpected(Error::kBadLength);
    }
    if (!parse_can_id(can_id)) {
      return make_unexpected(Error::kBadValue);
    }
    return CanSegmenter(packet, can_id, format);
  }
  /// Fills the next frame; false when the packet is done.
  [[nodiscard]] bool next(CanFrame* f) noexcept {
    if (pos_ >= packet_.size()) {
      return false;
    }
    const std::size_t chunk = can_max_data(format_) - 1;
    const std::size_t left = packet_.size() - pos_;
    const std::size_t n = left < chunk ? left : chunk;
    const bool last = n == left;
    auto tail = static_cast<std::uint8_t>(index_ & kTailIndexMask);
    if (pos_ == 0) {
      tail = static_cast<std::uint8_t>(tail | kTailStart);
    }
    if (last) {
      tail = static_cast<std::uint8_t>(tail | kTailEnd);
    }
    f->id = can_id_;
    f->format = format_;
    f->data = {};
    f->data[0] = tail;
    for (std::size_t i = 0; i < n; ++i) {
      f->data[1 + i] = packet_[pos_ + i];
    }
    const std::size_t len = 1 + n;
    f->len = static_cast<std::uint8_t>(format_ == CanFormat::kFd ? fd_length_for(len) : len);
    pos_ += n;
    ++index_;
    return true;
  }
  [[nodiscard]] std::size_t frame_count() const noexcept { return can_frames_for(packet_.size(), format_); }

 private:
  CanSegmenter(Span<const std::uint8_t> packet, std::uint16_t can_id, CanFormat format) noexcept
      : packet_(packet), can_id_(can_id), format_(format) {}
  Span<const std::uint8_t> packet_;
  std::size_t pos_ = 0;
  std::uint16_t can_id_ = 0;
  std::uint8_t index_ = 0;
  CanFormat format_ = CanFormat::kClassic;
};

struct CanPacket {
  CanIdParts from{};
  PacketView packet{};  ///< points into the reassembler; valid during the callback only
};

struct CanStats {
  std::uint32_t frames = 0;              ///< frames taken
  std::uint32_t foreign = 0;             ///< identifiers outside the plan (ignored)
  std::uint32_t malformed = 0;           ///< bad length, DLC or tail byte; non-final segment not full
  std::uint32_t lost_segments = 0;       ///< packets abandoned because a segment was missing or out of order
  std::uint32_t orphans = 0;             ///< continuation with no packet started (its start was lost)
  std::uint32_t duplicate_segments = 0;  ///< the previous segment again (dropped)
  std::uint32_t aborted = 0;             ///< a new start while a packet was incomplete
  std::uint32_t evicted = 0;             ///< incomplete packets dropped because every slot was busy
  std::uint32_t bad_crc = 0;             ///< reassembled packets whose CRC failed
  std::uint32_t packets = 0;             ///< packets delivered
  std::uint32_t duplicate_packets = 0;   ///< a whole packet repeating its sender's last seq (dropped)
  std::uint32_t lost_packets = 0;        ///< sequence gaps summed over all senders
  std::uint32_t late_packets = 0;        ///< delivered after a newer packet of the same sender
};

/// Reassembles packets of up to kSlots senders (identifiers) at once; a further sender takes the slot used least
/// recently. Fixed memory: kSlots * ~280 bytes. There is no clock here: a packet whose end never comes is dropped
/// when its sender starts the next one (counted as aborted) or when its slot is taken (evicted).
template <std::size_t kSlots = 8>
class CanReassembler {
 public:
  template <typename F>
  void push(const CanFrame& f, F&& on_packet) noexcept {
    ++stats_.frames;
    const auto id = parse_can_id(f.id);
    if (!id) {
      ++stats_.foreign;
      return;
    }
    const std::size_t max = can_max_data(f.format);
    if (f.len < 2 || f.len > max || (f.format == CanFormat::kFd && !is_fd_length(f.len))) {
      ++stats_.malformed;
      return;
    }
    const std::uint8_t tail = f.data[0];
    const bool start = (tail & kTailStart) != 0;
    const bool end = (tail & kTailEnd) != 0;
    const auto index = static_cast<std::uint8_t>(tail & kTailIndexMask);
    if (!end && f.len != max) {
      ++stats_.malformed;
      return;
    }
    Slot& s = slot_for(f.id);
    s.last_use = ++clock_;
    if (start) {
      if (s.in_progress) {
        ++stats_.aborted;
      }
      s.in_progress = false;
      if (index != 0) {
        ++stats_.malformed;
        return;
      }
      s.n = 0;
      s.expected = kPacketOverhead + f.data[1];
    } else {
      if (!s.in_progress) {
        ++stats_.orphans;
        return;
      }
      if (index == static_cast<std::uint8_t>((s.next_index - 1U) & kTailIndexMask)) {
        ++stats_.duplicate_segments;
        return;
      }
      if (index != s.next_index) {
        ++stats_.lost_segments;
        s.in_progress = false;
        return;
      }
    }
    const std::size_t chunk = static_cast<std::size_t>(f.len) - 1;
    const std::size_t want = s.expected - s.n;
    // Only a last segment may carry padding; a non-last one that overruns the packet is corrupt.
    if ((!end && chunk >= want) || (end && chunk < want)) {
      ++stats_.malformed;
      s.in_progress = false;
      return;
    }
    const std::size_t take = chunk < want ? chunk : want;
    for (std::size_t i = 0; i < take; ++i) {
      s.buf[s.n + i] = f.data[1 + i];
    }
    s.n += take;
    s.next_index = static_cast<std::uint8_t>((index + 1U) & kTailIndexMask);
    s.in_progress = !end;
    if (!end) {
      return;
    }
    auto p = parse_packet(Span<const std::uint8_t>(s.buf.data(), s.n));
    if (!p) {
      ++stats_.bad_crc;
      return;
    }
    const SeqVerdict v = s.seq.push(p->seq);
    if (v == SeqVerdict::kDuplicate) {
      ++stats_.duplicate_packets;
      return;
    }
    if (v == SeqVerdict::kGap) {
      stats_.lost_packets += gap_of(s);
    }
    p->late = v == SeqVerdict::kLate;
    stats_.late_packets += p->late ? 1U : 0U;
    ++stats_.packets;
    CanPacket out;
    out.from = *id;
    out.packet = *p;
    on_packet(static_cast<const CanPacket&>(out));
  }

  [[nodiscard]] const CanStats& stats() const noexcept { return stats_; }
  /// Sequence statistics of one sender, if it holds a slot.
  [[nodiscard]] const SeqStats* seq_stats(std::uint16_t can_id) const noexcept {
    for (const Slot& s : slots_) {
      if (s.used && s.can_id == can_id) {
        return &s.seq.stats();
      }
    }
    return nullptr;
  }

 private:
  struct Slot {
    std::array<std::uint8_t, kMaxPacketSize> buf{};
    std::size_t n = 0;
    std::size_t expected = 0;
    std::uint32_t last_use = 0;
    std::uint32_t lost_seen = 0;
    SeqTracker<std::uint8_t> seq{};
    std::uint16_t can_id = 0;
    std::uint8_t next_index = 0;
    bool used = false;
    bool in_progress = false;
  };

  static std::uint32_t gap_of(Slot& s) noexcept {
    const std::uint32_t now = s.seq.stats().lost;
    const std::uint32_t d = now - s.lost_seen;
    s.lost_seen = now;
    return d;
  }

  Slot& slot_for(std::uint16_t can_id) noexcept {
    Slot* victim = &slots_[0];
    for (Slot& s : slots_) {
      if (s.used && s.can_id == can_id) {
        return s;
      }
    }
    for (Slot& s : slots_) {
      if (!s.used) {
        victim = &s;
        break;
      }
      if (s.last_use < victim->last_use) {
        victim = &s;
      }
    }
    if (victim->used && victim->in_progress) {
      ++stats_.evicted;
    }
    victim->used = true;
    victim->can_id = can_id;
    victim->in_progress = false;
    victim->n = 0;
    victim->lost_seen = 0;
    victim->seq.reset();
    return *victim;
  }

  std::array<Slot, kSlots> slots_{};
  CanStats stats_{};
  std::uint32_t clock_ = 0;
};

}  // namespace legcal::proto
