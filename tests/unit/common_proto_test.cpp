// Wire protocol of common/proto: golden bytes from tests/data/make_proto_golden.py (an independent Python
// implementation of the format), round trips over both link mappings, and damaged links.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/proto/can.hpp"
#include "legcal/proto/crc.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/hid.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/proto/record.hpp"

namespace legcal::proto {
namespace {

using Bytes = std::vector<std::uint8_t>;

Span<const std::uint8_t> view(const Bytes& b) {
  return Span<const std::uint8_t>(b.data(), b.size());
}

const std::map<std::string, Bytes>& golden() {
  static const std::map<std::string, Bytes> kGolden = [] {
    std::map<std::string, Bytes> out;
    std::ifstream in(LEGCAL_TEST_DATA_DIR "/proto_golden.txt");
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') {
        continue;
      }
      std::istringstream ls(line);
      std::string name;
      std::string hex;
      ls >> name >> hex;
      Bytes b;
      for (std::size_t i = 0; i + 1 < hex.size(); i += 2) {
        b.push_back(static_cast<std::uint8_t>(std::stoul(hex.substr(i, 2), nullptr, 16)));
      }
      out[name] = b;
    }
    return out;
  }();
  return kGolden;
}

const Bytes& gold(const std::string& name) {
  const auto it = golden().find(name);
  if (it == golden().end()) {
    ADD_FAILURE() << "no golden vector " << name << " in tests/data/proto_golden.txt";
    static const Bytes kEmpty;
    return kEmpty;
  }
  return it->second;
}

template <typename M>
Bytes frame_of(const M& m, std::uint8_t seq) {
  std::array<std::uint8_t, kMaxFrameSize> buf{};
  const auto n = encode_frame(m, seq, Span<std::uint8_t>(buf));
  EXPECT_TRUE(n.has_value());
  return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n ? *n : 0));
}
template <typename M>
Bytes packet_of(const M& m, std::uint8_t seq) {
  std::array<std::uint8_t, kMaxPacketSize> buf{};
  const auto n = encode_packet(m, seq, Span<std::uint8_t>(buf));
  EXPECT_TRUE(n.has_value());
  return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n ? *n : 0));
}

// The messages of the golden file, built field by field as make_proto_golden.py does.
DeviceInfo golden_device_info() {
  DeviceInfo d;
  d.serial = 0x0123456789ABCDEFULL;
  d.hw_version = 0x0102;
  d.fw_major = 0;
  d.fw_minor = 3;
  d.fw_patch = 14;
  d.protocol_version = 1;
  d.imu_chip = {ImuChip::kIcm42688, ImuChip::kIcm42688, ImuChip::kBmi270};
  d.imu_port = {0, 1, 2};
  d.imu_caps = {3, 3, 1};
  d.sample_rate_hz = 200;
  d.acc_range_g = 16;
  d.gyr_range_dps = 2000;
  d.can_node_id = 5;
  return d;
}

SampleFrame golden_sample() {
  SampleFrame s;
  s.sample_seq = 1000;
  s.timestamp_us = 5000000123ULL;
  s.hub_flags = kHubTimeSynced;
  s.imu[0] = {{0.0F, 0.0F, 9.81F}, {1.234F, -0.5F, 0.0F}, {20.0F, -5.0F, 40.0F}, {1.0F, 0.0F, 0.0F, 0.0F}, 0x2F, 0, 0};
  s.imu[1] = {{200.0F, -1.0F, 9.0F},
              {0.0F, 33.0F, -0.001F},
              {0.0F, 0.0F, 0.0F},
              {0.70710677F, 0.70710677F, 0.0F, 0.0F},
              0x05,
              3,
              17};
  s.imu[2] = {{-9.81F, 0.25F, 0.125F},
              {0.01F, 0.02F, 0.03F},
              {-30.0F, 10.0F, 0.05F},
              {0.5F, -0.5F, 0.5F, -0.5F},
              0x1D,
              65535,
              1};
  return s;
}

LeverArms golden_lever_arms() {
  LeverArms l;
  l.generation = 7;
  l.created_unix_s = 1765584000U;
  l.source = LeverSource::kHost;
  l.method = 3;
  l.status = 0;
  for (int i = 0; i < 12; ++i) {
    const double sign = (i % 2 == 0) ? 1.0 : -1.0;
    l.lever_m[static_cast<std::size_t>(i)] = static_cast<float>(0.01 * (i + 1) * sign);
    l.std_m[static_cast<std::size_t>(i)] = static_cast<float>(0.001 * (i + 1));
  }
  l.std_m[6] = std::nanf("");
  l.hip_axis_B = {0.0F, 0.0F, 1.0F};
  l.knee_axis_B = {0.0F, 1.0F, 0.0F};
  l.knee_axis_C = {0.0F, 1.0F, 0.0F};
  return l;
}

Log golden_log() {
  Log g;
  g.hub_time_us = 123456789;
  g.level = Severity::kError;
  const char* text = "imu B: bus error";
  g.text_len = static_cast<std::uint8_t>(std::strlen(text));
  std::memcpy(g.text.data(), text, g.text_len);
  return g;
}

Ack golden_ack() {
  return Ack{MsgId::kTimeSync, 5, 0x0102030405060708ULL};
}

// ------------------------------------------------------------------------------------------------------------
TEST(ProtoCrc, StandardCheckValues) {
  const char* check = "123456789";
  const Span<const std::uint8_t> b(reinterpret_cast<const std::uint8_t*>(check), 9);
  EXPECT_EQ(crc16(b), 0x29B1);        // CRC-16/CCITT-FALSE
  EXPECT_EQ(crc32c(b), 0xE3069283U);  // CRC-32C
  // Continuing over pieces gives the same CRC as one pass.
  EXPECT_EQ(crc16_update(crc16(b.subspan(0, 4)), b.subspan(4, 5)), 0x29B1);
  EXPECT_EQ(crc32c_final(crc32c_update(crc32c_update(kCrc32cInit, b.subspan(0, 2)), b.subspan(2, 7))), 0xE3069283U);
}

