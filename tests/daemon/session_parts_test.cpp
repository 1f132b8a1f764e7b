// The session's rooms on their own: the command channel's retry policy, the history document and its state file,
// the sample ingest's gap attribution, the window assembler's interpolation and restarts.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "legcal/session/command_channel.hpp"
#include "legcal/session/history.hpp"
#include "legcal/session/ingest.hpp"
#include "legcal/session/record.hpp"
#include "legcal/session/window.hpp"
#include "temp_dir.hpp"

namespace legcal::session {
namespace {

// --- CommandChannel ---------------------------------------------------------------------------------------------

TEST(CommandChannel, ResendsAtEachDeadlineAndGivesUpAfterTheRetries) {
  CommandChannel ch(CommandPolicy{500, 2, 100000});
  ch.enqueue(Command::kPush);
  const auto c = ch.next();
  ASSERT_TRUE(c.has_value());
  EXPECT_EQ(*c, Command::kPush);
  ch.sent(Command::kPush, proto::MsgId::kSetLeverArms, std::uint8_t{7}, 1000);
  EXPECT_EQ(ch.due(1000 + 499999), CommandChannel::Due::kNothing);
  EXPECT_EQ(ch.due(1000 + 500000), CommandChannel::Due::kResend);  // attempt 1 of 1 + 2
  ch.sent(Command::kPush, proto::MsgId::kSetLeverArms, std::uint8_t{8}, 501000);
  EXPECT_EQ(ch.due(1001000), CommandChannel::Due::kResend);                     // attempt 2
  ch.sent(Command::kPush, proto::MsgId::kSetLeverArms, std::nullopt, 1001000);  // a failed send counts
  EXPECT_EQ(ch.in_flight()->attempts, 3U);
  EXPECT_EQ(ch.due(1500999), CommandChannel::Due::kNothing);
  EXPECT_EQ(ch.due(1501000), CommandChannel::Due::kGiveUp);
  const auto given_up = ch.take();
  ASSERT_TRUE(given_up.has_value());
  EXPECT_EQ(given_up->seqs.size(), 2U);
  EXPECT_FALSE(ch.in_flight().has_value());
  EXPECT_EQ(ch.due(9999999), CommandChannel::Due::kNothing);
}

TEST(CommandChannel, AnAnswerToAnyAttemptCountsAndStrayAnswersDoNot) {
  CommandChannel ch(CommandPolicy{});
  ch.enqueue(Command::kVerify);
  ASSERT_TRUE(ch.next().has_value());
  ch.sent(Command::kVerify, proto::MsgId::kGetLeverArms, std::uint8_t{3}, 0);
  ch.sent(Command::kVerify, proto::MsgId::kGetLeverArms, std::uint8_t{4}, 500000);
  EXPECT_FALSE(ch.answer(proto::MsgId::kGetLeverArms, 5).has_value());  // never sent
  EXPECT_FALSE(ch.answer(proto::MsgId::kStartStream, 3).has_value());   // another command's
  ASSERT_TRUE(ch.in_flight().has_value());
  const auto a = ch.answer(proto::MsgId::kGetLeverArms, 3);  // the first attempt's answer, late
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->command, Command::kVerify);
  EXPECT_EQ(a->attempts, 2U);
  EXPECT_FALSE(ch.in_flight().has_value());
  EXPECT_FALSE(ch.answer(proto::MsgId::kGetLeverArms, 4).has_value());  // the same command answered twice
}

TEST(CommandChannel, OneCommandInFlightTheQueueInOrderAndAheadWhenAsked) {
  CommandChannel ch(CommandPolicy{});
  ch.enqueue(Command::kReadRecord);
  ch.enqueue(Command::kStartStream);
  ch.enqueue_first(Command::kPush);
  EXPECT_TRUE(ch.pending(Command::kStartStream));
  EXPECT_FALSE(ch.pending(Command::kTimeSync));
  EXPECT_EQ(ch.next(), Command::kPush);
  ch.sent(Command::kPush, proto::MsgId::kSetLeverArms, std::uint8_t{1}, 0);
  EXPECT_FALSE(ch.next().has_value());  // one at a time
  EXPECT_TRUE(ch.pending(Command::kPush));
  ASSERT_TRUE(ch.answer(proto::MsgId::kSetLeverArms, 1).has_value());
  EXPECT_EQ(ch.next(), Command::kReadRecord);
  ch.clear();
  EXPECT_FALSE(ch.pending(Command::kStartStream));
  EXPECT_FALSE(ch.next().has_value());
}

TEST(CommandChannel, BusyResumesAfterThePauseAndRetriesRunOut) {
  CommandChannel ch(CommandPolicy{500, 1, 100000});
  ch.enqueue(Command::kReadRecord);
  ASSERT_TRUE(ch.next().has_value());
  ch.sent(Command::kReadRecord, proto::MsgId::kGetLeverArms, std::uint8_t{9}, 0);
  auto a = ch.answer(proto::MsgId::kGetLeverArms, 9);
  ASSERT_TRUE(a.has_value());
  ASSERT_TRUE(ch.may_retry(*a));  // 1 attempt, 1 retry allowed
  ch.resume_after_busy(*a, 20000);
  EXPECT_EQ(ch.due(119999), CommandChannel::Due::kNothing);
  EXPECT_EQ(ch.due(120000), CommandChannel::Due::kResend);
  ch.sent(Command::kReadRecord, proto::MsgId::kGetLeverArms, std::uint8_t{10}, 120000);
  a = ch.answer(proto::MsgId::kGetLeverArms, 10);
  ASSERT_TRUE(a.has_value());
  EXPECT_FALSE(ch.may_retry(*a));  // 2 attempts: the retry is used up
}

// --- History ----------------------------------------------------------------------------------------------------

using test::TempDir;

proto::LeverArms record(std::uint32_t generation, calib::CalibStatus status) {
  proto::LeverArms r;
  r.generation = generation;
  r.source = proto::LeverSource::kHost;
  r.status = static_cast<std::uint8_t>(status);
  for (std::size_t i = 0; i < r.lever_m.size(); ++i) {
    r.lever_m[i] = 0.01F * static_cast<float>(i + generation);
    r.std_m[i] = 0.001F;
  }
  r.hip_axis_B = {0.0F, 1.0F, 0.0F};
  r.knee_axis_B = {0.0F, 1.0F, 0.0F};
  r.knee_axis_C = {0.0F, 0.0F, 1.0F};
  return r;
}

nlohmann::ordered_json entry(std::uint64_t op, const proto::LeverArms* rec, bool with_result) {
  nlohmann::ordered_json e{{"op", op}, {"ok", rec != nullptr}};
  if (rec != nullptr) {
    e["record"] = {{"record_hex", record_hex(*rec)}};
  }
  if (with_result) {
    e["result"] = nlohmann::ordered_json::object();
  }
  return e;
}

TEST(History, SavesAndLoadsTheDocumentKeepingTheNewestEntries) {
  TempDir dir;
  const HistoryStore store(dir.path);
  const std::uint64_t serial = 0xABCULL;
  EXPECT_EQ(store.path_for(serial), dir.path + "/0000000000000abc.json");
  const proto::LeverArms current = record(4, calib::CalibStatus::kOk);
  {
    History h(serial, &store, 3);
    EXPECT_TRUE(h.load_warning().empty());
    EXPECT_EQ(h.next_op_id(), 1U);
    EXPECT_FALSE(h.current_record().has_value());
    EXPECT_EQ(h.last_generation(), 0U);
    for (std::uint64_t op = 1; op <= 5; ++op) {
      h.append(entry(op, nullptr, false));
    }
    h.set_current(current);
    h.set_last_generation(6);
    std::string error;
    ASSERT_TRUE(h.save(&error)) << error;
  }
  const History h(serial, &store, 3);
  EXPECT_TRUE(h.load_warning().empty());
  ASSERT_EQ(h.entries().size(), 3U);  // ops 3, 4, 5: the oldest went first
  EXPECT_EQ(h.entries()[0]["op"], 3);
  EXPECT_EQ(h.next_op_id(), 6U);
  EXPECT_TRUE(h.find(5).has_value());
  EXPECT_FALSE(h.find(2).has_value());
  EXPECT_EQ(h.last_generation(), 6U);
  const auto back = h.current_record();
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(encode_record(*back), encode_record(current));
}

TEST(History, ATornStateFileIsMovedAsideAndTheDocumentStartsEmpty) {
  TempDir dir;
  const HistoryStore store(dir.path);
  const std::uint64_t serial = 42;
  {
    History h(serial, &store, 10);
    h.append(entry(7, nullptr, false));
    std::string error;
    ASSERT_TRUE(h.save(&error)) << error;
  }
  // Cut the file in the middle, as a crash of a non-atomic writer would.
  const std::string path = store.path_for(serial);
  std::stringstream ss;
  ss << std::ifstream(path).rdbuf();
  const std::string whole = ss.str();
  ASSERT_GT(whole.size(), 10U);
  std::ofstream(path, std::ios::trunc) << whole.substr(0, whole.size() / 2);

  const History h(serial, &store, 10);
  EXPECT_NE(h.load_warning().find("does not parse"), std::string::npos) << h.load_warning();
  EXPECT_TRUE(h.entries().empty());
  EXPECT_EQ(h.next_op_id(), 1U);
  EXPECT_EQ(::access((path + ".corrupt").c_str(), F_OK), 0);  // kept for a look, not overwritten
  EXPECT_NE(::access(path.c_str(), F_OK), 0);
}

TEST(History, TheLatestOkRecordSkipsUnsolvedAndFailedEntries) {
  History h(1, nullptr, 10);
  const proto::LeverArms ok = record(2, calib::CalibStatus::kOk);
  const proto::LeverArms failed = record(3, calib::CalibStatus::kNoConvergence);
  EXPECT_FALSE(h.latest_ok_record().has_value());
  h.append(entry(1, &ok, true));
  h.append(entry(2, &failed, true));   // solved, status not ok
  h.append(entry(3, &failed, false));  // no result
  h.append(entry(4, nullptr, false));  // no record
  const auto r = h.latest_ok_record();
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->generation, 2U);
  std::string error;
  EXPECT_TRUE(h.save(&error));  // no store: kept in memory only
}

