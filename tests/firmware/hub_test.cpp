// The hub application end to end on the host: commands and answers over the real HID link code, sampling on a
// manual clock, NV through a fake store, and on-hub recalibration against the host pipeline on the same samples.
#include "legcal/firmware/app/hub.hpp"

#include <cmath>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/host/calibration.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal {
namespace {

using proto::MsgId;

class ManualClock final : public hal::Clock {
 public:
  [[nodiscard]] std::uint64_t now_us() const noexcept override { return t_us; }
  void delay_us(std::uint32_t us) noexcept override { t_us += us; }
  std::uint64_t t_us = 1000;
};

class LoopbackHid final : public hal::HidEndpoint {
 public:
  using Report = std::array<std::uint8_t, proto::kHidReportSize>;
  [[nodiscard]] hal::Result<void> send_report(Span<const std::uint8_t> r) noexcept override {
    if (!plugged) {
      return make_unexpected(hal::Error::kDisconnected);
    }
    if (to_host.size() >= capacity) {
      return make_unexpected(hal::Error::kBusy);
    }
    Report rep{};
    std::copy(r.begin(), r.end(), rep.begin());
    to_host.push_back(rep);
    return {};
  }
  [[nodiscard]] hal::Result<std::size_t> receive_report(Span<std::uint8_t> out) noexcept override {
    if (to_hub.empty()) {
      return std::size_t{0};
    }
    std::copy(to_hub.front().begin(), to_hub.front().end(), out.begin());
    to_hub.pop_front();
    return proto::kHidReportSize;
  }
  [[nodiscard]] bool connected() const noexcept override { return plugged; }
  std::deque<Report> to_host;
  std::deque<Report> to_hub;
  std::size_t capacity = 1U << 20U;
  bool plugged = true;
};

/// An IMU whose readings come from a function of time (the simulator's body model in the recalibration test).
class ScriptedImu final : public firmware::sensing::Imu {
 public:
  explicit ScriptedImu(const hal::Clock& clock) : clock_(clock) {}
  [[nodiscard]] Expected<void, firmware::sensing::ImuError> start(
      const firmware::sensing::ImuConfig& c) noexcept override {
    config = c;
    ++starts;
    if (fail_start) {
      return make_unexpected(firmware::sensing::ImuError::kWrongIdentity);
    }
    return {};
  }
  [[nodiscard]] Expected<firmware::sensing::ImuReading, firmware::sensing::ImuError> read() noexcept override {
    if (fail_reads > 0) {
      --fail_reads;
      return make_unexpected(firmware::sensing::ImuError::kBus);
    }
    return source ? source(clock_.now_us()) : firmware::sensing::ImuReading{};
  }
  [[nodiscard]] proto::ImuChip chip() const noexcept override { return proto::ImuChip::kIcm20948; }
  [[nodiscard]] std::uint8_t caps() const noexcept override { return proto::kCapMag; }
  std::function<firmware::sensing::ImuReading(std::uint64_t)> source;
  firmware::sensing::ImuConfig config;
  bool fail_start = false;
  int fail_reads = 0;
  int starts = 0;

 private:
  const hal::Clock& clock_;
};

class MemStore final : public firmware::storage::LeverArmStore {
 public:
  [[nodiscard]] Expected<proto::LeverArms, firmware::storage::StoreError> load() noexcept override {
    if (!record) {
      return make_unexpected(firmware::storage::StoreError::kEmpty);
    }
    return *record;
  }
  [[nodiscard]] Expected<void, firmware::storage::StoreError> store(const proto::LeverArms& r) noexcept override {
    if (fail) {
      return make_unexpected(firmware::storage::StoreError::kIo);
    }
    record = r;
    ++writes;
    return {};
  }
  [[nodiscard]] Expected<void, firmware::storage::StoreError> erase_all() noexcept override {
    record.reset();
    return {};
  }
  [[nodiscard]] std::uint8_t invalid_slots() const noexcept override { return invalid; }
  std::optional<proto::LeverArms> record;
  bool fail = false;
  int writes = 0;
  std::uint8_t invalid = 0;
};

struct Received {
  MsgId id;
  std::uint8_t seq;
  std::vector<std::uint8_t> payload;
  std::uint8_t version;
  template <typename M>
  [[nodiscard]] M as() const {
    const auto m = proto::decode_payload<M>(version, Span<const std::uint8_t>(payload.data(), payload.size()));
    EXPECT_TRUE(m.has_value());
    return m ? *m : M{};
  }
};

class Bench : public ::testing::Test {
 protected:
  Bench() : imu_a(clock), imu_b(clock), imu_c(clock) {}