TEST(ProtoGolden, EncodersProduceTheGoldenBytes) {
  EXPECT_EQ(frame_of(StartStream{}, 7), gold("frame_start_stream"));
  EXPECT_EQ(frame_of(StopStream{}, 8), gold("frame_stop_stream"));
  EXPECT_EQ(frame_of(GetLeverArms{}, 9), gold("frame_get_lever_arms"));
  EXPECT_EQ(frame_of(GetDeviceInfo{}, 10), gold("frame_get_device_info"));
  EXPECT_EQ(frame_of(Recalibrate{30000}, 2), gold("frame_recalibrate"));
  EXPECT_EQ(frame_of(SetConfig{400, 16, 2000, 1}, 1), gold("frame_set_config"));
  EXPECT_EQ(frame_of(TimeSync{1765584000123456ULL}, 5), gold("frame_time_sync"));
  EXPECT_EQ(frame_of(Reset{ResetKind::kFactory}, 6), gold("frame_reset_factory"));
  EXPECT_EQ(frame_of(golden_ack(), 3), gold("frame_ack"));
  EXPECT_EQ(frame_of(Nack{MsgId::kSetConfig, 1, NackReason::kOutOfRange, 401}, 200), gold("frame_nack"));
  EXPECT_EQ(frame_of(golden_device_info(), 0), gold("frame_device_info"));
  EXPECT_EQ(frame_of(golden_sample(), 42), gold("frame_sample"));
  EXPECT_EQ(frame_of(golden_lever_arms(), 11), gold("frame_lever_arms"));
  EXPECT_EQ(frame_of(SetLeverArms{golden_lever_arms()}, 12), gold("frame_set_lever_arms"));
  EXPECT_EQ(frame_of(Event{987654321, EventCode::kImuBusError, 1, Severity::kError, -5}, 13), gold("frame_event"));
  EXPECT_EQ(frame_of(golden_log(), 14), gold("frame_log"));
}

TEST(ProtoGolden, DecodersReadTheGoldenBytes) {
  const auto p = parse_frame(view(gold("frame_sample")));
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->id, MsgId::kSampleFrame);
  EXPECT_EQ(p->seq, 42);
  EXPECT_EQ(p->size, gold("frame_sample").size());
  const auto s = decode<SampleFrame>(*p);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->sample_seq, 1000U);
  EXPECT_EQ(s->timestamp_us, 5000000123ULL);
  EXPECT_EQ(s->hub_flags, kHubTimeSynced);
  EXPECT_FLOAT_EQ(s->imu[0].acc_mps2[2], 1962 * 0.005F);
  EXPECT_FLOAT_EQ(s->imu[0].gyr_rad_s[0], 1.234F);
  EXPECT_FLOAT_EQ(s->imu[0].mag_ut[2], 40.0F);
  EXPECT_FLOAT_EQ(s->imu[1].quat_wxyz[0], 11585.0F / 16384.0F);
  // B's acc x (200 m/s^2) and gyro y (33 rad/s) do not fit: saturated and flagged.
  EXPECT_FLOAT_EQ(s->imu[1].acc_mps2[0], 32767 * 0.005F);
  EXPECT_FLOAT_EQ(s->imu[1].gyr_rad_s[1], 32.767F);
  EXPECT_EQ(s->imu[1].flags, 0x05 | kImuClipping);
  EXPECT_EQ(s->imu[1].bus_error_count, 3);
  EXPECT_EQ(s->imu[1].clip_count, 17);
  EXPECT_EQ(s->imu[2].bus_error_count, 65535);
  EXPECT_FLOAT_EQ(s->imu[2].quat_wxyz[3], -0.5F);

  const auto d = decode<DeviceInfo>(*parse_frame(view(gold("frame_device_info"))));
  ASSERT_TRUE(d.has_value());
  EXPECT_EQ(d->serial, 0x0123456789ABCDEFULL);
  EXPECT_EQ(d->imu_chip[2], ImuChip::kBmi270);
  EXPECT_EQ(d->imu_caps[2], kCapMag);
  EXPECT_EQ(d->gyr_range_dps, 2000);
  EXPECT_EQ(d->can_node_id, 5);

  const auto l = decode<LeverArms>(*parse_frame(view(gold("frame_lever_arms"))));
  ASSERT_TRUE(l.has_value());
  EXPECT_EQ(l->generation, 7U);
  EXPECT_FLOAT_EQ(l->lever_m[1], -0.02F);
  EXPECT_FLOAT_EQ(l->lever_m[11], -0.12F);
  EXPECT_TRUE(std::isnan(l->std_m[6]));
  EXPECT_FLOAT_EQ(l->knee_axis_C[1], 1.0F);

  const auto a = decode<Ack>(*parse_frame(view(gold("frame_ack"))));
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->command, MsgId::kTimeSync);
  EXPECT_EQ(a->hub_time_us, 0x0102030405060708ULL);
  const auto n = decode<Nack>(*parse_frame(view(gold("frame_nack"))));
  ASSERT_TRUE(n.has_value());
  EXPECT_EQ(n->reason, NackReason::kOutOfRange);
  EXPECT_EQ(n->detail, 401);
  const auto g = decode<Log>(*parse_frame(view(gold("frame_log"))));
  ASSERT_TRUE(g.has_value());
  EXPECT_EQ(std::string(g->text.data(), g->text_len), "imu B: bus error");
  const auto e = decode<Event>(*parse_frame(view(gold("frame_event"))));
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, EventCode::kImuBusError);
  EXPECT_EQ(e->value, -5);
  const auto c = decode<SetConfig>(*parse_frame(view(gold("frame_set_config"))));
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(c->sample_rate_hz, 400);
  EXPECT_TRUE(is_supported(*c));
  const auto r = decode<Reset>(*parse_frame(view(gold("frame_reset_factory"))));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->kind, ResetKind::kFactory);
  EXPECT_EQ(decode<TimeSync>(*parse_frame(view(gold("frame_time_sync"))))->host_time_us, 1765584000123456ULL);
  EXPECT_EQ(decode<Recalibrate>(*parse_frame(view(gold("frame_recalibrate"))))->window_length_ms, 30000U);
}