// --- SampleIngest -----------------------------------------------------------------------------------------------

proto::SampleFrame frame(std::uint32_t seq, std::uint64_t ts_us, std::uint8_t hub_flags = 0) {
  proto::SampleFrame s;
  s.sample_seq = seq;
  s.timestamp_us = ts_us;
  s.hub_flags = hub_flags;
  return s;
}

TEST(SampleIngest, GapsAreCountedByWhereTheyWereLost) {
  SampleIngest in;
  in.restart_link(100);
  EXPECT_TRUE(in.push(frame(10, 0), 100.0, 100).take);
  // 2 missing, the link lost 2 packets meanwhile.
  SampleStep st = in.push(frame(13, 30000), 100.0, 102);
  EXPECT_TRUE(st.take);
  EXPECT_EQ(st.missing, 2U);
  EXPECT_FALSE(st.time_jump);
  EXPECT_EQ(in.counters().lost_link, 2U);
  EXPECT_EQ(in.last_gap_cause(), "lost on the link");
  // 3 missing, the hub says it overran.
  st = in.push(frame(17, 70000, proto::kHubSampleOverrun), 100.0, 102);
  EXPECT_EQ(in.counters().lost_overrun, 3U);
  // 1 missing, no link loss: the hub did not send it.
  st = in.push(frame(19, 90000), 100.0, 102);
  EXPECT_EQ(in.counters().lost_unsent, 1U);
  EXPECT_EQ(in.last_gap_cause(), "not sent by the hub");
  EXPECT_EQ(in.counters().lost, 6U);
  // A duplicate and a late one are not taken.
  EXPECT_FALSE(in.push(frame(19, 90000), 100.0, 102).take);
  EXPECT_FALSE(in.push(frame(18, 80000), 100.0, 102).take);
  EXPECT_EQ(in.counters().late, 1U);
  EXPECT_EQ(in.counters().samples, 6U);
}

