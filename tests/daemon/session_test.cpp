// Session logic against a fake link and a fake solver, on virtual time: handshake, ingest (gaps, time jumps,
// duplicates), window filling, push with Ack / Nack / retry / timeout, read-back verification, history file.
#include "legcal/session/session.hpp"

#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <sstream>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "legcal/link/link.hpp"
#include "legcal/sim/simulator.hpp"
#include "temp_dir.hpp"

namespace legcal::session {
namespace {

// Encodes a message the way a hub would send it, as the link would deliver it.
template <typename M>
link::Packet hub_packet(const M& m, std::uint8_t seq = 0, std::uint64_t rx_us = 0) {
  std::array<std::uint8_t, proto::kMaxPacketSize> buf{};
  const auto n = proto::encode_packet(m, seq, Span<std::uint8_t>(buf));
  EXPECT_TRUE(n.has_value());
  const auto v = proto::parse_packet(Span<const std::uint8_t>(buf.data(), *n));
  EXPECT_TRUE(v.has_value());
  return link::Packet::from_view(*v, rx_us);
}

class FakeLink final : public link::Link {
 public:
  Expected<void, link::LinkFailure> open() override { return {}; }
  void close() noexcept override {}
  bool is_open() const noexcept override { return true; }
  Expected<void, link::LinkFailure> send_packet(Span<const std::uint8_t> packet) override {
    const auto v = proto::parse_packet(packet);
    EXPECT_TRUE(v.has_value());
    sent.push_back(link::Packet::from_view(*v, 0));
    return {};
  }
  Expected<std::size_t, link::LinkFailure> poll(std::vector<link::Packet>*, int) override { return std::size_t{0}; }
  link::LinkStats stats() const override { return {}; }
  std::string describe() const override { return "fake"; }

  /// Removes and returns the oldest command sent (fails the test if there is none).
  link::Packet take() {
    EXPECT_FALSE(sent.empty());
    if (sent.empty()) {
      return {};
    }
    link::Packet p = sent.front();
    sent.pop_front();
    return p;
  }
  std::deque<link::Packet> sent;
};

class FakeSolver final : public Solver {
 public:
  void submit(io::Recording rec) override {
    submitted.push_back(std::move(rec));
    pending = true;
  }
  std::optional<SolveOutput> poll() override {
    if (!pending || !release) {
      return std::nullopt;
    }
    pending = false;
    SolveOutput o;
    o.input_ok = true;
    o.result.result.status = status;
    o.result.result.method = calib::Method::kAuto;
    o.result.result.lever.l_ma_m = Vec3<double>(0.10, -0.02, 0.05);
    o.result.result.lever.l_mb_m = Vec3<double>(-0.20, 0.01, 0.06);
    o.result.result.lever.l_nb_m = Vec3<double>(0.21, 0.00, 0.05);
    o.result.result.lever.l_nc_m = lever_nc_m;
    o.result.result.std_m.l_nc_m = Vec3<double>(0.001, std::numeric_limits<double>::infinity(), 0.002);
    o.result.result.knee_axis_b = Vec3<double>(0, 1, 0);
    o.result.gate.hip.verdict = hip_verdict;
    o.result.gate.hip.reason = hip_verdict == calib::Verdict::kOk ? calib::GateReason::kNone : hip_reason;
    o.result.gate.knee.verdict = calib::Verdict::kOk;
    o.result.gate.knee.reason = calib::GateReason::kNone;
    o.json = {{"status", calib::to_string(status)}};
    return o;
  }
  std::vector<io::Recording> submitted;
  bool pending = false;
  bool release = true;
  calib::CalibStatus status = calib::CalibStatus::kOk;
  calib::Verdict hip_verdict = calib::Verdict::kOk;
  calib::GateReason hip_reason = calib::GateReason::kNone;
  Vec3<double> lever_nc_m{-0.15, 0.02, 0.04};
};

proto::DeviceInfo test_info(std::uint16_t rate_hz = 100) {
  proto::DeviceInfo d;
  d.serial = 0x1234;
  d.sample_rate_hz = rate_hz;
  for (std::size_t i = 0; i < proto::kImuCount; ++i) {
    d.imu_chip[i] = proto::ImuChip::kSimulated;
    d.imu_caps[i] = proto::kCapMag | proto::kCapQuat;
  }
  return d;
}

proto::SampleFrame sample(std::uint32_t seq, std::uint64_t ts_us) {
  proto::SampleFrame s;
  s.sample_seq = seq;
  s.timestamp_us = ts_us;
  for (std::size_t i = 0; i < proto::kImuCount; ++i) {
    s.imu[i].flags = proto::kImuPresent | proto::kImuFusionValid | proto::kImuMagValid;
    s.imu[i].acc_mps2 = {0.0F, 0.0F, 9.81F};
    // Some rotation so the meter has something; exact values do not matter here.
    s.imu[i].gyr_rad_s = {0.1F * static_cast<float>(i), 0.2F, static_cast<float>(seq % 7) * 0.05F};
  }
  return s;
}

using test::TempDir;

class SessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config.window_s = 2.0;
    config.max_window_s = 2.0;
    config.excitation_target = 0.0;  // the fake samples do not move; MaxWindowBelowTheTarget... sets it
    config.command_timeout_ms = 100;
    config.command_retries = 2;
    config.time_sync_interval_ms = 1000000;  // out of the way unless a test wants it
    auto s = std::make_unique<FakeSolver>();
    solver = s.get();
    session = std::make_unique<Session>(0x1234, config, std::move(s), &store);
  }