TEST(ProtoGolden, HidAndCanTrainsMatch) {
  const Bytes frame = gold("frame_sample");
  std::array<std::uint8_t, 4 * kHidReportSize> reports{};
  const auto nr = encode_hid_reports(kHidReportIdIn, view(frame), Span<std::uint8_t>(reports));
  ASSERT_TRUE(nr.has_value());
  EXPECT_EQ(*nr, 2U);
  EXPECT_EQ(Bytes(reports.begin(), reports.begin() + 2 * std::ptrdiff_t{64}), gold("hid_sample"));
  const Bytes cfg = gold("frame_set_config");
  const auto nc = encode_hid_reports(kHidReportIdOut, view(cfg), Span<std::uint8_t>(reports));
  ASSERT_TRUE(nc.has_value());
  EXPECT_EQ(Bytes(reports.begin(), reports.begin() + 64), gold("hid_set_config"));

  auto train = [](const Bytes& packet, std::uint16_t id, CanFormat fmt) {
    Bytes out;
    auto seg = CanSegmenter::make(view(packet), id, fmt);
    EXPECT_TRUE(seg.has_value());
    CanFrame f;
    while (seg->next(&f)) {
      out.push_back(static_cast<std::uint8_t>(f.id & 0xFF));
      out.push_back(static_cast<std::uint8_t>(f.id >> 8));
      out.push_back(f.len);
      out.insert(out.end(), f.data.begin(), f.data.begin() + f.len);
    }
    return out;
  };
  const Bytes sample_packet(frame.begin() + 2, frame.end());
  const std::uint16_t sample_id = make_can_id(CanPriority::kSample, 5, Direction::kToHost);
  EXPECT_EQ(sample_id, 0x416);
  EXPECT_EQ(train(sample_packet, sample_id, CanFormat::kClassic), gold("can_classic_sample_node5"));
  EXPECT_EQ(train(sample_packet, sample_id, CanFormat::kFd), gold("can_fd_sample_node5"));
  const Bytes ack = gold("frame_ack");
  EXPECT_EQ(train(Bytes(ack.begin() + 2, ack.end()), make_can_id(CanPriority::kAck, 5, Direction::kToHost),
                  CanFormat::kClassic),
            gold("can_classic_ack_node5"));
  const Bytes set = gold("frame_set_lever_arms");
  EXPECT_EQ(train(Bytes(set.begin() + 2, set.end()), make_can_id(CanPriority::kCommand, 63, Direction::kToHub),
                  CanFormat::kFd),
            gold("can_fd_set_lever_arms_node63"));
}

TEST(ProtoGolden, RecordingHeaderAndRecord) {
  RecordingHeader h;
  h.start_unix_us = 1765584000000000ULL;
  h.device = golden_device_info();
  std::array<std::uint8_t, kMaxRecHeaderSize> buf{};
  const auto n = encode_recording_header(h, Span<std::uint8_t>(buf));
  ASSERT_TRUE(n.has_value());
  EXPECT_EQ(Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*n)), gold("rec_header"));
  const auto back = parse_recording_header(view(gold("rec_header")));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->start_unix_us, h.start_unix_us);
  EXPECT_EQ(back->device.serial, h.device.serial);

  std::array<std::uint8_t, kMaxRecordSize> rec{};
  const Bytes frame = gold("frame_sample");
  const auto m = encode_record(1500, view(frame), Span<std::uint8_t>(rec));
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(Bytes(rec.begin(), rec.begin() + static_cast<std::ptrdiff_t>(*m)), gold("rec_record_sample"));
  const auto r = parse_record(view(gold("rec_record_sample")));
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->host_rx_us, 1500U);
  EXPECT_EQ(Bytes(r->frame.begin(), r->frame.end()), frame);
}

// ------------------------------------------------------------------------------------------------------------
// Round trips over both mappings. Messages compare by their encoding: decode then encode must give the bytes
// back, and the golden tests above pin what the bytes mean.

template <typename M>
Bytes payload_of(const M& m) {
  std::array<std::uint8_t, kMaxPayloadSize> buf{};
  const auto n = encode_payload(m, Span<std::uint8_t>(buf));
  EXPECT_TRUE(n.has_value());
  return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n ? *n : 0));
}

template <typename M>
void expect_round_trip(const M& m) {
  SCOPED_TRACE(static_cast<int>(MessageTraits<M>::kId));
  const Bytes want = payload_of(m);
  // USB-HID: frame -> reports -> decoder.
  {
    const Bytes frame = frame_of(m, 77);
    std::array<std::uint8_t, 5 * kHidReportSize> reports{};
    const auto nr = encode_hid_reports(kHidReportIdIn, view(frame), Span<std::uint8_t>(reports));
    ASSERT_TRUE(nr.has_value());
    EXPECT_EQ(*nr, hid_reports_for(frame.size()));
    HidReportDecoder dec(kHidReportIdIn);
    int got = 0;
    for (std::size_t r = 0; r < *nr; ++r) {
      const auto ok = dec.feed_report(Span<const std::uint8_t>(reports.data() + r * 64, 64), [&](const PacketView& p) {
        EXPECT_EQ(p.seq, 77);
        const auto back = decode<M>(p);
        ASSERT_TRUE(back.has_value());
        EXPECT_EQ(payload_of(*back), want);
        ++got;
      });
      EXPECT_TRUE(ok.has_value());
    }
    EXPECT_EQ(got, 1);
  }
  // CAN classic and CAN FD: packet -> segments -> reassembler.
  for (const CanFormat fmt : {CanFormat::kClassic, CanFormat::kFd}) {
    const Bytes packet = packet_of(m, 78);
    const std::uint16_t id = make_can_id(priority_of(MessageTraits<M>::kId), 9,
                                         is_command(MessageTraits<M>::kId) ? Direction::kToHub : Direction::kToHost);
    auto seg = CanSegmenter::make(view(packet), id, fmt);
    ASSERT_TRUE(seg.has_value());
    CanReassembler<4> re;
    int got = 0;
    std::size_t frames = 0;
    CanFrame f;
    while (seg->next(&f)) {
      ++frames;
      EXPECT_LE(f.len, can_max_data(fmt));
      re.push(f, [&](const CanPacket& p) {
        EXPECT_EQ(p.from.node_id, 9);
        const auto back = decode<M>(p.packet);
        ASSERT_TRUE(back.has_value());
        EXPECT_EQ(payload_of(*back), want);
        ++got;
      });
    }
    EXPECT_EQ(frames, can_frames_for(packet.size(), fmt));
    EXPECT_EQ(got, 1);
  }
}

TEST(ProtoRoundTrip, EveryMessageOverHidAndCan) {
  expect_round_trip(golden_device_info());
  expect_round_trip(golden_sample());
  expect_round_trip(golden_lever_arms());
  expect_round_trip(Event{1, EventCode::kSampleOverrun, kNoImu, Severity::kWarning, 12});
  expect_round_trip(golden_log());
  expect_round_trip(Log{});
  expect_round_trip(StartStream{});
  expect_round_trip(StopStream{});
  expect_round_trip(SetLeverArms{golden_lever_arms()});
  expect_round_trip(GetLeverArms{});
  expect_round_trip(GetDeviceInfo{});
  expect_round_trip(Recalibrate{12345});
  expect_round_trip(SetConfig{50, 2, 125, 0});
  expect_round_trip(TimeSync{0xFFFFFFFFFFFFFFFFULL});
  expect_round_trip(Reset{ResetKind::kReboot});
  expect_round_trip(golden_ack());
  expect_round_trip(Nack{MsgId::kRecalibrate, 250, NackReason::kBusy, 0});
}

