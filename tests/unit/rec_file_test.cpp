// Recording files on the host: writer, crash-truncated reader, and the CSV interchange of export / import.
#include "legcal/io/rec_file.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/io/csv.hpp"
#include "legcal/proto/frame.hpp"

namespace legcal::io {
namespace {

namespace fs = std::filesystem;

class RecFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() / ("legcal_rec_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                                     "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string path(const char* name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::vector<std::uint8_t> sample_frame(std::uint32_t seq, std::uint64_t t_us) {
  proto::SampleFrame s;
  s.sample_seq = seq;
  s.timestamp_us = t_us;
  s.imu[0].acc_mps2 = {0.0F, 0.0F, 9.81F};
  s.imu[0].flags = proto::kImuPresent;
  std::vector<std::uint8_t> f(proto::kMaxFrameSize);
  f.resize(*proto::encode_frame(s, static_cast<std::uint8_t>(seq), Span<std::uint8_t>(f.data(), f.size())));
  return f;
}

proto::RecordingHeader header_abc() {
  proto::RecordingHeader h;
  h.start_unix_us = 1765584000000000ULL;
  h.device.serial = 42;
  h.device.imu_chip = {proto::ImuChip::kBmi270, proto::ImuChip::kNone, proto::ImuChip::kBmi270};
  h.device.imu_caps = {proto::kCapQuat, 0, 0};
  h.device.sample_rate_hz = 100;
  return h;
}

TEST_F(RecFileTest, WriterAndReaderAgreeAndATruncatedTailIsReported) {
  RecWriter w;
  std::string err;
  ASSERT_TRUE(w.open(path("a.rec"), header_abc(), &err)) << err;
  for (std::uint32_t i = 0; i < 10; ++i) {
    const auto f = sample_frame(i, 10000ULL * i);
    ASSERT_TRUE(w.append(10000ULL * i + 300, Span<const std::uint8_t>(f.data(), f.size()), &err)) << err;
  }
  ASSERT_TRUE(w.close(&err)) << err;
  RecWriter again;
  EXPECT_FALSE(again.open(path("a.rec"), header_abc(), &err));  // never overwrites

  const auto rec = read_rec_file(path("a.rec"));
  ASSERT_TRUE(rec.has_value()) << rec.error();
  EXPECT_EQ(rec->header.device.serial, 42U);
  ASSERT_EQ(rec->frames.size(), 10U);
  EXPECT_EQ(rec->frames[3].host_rx_us, 30300U);
  EXPECT_EQ(rec->frames[3].frame, sample_frame(3, 30000));
  EXPECT_EQ(rec->scan.truncated_tail_bytes, 0U);

  // A crash in the middle of the last record.
  fs::resize_file(path("a.rec"), fs::file_size(path("a.rec")) - 50);
  const auto cut = read_rec_file(path("a.rec"));
  ASSERT_TRUE(cut.has_value()) << cut.error();
  EXPECT_EQ(cut->frames.size(), 9U);
  EXPECT_EQ(cut->scan.truncated_tail_bytes, proto::kRecordOverhead + 114 - 50);
  ExportStats st;
  const auto csv = rec_to_csv(*cut, &st);
  ASSERT_TRUE(csv.has_value()) << csv.error();
  EXPECT_EQ(csv->size(), 9U);
  EXPECT_TRUE(csv->has_imu[0] && !csv->has_imu[1] && csv->has_imu[2]);
  EXPECT_TRUE(csv->has_quat[0] && !csv->has_mag[0]);
  EXPECT_EQ(st.absent_imu_samples, 9U);  // C is on the device but its flags say no data

  // A file cut inside its header is an error, not an empty recording.
  fs::resize_file(path("a.rec"), 20);
  EXPECT_FALSE(read_rec_file(path("a.rec")).has_value());
  EXPECT_FALSE(read_rec_file(path("missing.rec")).has_value());
}

TEST_F(RecFileTest, ExportOrdersBySampleTimeDropsRepeatsAndCountsGaps) {
  RecFile rec;
  rec.header = header_abc();
  for (const auto& [seq, t] : std::vector<std::pair<std::uint32_t, std::uint64_t>>{
           {0, 0}, {1, 10000}, {3, 30000}, {2, 20000}, {3, 30000}, {7, 70000}}) {
    rec.frames.push_back(StoredFrame{t, sample_frame(seq, t)});
  }
  std::vector<std::uint8_t> ack(proto::kMaxFrameSize);
  ack.resize(*proto::encode_frame(proto::Ack{}, 0, Span<std::uint8_t>(ack.data(), ack.size())));
  rec.frames.push_back(StoredFrame{1, ack});
  auto broken = sample_frame(8, 80000);
  broken[20] ^= 1;
  rec.frames.push_back(StoredFrame{2, broken});
  ExportStats st;
  const auto csv = rec_to_csv(rec, &st);
  ASSERT_TRUE(csv.has_value()) << csv.error();
  const std::vector<double> want_t = {0.0, 0.01, 0.02, 0.03, 0.07};
  ASSERT_EQ(csv->t_s.size(), want_t.size());
  for (std::size_t i = 0; i < want_t.size(); ++i) {
    EXPECT_NEAR(csv->t_s[i], want_t[i], 1e-12);
  }
  EXPECT_EQ(st.dropped_samples, 1U);
  EXPECT_EQ(st.lost_samples, 3U);  // 4, 5, 6
  EXPECT_EQ(st.other_messages, 1U);
  EXPECT_EQ(st.bad_frames, 1U);
}

Recording small_csv() {
  Recording r;
  r.comments = {"legcal simulate: type 0, seed 3", std::string(120, 'x')};
  r.has_imu = {true, true, true};
  r.has_mag = {true, false, false};
  r.has_quat = {true, true, false};
  for (int i = 0; i < 50; ++i) {
    const double t = 0.25 + 0.01 * i;
    r.t_s.push_back(t);
    std::array<ImuRow, kImuCount> row{};
    for (std::size_t s = 0; s < kImuCount; ++s) {
      const double ph = t * (1.0 + static_cast<double>(s));
      row[s].acc_mps2 = {std::sin(ph), std::cos(ph), 9.81 + 0.1 * std::sin(3 * ph)};
      row[s].gyr_rad_s = {0.5 * std::cos(ph), -2.0 * std::sin(ph), 0.01 * i};
      row[s].mag_ut = {20.0 + std::sin(ph), -5.0, 40.0};
      const double half = 0.5 * ph;
      row[s].quat_wxyz = {std::cos(half), 0.0, 0.0, std::sin(half)};
    }
    r.rows.push_back(row);
  }
  return r;
}

TEST_F(RecFileTest, ImportThenExportGivesTheCsvBackToTheWireResolution) {
  const Recording in = small_csv();
  ImportStats ist;
  std::string err;
  ASSERT_TRUE(csv_to_rec_file(in, path("b.rec"), 7, &ist, &err)) << err;
  EXPECT_EQ(ist.samples, 50U);
  EXPECT_EQ(ist.clipped_samples, 0U);
  EXPECT_FALSE(fs::exists(path("b.rec.tmp")));
  EXPECT_FALSE(csv_to_rec_file(in, path("b.rec"), 8, &ist, &err));  // never overwrites
  EXPECT_NE(err.find("exists"), std::string::npos);
  const auto rec = read_rec_file(path("b.rec"));
  ASSERT_TRUE(rec.has_value()) << rec.error();
  EXPECT_EQ(rec->header.device.sample_rate_hz, 100);
  EXPECT_EQ(rec->header.start_unix_us, 7U);
  ASSERT_EQ(rec->frames.size(), 52U);  // 2 comments as Log messages, 50 samples
  EXPECT_EQ(rec->frames.front().host_rx_us, 0U);
  EXPECT_EQ(rec->frames.back().host_rx_us, 490000U);
  ExportStats est;
  const auto out = rec_to_csv(*rec, &est);
  ASSERT_TRUE(out.has_value()) << out.error();
  ASSERT_EQ(out->size(), in.size());
  EXPECT_EQ(out->has_mag, in.has_mag);
  EXPECT_EQ(out->has_quat, in.has_quat);
  EXPECT_EQ(est.lost_samples, 0U);
  EXPECT_EQ(est.log_messages, 2U);
  ASSERT_EQ(out->comments.size(), 4U);  // the export's two lines, then the CSV's comments
  EXPECT_EQ(out->comments[2], "legcal simulate: type 0, seed 3");
  EXPECT_EQ(out->comments[3], std::string(96, 'x'));  // a Log holds 96 bytes
  for (std::size_t i = 0; i < in.size(); ++i) {
    EXPECT_NEAR(out->t_s[i], in.t_s[i], 0.5e-6);
    for (std::size_t s = 0; s < kImuCount; ++s) {
      for (std::size_t a = 0; a < 3; ++a) {
        // Half a fixed-point step, plus the float32 rounding of the value on the way.
        EXPECT_NEAR(out->rows[i][s].acc_mps2[a], in.rows[i][s].acc_mps2[a], 0.0025 + 1e-5);
        EXPECT_NEAR(out->rows[i][s].gyr_rad_s[a], in.rows[i][s].gyr_rad_s[a], 0.0005 + 1e-6);
        if (in.has_mag[s]) {
          EXPECT_NEAR(out->rows[i][s].mag_ut[a], in.rows[i][s].mag_ut[a], 0.025 + 1e-5);
        }
      }
      if (in.has_quat[s]) {
        for (std::size_t q = 0; q < 4; ++q) {
          EXPECT_NEAR(out->rows[i][s].quat_wxyz[q], in.rows[i][s].quat_wxyz[q], 2.0 / 16384.0);
        }
      }
    }
  }
  // The exported CSV reads back through the CSV reader (unit quaternions, increasing time).
  std::string werr;
  ASSERT_TRUE(write_csv_file(*out, path("b.csv"), &werr)) << werr;
  const auto again = read_csv_file(path("b.csv"));
  ASSERT_TRUE(again.has_value()) << again.error().message;
  EXPECT_EQ(again->size(), in.size());
}

TEST_F(RecFileTest, ImportReportsSaturationAndRejectsTimesCloserThanAMicrosecond) {
  Recording in = small_csv();
  in.rows[3][1].acc_mps2[0] = 400.0;  // 40 g: beyond the wire's +-163.8 m/s^2
  ImportStats st;
  std::string err;
  ASSERT_TRUE(csv_to_rec_file(in, path("c.rec"), 0, &st, &err)) << err;
  EXPECT_EQ(st.clipped_samples, 1U);
  Recording close = small_csv();
  close.t_s[1] = close.t_s[0] + 1e-7;
  EXPECT_FALSE(csv_to_rec_file(close, path("d.rec"), 0, &st, &err));
  EXPECT_FALSE(fs::exists(path("d.rec")));
}

}  // namespace
}  // namespace legcal::io
