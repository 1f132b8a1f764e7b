// SocketCanPort on real CAN controller drivers: two SJA1000s (QEMU's kvaser_pci, driver sja1000 + kvaser_pci) on
// one emulated bus, can0 and can1 at 1 Mbit/s, set up by tests/hil/init for the hil.can_sja1000 boot. QEMU moves a
// frame to the other controller at once, with no bit timing, so a sender that keeps the TX queue full overruns
// the receiver's 64-byte RX FIFO, as on a loaded real bus; a sender with a few frames in flight loses none.
#include <array>
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "hil_util.hpp"
#include "legcal/hal/linux/socket_can_port.hpp"
#include "legcal/proto/can.hpp"
#include "legcal/proto/frame.hpp"

namespace legcal::hil {
namespace {

using hal::linux_port::SocketCanPort;
using proto::CanFormat;
using proto::CanFrame;

std::unique_ptr<SocketCanPort> open_port(const char* ifname) {
  int err = 0;
  auto p = SocketCanPort::open(ifname, &err);
  EXPECT_TRUE(p.has_value()) << ifname << ": " << hal::to_string(p.error()) << " errno " << err;
  return p ? std::move(*p) : nullptr;
}

std::uint64_t stat_of(const char* ifname, const char* counter) {
  std::ifstream f(std::string("/sys/class/net/") + ifname + "/statistics/" + counter);
  std::uint64_t v = 0;
  f >> v;
  return v;
}

bool have_both() {
  return exists("/sys/class/net/can0") && exists("/sys/class/net/can1");
}

struct Transfer {
  std::uint32_t sent = 0;
  std::uint32_t received = 0;
  std::uint32_t lost = 0;          ///< sequence numbers never seen
  std::uint32_t out_of_order = 0;  ///< a number below the next one expected
  std::uint32_t busy = 0;          ///< kBusy from send (TX queue full)
  std::uint64_t rx_overruns = 0;   ///< the receiving controller's RX FIFO overruns (driver statistics)
  std::uint64_t tx_dropped = 0;    ///< the sending interface's tx_dropped (queue discipline or driver)
  std::uint64_t rx_dropped = 0;    ///< the receiving interface's rx_dropped
  std::uint64_t tx_packets = 0;    ///< frames the sending controller put on the bus
  std::uint64_t rx_packets = 0;    ///< frames the receiving controller's driver took from its FIFO
  std::uint32_t socket_drops = 0;  ///< frames the kernel dropped at the receiving socket (queue full)
  double seconds = 0;
};

constexpr std::uint16_t kMarkerId = 0x322;

enum class Pacing : std::uint8_t {
  kBurst,        ///< write all frames (until the kernel says busy), then read
  kInterleaved,  ///< unpaced writes, but the reader takes what has arrived after every write
  kWindow,       ///< at most `window` frames sent and not yet received
};

/// Sends count 8-byte frames from tx to rx, each carrying its number; frames not seen within 0.5 s are lost.
Transfer transfer(SocketCanPort& tx, SocketCanPort& rx, const char* tx_if, const char* rx_if, std::uint32_t count,
                  Pacing pacing, std::uint32_t window = 0) {
  Transfer t;
  const std::uint32_t drops_before = rx.dropped_frames();
  const std::uint64_t overruns_before = stat_of(rx_if, "rx_over_errors");
  const std::uint64_t rx_dropped_before = stat_of(rx_if, "rx_dropped");
  const std::uint64_t tx_dropped_before = stat_of(tx_if, "tx_dropped");
  const std::uint64_t tx_packets_before = stat_of(tx_if, "tx_packets");
  const std::uint64_t rx_packets_before = stat_of(rx_if, "rx_packets");
  std::uint32_t next = 0;  // the number expected next
  const auto take = [&](const CanFrame& f) {
    if (f.id == kMarkerId) {
      return;
    }
    std::uint32_t n = 0;
    std::memcpy(&n, f.data.data(), sizeof n);
    ++t.received;
    if (n < next) {
      ++t.out_of_order;
      return;
    }
    t.lost += n - next;
    next = n + 1;
  };
  const double start = now_s();
  double last_rx = start;
  while (true) {
    const std::uint32_t turn_start = t.sent;
    while (t.sent < count && (pacing != Pacing::kWindow || next + window > t.sent) &&
           (pacing != Pacing::kInterleaved || t.sent == turn_start)) {
      CanFrame f;
      f.id = 0x321;
      f.len = 8;
      std::memcpy(f.data.data(), &t.sent, sizeof t.sent);
      const auto r = tx.send(f);
      if (!r) {
        EXPECT_EQ(r.error(), hal::Error::kBusy) << "errno " << tx.last_errno();
        ++t.busy;
        break;
      }
      ++t.sent;
    }
    // Take everything that has arrived.
    bool any = false;
    for (;;) {
      CanFrame got;
      const auto r = rx.receive(&got);
      EXPECT_TRUE(r.has_value());
      if (!r || !*r) {
        break;
      }
      take(got);
      any = true;
    }
    if (any) {
      last_rx = now_s();
      continue;
    }
    if (now_s() - last_rx > 0.5) {
      if (t.sent == count) {
        break;  // quiet for 0.5 s after the last frame: whatever is missing is lost
      }
      // Paced sender stuck waiting for frames that will not come: give them up and go on.
      t.lost += t.sent - next;
      next = t.sent;
      last_rx = now_s();
    }
  }
  t.lost += t.sent - next;
  t.seconds = last_rx - start;
  t.rx_overruns = stat_of(rx_if, "rx_over_errors") - overruns_before;
  t.rx_dropped = stat_of(rx_if, "rx_dropped") - rx_dropped_before;
  t.tx_dropped = stat_of(tx_if, "tx_dropped") - tx_dropped_before;
  t.tx_packets = stat_of(tx_if, "tx_packets") - tx_packets_before;
  t.rx_packets = stat_of(rx_if, "rx_packets") - rx_packets_before;
  // The kernel's drop count travels with the next frame queued after the drops: a marker frame brings it.
  CanFrame marker;
  marker.id = kMarkerId;
  if (wait_until([&] { return tx.send(marker).has_value(); }, 2.0)) {
    CanFrame got;
    wait_until([&] { return or_default(rx.receive(&got), false) && got.id == kMarkerId; }, 2.0);
  }
  t.socket_drops = rx.dropped_frames() - drops_before;
  return t;
}

void print(const char* what, const Transfer& t) {
  std::printf("[hil] SJA1000 1 Mbit/s, %s: %u sent (%" PRIu64 " on the bus, %" PRIu64
              " tx_dropped, %u busy), "
              "%u received (driver rx_packets %" PRIu64
              ", %u dropped at the socket), %u lost, %u out of order, %" PRIu64 " RX FIFO overruns, %" PRIu64
              " rx_dropped; %.0f frames/s\n",
              what, t.sent, t.tx_packets, t.tx_dropped, t.busy, t.received, t.rx_packets, t.socket_drops, t.lost,
              t.out_of_order, t.rx_overruns, t.rx_dropped, t.received / t.seconds);
}

TEST(HilSja1000, ClassicFramesBothWays) {
  HIL_REQUIRE(have_both(), "can0 and can1 (kvaser_pci)");
  auto a = open_port("can0");
  auto b = open_port("can1");
  ASSERT_TRUE(a && b);
  EXPECT_FALSE(a->fd_capable());
  CanFrame f;
  f.id = 0x7E1;
  f.len = 8;
  f.data = {1, 2, 3, 4, 5, 6, 7, 8};
  CanFrame fd = f;
  fd.format = CanFormat::kFd;
  EXPECT_EQ(a->send(fd).error(), hal::Error::kInvalidArgument);
  for (auto* pair : {&a, &b}) {
    SocketCanPort& tx = **pair;
    SocketCanPort& rx = pair == &a ? *b : *a;
    ASSERT_TRUE(tx.send(f).has_value()) << "errno " << tx.last_errno();
    CanFrame got;
    bool received = false;
    wait_until([&] { return (received = or_default(rx.receive(&got), false)); }, 2.0);
    ASSERT_TRUE(received);
    EXPECT_EQ(got.id, f.id);
    EXPECT_EQ(got.len, f.len);
    EXPECT_EQ(got.data, f.data);
    ++f.id;
  }
}

TEST(HilSja1000, ProtocolPacketWithPacedSegments) {
  HIL_REQUIRE(have_both(), "can0 and can1 (kvaser_pci)");
  auto a = open_port("can0");
  auto b = open_port("can1");
  ASSERT_TRUE(a && b);
  for (std::uint32_t seq = 0; seq < 20; ++seq) {
    std::array<std::uint8_t, proto::kMaxPacketSize> packet{};
    const auto size = proto::encode_packet(test_sample(seq), static_cast<std::uint8_t>(seq),
                                           Span<std::uint8_t>(packet.data(), packet.size()));
    ASSERT_TRUE(size.has_value());
    const std::uint16_t id = proto::make_can_id(proto::CanPriority::kSample, 9, proto::Direction::kToHost);
    auto seg = proto::CanSegmenter::make(Span<const std::uint8_t>(packet.data(), *size), id, CanFormat::kClassic);
    ASSERT_TRUE(seg.has_value());
    proto::CanReassembler<> reassembler;
    int delivered = 0;
    CanFrame f;
    // One segment in flight at a time (the paced sender at its strictest).
    while (seg->next(&f)) {
      ASSERT_TRUE(a->send(f).has_value());
      CanFrame got;
      bool received = false;
      wait_until([&] { return (received = or_default(b->receive(&got), false)); }, 2.0);
      ASSERT_TRUE(received);
      reassembler.push(got, [&](const proto::CanPacket& p) {
        ++delivered;
        const auto m = proto::decode<proto::SampleFrame>(p.packet);
        ASSERT_TRUE(m.has_value());
        EXPECT_EQ(m->sample_seq, seq);
      });
    }
    ASSERT_EQ(delivered, 1) << "packet " << seq;
    EXPECT_EQ(reassembler.stats().malformed + reassembler.stats().lost_segments, 0U);
  }
}

TEST(HilSja1000, UnpacedBurstThenPacedSender) {
  HIL_REQUIRE(have_both(), "can0 and can1 (kvaser_pci)");
  auto a = open_port("can0");
  auto b = open_port("can1");
  ASSERT_TRUE(a && b);
  constexpr std::uint32_t kFrames = 2000;
  // Unpaced: whatever is lost is reported, not asserted (it depends on how QEMU schedules the two devices). A
  // burst written before the reader runs overflows the reader's socket queue (the kernel counts those drops);
  // unpaced writes with the reader draining between them show what the controllers and drivers lose.
  const Transfer burst = transfer(*a, *b, "can0", "can1", kFrames, Pacing::kBurst);
  print("unpaced burst, then read", burst);
  EXPECT_EQ(burst.sent, kFrames);
  EXPECT_EQ(burst.lost, burst.socket_drops + (burst.rx_packets < kFrames ? kFrames - burst.rx_packets : 0))
      << "every lost frame is either dropped at the socket or never reached the driver";
  const Transfer unpaced = transfer(*a, *b, "can0", "can1", kFrames, Pacing::kInterleaved);
  print("unpaced, reader draining", unpaced);
  // Paced: a few frames in flight, the way the firmware's CAN link sends; nothing may be lost.
  for (const std::uint32_t window : {1U, 4U}) {
    const Transfer paced = transfer(*a, *b, "can0", "can1", kFrames, Pacing::kWindow, window);
    char what[48];
    std::snprintf(what, sizeof what, "paced, %u in flight", window);
    print(what, paced);
    EXPECT_EQ(paced.received, kFrames);
    EXPECT_EQ(paced.lost, 0U);
    EXPECT_EQ(paced.out_of_order, 0U);
    EXPECT_EQ(paced.rx_overruns, 0U);
    EXPECT_EQ(paced.socket_drops, 0U);
  }
}

}  // namespace
}  // namespace legcal::hil