TEST(ProtoFixedPoint, QuantisesWithinHalfAStepAndFlagsClipping) {
  SampleFrame s;
  s.imu[0].acc_mps2 = {9.8123F, -0.0026F, 163.83F};
  s.imu[0].gyr_rad_s = {-32.7664F, 0.00049F, 3.14159F};
  s.imu[0].mag_ut = {48.31F, -1638.3F, 0.02F};
  s.imu[0].quat_wxyz = {0.9238795F, 0.0F, 0.3826834F, 0.0F};
  s.imu[1].acc_mps2 = {0.0F, 0.0F, -170.0F};
  s.imu[2].mag_ut = {0.0F, std::nanf(""), 0.0F};
  const auto back = decode_payload<SampleFrame>(1, view(payload_of(s)));
  ASSERT_TRUE(back.has_value());
  for (std::size_t a = 0; a < 3; ++a) {
    EXPECT_NEAR(back->imu[0].acc_mps2[a], s.imu[0].acc_mps2[a], 0.0025F + 1e-5F);
    EXPECT_NEAR(back->imu[0].gyr_rad_s[a], s.imu[0].gyr_rad_s[a], 0.0005F + 1e-6F);
    EXPECT_NEAR(back->imu[0].mag_ut[a], s.imu[0].mag_ut[a], 0.025F + 1e-4F);
  }
  for (std::size_t q = 0; q < 4; ++q) {
    EXPECT_NEAR(back->imu[0].quat_wxyz[q], s.imu[0].quat_wxyz[q], 0.5F / 16384.0F);
  }
  EXPECT_EQ(back->imu[0].flags & kImuClipping, 0);  // all within range, even 163.83 and -1638.3
  EXPECT_NE(back->imu[1].flags & kImuClipping, 0);  // -170 m/s^2 is beyond -163.835
  EXPECT_FLOAT_EQ(back->imu[1].acc_mps2[2], -163.835F);
  EXPECT_NE(back->imu[2].flags & kImuClipping, 0);  // NaN
  EXPECT_FLOAT_EQ(back->imu[2].mag_ut[1], 0.0F);
}

TEST(ProtoDecode, RejectsShortPayloadsBadVersionsAndValues) {
  const Bytes cfg = payload_of(SetConfig{});
  EXPECT_EQ(decode_payload<SetConfig>(1, view(cfg).subspan(0, 5)).error(), Error::kBadLength);
  EXPECT_EQ(decode_payload<SetConfig>(0, view(cfg)).error(), Error::kUnsupportedVersion);
  // A newer version appending a field still decodes.
  Bytes longer = cfg;
  longer.push_back(0xAB);
  const auto newer = decode_payload<SetConfig>(2, view(longer));
  ASSERT_TRUE(newer.has_value());
  EXPECT_EQ(newer->gyr_range_dps, 2000);
  EXPECT_EQ(decode_payload<Reset>(1, view(Bytes{2})).error(), Error::kBadValue);
  EXPECT_EQ(decode_payload<SetConfig>(1, view(Bytes{100, 0, 16, 0xD0, 0x07, 2})).error(), Error::kBadValue);
  EXPECT_FALSE(is_supported(SetConfig{300, 16, 2000, 1}));
  EXPECT_EQ(decode_payload<Nack>(1, view(Bytes{0x10, 0, 0, 0, 0})).error(), Error::kBadValue);
  EXPECT_EQ(decode_payload<Event>(1, view(payload_of(Event{0, EventCode::kImuMissing, 3, Severity::kInfo, 0}))).error(),
            Error::kBadValue);
  // Log text longer than its payload.
  Bytes log = payload_of(golden_log());
  log.resize(log.size() - 1);
  EXPECT_EQ(decode_payload<Log>(1, view(log)).error(), Error::kTruncated);
  // Wrong message type for the packet.
  EXPECT_EQ(decode<Ack>(*parse_frame(view(gold("frame_nack")))).error(), Error::kUnknownMessage);
}

TEST(ProtoDecode, LeverArmsRecordIsChecked) {
  Bytes rec = payload_of(golden_lever_arms());
  ASSERT_EQ(rec.size(), kLeverArmsSize);
  ASSERT_TRUE(decode_payload<LeverArms>(1, view(rec)).has_value());
  for (const std::size_t i : {std::size_t{0}, std::size_t{20}, kLeverArmsSize - 1}) {
    Bytes bad = rec;
    bad[i] ^= 0x10;
    EXPECT_EQ(decode_payload<LeverArms>(1, view(bad)).error(), Error::kBadValue) << "byte " << i;
  }
  LeverArms inf = golden_lever_arms();
  inf.lever_m[4] = INFINITY;
  EXPECT_EQ(decode_payload<LeverArms>(1, view(payload_of(inf))).error(), Error::kBadValue);
  LeverArms negative_std = golden_lever_arms();
  negative_std.std_m[0] = -0.001F;
  EXPECT_EQ(decode_payload<LeverArms>(1, view(payload_of(negative_std))).error(), Error::kBadValue);
}

TEST(ProtoFrame, BufferBoundsAreRespected) {
  std::array<std::uint8_t, 113> small{};  // one short of a SampleFrame frame
  EXPECT_EQ(encode_frame(golden_sample(), 0, Span<std::uint8_t>(small)).error(), Error::kBufferTooSmall);
  const Bytes f = gold("frame_sample");
  for (std::size_t n = 0; n < f.size(); ++n) {
    EXPECT_FALSE(parse_frame(view(f).subspan(0, n)).has_value()) << n;
  }
  EXPECT_EQ(parse_frame(view(f).subspan(1, f.size() - 1)).error(), Error::kBadMagic);
}

// ------------------------------------------------------------------------------------------------------------
// Damaged byte streams.

struct Collected {
  std::vector<std::uint8_t> seqs;
  std::vector<bool> late;
};

