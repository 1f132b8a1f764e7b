#include "legcal/link/links.hpp"

#include <atomic>
#include <chrono>
#include <cstring>

#include <sys/random.h>

#include "legcal/link/local_socket.hpp"

namespace legcal::link {

std::uint64_t mono_now_us() noexcept {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
          .count());
}

std::uint64_t unix_now_us() noexcept {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count());
}

std::uint8_t random_link_seq() noexcept {
  std::uint8_t b = 0;
  if (::getrandom(&b, 1, GRND_NONBLOCK) == 1) {
    return b;
  }
  // No entropy yet (early boot) or no getrandom: the clock's low bits, mixed with a per-process counter so that
  // links opened in the same microsecond differ.
  static std::atomic<std::uint32_t> counter{0};
  const std::uint64_t x = mono_now_us() * 0x9E3779B97F4A7C15ULL + counter.fetch_add(1) * 0xBF58476D1CE4E5B9ULL;
  return static_cast<std::uint8_t>(x >> 56U);
}

void Packet::to_frame(std::vector<std::uint8_t>* out) const {
  out->clear();
  out->reserve(proto::kSyncSize + size);
  out->push_back(proto::kSync0);
  out->push_back(proto::kSync1);
  out->insert(out->end(), bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(size));
}

Packet Packet::from_view(const proto::PacketView& v, std::uint64_t rx_us) noexcept {
  Packet p;
  p.id = v.id;
  p.version = v.version;
  p.seq = v.seq;
  p.late = v.late;
  p.rx_us = rx_us;
  // The view's payload sits kPacketHeaderSize bytes into the packet it was parsed from, whether the view came
  // from a frame (sync bytes before it) or a bare packet (CAN).
  const std::uint8_t* start = v.payload.data() - proto::kPacketHeaderSize;
  p.size = proto::kPacketOverhead + v.payload.size();
  std::memcpy(p.bytes.data(), start, p.size);
  return p;
}

// ---------------------------------------------------------------------------------------------------------------

Expected<void, LinkFailure> HidLink::open() {
  decoder_ = proto::HidReportDecoder(proto::kHidReportIdIn);
  restart_tx_seq();
  return transport_->open();
}

Expected<void, LinkFailure> HidLink::send_packet(Span<const std::uint8_t> packet) {
  if (!transport_->is_open()) {
    return fail(LinkError::kNotOpen, "link not open");
  }
  std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
  if (packet.size() + proto::kSyncSize > frame.size()) {
    return fail(LinkError::kEncode, "packet too long");
  }
  frame[0] = proto::kSync0;
  frame[1] = proto::kSync1;
  std::memcpy(frame.data() + proto::kSyncSize, packet.data(), packet.size());
  std::array<std::uint8_t, proto::hid_reports_for(proto::kMaxFrameSize) * proto::kHidReportSize> reports{};
  const auto n = proto::encode_hid_reports(proto::kHidReportIdOut,
                                           Span<const std::uint8_t>(frame.data(), packet.size() + proto::kSyncSize),
                                           Span<std::uint8_t>(reports));
  if (!n) {
    return fail(LinkError::kEncode, proto::to_string(n.error()));
  }
  for (std::size_t i = 0; i < *n; ++i) {
    auto w =
        transport_->write(Span<const std::uint8_t>(reports.data() + i * proto::kHidReportSize, proto::kHidReportSize));
    if (!w) {
      return w;
    }
    ++reports_tx_;
  }
  ++packets_tx_;
  return {};
}

