#include "fake_hub.hpp"

#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <thread>
#include <vector>

#include <unistd.h>

#include "legcal/link/local_socket.hpp"
#include "legcal/proto/can.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/hid.hpp"

namespace legcal::fakehub {

namespace {

std::uint64_t mono_us() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
          .count());
}

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

}  // namespace

struct FakeHub::Impl {
  Options o;
  sim::SimConfig sim_config;
  bool can = false;
  sim::SimOutput sim;
  proto::DeviceInfo info;
  link::Fd listener;
  link::Fd conn;
  // Per connection ("power cycle" on replug).
  std::uint64_t boot_us = 0;
  bool streaming = false;
  std::uint64_t stream_start_hub_us = 0;
  std::uint64_t next_sample = 0;
  std::uint8_t tx_seq = 0;
  std::map<std::uint16_t, std::uint8_t> can_tx_seq;
  proto::HidReportDecoder hid_rx{proto::kHidReportIdOut};
  proto::CanReassembler<4> can_rx{};
  // Kept across power cycles, like the hub's NV storage.
  std::vector<std::uint8_t> stored;  ///< the record as sent (150 bytes), empty until the first SetLeverArms
  std::uint64_t sets = 0;
  bool unplugged_once = false;

  std::uint64_t hub_now_us() const {
    return static_cast<std::uint64_t>(static_cast<double>(mono_us() - boot_us) * o.speed);
  }

  void send_packet(Span<const std::uint8_t> packet, proto::MsgId id) {
    if (!can) {
      std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
      frame[0] = proto::kSync0;
      frame[1] = proto::kSync1;
      std::memcpy(frame.data() + 2, packet.data(), packet.size());
      std::array<std::uint8_t, 5 * proto::kHidReportSize> reports{};
      const auto n =
          proto::encode_hid_reports(proto::kHidReportIdIn, Span<const std::uint8_t>(frame.data(), packet.size() + 2),
                                    Span<std::uint8_t>(reports));
      for (std::size_t i = 0; n && i < *n; ++i) {
        (void)link::datagram_send(
            conn, Span<const std::uint8_t>(reports.data() + i * proto::kHidReportSize, proto::kHidReportSize), 1000);
      }
      return;
    }
    const auto can_id = proto::make_can_id(proto::priority_of(id), o.can_node, proto::Direction::kToHost);
    auto seg = proto::CanSegmenter::make(packet, can_id, o.can_fd ? proto::CanFormat::kFd : proto::CanFormat::kClassic);
    proto::CanFrame f;
    while (seg && seg->next(&f)) {
      std::array<std::uint8_t, link::kMaxCanDatagram> d{};
      const std::size_t n = link::encode_can_datagram(f, Span<std::uint8_t>(d));
      (void)link::datagram_send(conn, Span<const std::uint8_t>(d.data(), n), 1000);
    }
  }

  template <typename M>
  void send(const M& m) {
    std::array<std::uint8_t, proto::kMaxPacketSize> buf{};
    const proto::MsgId id = proto::MessageTraits<M>::kId;
    // HID: one seq counter for the link; CAN: one per identifier (can.hpp).
    std::uint8_t* seq = &tx_seq;
    if (can) {
      seq = &can_tx_seq[proto::make_can_id(proto::priority_of(id), o.can_node, proto::Direction::kToHost)];
    }
    const auto n = proto::encode_packet(m, *seq, Span<std::uint8_t>(buf));
    *seq = static_cast<std::uint8_t>(*seq + 1U);
    if (n) {
      send_packet(Span<const std::uint8_t>(buf.data(), *n), id);
    }
  }

  void ack(proto::MsgId cmd, std::uint8_t seq) { send(proto::Ack{cmd, seq, hub_now_us()}); }
  void nack(proto::MsgId cmd, std::uint8_t seq, proto::NackReason r) { send(proto::Nack{cmd, seq, r, 0}); }

