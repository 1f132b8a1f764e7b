// SocketCanPort against the kernel's CAN stack: vcan0 (CAN FD, mtu 72) and vcan1 (classic, mtu 16), set up by
// tests/hil/init for the hil.can_fd_vcan boot. Two sockets on one interface see each other's frames (vcan echoes
// a frame to every socket but its sender), so port a talks to port b.
#include "legcal/proto/can.hpp"

#include <array>
#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "hil_util.hpp"
#include "legcal/hal/linux/socket_can_port.hpp"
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

/// Waits up to 2 s for one frame.
bool receive_one(SocketCanPort& port, CanFrame* out) {
  bool got = false;
  wait_until(
      [&] {
        const auto r = port.receive(out);
        EXPECT_TRUE(r.has_value());
        got = r && *r;
        return got || !r;
      },
      2.0);
  return got;
}

CanFrame frame_of(std::uint16_t id, CanFormat format, std::uint8_t len, std::uint8_t seed) {
  CanFrame f;
  f.id = id;
  f.format = format;
  f.len = len;
  for (std::size_t i = 0; i < len; ++i) {
    f.data[i] = static_cast<std::uint8_t>(seed + 7 * i);
  }
  return f;
}

void expect_same(const CanFrame& got, const CanFrame& want) {
  EXPECT_EQ(got.id, want.id);
  EXPECT_EQ(got.len, want.len);
  EXPECT_EQ(got.format, want.format);
  EXPECT_EQ(got.data, want.data);
}

TEST(HilVcan, ClassicAndFdFramesBothWays) {
  HIL_REQUIRE(exists("/sys/class/net/vcan0"), "vcan0");
  auto a = open_port("vcan0");
  auto b = open_port("vcan0");
  ASSERT_TRUE(a && b);
  EXPECT_TRUE(a->fd_capable());
  const CanFrame frames[] = {
      frame_of(0x123, CanFormat::kClassic, 8, 1), frame_of(0x7FF, CanFormat::kClassic, 0, 0),
      frame_of(0x456, CanFormat::kFd, 64, 3),     frame_of(0x001, CanFormat::kFd, 12, 4),
      frame_of(0x2AA, CanFormat::kFd, 48, 5),
  };
  for (const CanFrame& f : frames) {
    for (auto* pair : {&a, &b}) {
      SocketCanPort& tx = **pair;
      SocketCanPort& rx = pair == &a ? *b : *a;
      ASSERT_TRUE(tx.send(f).has_value()) << "errno " << tx.last_errno();
      CanFrame got;
      ASSERT_TRUE(receive_one(rx, &got)) << "frame 0x" << std::hex << f.id << " not received";
      expect_same(got, f);
    }
  }
  // The sender does not see its own frame (no CAN_RAW_RECV_OWN_MSGS).
  CanFrame extra;
  const auto r = a->receive(&extra);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(*r);
  // Not a DLC length, and ids beyond 11 bits, are refused before the kernel sees them.
  EXPECT_EQ(a->send(frame_of(0x10, CanFormat::kFd, 13, 0)).error(), hal::Error::kInvalidArgument);
  EXPECT_EQ(a->send(frame_of(0x800, CanFormat::kClassic, 1, 0)).error(), hal::Error::kInvalidArgument);
}

TEST(HilVcan, ClassicOnlyInterfaceRefusesFdFrames) {
  HIL_REQUIRE(exists("/sys/class/net/vcan1"), "vcan1");
  auto a = open_port("vcan1");
  auto b = open_port("vcan1");
  ASSERT_TRUE(a && b);
  EXPECT_FALSE(a->fd_capable());
  EXPECT_EQ(a->send(frame_of(0x100, CanFormat::kFd, 16, 0)).error(), hal::Error::kInvalidArgument);
  const CanFrame f = frame_of(0x100, CanFormat::kClassic, 5, 9);
  ASSERT_TRUE(a->send(f).has_value());
  CanFrame got;
  ASSERT_TRUE(receive_one(*b, &got));
  expect_same(got, f);
}

