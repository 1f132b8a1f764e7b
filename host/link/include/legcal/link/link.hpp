// One interface for every way a hub reaches the host: USB-HID (hidapi), SocketCAN, and the local transport of the
// simulated hub (AF_UNIX SOCK_SEQPACKET, HID or CAN flavour). A Link carries protocol packets (frame.hpp); the
// HID and CAN mappings and their decoders live below it, so the session never sees reports or CAN frames.
//
// Threading: a Link is used from one thread at a time (the device's connection thread). Errors are values.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "legcal/proto/frame.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::link {

enum class LinkError : std::uint8_t {
  kNotOpen,       ///< send or poll before open() succeeded
  kOpenFailed,    ///< the device or socket could not be opened (absent, permission, refused)
  kDisconnected,  ///< the device went away (unplug, peer closed, interface down): reopen to continue
  kIo,            ///< a read or write failed in a way that may pass (buffer full, interrupted)
  kEncode,        ///< the message does not fit the protocol (a bug in the caller)
  kUnavailable,   ///< this transport is not available on this host (library or kernel feature missing)
};

[[nodiscard]] constexpr const char* to_string(LinkError e) noexcept {
  switch (e) {
    case LinkError::kNotOpen: return "not_open";
    case LinkError::kOpenFailed: return "open_failed";
    case LinkError::kDisconnected: return "disconnected";
    case LinkError::kIo: return "io";
    case LinkError::kEncode: return "encode";
    case LinkError::kUnavailable: return "unavailable";
  }
  return "unknown";
}

struct LinkFailure {
  LinkError code = LinkError::kIo;
  std::string message;
};

[[nodiscard]] inline Unexpected<LinkFailure> fail(LinkError code, std::string message) {
  return make_unexpected(LinkFailure{code, std::move(message)});
}

/// One checked packet as received. Fixed storage: the ingest path does not allocate per packet.
struct Packet {
  proto::MsgId id = proto::MsgId::kStartStream;
  std::uint8_t version = 0;
  std::uint8_t seq = 0;
  bool late = false;        ///< arrived after a newer packet of its sender
  std::uint64_t rx_us = 0;  ///< host monotonic clock (steady_clock) when the link delivered it
  std::size_t size = 0;     ///< bytes used in bytes
  std::array<std::uint8_t, proto::kMaxPacketSize> bytes{};  ///< the whole packet, len .. CRC-16

  [[nodiscard]] Span<const std::uint8_t> payload() const noexcept {
    return Span<const std::uint8_t>(bytes.data() + proto::kPacketHeaderSize, size - proto::kPacketOverhead);
  }
  /// The packet as a byte-stream frame (sync bytes + packet), the form recordings store.
  void to_frame(std::vector<std::uint8_t>* out) const;
  static Packet from_view(const proto::PacketView& v, std::uint64_t rx_us) noexcept;
};

template <typename M>
[[nodiscard]] Expected<M, proto::Error> decode(const Packet& p) noexcept {
  if (p.id != proto::MessageTraits<M>::kId) {
    return make_unexpected(proto::Error::kUnknownMessage);
  }
  return proto::decode_payload<M>(p.version, p.payload());
}

struct LinkStats {
  std::uint64_t packets_rx = 0;
  std::uint64_t packets_tx = 0;
  std::uint64_t units_rx = 0;   ///< HID reports or CAN frames received
  std::uint64_t units_tx = 0;   ///< HID reports or CAN frames sent
  std::uint64_t bad_units = 0;  ///< reports with a wrong id or length, malformed CAN frames, foreign CAN ids
  std::uint64_t bad_crc = 0;    ///< frames or reassembled packets whose CRC-16 failed
  std::uint64_t bytes_skipped = 0;
  std::uint64_t lost_packets = 0;  ///< link sequence gaps (packets lost on the wire or in a host queue)
  std::uint64_t duplicates = 0;
  std::uint64_t late = 0;
  std::uint64_t kernel_drops = 0;  ///< frames the kernel dropped, its receive queue full (SocketCAN; 0 elsewhere)
};

/// Monotonic host time in microseconds (steady_clock), the clock of Packet::rx_us.
[[nodiscard]] std::uint64_t mono_now_us() noexcept;
/// Wall-clock time in microseconds since the Unix epoch.
[[nodiscard]] std::uint64_t unix_now_us() noexcept;
/// A random link sequence number (getrandom; a clock-and-counter mix where that fails), where a link's counter
/// starts.
[[nodiscard]] std::uint8_t random_link_seq() noexcept;

/// The link sequence counter starts at a random value on every link and again on every open(): the hub's stream
/// decoder drops a packet that repeats the previous packet's seq as a duplicate, and a hub that stayed powered
/// across a daemon restart (or a reconnect without a bus reset, as on CAN) still holds the seq of the old
/// connection's last command. A counter starting at 0 each time loses the new connection's first command whenever
/// the old connection's last one carried 0 too (after 1, 257, ... commands); a random start makes it 1 in 256
/// per (re)connection, and the handshake retries GetDeviceInfo.
class Link {
 public:
  Link() noexcept : tx_seq_(random_link_seq()) {}
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;
  virtual ~Link() = default;

  [[nodiscard]] virtual Expected<void, LinkFailure> open() = 0;
  virtual void close() noexcept = 0;
  [[nodiscard]] virtual bool is_open() const noexcept = 0;
  /// Sends one packet (len .. CRC-16, as proto::encode_packet writes it).
  [[nodiscard]] virtual Expected<void, LinkFailure> send_packet(Span<const std::uint8_t> packet) = 0;
  /// Waits up to timeout_ms for input, then appends every packet decoded from what arrived (possibly none).
  [[nodiscard]] virtual Expected<std::size_t, LinkFailure> poll(std::vector<Packet>* out, int timeout_ms) = 0;
  [[nodiscard]] virtual LinkStats stats() const = 0;
  /// "sim-hid:/run/legcal/sim/a.hid.sock", "hidraw:/dev/hidraw3", "socketcan:can0:5": for logs and status.
  [[nodiscard]] virtual std::string describe() const = 0;

  /// Encodes m with the next link sequence number and sends it; returns that sequence number, which an Ack or
  /// Nack names in command_seq.
  template <typename M>
  [[nodiscard]] Expected<std::uint8_t, LinkFailure> send(const M& m) {
    std::array<std::uint8_t, proto::kMaxPacketSize> buf{};
    const std::uint8_t seq = tx_seq_;
    const auto n = proto::encode_packet(m, seq, Span<std::uint8_t>(buf));
    if (!n) {
      return fail(LinkError::kEncode, proto::to_string(n.error()));
    }
    auto r = send_packet(Span<const std::uint8_t>(buf.data(), *n));
    if (!r) {
      return make_unexpected(r.error());
    }
    tx_seq_ = static_cast<std::uint8_t>(tx_seq_ + 1U);
    return seq;
  }
  /// The sequence number the next send() uses.
  [[nodiscard]] std::uint8_t tx_seq() const noexcept { return tx_seq_; }

 protected:
  /// A new connection on the same link object: a fresh random start (the concrete open() calls it).
  void restart_tx_seq() noexcept { tx_seq_ = random_link_seq(); }

 private:
  std::uint8_t tx_seq_;
};

}  // namespace legcal::link