  // Attach and answer the start-up commands: GetLeverArms (an empty default record), StartStream.
  void connect() {
    session->attach(&link, test_info(), now);
    tick();
    link::Packet get = link.take();
    ASSERT_EQ(get.id, proto::MsgId::kGetLeverArms);
    session->on_packet(hub_packet(proto::LeverArms{}), now);
    session->on_packet(hub_packet(proto::Ack{proto::MsgId::kGetLeverArms, get.seq, 0}), now);
    tick();
    link::Packet start = link.take();
    ASSERT_EQ(start.id, proto::MsgId::kStartStream);
    session->on_packet(hub_packet(proto::Ack{proto::MsgId::kStartStream, start.seq, 0}), now);
    tick();
    link::Packet sync = link.take();  // the first TimeSync goes out as soon as the hub streams
    ASSERT_EQ(sync.id, proto::MsgId::kTimeSync);
    session->on_packet(hub_packet(proto::Ack{proto::MsgId::kTimeSync, sync.seq, 777}), now);
    EXPECT_TRUE(session->status()["time_sync"]["valid"].get<bool>());
  }
  void tick(std::uint64_t advance_us = 1000) {
    now += advance_us;
    session->tick(now);
  }
  void feed(std::uint32_t from_seq, std::uint32_t count, std::uint64_t ts_offset_us = 0) {
    for (std::uint32_t k = from_seq; k < from_seq + count; ++k) {
      session->on_packet(hub_packet(sample(k, ts_offset_us + 10000ULL * k)), now);
    }
  }
  // Fills the window (2 s at 100 Hz) so that the solve runs, then lets the fake solver answer.
  void fill_and_solve() {
    feed(0, 201);
    tick();
  }
  // Connects, solves, and acks the SetLeverArms that follows: the session is then verifying. Returns the push.
  link::Packet push_acked() {
    connect();
    fill_and_solve();
    tick();
    link::Packet set = link.take();
    EXPECT_EQ(set.id, proto::MsgId::kSetLeverArms);
    session->on_packet(hub_packet(proto::Ack{proto::MsgId::kSetLeverArms, set.seq, 0}), now);
    return set;
  }
  nlohmann::ordered_json outcome() const { return session->status()["operation"]["outcome"]; }
  std::string state() const { return session->status()["operation"]["state"].get<std::string>(); }

  TempDir dir;
  HistoryStore store{dir.path};
  SessionConfig config;
  FakeLink link;
  FakeSolver* solver = nullptr;
  std::unique_ptr<Session> session;
  std::uint64_t now = 1000000;
};

TEST_F(SessionTest, HandshakeReadsRecordAndStartsStreaming) {
  connect();
  const auto st = session->status();
  EXPECT_TRUE(st["connected"].get<bool>());
  EXPECT_TRUE(st["streaming"].get<bool>());
  EXPECT_EQ(st["current"]["source"], "default");
  EXPECT_EQ(state(), "collecting");  // plug-in calibration
}

TEST_F(SessionTest, WindowFillsWithUniformTimesAndIsSolved) {
  connect();
  feed(0, 150);
  EXPECT_EQ(state(), "collecting");
  EXPECT_TRUE(solver->submitted.empty());
  feed(150, 51);
  ASSERT_EQ(solver->submitted.size(), 1U);
  const io::Recording& w = solver->submitted[0];
  ASSERT_EQ(w.size(), 201U);
  for (std::size_t i = 1; i < w.size(); ++i) {
    EXPECT_NEAR(w.t_s[i] - w.t_s[i - 1], 0.01, 1e-9);
  }
  EXPECT_TRUE(w.has_quat[0] && w.has_mag[2] && w.has_imu[1]);
}