TEST(SampleIngest, AClockThatDoesNotAdvanceOnePeriodPerStepIsAJump) {
  SampleIngest in;
  in.restart_link(0);
  (void)in.push(frame(1, 1000000), 100.0, std::nullopt);
  EXPECT_FALSE(in.push(frame(2, 1010000), 100.0, std::nullopt).time_jump);
  EXPECT_TRUE(in.push(frame(3, 5000000), 100.0, std::nullopt).time_jump);  // 4 s for one step
  EXPECT_TRUE(in.push(frame(4, 100), 100.0, std::nullopt).time_jump);      // backwards
  EXPECT_EQ(in.counters().time_jumps, 2U);
  in.restart_stream();
  EXPECT_FALSE(in.push(frame(1, 0), 100.0, std::nullopt).time_jump);  // a new stream has no previous sample
}

// --- WindowAssembler --------------------------------------------------------------------------------------------

ImuRows rows_with(double acc_x, double yaw_rad) {
  ImuRows r{};
  for (auto& row : r) {
    row.acc_mps2 = {acc_x, 0.0, 9.81};
    row.quat_wxyz = {std::cos(yaw_rad / 2), 0.0, 0.0, std::sin(yaw_rad / 2)};
  }
  return r;
}

proto::DeviceInfo three_imus(std::uint8_t caps) {
  proto::DeviceInfo d;
  d.sample_rate_hz = 100;
  d.imu_chip = {proto::ImuChip::kSimulated, proto::ImuChip::kSimulated, proto::ImuChip::kSimulated};
  d.imu_caps = {caps, caps, caps};
  return d;
}