Collected feed_all(StreamDecoder& dec, const Bytes& stream, bool byte_by_byte = false) {
  Collected c;
  auto sink = [&](const PacketView& p) {
    c.seqs.push_back(p.seq);
    c.late.push_back(p.late);
  };
  if (byte_by_byte) {
    for (const std::uint8_t b : stream) {
      dec.feed(Span<const std::uint8_t>(&b, 1), sink);
    }
  } else {
    dec.feed(view(stream), sink);
  }
  return c;
}

Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) {
    out.insert(out.end(), p.begin(), p.end());
  }
  return out;
}

TEST(ProtoStream, ResynchronisesAfterGarbageAndBrokenFrames) {
  const Bytes a = frame_of(golden_sample(), 1);
  const Bytes b = frame_of(StartStream{}, 2);
  Bytes cut = frame_of(golden_sample(), 3);
  cut.resize(50);  // a frame cut short: its CRC can never match
  const Bytes c = frame_of(golden_ack(), 4);
  Bytes flipped = frame_of(golden_log(), 5);
  flipped[10] ^= 0x01;
  const Bytes d = frame_of(Reset{}, 6);
  const Bytes garbage = {0x00, 0xA5, 0xA5, 0x5A, 0x13, 0x5A, 0xFF, 0xA5};
  const Bytes stream = cat({garbage, a, garbage, b, cut, c, flipped, d, garbage});
  for (const bool bytewise : {false, true}) {
    StreamDecoder dec;
    const Collected got = feed_all(dec, stream, bytewise);
    EXPECT_EQ(got.seqs, (std::vector<std::uint8_t>{1, 2, 4, 6}));
    EXPECT_GE(dec.stats().bad_crc, 2U);
    EXPECT_EQ(dec.stats().seq.lost, 2U);  // 3 and 5
    EXPECT_EQ(dec.stats().packets, 4U);
  }
}

TEST(ProtoStream, ForgedLengthDoesNotLoseTheFramesBehindIt) {
  // A sync pair and a 255-byte length made by noise: the decoder waits for 263 bytes, fails the CRC, rescans.
  const Bytes fake = {0xA5, 0x5A, 0xFF, 0x02, 0x01};
  Bytes stream = fake;
  for (std::uint8_t s = 10; s < 14; ++s) {
    const Bytes f = frame_of(golden_sample(), s);
    stream.insert(stream.end(), f.begin(), f.end());
  }
  StreamDecoder dec;
  const Collected got = feed_all(dec, stream);
  EXPECT_EQ(got.seqs, (std::vector<std::uint8_t>{10, 11, 12, 13}));
}

TEST(ProtoStream, DropsDuplicatesCountsGapsAndMarksLateFrames) {
  Bytes stream;
  for (const int s : {250, 251, 251, 253, 252, 254, 255, 0, 1, 1, 5}) {
    const Bytes f = frame_of(StopStream{}, static_cast<std::uint8_t>(s));
    stream.insert(stream.end(), f.begin(), f.end());
  }
  StreamDecoder dec;
  const Collected got = feed_all(dec, stream);
  EXPECT_EQ(got.seqs, (std::vector<std::uint8_t>{250, 251, 253, 252, 254, 255, 0, 1, 5}));
  EXPECT_EQ(got.late, (std::vector<bool>{false, false, false, true, false, false, false, false, false}));
  EXPECT_EQ(dec.stats().seq.duplicates, 2U);
  EXPECT_EQ(dec.stats().seq.late, 1U);
  // 252 was skipped then came late (counted lost when 253 came), and 2, 3, 4 are missing.
  EXPECT_EQ(dec.stats().seq.lost, 4U);
}

TEST(ProtoSeq, WideCounterRestartIsReanchored) {
  SeqTracker<std::uint32_t> t;
  EXPECT_EQ(t.push(1000000), SeqVerdict::kFirst);
  EXPECT_EQ(t.push(0), SeqVerdict::kLate);
  EXPECT_EQ(t.push(1), SeqVerdict::kLate);
  EXPECT_EQ(t.push(2), SeqVerdict::kLate);  // third late in a row: the sender restarted
  EXPECT_EQ(t.push(3), SeqVerdict::kInOrder);
}

// A long stream damaged at random (fixed seed): bytes flipped, garbage inserted, stretches dropped. Whatever the
// decoder delivers must be one of the frames sent, byte for byte, and every frame left intact must come through.
TEST(ProtoStream, RandomDamageNeverYieldsAFrameThatWasNotSent) {
  std::mt19937 rng(12345);
  std::vector<Bytes> sent;
  Bytes stream;
  std::vector<bool> intact;
  for (int i = 0; i < 400; ++i) {
    SampleFrame s = golden_sample();
    s.sample_seq = static_cast<std::uint32_t>(i);
    Bytes f = frame_of(s, static_cast<std::uint8_t>(i));
    sent.push_back(f);
    const auto what = rng() % 8;
    if (what == 0) {
      f[rng() % f.size()] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
    } else if (what == 1) {
      f.erase(f.begin() + static_cast<std::ptrdiff_t>(rng() % f.size()), f.end());
    } else if (what == 2) {
      Bytes junk(rng() % 40);
      for (auto& b : junk) {
        b = static_cast<std::uint8_t>(rng() % 3 == 0 ? kSync0 : rng());
      }
      stream.insert(stream.end(), junk.begin(), junk.end());
    }
    intact.push_back(what >= 2);
    stream.insert(stream.end(), f.begin(), f.end());
  }
  StreamDecoder dec;
  std::vector<bool> got(sent.size(), false);
  dec.feed(view(stream), [&](const PacketView& p) {
    const auto s = decode<SampleFrame>(p);
    ASSERT_TRUE(s.has_value());
    ASSERT_LT(s->sample_seq, sent.size());
    const Bytes& want = sent[s->sample_seq];
    EXPECT_EQ(Bytes(p.payload.begin(), p.payload.end()), Bytes(want.begin() + 6, want.end() - 2));
    got[s->sample_seq] = true;
  });
  std::size_t intact_count = 0;
  for (std::size_t i = 0; i < sent.size(); ++i) {
    intact_count += intact[i] ? 1U : 0U;
    if (intact[i]) {
      EXPECT_TRUE(got[i]) << "intact frame " << i << " was lost";
    }
  }
  EXPECT_GT(intact_count, 250U);
  EXPECT_EQ(dec.stats().packets, static_cast<std::uint32_t>(std::count(got.begin(), got.end(), true)));
}

// ------------------------------------------------------------------------------------------------------------
// USB-HID.