TEST_F(SessionTest, ShortGapIsInterpolatedLongGapRestartsWindow) {
  connect();
  feed(0, 50);
  feed(53, 10);  // samples 50..52 lost
  auto in = session->status()["ingest"];
  EXPECT_EQ(in["lost"], 3);
  EXPECT_EQ(in["interpolated"], 3);
  EXPECT_EQ(session->status()["operation"]["frames"], 63);
  EXPECT_EQ(session->status()["operation"]["window_restarts"], 0);
  feed(100, 10);  // 37 lost: more than max_interpolated_gap
  const auto op = session->status()["operation"];
  EXPECT_EQ(op["window_restarts"], 1);
  EXPECT_NE(op["last_restart_reason"].get<std::string>().find("missing"), std::string::npos);
  EXPECT_EQ(op["frames"], 10);
}

TEST_F(SessionTest, AHubFilterRestartKeepsTheWindowWhenThePipelineSmooths) {
  // The default pipeline smooths from raw data: samples whose hub filter is not valid (restarted) still count.
  connect();
  feed(0, 50);
  for (std::uint32_t k = 50; k < 80; ++k) {
    proto::SampleFrame f = sample(k, 10000ULL * k);
    for (auto& m : f.imu) {
      m.flags = static_cast<std::uint8_t>(m.flags & ~proto::kImuFusionValid);
    }
    session->on_packet(hub_packet(f), now);
  }
  feed(80, 10);
  auto op = session->status()["operation"];
  EXPECT_EQ(op["frames"], 90);
  EXPECT_EQ(op["window_restarts"], 0);

  // With the hub's quaternions in use, those samples are a gap, and a long one restarts the window.
  config.pipeline.orientation = host::OrientationSource::kRecording;
  auto fake = std::make_unique<FakeSolver>();
  solver = fake.get();
  session = std::make_unique<Session>(0x1234, config, std::move(fake), &store);
  connect();
  feed(0, 50);
  for (std::uint32_t k = 50; k < 80; ++k) {
    proto::SampleFrame f = sample(k, 10000ULL * k);
    for (auto& m : f.imu) {
      m.flags = static_cast<std::uint8_t>(m.flags & ~proto::kImuFusionValid);
    }
    session->on_packet(hub_packet(f), now);
  }
  feed(80, 10);
  op = session->status()["operation"];
  EXPECT_EQ(op["window_restarts"], 1);
  EXPECT_EQ(op["frames"], 10);
}

TEST_F(SessionTest, TimeJumpRestartsWindowAndDuplicatesAreDropped) {
  connect();
  feed(0, 50);
  session->on_packet(hub_packet(sample(49, 490000)), now);  // duplicate
  EXPECT_EQ(session->status()["operation"]["frames"], 50);
  // Next sequence number, but the clock leaps a second ahead.
  session->on_packet(hub_packet(sample(50, 1500000)), now);
  const auto st = session->status();
  EXPECT_EQ(st["ingest"]["time_jumps"], 1);
  EXPECT_EQ(st["ingest"]["lost"], 0);
  EXPECT_EQ(st["operation"]["window_restarts"], 1);
  EXPECT_EQ(st["operation"]["last_restart_reason"], "hub clock jumped");
  EXPECT_EQ(st["operation"]["frames"], 1);
}

TEST_F(SessionTest, MaxWindowBelowTheExcitationTargetIsSolvedButNotPushedUntilAsked) {
  config.excitation_target = 0.5;
  config.max_window_s = 3.0;
  session = std::make_unique<Session>(0x1234, config, std::make_unique<FakeSolver>(), &store);
  solver = nullptr;
  connect();
  feed(0, 250);  // 2.5 s of a still suit: the window is full, the meter is not
  EXPECT_EQ(state(), "collecting");
  feed(250, 52);  // max_window_s reached (3.01 s: sample times are sums of 0.01 s steps)
  tick();
  // The fake solver of this session answers at once (release is its default).
  for (int i = 0; i < 5 && state() != "done"; ++i) {
    tick();
  }
  ASSERT_EQ(state(), "done") << session->status().dump(1);
  EXPECT_EQ(outcome()["outcome"], "low_excitation");
  EXPECT_EQ(outcome()["trigger"], "max_window");
  EXPECT_FALSE(outcome()["pushed"].get<bool>());
  EXPECT_NE(outcome()["message"].get<std::string>().find("below the target"), std::string::npos);
  ASSERT_TRUE(outcome().contains("record"));  // kept for a push by hand
  while (!link.sent.empty()) {
    EXPECT_NE(link.take().id, proto::MsgId::kSetLeverArms);
  }
  std::string why;
  EXPECT_NE(session->push_latest(&why), 0U) << why;
  tick();
  EXPECT_EQ(link.take().id, proto::MsgId::kSetLeverArms);
  EXPECT_EQ(state(), "pushing");
}