TEST(WindowAssembler, AShortGapIsFilledOnTheGridWithUnitQuaternions) {
  WindowAssembler w(0.5, 0.01, 5);
  w.restart(three_imus(proto::kCapMag), 1, "");
  EXPECT_EQ(w.add(0, rows_with(0.0, 0.0), 100.0).kind, WindowAssembler::Added::Kind::kFirst);
  EXPECT_EQ(w.add(10000, rows_with(1.0, 0.0), 100.0).kind, WindowAssembler::Added::Kind::kAppended);
  const auto a = w.add(40000, rows_with(4.0, 0.6), 100.0);  // 2 samples missing
  EXPECT_EQ(a.kind, WindowAssembler::Added::Kind::kAppended);
  EXPECT_EQ(a.missing, 2U);
  EXPECT_EQ(w.frames(), 5U);
  EXPECT_EQ(w.interpolated(), 2U);
  EXPECT_NEAR(w.elapsed_s(), 0.04, 1e-12);
  const io::Recording rec = w.take();
  EXPECT_TRUE(w.empty());
  ASSERT_EQ(rec.size(), 5U);
  for (std::size_t k = 0; k < rec.size(); ++k) {
    EXPECT_NEAR(rec.t_s[k], 0.01 * static_cast<double>(k), 1e-12);
    EXPECT_NEAR(rec.rows[k][0].acc_mps2[0], static_cast<double>(k), 1e-9);  // on the line from 1 to 4
    double n = 0.0;
    for (const double q : rec.rows[k][1].quat_wxyz) {
      n += q * q;
    }
    EXPECT_NEAR(n, 1.0, 1e-12);
  }
  // nlerp between unit quaternions 0.6 rad of yaw apart: the filled-in yaws increase, symmetric about 0.3 rad.
  const auto yaw = [&](std::size_t k) {
    return 2.0 * std::atan2(rec.rows[k][2].quat_wxyz[3], rec.rows[k][2].quat_wxyz[0]);
  };
  EXPECT_GT(yaw(2), 0.0);
  EXPECT_GT(yaw(3), yaw(2));
  EXPECT_LT(yaw(3), 0.6);
  EXPECT_NEAR(yaw(2) + yaw(3), 0.6, 1e-12);
  EXPECT_TRUE(rec.has_imu[0] && rec.has_mag[0] && !rec.has_quat[0]);
}

TEST(WindowAssembler, ALongGapOrAnOldSampleIsNotTakenAndRestartsAreCounted) {
  WindowAssembler w(0.5, 0.01, 2);
  const auto info = three_imus(0);
  w.restart(info, 1, "empty: not counted");
  EXPECT_EQ(w.restarts(), 0U);
  (void)w.add(0, rows_with(0.0, 0.0), 100.0);
  (void)w.add(10000, rows_with(0.0, 0.0), 100.0);
  EXPECT_EQ(w.add(10000, rows_with(0.0, 0.0), 100.0).kind, WindowAssembler::Added::Kind::kNotAfter);
  const auto a = w.add(50000, rows_with(0.0, 0.0), 100.0);  // 3 missing > 2
  EXPECT_EQ(a.kind, WindowAssembler::Added::Kind::kGapTooLong);
  EXPECT_EQ(a.missing, 3U);
  EXPECT_EQ(w.frames(), 2U);
  w.restart(info, 1, "3 samples missing");
  EXPECT_EQ(w.restarts(), 1U);
  EXPECT_EQ(w.last_restart_reason(), "3 samples missing");
  EXPECT_TRUE(w.empty());
  EXPECT_EQ(w.add(50000, rows_with(0.0, 0.0), 100.0).kind, WindowAssembler::Added::Kind::kFirst);
  w.reset_restarts();
  EXPECT_EQ(w.restarts(), 0U);
}

TEST(WindowAssembler, ASampleWithAnAbsentImuIsNotUsable) {
  const auto info = three_imus(proto::kCapQuat);
  proto::SampleFrame s;
  for (auto& m : s.imu) {
    m.flags = proto::kImuPresent;  // fusion not (yet) valid
    m.quat_wxyz = {2.0F, 0.0F, 0.0F, 0.0F};
  }
  ImuRows rows{};
  EXPECT_TRUE(sample_rows(s, info, false, &rows));  // the smoother does not need the hub's filter
  EXPECT_DOUBLE_EQ(rows[0].quat_wxyz[0], 1.0);      // normalised
  EXPECT_FALSE(sample_rows(s, info, true, &rows));  // the hub's quaternions are used: not valid yet
  s.imu[1].flags = 0;
  EXPECT_FALSE(sample_rows(s, info, false, &rows));
}

}  // namespace
}  // namespace legcal::session