TEST(ProtoHid, ReportDescriptorDeclaresVendorPageAndTwo64ByteReports) {
  // Walk the short items (HID 1.11, 6.2.2.2): prefix = tag(4) type(2) size(2), size 3 means 4 bytes.
  const auto& d = kHidReportDescriptor;
  std::uint32_t usage_page = 0;
  std::uint32_t report_size = 0;
  std::uint32_t report_count = 0;
  std::uint32_t report_id = 0;
  std::map<std::uint32_t, std::uint32_t> input_bits;
  std::map<std::uint32_t, std::uint32_t> output_bits;
  int depth = 0;
  std::size_t i = 0;
  while (i < d.size()) {
    const std::uint8_t prefix = d[i];
    const std::size_t size = (prefix & 3) == 3 ? 4 : (prefix & 3);
    ASSERT_LE(i + 1 + size, d.size());
    std::uint32_t value = 0;
    for (std::size_t k = 0; k < size; ++k) {
      value |= static_cast<std::uint32_t>(d[i + 1 + k]) << (8 * k);
    }
    switch (prefix & 0xFC) {
      case 0x04: usage_page = value; break;
      case 0x74: report_size = value; break;
      case 0x94: report_count = value; break;
      case 0x84: report_id = value; break;
      case 0xA0: ++depth; break;
      case 0xC0: --depth; break;
      case 0x80: input_bits[report_id] += report_size * report_count; break;
      case 0x90: output_bits[report_id] += report_size * report_count; break;
      default: break;
    }
    i += 1 + size;
  }
  EXPECT_EQ(usage_page, kHidUsagePage);
  EXPECT_EQ(depth, 0);
  // 63 data bytes + the report id byte = 64 bytes on the wire: one full-speed interrupt packet.
  EXPECT_EQ(input_bits, (std::map<std::uint32_t, std::uint32_t>{{kHidReportIdIn, 63 * 8}}));
  EXPECT_EQ(output_bits, (std::map<std::uint32_t, std::uint32_t>{{kHidReportIdOut, 63 * 8}}));
}

TEST(ProtoHid, BadReportsAreRejectedAndALostReportCostsOnlyItsFrame) {
  HidReportDecoder dec(kHidReportIdIn);
  std::vector<std::uint8_t> seqs;
  auto sink = [&](const PacketView& p) { seqs.push_back(p.seq); };
  std::array<std::uint8_t, 64> rep{};
  rep[0] = kHidReportIdOut;  // the other direction's id
  rep[1] = 10;
  EXPECT_EQ(dec.feed_report(Span<const std::uint8_t>(rep), sink).error(), Error::kBadMagic);
  rep[0] = kHidReportIdIn;
  rep[1] = 63;
  EXPECT_EQ(dec.feed_report(Span<const std::uint8_t>(rep), sink).error(), Error::kBadLength);
  rep[1] = 20;
  EXPECT_EQ(dec.feed_report(Span<const std::uint8_t>(rep.data(), 10), sink).error(), Error::kBadLength);
  EXPECT_EQ(dec.hid_stats().bad_reports, 3U);

  std::vector<std::array<std::uint8_t, 64>> reports;
  for (std::uint8_t s = 0; s < 4; ++s) {
    const Bytes f = frame_of(golden_sample(), s);
    std::array<std::uint8_t, 128> two{};
    ASSERT_EQ(*encode_hid_reports(kHidReportIdIn, view(f), Span<std::uint8_t>(two)), 2U);
    std::array<std::uint8_t, 64> r0{};
    std::array<std::uint8_t, 64> r1{};
    std::memcpy(r0.data(), two.data(), 64);
    std::memcpy(r1.data(), two.data() + 64, 64);
    reports.push_back(r0);
    reports.push_back(r1);
  }
  reports.erase(reports.begin() + 2);  // first half of frame 1 lost
  reports.erase(reports.begin() + 4);  // second half of frame 2 lost (index 5 before the first erase)
  for (const auto& r : reports) {
    EXPECT_TRUE(dec.feed_report(Span<const std::uint8_t>(r), sink).has_value());
  }
  EXPECT_EQ(seqs, (std::vector<std::uint8_t>{0, 3}));
  EXPECT_EQ(dec.stream_stats().seq.lost, 2U);
}

// ------------------------------------------------------------------------------------------------------------
// CAN.

TEST(ProtoCan, IdentifierPlanPutsCommandsAndAcksAboveEverySample) {
  std::uint16_t worst_command_or_ack = 0;
  std::uint16_t best_sample = 0x7FF;
  for (std::uint8_t node = kMinNodeId; node <= kMaxNodeId; ++node) {
    for (const Direction d : {Direction::kToHub, Direction::kToHost}) {
      for (const CanPriority p : {CanPriority::kCommand, CanPriority::kAck}) {
        const std::uint16_t id = make_can_id(p, node, d);
        worst_command_or_ack = std::max(worst_command_or_ack, id);
        const auto parts = parse_can_id(id);
        ASSERT_TRUE(parts.has_value());
        EXPECT_EQ(parts->node_id, node);
        EXPECT_EQ(parts->direction, d);
        EXPECT_EQ(parts->priority, p);
      }
      best_sample = std::min(best_sample, make_can_id(CanPriority::kSample, node, d));
    }
  }
  EXPECT_LT(worst_command_or_ack, best_sample);  // lower identifier wins arbitration
  EXPECT_LE(make_can_id(CanPriority::kLog, kMaxNodeId, Direction::kToHost), 0x7FF);
  EXPECT_FALSE(parse_can_id(0x000).has_value());  // priority 0 reserved
  EXPECT_FALSE(parse_can_id(0x700).has_value());  // priority 7 reserved
  EXPECT_FALSE(parse_can_id(0x417).has_value());  // reserved bit 0
  EXPECT_FALSE(parse_can_id(0x402).has_value());  // node 0
  EXPECT_EQ(priority_of(MsgId::kReset), CanPriority::kCommand);
  EXPECT_EQ(priority_of(MsgId::kNack), CanPriority::kAck);
}

std::vector<CanFrame> segments(const Bytes& packet, std::uint16_t id, CanFormat fmt) {
  std::vector<CanFrame> out;
  auto seg = CanSegmenter::make(view(packet), id, fmt);
  EXPECT_TRUE(seg.has_value());
  CanFrame f;
  while (seg->next(&f)) {
    out.push_back(f);
  }
  return out;
}