TEST_F(SessionTest, ASilentStreamIsAskedForAgainAndTheWindowStartsOver) {
  connect();
  feed(0, 50);
  EXPECT_EQ(session->status()["operation"]["frames"], 50);
  tick(1'000'000);  // quiet for 1 s: still streaming
  EXPECT_TRUE(link.sent.empty());
  tick(600'000);  // 1.6 s: a rebooted or swapped hub on CAN looks like this
  link::Packet get = link.take();
  EXPECT_EQ(get.id, proto::MsgId::kGetLeverArms);
  session->on_packet(hub_packet(proto::LeverArms{}), now);
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kGetLeverArms, get.seq, 0}), now);
  tick();
  link::Packet start = link.take();
  EXPECT_EQ(start.id, proto::MsgId::kStartStream);
  const auto st = session->status();
  EXPECT_EQ(st["ingest"]["stream_restarts"], 1);
  EXPECT_FALSE(st["streaming"].get<bool>());
  EXPECT_EQ(st["operation"]["frames"], 0);
  EXPECT_EQ(st["operation"]["last_restart_reason"], "stream went silent");
  // The new hub's clock starts again from zero: accepted as a fresh stream, not as a time jump.
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kStartStream, start.seq, 0}), now);
  feed(0, 10, 0);
  EXPECT_EQ(session->status()["operation"]["frames"], 10);
  EXPECT_EQ(session->status()["ingest"]["time_jumps"], 0);
}

TEST_F(SessionTest, PushAckAndReadBackVerify) {
  connect();
  fill_and_solve();
  EXPECT_EQ(state(), "pushing");
  tick();
  link::Packet set = link.take();
  ASSERT_EQ(set.id, proto::MsgId::kSetLeverArms);
  const auto rec = link::decode<proto::SetLeverArms>(set);
  ASSERT_TRUE(rec.has_value());
  EXPECT_EQ(rec->record.generation, 1U);
  EXPECT_EQ(rec->record.source, proto::LeverSource::kHost);
  EXPECT_FLOAT_EQ(rec->record.lever_m[0], 0.10F);
  EXPECT_TRUE(std::isnan(rec->record.std_m[10]));  // +inf from the solver is "unobservable" (NaN) on the wire
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kSetLeverArms, set.seq, 0}), now);
  tick();
  link::Packet get = link.take();
  ASSERT_EQ(get.id, proto::MsgId::kGetLeverArms);
  session->on_packet(hub_packet(rec->record), now);
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kGetLeverArms, get.seq, 0}), now);
  EXPECT_EQ(state(), "done");
  const auto o = outcome();
  EXPECT_EQ(o["outcome"], "verified");
  EXPECT_TRUE(o["verified"].get<bool>());
  EXPECT_EQ(session->status()["current"]["generation"], 1);

  // The history is on disk, atomically replaced, and a new session for the serial reads it back.
  std::ifstream in(store.path_for(0x1234));
  ASSERT_TRUE(in.good());
  std::stringstream ss;
  ss << in.rdbuf();
  const auto doc = nlohmann::ordered_json::parse(ss.str());
  ASSERT_EQ(doc["history"].size(), 1U);
  EXPECT_EQ(doc["history"][0]["outcome"], "verified");
  EXPECT_EQ(::access((store.path_for(0x1234) + ".tmp").c_str(), F_OK), -1);
  Session again(0x1234, config, std::make_unique<FakeSolver>(), &store);
  EXPECT_EQ(again.show()["history"].size(), 1U);
  EXPECT_EQ(again.show()["current"]["generation"], 1);
}

TEST_F(SessionTest, NackThatIsNotTransientFailsWithoutRetry) {
  connect();
  fill_and_solve();
  tick();
  link::Packet set = link.take();
  session->on_packet(hub_packet(proto::Nack{proto::MsgId::kSetLeverArms, set.seq, proto::NackReason::kInvalidState, 0}),
                     now);
  EXPECT_EQ(state(), "failed");
  EXPECT_EQ(outcome()["outcome"], "nack");
  EXPECT_NE(outcome()["message"].get<std::string>().find("invalid_state"), std::string::npos);
  tick(1000000);
  EXPECT_TRUE(link.sent.empty());  // no retry, no read-back
  EXPECT_EQ(session->status()["current"]["source"], "default");
}