  void handle(const proto::PacketView& p, Stats& stats) {
    switch (p.id) {
      case proto::MsgId::kGetDeviceInfo:
        send(info);
        ack(p.id, p.seq);
        return;
      case proto::MsgId::kStartStream:
        if (!streaming) {
          streaming = true;
          stream_start_hub_us = hub_now_us();
          next_sample =
              static_cast<std::uint64_t>(std::ceil(static_cast<double>(stream_start_hub_us) * 1e-6 * o.rate_hz));
        }
        ack(p.id, p.seq);
        send(info);  // "once when streaming starts"
        return;
      case proto::MsgId::kStopStream:
        streaming = false;
        ack(p.id, p.seq);
        return;
      case proto::MsgId::kTimeSync: ack(p.id, p.seq); return;
      case proto::MsgId::kSetLeverArms: {
        ++sets;
        stats.sets_received.fetch_add(1);
        const auto m = proto::decode<proto::SetLeverArms>(p);
        if (!m) {
          nack(
              p.id, p.seq,
              m.error() == proto::Error::kBadValue ? proto::NackReason::kBadRecordCrc : proto::NackReason::kBadPayload);
          return;
        }
        if (o.drop_first_set && sets == 1) {
          return;
        }
        if (o.nack == NackMode::kAlways) {
          nack(p.id, p.seq, proto::NackReason::kStorageFailure);
          return;
        }
        if (o.nack == NackMode::kRefuse) {
          nack(p.id, p.seq, proto::NackReason::kInvalidState);
          return;
        }
        if (o.nack == NackMode::kOnce && sets == 1) {
          nack(p.id, p.seq, proto::NackReason::kBusy);
          return;
        }
        stored.assign(p.payload.begin(), p.payload.begin() + proto::kLeverArmsSize);
        stats.stored_generation.store(m->record.generation);
        stats.sets_acked.fetch_add(1);
        ack(p.id, p.seq);
        return;
      }
      case proto::MsgId::kGetLeverArms: {
        proto::LeverArms rec;
        if (!stored.empty()) {
          auto r = proto::decode_payload<proto::LeverArms>(1, Span<const std::uint8_t>(stored));
          if (r) {
            rec = *r;
          }
        }
        if (o.corrupt_readback && !stored.empty()) {
          rec.lever_m[0] += 0.01F;  // a flash bit error the CRC of the re-encoded record does not reveal
        }
        send(rec);
        ack(p.id, p.seq);
        return;
      }
      default: nack(p.id, p.seq, proto::NackReason::kUnknownCommand); return;
    }
  }

  proto::SampleFrame sample(std::uint64_t k) const {
    proto::SampleFrame s;
    s.sample_seq = static_cast<std::uint32_t>(k);
    s.timestamp_us = static_cast<std::uint64_t>(std::llround(static_cast<double>(k) * 1e6 / o.rate_hz));
    s.hub_flags = proto::kHubTimeSynced;
    const std::size_t row = static_cast<std::size_t>(k % sim.rec.size());
    for (std::size_t i = 0; i < proto::kImuCount; ++i) {
      const io::ImuRow& r = sim.rec.rows[row][i];
      proto::ImuSample& m = s.imu[i];
      for (std::size_t c = 0; c < 3; ++c) {
        m.acc_mps2[c] = static_cast<float>(r.acc_mps2[c]);
        m.gyr_rad_s[c] = static_cast<float>(r.gyr_rad_s[c]);
        m.mag_ut[c] = static_cast<float>(r.mag_ut[c]);
      }
      for (std::size_t c = 0; c < 4; ++c) {
        m.quat_wxyz[c] = static_cast<float>(r.quat_wxyz[c]);
      }
      m.flags = proto::kImuPresent | proto::kImuFusionValid | proto::kImuMagValid;
    }
    return s;
  }

  void power_on() {
    boot_us = mono_us();
    streaming = false;
    next_sample = 0;
    tx_seq = 0;
    can_tx_seq.clear();
    hid_rx = proto::HidReportDecoder(proto::kHidReportIdOut);
    can_rx = proto::CanReassembler<4>();
  }
};

FakeHub::FakeHub(Options o) : impl_(std::make_unique<Impl>()) {
  impl_->o = std::move(o);
}
FakeHub::~FakeHub() {
  if (impl_ && impl_->listener.valid()) {
    ::unlink(impl_->o.socket_path.c_str());
  }
}

const sim::Truth& FakeHub::truth() const {
  return impl_->sim.truth;
}

nlohmann::json FakeHub::truth_json() const {
  return sim::truth_to_json(impl_->sim.truth, impl_->sim_config);
}