struct CanSink {
  std::vector<std::pair<std::uint8_t, std::uint8_t>> node_seq;
  void operator()(const CanPacket& p) {
    EXPECT_TRUE(decode<SampleFrame>(p.packet).has_value());
    node_seq.emplace_back(p.from.node_id, p.packet.seq);
  }
};

TEST(ProtoCan, SeveralHubsInterleavedOnOneBus) {
  for (const CanFormat fmt : {CanFormat::kClassic, CanFormat::kFd}) {
    // Three hubs send two SampleFrames each; the bus interleaves their frames one by one.
    std::vector<std::vector<CanFrame>> per_node;
    for (const std::uint8_t node : {std::uint8_t{1}, std::uint8_t{2}, std::uint8_t{3}}) {
      std::vector<CanFrame> train;
      for (std::uint8_t s = 0; s < 2; ++s) {
        const auto part =
            segments(packet_of(golden_sample(), s), make_can_id(CanPriority::kSample, node, Direction::kToHost), fmt);
        train.insert(train.end(), part.begin(), part.end());
      }
      per_node.push_back(train);
    }
    CanReassembler<4> re;
    CanSink sink;
    for (std::size_t i = 0; i < per_node[0].size(); ++i) {
      for (const auto& t : per_node) {
        re.push(t[i], sink);
      }
    }
    using P = std::pair<std::uint8_t, std::uint8_t>;
    EXPECT_EQ(sink.node_seq, (std::vector<P>{{1, 0}, {2, 0}, {3, 0}, {1, 1}, {2, 1}, {3, 1}}));
    EXPECT_EQ(re.stats().packets, 6U);
    EXPECT_EQ(re.stats().lost_segments + re.stats().malformed + re.stats().bad_crc, 0U);
  }
}

TEST(ProtoCan, LostDuplicatedReorderedAndCorruptedSegments) {
  const std::uint16_t id = make_can_id(CanPriority::kSample, 7, Direction::kToHost);
  std::vector<std::vector<CanFrame>> trains;
  for (std::uint8_t s = 0; s < 6; ++s) {
    trains.push_back(segments(packet_of(golden_sample(), s), id, CanFormat::kClassic));
  }
  ASSERT_EQ(trains[0].size(), 16U);
  trains[1].erase(trains[1].begin() + 5);                 // a middle segment lost
  trains[2].insert(trains[2].begin() + 3, trains[2][2]);  // a segment repeated: dropped, packet fine
  std::swap(trains[3][7], trains[3][8]);                  // two segments swapped
  trains[4][9].data[3] ^= 0x40;                           // a bit flipped that CAN's own CRC missed
  CanReassembler<2> re;
  CanSink sink;
  for (const auto& t : trains) {
    for (const CanFrame& f : t) {
      re.push(f, sink);
    }
  }
  using P = std::pair<std::uint8_t, std::uint8_t>;
  EXPECT_EQ(sink.node_seq, (std::vector<P>{{7, 0}, {7, 2}, {7, 5}}));
  EXPECT_EQ(re.stats().duplicate_segments, 1U);
  EXPECT_EQ(re.stats().lost_segments, 2U);  // the gap in train 1, the swap in train 3
  EXPECT_EQ(re.stats().bad_crc, 1U);
  EXPECT_EQ(re.stats().lost_packets, 3U);  // seq 1, 3, 4 never delivered
  EXPECT_GT(re.stats().orphans, 0U);       // the rest of an abandoned train
}

// Two hubs, frames dropped, repeated and swapped at random (fixed seed): every delivered packet is one that was
// sent, from the hub that sent it, and every train left untouched is delivered.
TEST(ProtoCan, RandomDamageNeverYieldsAPacketThatWasNotSent) {
  std::mt19937 rng(777);
  for (const CanFormat fmt : {CanFormat::kClassic, CanFormat::kFd}) {
    std::vector<CanFrame> bus;
    std::map<std::pair<int, int>, bool> intact;
    for (int i = 0; i < 150; ++i) {
      for (const std::uint8_t node : {std::uint8_t{4}, std::uint8_t{9}}) {
        SampleFrame s = golden_sample();
        s.sample_seq = static_cast<std::uint32_t>(i);
        s.imu[0].bus_error_count = node;
        auto train = segments(packet_of(s, static_cast<std::uint8_t>(i)),
                              make_can_id(CanPriority::kSample, node, Direction::kToHost), fmt);
        const auto what = rng() % 6;
        const std::size_t k = rng() % train.size();
        if (what == 0) {
          train.erase(train.begin() + static_cast<std::ptrdiff_t>(k));
        } else if (what == 1 && train.size() > 1) {
          std::swap(train[k], train[(k + 1) % train.size()]);
        } else if (what == 2) {
          train.insert(train.begin() + static_cast<std::ptrdiff_t>(k), train[k]);  // a repeat: still delivered
        }
        intact[{node, i}] = what >= 2 || (what == 1 && train.size() == 1);
        bus.insert(bus.end(), train.begin(), train.end());
      }
    }
    CanReassembler<4> re;
    std::map<std::pair<int, int>, int> got;
    for (const CanFrame& f : bus) {
      re.push(f, [&](const CanPacket& p) {
        const auto s = decode<SampleFrame>(p.packet);
        ASSERT_TRUE(s.has_value());
        EXPECT_EQ(s->imu[0].bus_error_count, p.from.node_id);
        EXPECT_EQ(s->sample_seq % 256, p.packet.seq);
        ++got[{p.from.node_id, static_cast<int>(s->sample_seq)}];
      });
    }
    for (const auto& [key, ok] : intact) {
      if (ok) {
        EXPECT_EQ(got[key], 1) << "node " << key.first << " packet " << key.second;
      }
      EXPECT_LE(got[key], 1);
    }
  }
}

TEST(ProtoCan, DuplicatePacketsForeignFramesAndBadLengths) {
  const std::uint16_t id = make_can_id(CanPriority::kAck, 2, Direction::kToHost);
  const auto train = segments(packet_of(golden_ack(), 9), id, CanFormat::kFd);
  ASSERT_EQ(train.size(), 1U);
  EXPECT_EQ(train[0].len, 20U);  // 1 + 16-byte packet = 17, padded to the DLC length 20
  CanReassembler<2> re;
  int got = 0;
  auto sink = [&](const CanPacket&) { ++got; };
  re.push(train[0], sink);
  re.push(train[0], sink);  // a retransmission
  EXPECT_EQ(got, 1);
  EXPECT_EQ(re.stats().duplicate_packets, 1U);
  CanFrame foreign = train[0];
  foreign.id = 0x7E8;  // an OBD reply: priority 7, not ours
  re.push(foreign, sink);
  EXPECT_EQ(re.stats().foreign, 1U);
  CanFrame odd = train[0];
  odd.len = 19;  // no DLC means 19 bytes in CAN FD
  re.push(odd, sink);
  CanFrame classic_long = train[0];
  classic_long.format = CanFormat::kClassic;  // 20 bytes cannot be a classic frame
  re.push(classic_long, sink);
  EXPECT_EQ(re.stats().malformed, 2U);
  EXPECT_EQ(got, 1);
}