TEST_F(SessionTest, BusyNackIsRetriedThenVerified) {
  connect();
  fill_and_solve();
  tick();
  link::Packet set1 = link.take();
  session->on_packet(hub_packet(proto::Nack{proto::MsgId::kSetLeverArms, set1.seq, proto::NackReason::kBusy, 0}), now);
  link::Packet set2 = link.take();
  ASSERT_EQ(set2.id, proto::MsgId::kSetLeverArms);
  EXPECT_NE(set2.seq, set1.seq);
  EXPECT_EQ(std::vector<std::uint8_t>(set1.payload().begin(), set1.payload().end()),
            std::vector<std::uint8_t>(set2.payload().begin(), set2.payload().end()));
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kSetLeverArms, set2.seq, 0}), now);
  tick();
  link::Packet get = link.take();
  session->on_packet(hub_packet(link::decode<proto::SetLeverArms>(set2)->record), now);
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kGetLeverArms, get.seq, 0}), now);
  EXPECT_EQ(outcome()["outcome"], "verified");
}

TEST_F(SessionTest, LostAckIsRetriedAndAnAckToAnEarlierAttemptCounts) {
  connect();
  fill_and_solve();
  tick();
  link::Packet set1 = link.take();
  tick(150000);  // past the 100 ms timeout: second attempt
  link::Packet set2 = link.take();
  ASSERT_EQ(set2.id, proto::MsgId::kSetLeverArms);
  // The first attempt's Ack arrives late: it is the same record, so it completes the push.
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kSetLeverArms, set1.seq, 0}), now);
  EXPECT_EQ(state(), "verifying");
}

TEST_F(SessionTest, NoAnswerAtAllTimesOutAfterRetries) {
  connect();
  fill_and_solve();
  for (int i = 0; i < 10; ++i) {
    tick(150000);
  }
  std::size_t sets = 0;
  for (const auto& p : link.sent) {
    sets += p.id == proto::MsgId::kSetLeverArms ? 1U : 0U;
  }
  EXPECT_EQ(sets, 3U);  // one attempt + command_retries
  EXPECT_EQ(outcome()["outcome"], "timeout");
}

// A CAN hub whose link had no room for the record Nacks the read-back busy (firmware::app::Hub); that is no mismatch
// and no failure yet: asked again once the hub's queues have had time to drain.
TEST_F(SessionTest, ReadBackNackedBusyIsAskedAgainALittleLaterThenVerified) {
  const link::Packet set = push_acked();
  tick();
  link::Packet get1 = link.take();
  ASSERT_EQ(get1.id, proto::MsgId::kGetLeverArms);
  session->on_packet(hub_packet(proto::Nack{proto::MsgId::kGetLeverArms, get1.seq, proto::NackReason::kBusy, 0}), now);
  EXPECT_EQ(state(), "verifying");
  tick(50000);
  EXPECT_TRUE(link.sent.empty()) << "asked again at once, into the same full queue";
  tick(60000);
  link::Packet get2 = link.take();
  ASSERT_EQ(get2.id, proto::MsgId::kGetLeverArms);
  session->on_packet(hub_packet(link::decode<proto::SetLeverArms>(set)->record), now);
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kGetLeverArms, get2.seq, 0}), now);
  EXPECT_EQ(outcome()["outcome"], "verified");
}

TEST_F(SessionTest, ReadBackBusyEveryTimeFailsAfterTheRetriesAndSaysBusy) {
  (void)push_acked();
  int gets = 0;
  for (int i = 0; i < 10 && state() == "verifying"; ++i) {
    tick(150000);
    while (!link.sent.empty()) {
      link::Packet get = link.take();
      ASSERT_EQ(get.id, proto::MsgId::kGetLeverArms);
      ++gets;
      session->on_packet(hub_packet(proto::Nack{proto::MsgId::kGetLeverArms, get.seq, proto::NackReason::kBusy, 0}),
                         now);
    }
  }
  EXPECT_EQ(gets, 3);  // one attempt + command_retries
  EXPECT_EQ(outcome()["outcome"], "verify_failed");
  EXPECT_NE(outcome()["message"].get<std::string>().find("busy"), std::string::npos);
  EXPECT_EQ(session->status()["current"]["source"], "default");
}