bool FakeHub::start(std::string* error) {
  Impl& h = *impl_;
  h.can = ends_with(h.o.socket_path, ".can.sock");
  if (!h.can && !ends_with(h.o.socket_path, ".hid.sock")) {
    *error = "socket path must end in .hid.sock or .can.sock";
    return false;
  }
  sim::SimConfig sc;
  sc.motion_type = h.o.motion_type;
  sc.seed = h.o.seed;
  sc.duration_s = h.o.sim_duration_s;
  sc.rate_hz = h.o.rate_hz;
  if (h.o.mems_noise) {
    sc.noise = sim::consumer_mems(h.o.rate_hz);
  }
  try {
    h.sim = sim::simulate(sc);
    h.sim_config = sc;
  } catch (const std::exception& e) {
    *error = std::string("simulate: ") + e.what();
    return false;
  }
  h.info.serial = h.o.serial;
  h.info.hw_version = 0x0100;
  h.info.fw_major = 0;
  h.info.fw_minor = 1;
  h.info.fw_patch = 0;
  for (std::size_t i = 0; i < proto::kImuCount; ++i) {
    h.info.imu_chip[i] = proto::ImuChip::kSimulated;
    h.info.imu_port[i] = static_cast<std::uint8_t>(i);
    h.info.imu_caps[i] = proto::kCapMag | proto::kCapQuat;
  }
  h.info.sample_rate_hz = static_cast<std::uint16_t>(h.o.rate_hz);
  h.info.acc_range_g = 16;
  h.info.gyr_range_dps = 2000;
  h.info.can_node_id = h.can ? h.o.can_node : 0;
  auto l = link::seqpacket_listen(h.o.socket_path, 0660);
  if (!l) {
    *error = l.error().message;
    return false;
  }
  h.listener = std::move(*l);
  h.power_on();
  return true;
}

void FakeHub::run() {
  Impl& h = *impl_;
  while (!stop_.load()) {
    if (!h.conn.valid()) {
      auto c = link::seqpacket_accept(h.listener, 50);
      if (c && c->valid()) {
        h.conn = std::move(*c);
        stats_.connections.fetch_add(1);
      }
      continue;
    }
    // Samples due by now, in a burst if this process was descheduled (their timestamps stay exact).
    if (h.streaming) {
      const double hub_s = static_cast<double>(h.hub_now_us()) * 1e-6;
      const auto due = static_cast<std::uint64_t>(hub_s * h.o.rate_hz);
      for (int burst = 0; h.next_sample <= due && burst < 500; ++burst) {
        h.send(h.sample(h.next_sample));
        ++h.next_sample;
        stats_.samples_sent.fetch_add(1);
      }
      if (h.o.unplug_after_s > 0.0 && !h.unplugged_once &&
          hub_s - static_cast<double>(h.stream_start_hub_us) * 1e-6 >= h.o.unplug_after_s) {
        // Unplug: the host sees its connection end and the socket vanish; the hub loses power (reboot).
        h.unplugged_once = true;
        stats_.unplugs.fetch_add(1);
        h.conn.reset();
        h.listener.reset();
        ::unlink(h.o.socket_path.c_str());
        std::this_thread::sleep_for(std::chrono::microseconds(static_cast<long long>(h.o.unplug_for_s * 1e6)));
        auto l = link::seqpacket_listen(h.o.socket_path, 0660);
        if (!l) {
          return;
        }
        h.listener = std::move(*l);
        h.power_on();
        continue;
      }
    }
    const double period_host_ms = 1000.0 / (h.o.rate_hz * h.o.speed);
    const int wait_ms = h.streaming ? std::max(0, static_cast<int>(period_host_ms)) : 20;
    std::array<std::uint8_t, 128> buf{};
    for (int i = 0; i < 64; ++i) {
      const auto n = link::datagram_recv(h.conn, Span<std::uint8_t>(buf), i == 0 ? wait_ms : 0);
      if (!n) {
        // The host went away (daemon restart): the hub stays powered and keeps its clock, but stops streaming
        // and starts its decoders afresh for the next host.
        h.conn.reset();
        h.streaming = false;
        h.hid_rx = proto::HidReportDecoder(proto::kHidReportIdOut);
        h.can_rx = proto::CanReassembler<4>();
        break;
      }
      if (*n == 0) {
        break;
      }
      if (!h.can) {
        (void)h.hid_rx.feed_report(Span<const std::uint8_t>(buf.data(), *n),
                                   [&](const proto::PacketView& p) { h.handle(p, stats_); });
        continue;
      }
      proto::CanFrame f;
      if (!link::decode_can_datagram(Span<const std::uint8_t>(buf.data(), *n), &f)) {
        continue;
      }
      const auto parts = proto::parse_can_id(f.id);
      if (!parts || parts->direction != proto::Direction::kToHub || parts->node_id != h.o.can_node) {
        continue;
      }
      h.can_rx.push(f, [&](const proto::CanPacket& cp) { h.handle(cp.packet, stats_); });
    }
  }
}

}  // namespace legcal::fakehub