  void make_hub() {
    firmware::app::BoardInfo board;
    board.serial = 0x1234'5678'9ABCULL;
    board.hw_version = 0x0102;
    recal = std::make_unique<firmware::app::Recalibrator>();
    hub = std::make_unique<firmware::app::Hub>(clock, std::array<firmware::sensing::Imu*, 3>{&imu_a, &imu_b, &imu_c},
                                               link, store, *recal, board);
    hub->start();
  }

  template <typename M>
  std::uint8_t command(const M& m) {
    std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
    const std::uint8_t seq = host_seq++;
    const auto n = proto::encode_frame(m, seq, Span<std::uint8_t>(frame.data(), frame.size()));
    EXPECT_TRUE(n.has_value());
    std::array<std::uint8_t, 5 * proto::kHidReportSize> reports{};
    const auto k = proto::encode_hid_reports(proto::kHidReportIdOut, Span<const std::uint8_t>(frame.data(), *n),
                                             Span<std::uint8_t>(reports.data(), reports.size()));
    EXPECT_TRUE(k.has_value());
    for (std::size_t r = 0; r < *k; ++r) {
      LoopbackHid::Report rep{};
      std::copy_n(reports.begin() + static_cast<std::ptrdiff_t>(r * proto::kHidReportSize), proto::kHidReportSize,
                  rep.begin());
      hid.to_hub.push_back(rep);
    }
    return seq;
  }

  /// Decodes everything the hub sent since the last call.
  std::vector<Received> drain() {
    std::vector<Received> out;
    while (!hid.to_host.empty()) {
      const auto rep = hid.to_host.front();
      hid.to_host.pop_front();
      (void)decoder.feed_report(Span<const std::uint8_t>(rep.data(), rep.size()), [&](const proto::PacketView& p) {
        out.push_back({p.id, p.seq, std::vector<std::uint8_t>(p.payload.begin(), p.payload.end()), p.version});
      });
    }
    return out;
  }

  /// Runs the main loop for duration_us of hub time, one tick per millisecond, solving any ready window.
  void run_for(std::uint64_t duration_us) {
    const std::uint64_t end = clock.t_us + duration_us;
    while (clock.t_us < end) {
      clock.t_us += 1000;
      hub->tick();
      recal->run_pending();
    }
  }

  static std::vector<Received> only(const std::vector<Received>& all, MsgId id) {
    std::vector<Received> out;
    for (const auto& r : all) {
      if (r.id == id) {
        out.push_back(r);
      }
    }
    return out;
  }