TEST_F(SessionTest, ReadBackMismatchFails) {
  const link::Packet set = push_acked();
  tick();
  link::Packet get = link.take();
  proto::LeverArms other = link::decode<proto::SetLeverArms>(set)->record;
  other.lever_m[4] += 0.001F;
  session->on_packet(hub_packet(other), now);
  session->on_packet(hub_packet(proto::Ack{proto::MsgId::kGetLeverArms, get.seq, 0}), now);
  EXPECT_EQ(state(), "failed");
  EXPECT_EQ(outcome()["outcome"], "readback_mismatch");
  EXPECT_EQ(session->status()["current"]["source"], "default");  // what the hub holds is not taken as pushed
}

TEST_F(SessionTest, NotOkResultIsNotPushed) {
  solver->status = calib::CalibStatus::kInsufficientExcitation;
  connect();
  fill_and_solve();
  EXPECT_EQ(outcome()["outcome"], "not_ok");
  tick();
  for (const auto& p : link.sent) {
    EXPECT_NE(p.id, proto::MsgId::kSetLeverArms);
  }
}

TEST_F(SessionTest, ASolvedResultTheGateRefusesIsNotPushedAndTheHistorySaysWhy) {
  solver->hip_verdict = calib::Verdict::kInconsistent;
  solver->hip_reason = calib::GateReason::kHalvesDisagree;
  connect();
  fill_and_solve();
  const auto o = outcome();
  EXPECT_EQ(o["outcome"], "not_ok");
  EXPECT_FALSE(o["pushed"].get<bool>());
  EXPECT_NE(o["message"].get<std::string>().find("hip inconsistent (halves_disagree)"), std::string::npos)
      << o["message"];
  EXPECT_EQ(o["verdict"]["hip"], "inconsistent");
  EXPECT_EQ(o["verdict"]["hip_reason"], "halves_disagree");
  EXPECT_EQ(o["verdict"]["knee"], "ok");
  tick();
  for (const auto& p : link.sent) {
    EXPECT_NE(p.id, proto::MsgId::kSetLeverArms);
  }
}

TEST_F(SessionTest, AWindowThatLostSamplesSaysSoInItsHistoryEntry) {
  solver->hip_verdict = calib::Verdict::kNeedsMoreMotion;  // finishes at once: not pushed, still in the history
  solver->hip_reason = calib::GateReason::kSigmaAboveTarget;
  connect();
  feed(0, 50);
  feed(100, 400);  // 50 lost: the window restarts, then fills
  tick();
  tick();
  const auto o = outcome();
  ASSERT_TRUE(o.contains("dropped")) << o.dump();
  EXPECT_GE(o["dropped"]["window_restarts"].get<int>(), 1);
  EXPECT_NE(o["dropped"]["last_restart_reason"].get<std::string>().find("missing"), std::string::npos);
  EXPECT_EQ(o["verdict"]["hip"], "needs_more_motion");
  EXPECT_EQ(o["verdict"]["knee"], "ok");
  EXPECT_EQ(o["verdict"]["hip_reason"], "sigma_above_target");  // the operation's outcome is its history entry
}

TEST_F(SessionTest, AResultOutsidePhysicalBoundsIsNotPushed) {
  solver->lever_nc_m = Vec3<double>(-0.55, 0.30, 0.04);  // 0.63 m: not a shank
  connect();
  fill_and_solve();
  EXPECT_EQ(state(), "failed");
  EXPECT_EQ(outcome()["outcome"], "out_of_bounds");
  EXPECT_NE(outcome()["message"].get<std::string>().find("l_nC"), std::string::npos);
  tick(1000000);
  for (const auto& p : link.sent) {
    EXPECT_NE(p.id, proto::MsgId::kSetLeverArms);
  }
  EXPECT_EQ(session->status()["current"]["source"], "default");
  std::string why;
  EXPECT_EQ(session->push_latest(&why), 0U);
}

TEST_F(SessionTest, UnplugDuringPushFailsAndReplugStartsANewWindow) {
  connect();
  fill_and_solve();
  tick();
  (void)link.take();
  session->detach(now, "unplugged");
  EXPECT_EQ(outcome()["outcome"], "disconnected");
  FakeLink second;
  session->attach(&second, test_info(), now);
  EXPECT_EQ(state(), "collecting");
  EXPECT_EQ(session->status()["connections"], 2);
}

TEST_F(SessionTest, UnplugMidWindowRestartsTheWindowOnReplug) {
  connect();
  feed(0, 100);
  session->detach(now, "unplugged");
  EXPECT_EQ(state(), "collecting");
  FakeLink second;
  session->attach(&second, test_info(), now);
  const auto op = session->status()["operation"];
  EXPECT_EQ(op["state"], "collecting");
  EXPECT_EQ(op["window_restarts"], 1);
  EXPECT_EQ(op["last_restart_reason"], "device reconnected");
}