TEST(ProtoCan, MoreSendersThanSlotsEvictsTheLeastRecent) {
  CanReassembler<2> re;
  CanSink sink;
  std::vector<std::vector<CanFrame>> trains;
  for (const std::uint8_t node : {std::uint8_t{1}, std::uint8_t{2}, std::uint8_t{3}}) {
    trains.push_back(segments(packet_of(golden_sample(), 0),
                              make_can_id(CanPriority::kSample, node, Direction::kToHost), CanFormat::kFd));
  }
  // Node 1 and 2 start; node 3's start takes node 1's slot; node 1's end then finds no packet in progress.
  re.push(trains[0][0], sink);
  re.push(trains[1][0], sink);
  re.push(trains[2][0], sink);
  re.push(trains[2][1], sink);
  re.push(trains[1][1], sink);
  re.push(trains[0][1], sink);
  using P = std::pair<std::uint8_t, std::uint8_t>;
  EXPECT_EQ(sink.node_seq, (std::vector<P>{{3, 0}, {2, 0}}));
  EXPECT_EQ(re.stats().evicted, 1U);
  EXPECT_EQ(re.stats().orphans, 1U);
}

TEST(ProtoCan, BusLoadArithmeticMatchesHandCounts) {
  // Classic 8-byte frame: 47 + 64 = 111 bits; worst stuffing floor((34 + 64 - 1) / 4) = 24 more.
  EXPECT_EQ(classic_frame_bits(8, false), 111U);
  EXPECT_EQ(classic_frame_bits(8, true), 135U);
  EXPECT_EQ(classic_frame_bits(0, true), 55U);  // 47 + floor(33 / 4)
  // CAN FD 64 bytes: 17 + 4 + 13 nominal; data phase 5 + 512 + 129 + 4 + 21 + 7.
  EXPECT_EQ(fd_frame_bits(64).nominal, 34U);
  EXPECT_EQ(fd_frame_bits(64).data, 678U);
  // CAN FD 8 bytes: 5 + 64 + (floor(85 / 4) - 4 = 17) + 4 + 17 + 6.
  EXPECT_EQ(fd_frame_bits(8).data, 113U);
  // A SampleFrame packet (112 bytes) takes 16 classic frames or 2 FD frames.
  const std::size_t packet = packet_of(golden_sample(), 0).size();
  EXPECT_EQ(packet, 112U);
  EXPECT_EQ(can_frames_for(packet, CanFormat::kClassic), 16U);
  EXPECT_EQ(can_frames_for(packet, CanFormat::kFd), 2U);
  EXPECT_EQ(fd_length_for(50), 64U);
  EXPECT_EQ(fd_length_for(9), 12U);
  EXPECT_EQ(fd_length_for(65), 0U);
}

// ------------------------------------------------------------------------------------------------------------
// Recording codec.

Bytes recording_bytes(int records, std::size_t cut_tail) {
  RecordingHeader h;
  h.start_unix_us = 1;
  h.device = golden_device_info();
  Bytes out(kMaxRecHeaderSize);
  out.resize(*encode_recording_header(h, Span<std::uint8_t>(out.data(), out.size())));
  for (int i = 0; i < records; ++i) {
    const Bytes f = frame_of(golden_sample(), static_cast<std::uint8_t>(i));
    std::array<std::uint8_t, kMaxRecordSize> rec{};
    const auto n = encode_record(static_cast<std::uint64_t>(i) * 5000, view(f), Span<std::uint8_t>(rec));
    out.insert(out.end(), rec.begin(), rec.begin() + static_cast<std::ptrdiff_t>(*n));
  }
  out.resize(out.size() - cut_tail);
  return out;
}

TEST(ProtoRecord, TruncatedTailIsToleratedAndReported) {
  const Bytes whole = recording_bytes(5, 0);
  const auto h = parse_recording_header(view(whole));
  ASSERT_TRUE(h.has_value());
  const std::size_t record_size = kRecordOverhead + 114;
  for (const std::size_t cut : {std::size_t{0}, std::size_t{1}, std::size_t{40}, record_size - 1}) {
    const Bytes b = recording_bytes(5, cut);
    std::vector<std::uint64_t> times;
    const ScanStats st = scan_records(view(b).subspan(h->size, b.size() - h->size),
                                      [&](const RecordView& r) { times.push_back(r.host_rx_us); });
    EXPECT_EQ(times.size(), cut == 0 ? 5U : 4U) << cut;
    EXPECT_EQ(st.truncated_tail_bytes, cut == 0 ? 0U : record_size - cut) << cut;
    EXPECT_EQ(st.corrupt_regions, 0U);
  }
  EXPECT_EQ(parse_recording_header(view(whole).subspan(0, 30)).error(), Error::kTruncated);
}

TEST(ProtoRecord, CorruptRecordInTheMiddleIsSkipped) {
  Bytes b = recording_bytes(5, 0);
  const std::size_t hs = parse_recording_header(view(b))->size;
  const std::size_t record_size = kRecordOverhead + 114;
  b[hs + record_size * 2 + 3] ^= 0x01;   // length byte of record 2: it now claims 370 bytes, more than may be
  b[hs + record_size * 3 + 50] ^= 0x80;  // a payload byte of record 3
  std::vector<std::uint64_t> times;
  const ScanStats st =
      scan_records(view(b).subspan(hs, b.size() - hs), [&](const RecordView& r) { times.push_back(r.host_rx_us); });
  EXPECT_EQ(times, (std::vector<std::uint64_t>{0, 5000, 20000}));
  EXPECT_EQ(st.bytes_skipped, 2 * record_size);
  EXPECT_EQ(st.truncated_tail_bytes, 0U);
  Bytes bad_header = b;
  bad_header[12] ^= 1;  // start time
  EXPECT_EQ(parse_recording_header(view(bad_header)).error(), Error::kBadCrc);
}

}  // namespace
}  // namespace legcal::proto