  ManualClock clock;
  ScriptedImu imu_a;
  ScriptedImu imu_b;
  ScriptedImu imu_c;
  LoopbackHid hid;
  firmware::link::HidLink link{hid};
  MemStore store;
  std::unique_ptr<firmware::app::Recalibrator> recal;
  std::unique_ptr<firmware::app::Hub> hub;
  proto::HidReportDecoder decoder{proto::kHidReportIdIn};
  std::uint8_t host_seq = 0;
};

firmware::sensing::ImuReading at_rest() {
  firmware::sensing::ImuReading r;
  r.acc_mps2 = {0.0F, 0.0F, 9.81F};
  r.mag_ut = {0.0F, 20.0F, -40.0F};
  r.mag_valid = true;
  return r;
}

TEST_F(Bench, StartStreamSendsDeviceInfoThenAckThenFramesOnTheSampleGrid) {
  for (ScriptedImu* i : {&imu_a, &imu_b, &imu_c}) {
    i->source = [](std::uint64_t) { return at_rest(); };
  }
  make_hub();
  const std::uint8_t seq = command(proto::StartStream{});
  run_for(100'000);
  const auto got = drain();
  ASSERT_GE(got.size(), 3U);
  EXPECT_EQ(got[0].id, MsgId::kDeviceInfo);
  const auto info = got[0].as<proto::DeviceInfo>();
  EXPECT_EQ(info.serial, 0x1234'5678'9ABCULL);
  EXPECT_EQ(info.sample_rate_hz, 100);
  EXPECT_EQ(info.imu_chip[1], proto::ImuChip::kIcm20948);
  EXPECT_EQ(info.imu_caps[2], proto::kCapMag | proto::kCapQuat);
  ASSERT_EQ(got[1].id, MsgId::kAck);
  EXPECT_EQ(got[1].as<proto::Ack>().command, MsgId::kStartStream);
  EXPECT_EQ(got[1].as<proto::Ack>().command_seq, seq);
  const auto frames = only(got, MsgId::kSampleFrame);
  ASSERT_GE(frames.size(), 9U);
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const auto a = frames[i - 1].as<proto::SampleFrame>();
    const auto b = frames[i].as<proto::SampleFrame>();
    EXPECT_EQ(b.sample_seq, a.sample_seq + 1);
    EXPECT_EQ(b.timestamp_us - a.timestamp_us, 10'000U);
    EXPECT_NE(b.imu[0].flags & proto::kImuPresent, 0);
    EXPECT_NEAR(b.imu[0].acc_mps2[2], 9.81F, 0.005F);
  }
  EXPECT_EQ(imu_a.config.odr_hz, 100);
}

TEST_F(Bench, LateTickSkipsInstantsOnTheGridAndSaysSo) {
  make_hub();
  (void)command(proto::StartStream{});
  run_for(30'000);
  (void)drain();
  clock.t_us = hub->next_sample_us() + 35'000;  // 3.5 periods late: instants +0, +1, +2 periods are gone
  hub->tick();
  run_for(20'000);
  const auto frames = only(drain(), MsgId::kSampleFrame);
  ASSERT_GE(frames.size(), 2U);
  EXPECT_EQ(hub->stats().overruns, 3U);
  bool saw_overrun_flag = false;
  for (const auto& f : frames) {
    saw_overrun_flag = saw_overrun_flag || (f.as<proto::SampleFrame>().hub_flags & proto::kHubSampleOverrun) != 0;
  }
  EXPECT_TRUE(saw_overrun_flag);
}

/// Yaw of a streamed quaternion that rotates about z only.
double yaw_of(const proto::SampleFrame& f, std::size_t imu) {
  const auto& q = f.imu[imu].quat_wxyz;
  return 2.0 * std::atan2(static_cast<double>(q[3]), static_cast<double>(q[0]));
}

TEST_F(Bench, AShortSkipIsBridgedInTheFusionAndALongOneRestartsIt) {
  // Spinning about the vertical at 1 rad/s, no magnetometer: the 6D yaw is the integral of the rate.
  for (ScriptedImu* i : {&imu_a, &imu_b, &imu_c}) {
    i->source = [](std::uint64_t) {
      firmware::sensing::ImuReading r;
      r.acc_mps2 = {0.0F, 0.0F, 9.81F};
      r.gyr_rad_s = {0.0F, 0.0F, 1.0F};
      return r;
    };
  }
  make_hub();
  (void)command(proto::StartStream{});
  run_for(3'000'000);  // past the filter's start-up, so that its output is flagged valid
  auto frames = only(drain(), MsgId::kSampleFrame);
  ASSERT_FALSE(frames.empty());
  ASSERT_NE(frames.back().as<proto::SampleFrame>().imu[0].flags & proto::kImuFusionValid, 0);
  const auto a = frames.back().as<proto::SampleFrame>();
  clock.t_us = hub->next_sample_us() + 35'000;  // three instants skipped
  hub->tick();
  run_for(20'000);
  frames = only(drain(), MsgId::kSampleFrame);
  ASSERT_GE(frames.size(), 2U);
  const auto b = frames[0].as<proto::SampleFrame>();
  ASSERT_EQ(b.sample_seq - a.sample_seq, 4U);
  ASSERT_NE(b.hub_flags & proto::kHubSampleOverrun, 0);
  // Four periods of rotation between the two frames, as if no instant had been skipped (one period without it).
  double d = yaw_of(b, 0) - yaw_of(a, 0);
  d = std::remainder(d, 2.0 * 3.14159265358979);
  EXPECT_NEAR(d, 0.04, 0.004);
  EXPECT_NE(b.imu[0].flags & proto::kImuFusionValid, 0);

  // Half a second lost: the orientation is unknown, and the filter says so until it has settled again.
  clock.t_us = hub->next_sample_us() + 500'000;
  hub->tick();
  frames = only(drain(), MsgId::kSampleFrame);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].as<proto::SampleFrame>().imu[0].flags & proto::kImuFusionValid, 0);
  run_for(3'000'000);
  frames = only(drain(), MsgId::kSampleFrame);
  ASSERT_FALSE(frames.empty());
  EXPECT_NE(frames.back().as<proto::SampleFrame>().imu[0].flags & proto::kImuFusionValid, 0);
}

proto::LeverArms some_record() {
  proto::LeverArms r;
  r.generation = 7;
  r.source = proto::LeverSource::kHost;
  r.lever_m = {0.05F, 0.09F, 0.03F, -0.17F, 0.004F, 0.03F, 0.2F, 0.01F, 0.0F, -0.2F, 0.02F, 0.01F};
  r.std_m.fill(0.001F);
  r.hip_axis_B = {0.0F, 0.0F, 1.0F};
  r.knee_axis_B = {0.0F, 0.0F, 1.0F};
  r.knee_axis_C = {0.0F, 0.0F, 1.0F};
  return r;
}

std::vector<std::uint8_t> bytes_of(const proto::LeverArms& r) {
  std::array<std::uint8_t, proto::kLeverArmsSize> b{};
  const auto n = proto::encode_payload(r, Span<std::uint8_t>(b.data(), b.size()));
  EXPECT_TRUE(n.has_value());
  return std::vector<std::uint8_t>(b.begin(), b.end());
}

TEST_F(Bench, SetLeverArmsIsStoredAndReadBackByteForByte) {
  make_hub();
  proto::SetLeverArms set;
  set.record = some_record();
  (void)command(set);
  run_for(2000);
  auto got = drain();
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].id, MsgId::kAck);
  ASSERT_TRUE(store.record.has_value());
  EXPECT_EQ(bytes_of(*store.record), bytes_of(set.record));
  (void)command(proto::GetLeverArms{});
  run_for(2000);
  got = drain();
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(got[0].id, MsgId::kLeverArms);
  EXPECT_EQ(got[0].payload, bytes_of(set.record));
  EXPECT_EQ(got[1].id, MsgId::kAck);
}

TEST_F(Bench, AnAckedResetIsTheLastThingTheHubSaysEvenMidStream) {
  make_hub();
  (void)command(proto::StartStream{});
  run_for(50'000);
  (void)drain();
  // The reset arrives on the very tick a sample is due: the hub must not stream after acknowledging it.
  clock.t_us = hub->next_sample_us() - 1000;
  proto::Reset reset;
  reset.kind = proto::ResetKind::kReboot;
  const std::uint8_t r = command(reset);
  clock.t_us += 1000;
  hub->tick();
  EXPECT_TRUE(hub->reset_requested());
  hub->tick();
  const auto got = drain();
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.back().id, MsgId::kAck);
  EXPECT_EQ(got.back().as<proto::Ack>().command, MsgId::kReset);
  EXPECT_EQ(got.back().as<proto::Ack>().command_seq, r);
}

TEST_F(Bench, StoredLeverArmsSurviveARestartOfTheHub) {
  store.record = some_record();
  make_hub();
  EXPECT_EQ(hub->lever_arms().generation, 7U);
  EXPECT_EQ(bytes_of(hub->lever_arms()), bytes_of(some_record()));
}

TEST_F(Bench, BadRecordCrcAndStorageFailureAreNackedAndKeepTheOldRecord) {
  store.record = some_record();
  make_hub();
  // A record with a broken CRC: encode a good one, then flip a byte of its body inside the frame.
  proto::SetLeverArms set;
  set.record = some_record();
  set.record.generation = 8;
  std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
  // The link drops a packet that repeats the previous one's sequence number: take a fresh one.
  const auto n = proto::encode_frame(set, host_seq++, Span<std::uint8_t>(frame.data(), frame.size()));
  ASSERT_TRUE(n.has_value());
  frame[proto::kSyncSize + proto::kPacketHeaderSize + 20] ^= 0x01U;
  // Recompute the packet CRC so only the record's own CRC-32C is wrong.
  const std::size_t body = *n - proto::kSyncSize - proto::kCrcSize;
  const std::uint16_t crc = proto::crc16(Span<const std::uint8_t>(frame.data() + proto::kSyncSize, body));
  frame[proto::kSyncSize + body] = static_cast<std::uint8_t>(crc & 0xFFU);
  frame[proto::kSyncSize + body + 1] = static_cast<std::uint8_t>(crc >> 8U);
  std::array<std::uint8_t, 5 * proto::kHidReportSize> reports{};
  const auto k = proto::encode_hid_reports(proto::kHidReportIdOut, Span<const std::uint8_t>(frame.data(), *n),
                                           Span<std::uint8_t>(reports.data(), reports.size()));
  ASSERT_TRUE(k.has_value());
  for (std::size_t r = 0; r < *k; ++r) {
    LoopbackHid::Report rep{};
    std::copy_n(reports.begin() + static_cast<std::ptrdiff_t>(r * proto::kHidReportSize), proto::kHidReportSize,
                rep.begin());
    hid.to_hub.push_back(rep);
  }
  run_for(2000);
  auto got = drain();
  ASSERT_EQ(got.size(), 1U);
  ASSERT_EQ(got[0].id, MsgId::kNack);
  EXPECT_EQ(got[0].as<proto::Nack>().reason, proto::NackReason::kBadRecordCrc);

  store.fail = true;
  (void)command(set);
  run_for(2000);
  got = drain();
  ASSERT_EQ(got.size(), 1U);
  ASSERT_EQ(got[0].id, MsgId::kNack);
  EXPECT_EQ(got[0].as<proto::Nack>().reason, proto::NackReason::kStorageFailure);
  EXPECT_EQ(hub->lever_arms().generation, 7U);
}

TEST_F(Bench, LeverArmsOutsidePhysicalBoundsAreNackedAndKeepTheOldRecord) {
  store.record = some_record();
  make_hub();
  const int writes_before = store.writes;
  struct Case {
    const char* what;
    void (*spoil)(proto::LeverArms*);
    std::uint16_t detail;
  };
  const Case cases[] = {
      {"l_mA 0.61 m", [](proto::LeverArms* r) { r->lever_m[0] = 0.61F; }, 1},
      {"l_nC 0.6 m split over x and y plus a little",
       [](proto::LeverArms* r) {
         r->lever_m[9] = 0.43F;
         r->lever_m[10] = 0.43F;
         r->lever_m[11] = 0.0F;
       },
       4},
      {"hip axis of length 2",
       [](proto::LeverArms* r) {
         r->hip_axis_B = {0.0F, 0.0F, 2.0F};
       },
       5},
      {"knee axis C of length 0.5",
       [](proto::LeverArms* r) {
         r->knee_axis_C = {0.5F, 0.0F, 0.0F};
       },
       7},
  };
  std::uint32_t gen = 8;
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    proto::SetLeverArms set;
    set.record = some_record();
    set.record.generation = gen++;
    c.spoil(&set.record);
    (void)command(set);
    run_for(2000);
    const auto got = drain();
    ASSERT_EQ(got.size(), 1U);
    ASSERT_EQ(got[0].id, MsgId::kNack);
    EXPECT_EQ(got[0].as<proto::Nack>().reason, proto::NackReason::kOutOfRange);
    EXPECT_EQ(got[0].as<proto::Nack>().detail, c.detail);
    EXPECT_EQ(hub->lever_arms().generation, 7U);
  }
  EXPECT_EQ(store.writes, writes_before);  // nothing reached the flash
  // Just inside the bound, and hand-pushed (no axes): stored.
  proto::SetLeverArms set;
  set.record = some_record();
  set.record.generation = 20;
  set.record.lever_m[0] = 0.599F;
  set.record.lever_m[1] = 0.0F;
  set.record.lever_m[2] = 0.0F;
  set.record.hip_axis_B = {0.0F, 0.0F, 0.0F};
  (void)command(set);
  run_for(2000);
  const auto got = drain();
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].id, MsgId::kAck);
  EXPECT_EQ(hub->lever_arms().generation, 20U);
}