TEST_F(SessionTest, SolveOnCommandAndTimeSync) {
  connect();
  feed(0, 50);
  std::string why;
  ASSERT_TRUE(session->solve_now(&why));
  tick();
  ASSERT_EQ(solver->submitted.size(), 1U);
  EXPECT_EQ(solver->submitted[0].size(), 50U);
  EXPECT_FALSE(session->solve_now(&why));
}

// ---------------------------------------------------------------------------------------------------------------

// A child process rewrites the history over and over, reporting each save that returned; once it has reported a
// save in this round it is killed with SIGKILL, after a pause that differs from round to round (0 to 29 ms: a
// save is a 100 kB write plus an fsync, so the kills land in different phases of it). The file must then hold a
// whole document: the last reported one, or the one after it (renamed into place before the report got out),
// never a torn or empty file. Waiting for the report, not for a time, makes every round test a writer that ran,
// however slow the machine.
TEST(HistoryStore, KillNineDuringAWriteLeavesTheLastCompleteDocument) {
  TempDir dir;
  const HistoryStore store(dir.path);
  nlohmann::ordered_json doc;
  doc["generation"] = 0;
  doc["history"] = nlohmann::ordered_json::array();
  for (int k = 0; k < 2000; ++k) {  // ~100 kB, so a kill often lands inside write()
    doc["history"].push_back({{"op", k}, {"outcome", "verified"}, {"message", std::string(30, 'x')}});
  }
  std::string error;
  ASSERT_TRUE(store.save(1, doc, &error)) << error;
  std::int64_t reported = 0;
  int next_was_in_place = 0;
  constexpr int kRounds = 30;
  for (int round = 0; round < kRounds; ++round) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      ::close(fds[0]);
      nlohmann::ordered_json d = doc;
      for (std::int64_t g = reported + 1;; ++g) {
        d["generation"] = g;
        std::string e;
        if (!store.save(1, d, &e)) {
          ::_exit(2);
        }
        if (::write(fds[1], &g, sizeof g) != static_cast<ssize_t>(sizeof g)) {
          ::_exit(3);
        }
      }
    }
    ::close(fds[1]);
    std::int64_t g = 0;
    ASSERT_EQ(::read(fds[0], &g, sizeof g), static_cast<ssize_t>(sizeof g)) << "round " << round << ": no save";
    reported = g;
    ::usleep(static_cast<useconds_t>((round * 7919) % 30000));
    ::kill(child, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the writer stopped on its own (status " << status << ")";
    while (::read(fds[0], &g, sizeof g) == static_cast<ssize_t>(sizeof g)) {
      reported = g;
    }
    ::close(fds[0]);
    std::string warning;
    const auto back = store.load(1, &warning);
    ASSERT_TRUE(warning.empty()) << "round " << round << ": " << warning;
    ASSERT_TRUE(back.contains("generation")) << "round " << round;
    const auto on_disk = back["generation"].get<std::int64_t>();
    ASSERT_TRUE(on_disk == reported || on_disk == reported + 1)
        << "round " << round << ": file has generation " << on_disk << ", last reported " << reported;
    ASSERT_EQ(back["history"].size(), doc["history"].size()) << "round " << round;
    next_was_in_place += on_disk == reported + 1 ? 1 : 0;
    reported = on_disk;
  }
  std::printf("%d rounds, %lld saves, the save after the last report already in place in %d\n", kRounds,
              static_cast<long long>(reported), next_was_in_place);
  ASSERT_TRUE(store.save(1, doc, &error)) << "a save after the kills: " << error;
}

TEST(ClockSync, OffsetAndDriftFromRoundTrips) {
  ClockSync c;
  // Hub clock = 5 s + 1.0001 x host (100 ppm fast); 200 us round trips.
  for (std::uint64_t i = 0; i < 20; ++i) {
    const std::uint64_t host = 1000000 + 500000 * i;
    const auto hub = static_cast<std::uint64_t>(5e6 + 1.0001 * (static_cast<double>(host) + 100.0));
    EXPECT_TRUE(c.add(host, host + 200, hub));
  }
  EXPECT_NEAR(c.drift_ppm(), 100.0, 1.0);
  const double host_of = c.hub_to_host_us(static_cast<std::uint64_t>(5e6 + 1.0001 * 8e6));
  EXPECT_NEAR(host_of, 8e6, 5.0);
  EXPECT_EQ(c.jumps(), 0U);
  // The hub reboots: its clock starts again near zero.
  EXPECT_FALSE(c.add(20000000, 20000200, 1000));
  EXPECT_EQ(c.jumps(), 1U);
  EXPECT_EQ(c.samples(), 1U);
}