/// Sends one SampleFrame packet segmented for the port's format and reassembles it on the other side.
void packet_round_trip(SocketCanPort& tx, SocketCanPort& rx, CanFormat format, std::uint32_t seq) {
  std::array<std::uint8_t, proto::kMaxPacketSize> packet{};
  const auto size = proto::encode_packet(test_sample(seq), static_cast<std::uint8_t>(seq),
                                         Span<std::uint8_t>(packet.data(), packet.size()));
  ASSERT_TRUE(size.has_value());
  const std::uint16_t id = proto::make_can_id(proto::CanPriority::kSample, 5, proto::Direction::kToHost);
  auto seg = proto::CanSegmenter::make(Span<const std::uint8_t>(packet.data(), *size), id, format);
  ASSERT_TRUE(seg.has_value());
  const std::size_t frames = seg->frame_count();
  proto::CanReassembler<> reassembler;
  int delivered = 0;
  CanFrame f;
  while (seg->next(&f)) {
    ASSERT_TRUE(tx.send(f).has_value()) << "errno " << tx.last_errno();
    CanFrame got;
    ASSERT_TRUE(receive_one(rx, &got));
    reassembler.push(got, [&](const proto::CanPacket& p) {
      ++delivered;
      EXPECT_EQ(p.from.node_id, 5);
      EXPECT_EQ(p.packet.id, proto::MsgId::kSampleFrame);
      const auto m = proto::decode<proto::SampleFrame>(p.packet);
      ASSERT_TRUE(m.has_value());
      EXPECT_EQ(m->sample_seq, seq);
      EXPECT_EQ(m->timestamp_us, test_sample(seq).timestamp_us);
      EXPECT_NEAR(m->imu[2].acc_mps2[0], test_sample(seq).imu[2].acc_mps2[0], 1e-3);  // fixed point on the wire
      EXPECT_EQ(m->imu[2].flags, test_sample(seq).imu[2].flags);
    });
  }
  EXPECT_EQ(delivered, 1);
  EXPECT_EQ(reassembler.stats().frames, frames);
  std::printf("[hil] %s: SampleFrame packet of %zu bytes = %zu frames\n",
              format == CanFormat::kFd ? "CAN FD" : "classic CAN", *size, frames);
}

TEST(HilVcan, ProtocolPacketRoundTripFdAndClassic) {
  HIL_REQUIRE(exists("/sys/class/net/vcan0") && exists("/sys/class/net/vcan1"), "vcan0 and vcan1");
  auto a = open_port("vcan0");
  auto b = open_port("vcan0");
  auto c = open_port("vcan1");
  auto d = open_port("vcan1");
  ASSERT_TRUE(a && b && c && d);
  packet_round_trip(*a, *b, CanFormat::kFd, 1);
  packet_round_trip(*b, *a, CanFormat::kFd, 2);
  packet_round_trip(*c, *d, CanFormat::kClassic, 3);
}

/// Frames per second from a to b with at most `window` frames sent and not yet received; every frame must
/// arrive in order (vcan loses nothing while the receiver keeps up). The rate is printed, not asserted.
void measure(SocketCanPort& a, SocketCanPort& b, CanFormat format, std::uint8_t len, std::uint32_t count,
             std::uint32_t window) {
  std::uint32_t sent = 0;
  std::uint32_t received = 0;
  std::uint32_t busy = 0;
  std::uint32_t out_of_order = 0;
  const double start = now_s();
  double last_progress = start;
  while (received < count) {
    while (sent < count && sent - received < window) {
      CanFrame f = frame_of(0x200, format, len, 0);
      std::memcpy(f.data.data(), &sent, sizeof sent);
      const auto r = a.send(f);
      if (!r) {
        ASSERT_EQ(r.error(), hal::Error::kBusy) << "errno " << a.last_errno();
        ++busy;
        break;
      }
      ++sent;
    }
    CanFrame got;
    const auto r = b.receive(&got);
    ASSERT_TRUE(r.has_value());
    if (*r) {
      std::uint32_t n = 0;
      std::memcpy(&n, got.data.data(), sizeof n);
      out_of_order += n == received ? 0U : 1U;
      ++received;
      last_progress = now_s();
    } else {
      ASSERT_LT(now_s() - last_progress, 5.0) << "no frame for 5 s: " << received << " of " << sent << " arrived";
    }
  }
  const double s = now_s() - start;
  EXPECT_EQ(out_of_order, 0U);
  std::printf("[hil] vcan %s %u-byte frames: %u in %.3f s = %.0f frames/s (%.2f MB/s payload), window %u, %u busy\n",
              format == CanFormat::kFd ? "CAN FD" : "classic", len, count, s, count / s, count * len / s / 1e6, window,
              busy);
}

TEST(HilVcan, Throughput) {
  HIL_REQUIRE(exists("/sys/class/net/vcan0"), "vcan0");
  auto a = open_port("vcan0");
  auto b = open_port("vcan0");
  ASSERT_TRUE(a && b);
  measure(*a, *b, CanFormat::kFd, 64, 20000, 32);
  measure(*a, *b, CanFormat::kClassic, 8, 20000, 32);
}

}  // namespace
}  // namespace legcal::hil