Expected<std::size_t, LinkFailure> HidLink::poll(std::vector<Packet>* out, int timeout_ms) {
  if (!transport_->is_open()) {
    return fail(LinkError::kNotOpen, "link not open");
  }
  std::array<std::uint8_t, proto::kHidReportSize + 1> buf{};
  std::size_t delivered = 0;
  // After the first report, drain what is queued without waiting, so one poll takes a burst.
  for (int i = 0; i < 256; ++i) {
    const auto n = transport_->read(Span<std::uint8_t>(buf), i == 0 ? timeout_ms : 0);
    if (!n) {
      return make_unexpected(n.error());
    }
    if (*n == 0) {
      break;
    }
    const std::uint64_t now = mono_now_us();
    (void)decoder_.feed_report(Span<const std::uint8_t>(buf.data(), *n), [&](const proto::PacketView& v) {
      out->push_back(Packet::from_view(v, now));
      ++delivered;
    });
  }
  return delivered;
}

LinkStats HidLink::stats() const {
  LinkStats s;
  const proto::StreamStats& st = decoder_.stream_stats();
  s.packets_rx = st.packets;
  s.packets_tx = packets_tx_;
  s.units_rx = decoder_.hid_stats().reports;
  s.units_tx = reports_tx_;
  s.bad_units = decoder_.hid_stats().bad_reports;
  s.bad_crc = st.bad_crc;
  s.bytes_skipped = st.bytes_skipped;
  s.lost_packets = st.seq.lost;
  s.duplicates = st.seq.duplicates;
  s.late = st.seq.late;
  return s;
}

// ---------------------------------------------------------------------------------------------------------------

Expected<void, LinkFailure> CanLink::open() {
  reassembler_ = proto::CanReassembler<8>();
  node_id_ = options_.node_id;
  restart_tx_seq();
  return transport_->open();
}

Expected<void, LinkFailure> CanLink::send_to(Span<const std::uint8_t> packet, std::uint8_t node) {
  const auto id = proto::make_can_id(proto::CanPriority::kCommand, node, proto::Direction::kToHub);
  auto seg = proto::CanSegmenter::make(packet, id, options_.tx_format);
  if (!seg) {
    return fail(LinkError::kEncode, proto::to_string(seg.error()));
  }
  proto::CanFrame f;
  while (seg->next(&f)) {
    auto w = transport_->write(f);
    if (!w) {
      return w;
    }
    ++frames_tx_;
  }
  return {};
}

Expected<void, LinkFailure> CanLink::send_packet(Span<const std::uint8_t> packet) {
  if (!transport_->is_open()) {
    return fail(LinkError::kNotOpen, "link not open");
  }
  if (node_id_ != 0) {
    auto r = send_to(packet, node_id_);
    if (r) {
      ++packets_tx_;
    }
    return r;
  }
  // Node not known yet: the transport carries one hub, so every node id reaches it and only it answers.
  for (std::uint8_t n = proto::kMinNodeId; n <= proto::kMaxNodeId; ++n) {
    auto r = send_to(packet, n);
    if (!r) {
      return r;
    }
  }
  ++packets_tx_;
  return {};
}

Expected<std::size_t, LinkFailure> CanLink::poll(std::vector<Packet>* out, int timeout_ms) {
  if (!transport_->is_open()) {
    return fail(LinkError::kNotOpen, "link not open");
  }
  std::size_t delivered = 0;
  proto::CanFrame f;
  for (int i = 0; i < 512; ++i) {
    const auto got = transport_->read(&f, i == 0 ? timeout_ms : 0);
    if (!got) {
      return make_unexpected(got.error());
    }
    if (!*got) {
      break;
    }
    const auto parts = proto::parse_can_id(f.id);
    if (parts && (parts->direction != proto::Direction::kToHost || (node_id_ != 0 && parts->node_id != node_id_))) {
      ++other_nodes_;
      continue;
    }
    const std::uint64_t now = mono_now_us();
    reassembler_.push(f, [&](const proto::CanPacket& cp) {
      if (node_id_ == 0) {
        node_id_ = cp.from.node_id;
      }
      out->push_back(Packet::from_view(cp.packet, now));
      ++delivered;
    });
  }
  return delivered;
}