TEST_F(Bench, SetConfigValidatesAndChangesTheSamplePeriod) {
  make_hub();
  proto::SetConfig c;
  c.sample_rate_hz = 150;
  (void)command(c);
  run_for(2000);
  auto got = drain();
  ASSERT_EQ(got.size(), 1U);
  ASSERT_EQ(got[0].id, MsgId::kNack);
  EXPECT_EQ(got[0].as<proto::Nack>().reason, proto::NackReason::kOutOfRange);
  EXPECT_EQ(got[0].as<proto::Nack>().detail, 150);

  c.sample_rate_hz = 400;
  (void)command(c);
  (void)command(proto::StartStream{});
  run_for(50'000);
  const auto all = drain();
  EXPECT_EQ(all[0].id, MsgId::kAck);
  const auto frames = only(all, MsgId::kSampleFrame);
  ASSERT_GE(frames.size(), 10U);
  EXPECT_EQ(frames[2].as<proto::SampleFrame>().timestamp_us - frames[1].as<proto::SampleFrame>().timestamp_us, 2500U);
  EXPECT_EQ(imu_b.config.odr_hz, 400);
}

TEST_F(Bench, UnknownCommandsAndHubMessagesAreNacked) {
  make_hub();
  (void)command(proto::Ack{});  // a hub-to-host message sent to the hub
  run_for(2000);
  const auto got = drain();
  ASSERT_EQ(got.size(), 1U);
  ASSERT_EQ(got[0].id, MsgId::kNack);
  EXPECT_EQ(got[0].as<proto::Nack>().reason, proto::NackReason::kUnknownCommand);
  EXPECT_EQ(got[0].as<proto::Nack>().command, MsgId::kAck);
}

TEST_F(Bench, MissingImuIsReportedRetriedAndBlocksRecalibration) {
  imu_c.fail_start = true;
  make_hub();
  (void)command(proto::StartStream{});
  run_for(20'000);
  auto got = drain();
  const auto events = only(got, MsgId::kEvent);
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events[0].as<proto::Event>().code, proto::EventCode::kImuMissing);
  EXPECT_EQ(events[0].as<proto::Event>().imu, 2);
  const auto info = only(got, MsgId::kDeviceInfo);
  ASSERT_EQ(info.size(), 1U);
  EXPECT_EQ(info[0].as<proto::DeviceInfo>().imu_chip[2], proto::ImuChip::kNone);
  const auto frames = only(got, MsgId::kSampleFrame);
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(frames.back().as<proto::SampleFrame>().imu[2].flags & proto::kImuPresent, 0);
  (void)command(proto::Recalibrate{});
  run_for(2000);
  const auto nacks = only(drain(), MsgId::kNack);
  ASSERT_EQ(nacks.size(), 1U);
  EXPECT_EQ(nacks[0].as<proto::Nack>().reason, proto::NackReason::kInvalidState);
  // The hub keeps trying: once the chip answers, it is back.
  const int starts = imu_c.starts;
  imu_c.fail_start = false;
  run_for(1'100'000);
  EXPECT_GT(imu_c.starts, starts);
  EXPECT_TRUE(hub->imu_present(2));
}

TEST_F(Bench, RecalibrateRejectsWindowsOutsideTheRamBudget) {
  make_hub();
  proto::Recalibrate r;
  r.window_length_ms = 5000;
  (void)command(r);
  r.window_length_ms = 60000;
  (void)command(r);
  run_for(2000);
  const auto nacks = only(drain(), MsgId::kNack);
  ASSERT_EQ(nacks.size(), 2U);
  EXPECT_EQ(nacks[0].as<proto::Nack>().reason, proto::NackReason::kOutOfRange);
  EXPECT_EQ(nacks[1].as<proto::Nack>().reason, proto::NackReason::kOutOfRange);
  EXPECT_EQ(nacks[1].as<proto::Nack>().detail, firmware::app::Recalibrator::max_window_ms(100) / 100);
  EXPECT_GE(firmware::app::Recalibrator::max_window_ms(100), 30000U);
}

/// The simulator's body model as three IMUs: exact specific force, rate and field at the hub's sample instants.
void attach_body(const sim::LowerBodyModel& body, std::array<ScriptedImu*, 3> imus) {
  for (std::size_t s = 0; s < 3; ++s) {
    imus[s]->source = [&body, s](std::uint64_t t_us) {
      const sim::BodyState st = body.evaluate(static_cast<double>(t_us) * 1e-6);
      const sim::ImuKinematics& k = st.imu[s];
      const Eigen::Vector3d f = k.specific_force_mps2();
      const Eigen::Vector3d m = k.R_GS.transpose() * sim::kEarthField_ut;
      firmware::sensing::ImuReading r;
      for (int i = 0; i < 3; ++i) {
        r.acc_mps2[static_cast<std::size_t>(i)] = static_cast<float>(f(i));
        r.gyr_rad_s[static_cast<std::size_t>(i)] = static_cast<float>(k.omega_rad_s(i));
        r.mag_ut[static_cast<std::size_t>(i)] = static_cast<float>(m(i));
      }
      r.mag_valid = true;
      return r;
    };
  }
}

TEST_F(Bench, OnHubRecalibrationMatchesTheHostPipelineOnTheStreamedSamples) {
  sim::SimConfig sc;
  sc.motion_type = 0;
  sc.seed = 5;
  sc.duration_s = 60.0;
  const sim::LowerBodyModel body(sc);
  attach_body(body, {&imu_a, &imu_b, &imu_c});
  make_hub();
  (void)command(proto::StartStream{});
  run_for(3'000'000);  // the filters settle
  (void)drain();
  proto::Recalibrate rc;
  rc.window_length_ms = 30000;
  (void)command(rc);
  run_for(31'000'000);
  const auto got = drain();

  // The window starts with the first SampleFrame after the Recalibrate Ack.
  std::size_t ack_at = got.size();
  for (std::size_t i = 0; i < got.size(); ++i) {
    if (got[i].id == MsgId::kAck && got[i].as<proto::Ack>().command == MsgId::kRecalibrate) {
      ack_at = i;
      break;
    }
  }
  ASSERT_LT(ack_at, got.size());
  io::Recording rec;
  rec.has_imu = {true, true, true};
  rec.has_quat = {true, true, true};
  for (std::size_t i = ack_at; i < got.size() && rec.size() < 3000; ++i) {
    if (got[i].id != MsgId::kSampleFrame) {
      continue;
    }
    const auto f = got[i].as<proto::SampleFrame>();
    rec.t_s.push_back(static_cast<double>(f.timestamp_us) * 1e-6);
    std::array<io::ImuRow, 3> row{};
    for (std::size_t s = 0; s < 3; ++s) {
      for (std::size_t k = 0; k < 3; ++k) {
        row[s].acc_mps2[k] = f.imu[s].acc_mps2[k];
        row[s].gyr_rad_s[k] = f.imu[s].gyr_rad_s[k];
      }
      for (std::size_t k = 0; k < 4; ++k) {
        row[s].quat_wxyz[k] = f.imu[s].quat_wxyz[k];
      }
    }
    rec.rows.push_back(row);
  }
  ASSERT_EQ(rec.size(), 3000U);

  const auto results = only(got, MsgId::kLeverArms);
  ASSERT_EQ(results.size(), 1U);
  const auto hub_rec = results[0].as<proto::LeverArms>();
  EXPECT_EQ(hub_rec.source, proto::LeverSource::kOnHub);
  EXPECT_EQ(hub_rec.status, static_cast<std::uint8_t>(calib::CalibStatus::kOk));
  const auto events = only(got, MsgId::kEvent);
  ASSERT_FALSE(events.empty());
  const auto done = events.back().as<proto::Event>();
  EXPECT_EQ(done.code, proto::EventCode::kRecalibrationDone);
  EXPECT_NE(static_cast<std::uint32_t>(done.value) & (1U << 8U), 0U) << "stored";
  ASSERT_TRUE(store.record.has_value());
  EXPECT_EQ(store.record->generation, 1U);

  host::PipelineOptions<double> po;
  po.preprocess.output_rate_hz = 20.0;
  // The hub's variant of the preprocessing: the fixed window, no time-offset search (docs/preprocessing.md).
  po.adapt.choose_window = false;
  po.adapt.estimate_time_offsets = false;
  const auto host_result = host::run_pipeline<double>(rec, po);
  ASSERT_TRUE(host_result.has_value()) << host_result.error();
  ASSERT_TRUE(host_result->result.ok());
  const VecN<double, 12> h = host_result->result.lever.stacked();
  double worst_vs_host = 0.0;
  for (int k = 0; k < 12; ++k) {
    worst_vs_host =
        std::max(worst_vs_host, std::abs(h(k) - static_cast<double>(hub_rec.lever_m[static_cast<std::size_t>(k)])));
  }
  EXPECT_LT(worst_vs_host, 1e-4) << "hub and host disagree on the same samples";
  // And both are near the truth (the hub's own fusion supplies the orientations).
  const sim::Truth& t = body.truth();
  const std::array<const std::array<double, 3>*, 4> truth = {&t.l_mA, &t.l_mB, &t.l_nB, &t.l_nC};
  double worst_vs_truth = 0.0;
  for (std::size_t v = 0; v < 4; ++v) {
    for (std::size_t k = 0; k < 3; ++k) {
      worst_vs_truth =
          std::max(worst_vs_truth, std::abs((*truth[v])[k] - static_cast<double>(hub_rec.lever_m[3 * v + k])));
    }
  }
  EXPECT_LT(worst_vs_truth, 0.01);
  std::printf("hub vs host %.1f um, hub vs truth %.2f mm\n", worst_vs_host * 1e6, worst_vs_truth * 1e3);
}

}  // namespace
}  // namespace legcal