TEST(ExcitationMeter, StillSuitIsInsufficientAndSaysWhatToDo) {
  ExcitationMeter m(0.5);
  std::array<io::ImuRow, io::kImuCount> row{};
  for (auto& r : row) {
    r.acc_mps2 = {0.0, 0.0, 9.81};
  }
  for (int k = 0; k < 500; ++k) {
    m.add(0.01 * k, row);
  }
  const ExcitationReport r = m.evaluate();
  EXPECT_TRUE(r.available);
  EXPECT_FALSE(r.sufficient());
  EXPECT_LT(r.hip.score, 0.5);
  EXPECT_NE(r.hip.hint.find("swing the leg"), std::string::npos);
  EXPECT_NE(r.knee.hint.find("bend"), std::string::npos);
}

}  // namespace
}  // namespace legcal::session

namespace legcal::session {
namespace {

// The meter on the simulator's axis-isolation phase (one joint DOF at a time) and on its rich motion.
TEST(ExcitationMeter, NamesTheMissingMovementOnSimulatedMotion) {
  sim::SimConfig c;
  c.motion_type = 1;
  c.seed = 2;
  c.duration_s = 60.0;
  c.noise = sim::consumer_mems(100.0);
  const sim::SimOutput s = sim::simulate(c);
  for (const auto& w : s.truth.isolation) {
    ExcitationMeter m(0.5);
    for (std::size_t k = 0; k < s.rec.size(); ++k) {
      if (s.rec.t_s[k] >= w.t0_s && s.rec.t_s[k] < w.t1_s) {
        m.add(s.rec.t_s[k], s.rec.rows[k]);
      }
    }
    const ExcitationReport r = m.evaluate();
    SCOPED_TRACE(w.dof);
    EXPECT_FALSE(r.sufficient());
    if (w.dof == "hip_flex" || w.dof == "hip_abd" || w.dof == "hip_rot") {
      EXPECT_FALSE(r.hip.sufficient);
      EXPECT_NE(r.hip.hint.find("one axis only"), std::string::npos) << r.hip.hint;
      EXPECT_NE(r.knee.hint.find("bend and straighten the knee"), std::string::npos) << r.knee.hint;
    }
    if (w.dof == "knee_flex") {
      EXPECT_NE(r.hip.hint.find("swing the leg at the hip"), std::string::npos) << r.hip.hint;
      EXPECT_FALSE(r.knee.sufficient);
      EXPECT_TRUE(r.knee_hinge);
    }
  }
  ExcitationMeter m(0.5);
  for (std::size_t k = 0; k < s.rec.size(); ++k) {
    if (s.rec.t_s[k] >= s.truth.main_motion_start_s) {
      m.add(s.rec.t_s[k], s.rec.rows[k]);
    }
  }
  const ExcitationReport r = m.evaluate();
  EXPECT_TRUE(r.sufficient()) << "hip " << r.hip.score << " knee " << r.knee.score;
  EXPECT_TRUE(r.hip.hint.empty() && r.knee.hint.empty());
}

}  // namespace
}  // namespace legcal::session

namespace legcal::session {
namespace {

// The meter reads the gate's kind of sigma (block-score scatter and model floor): on rich motion it says enough,
// and it never claims a joint known better than the model floor, as the old white-noise score did (sub-mm).
TEST(ExcitationMeter, ReadsTheGatesSigmaNotTheWhiteNoiseOne) {
  sim::SimConfig c;
  c.motion_type = 0;
  c.seed = 31;
  c.duration_s = 30.0;
  c.axis_isolation = false;
  c.noise = sim::consumer_mems(100.0);
  const sim::SimOutput s = sim::simulate(c);
  ExcitationMeter m(0.5);
  for (std::size_t k = 0; k < s.rec.size(); ++k) {
    m.add(s.rec.t_s[k], s.rec.rows[k]);
  }
  const ExcitationReport r = m.evaluate();
  EXPECT_TRUE(r.sufficient()) << r.hip.worst_2sigma_m << " " << r.knee.worst_2sigma_m;
  const double floor_2sigma = 2.0 * calib::UncertaintyOptions<double>().model_floor_m;
  EXPECT_GE(r.hip.worst_2sigma_m, floor_2sigma);
  EXPECT_GE(r.knee.worst_2sigma_m, floor_2sigma);
  EXPECT_LT(r.hip.worst_2sigma_m, 0.02);
}

}  // namespace
}  // namespace legcal::session