LinkStats CanLink::stats() const {
  const proto::CanStats& c = reassembler_.stats();
  LinkStats s;
  s.packets_rx = c.packets;
  s.packets_tx = packets_tx_;
  s.units_rx = c.frames;
  s.units_tx = frames_tx_;
  s.bad_units = c.foreign + c.malformed + c.orphans + c.lost_segments;
  s.bad_crc = c.bad_crc;
  s.lost_packets = c.lost_packets;
  s.duplicates = c.duplicate_packets + c.duplicate_segments;
  s.late = c.late_packets;
  s.kernel_drops = transport_->kernel_drops();
  return s;
}

std::string CanLink::describe() const {
  return transport_->describe() + (node_id_ != 0 ? " node " + std::to_string(node_id_) : std::string(" node ?"));
}

// ---------------------------------------------------------------------------------------------------------------
// Local transport (the sim hub's socket).

namespace {

class SimReportTransport final : public ReportTransport {
 public:
  explicit SimReportTransport(std::string path) : path_(std::move(path)) {}
  Expected<void, LinkFailure> open() override {
    auto fd = seqpacket_connect(path_);
    if (!fd) {
      return make_unexpected(fd.error());
    }
    fd_ = std::move(*fd);
    return {};
  }
  void close() noexcept override { fd_.reset(); }
  bool is_open() const noexcept override { return fd_.valid(); }
  Expected<void, LinkFailure> write(Span<const std::uint8_t> report) override {
    return datagram_send(fd_, report, 200);
  }
  Expected<std::size_t, LinkFailure> read(Span<std::uint8_t> buf, int timeout_ms) override {
    return datagram_recv(fd_, buf, timeout_ms);
  }
  std::string describe() const override { return "sim-hid:" + path_; }

 private:
  std::string path_;
  Fd fd_;
};

class SimFrameTransport final : public FrameTransport {
 public:
  explicit SimFrameTransport(std::string path) : path_(std::move(path)) {}
  Expected<void, LinkFailure> open() override {
    auto fd = seqpacket_connect(path_);
    if (!fd) {
      return make_unexpected(fd.error());
    }
    fd_ = std::move(*fd);
    return {};
  }
  void close() noexcept override { fd_.reset(); }
  bool is_open() const noexcept override { return fd_.valid(); }
  Expected<void, LinkFailure> write(const proto::CanFrame& f) override {
    std::array<std::uint8_t, kMaxCanDatagram> buf{};
    const std::size_t n = encode_can_datagram(f, Span<std::uint8_t>(buf));
    return datagram_send(fd_, Span<const std::uint8_t>(buf.data(), n), 200);
  }
  Expected<bool, LinkFailure> read(proto::CanFrame* f, int timeout_ms) override {
    std::array<std::uint8_t, kMaxCanDatagram + 1> buf{};
    for (;;) {
      const auto n = datagram_recv(fd_, Span<std::uint8_t>(buf), timeout_ms);
      if (!n) {
        return make_unexpected(n.error());
      }
      if (*n == 0) {
        return false;
      }
      if (decode_can_datagram(Span<const std::uint8_t>(buf.data(), *n), f)) {
        return true;
      }
      ++bad_;  // not a CAN frame: dropped, as a CAN controller drops a frame with a bad CRC
      timeout_ms = 0;
    }
  }
  std::string describe() const override { return "sim-can:" + path_; }

 private:
  std::string path_;
  Fd fd_;
  std::uint64_t bad_ = 0;
};

}  // namespace

std::unique_ptr<Link> make_sim_hid_link(const std::string& socket_path) {
  return std::make_unique<HidLink>(std::make_unique<SimReportTransport>(socket_path));
}

std::unique_ptr<Link> make_sim_can_link(const std::string& socket_path, proto::CanFormat tx_format) {
  CanLinkOptions o;
  o.tx_format = tx_format;
  return std::make_unique<CanLink>(std::make_unique<SimFrameTransport>(socket_path), o);
}

}  // namespace legcal::link
