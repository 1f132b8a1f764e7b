// Golden replay of the hub (PX4 / ArduPilot style): the recorded window the Cortex-M4F image replays, run through
// (a) the host's own pipeline (fusion, batch preprocessing in double, calibrate<double>) and (b) the hub firmware
// built for the host. (a) must equal the committed golden, so a change of the result shows in review; (b) and the
// target image (tests/cli/run_hub_image.sh) must agree with it within 0.1 mm.
// Regenerate the golden on purpose: LEGCAL_UPDATE_GOLDEN=1 legcal_firmware_tests --gtest_filter='HubGolden.*'
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "legcal/firmware/app/hub.hpp"
#include "legcal/firmware/sensing/replay_imu.hpp"
#include "legcal/fusion/fusion.hpp"
#include "legcal/host/calibration.hpp"

namespace legcal {
namespace {

constexpr std::size_t kWindowStart = 300;  // the image sends Recalibrate after 3 s of samples
constexpr std::size_t kWindowSamples = 3000;

const std::string kData = LEGCAL_TEST_DATA_DIR;

std::vector<std::uint8_t> read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

std::array<double, 12> read_golden() {
  std::ifstream f(kData + "/hub_window_golden.txt");
  std::string line;
  std::array<double, 12> v{};
  v.fill(std::nan(""));
  while (std::getline(f, line)) {
    std::istringstream is(line);
    std::string key;
    is >> key;
    if (key == "lever_m") {
      for (double& x : v) {
        is >> x;
      }
    }
  }
  return v;
}

std::array<double, 12> host_pipeline(const firmware::sensing::ReplayRecording& rec) {
  std::array<fusion::OrientationFilter<float>, 3> filters = {
      *fusion::OrientationFilter<float>::make(fusion::Params<float>{}, 0.01F),
      *fusion::OrientationFilter<float>::make(fusion::Params<float>{}, 0.01F),
      *fusion::OrientationFilter<float>::make(fusion::Params<float>{}, 0.01F)};
  io::Recording r;
  r.has_imu = {true, true, true};
  r.has_quat = {true, true, true};
  for (std::size_t i = 0; i < kWindowStart + kWindowSamples; ++i) {
    std::array<io::ImuRow, 3> row{};
    for (std::size_t s = 0; s < 3; ++s) {
      const firmware::sensing::ImuReading x = rec.reading(i, s);
      const Vec3<float> g(x.gyr_rad_s[0], x.gyr_rad_s[1], x.gyr_rad_s[2]);
      const Vec3<float> a(x.acc_mps2[0], x.acc_mps2[1], x.acc_mps2[2]);
      const Vec3<float> m(x.mag_ut[0], x.mag_ut[1], x.mag_ut[2]);
      (void)filters[s].update(g, a, m);
      const Quat<float> q = filters[s].heading_valid() ? filters[s].quat_9d() : filters[s].quat_6d();
      for (std::size_t k = 0; k < 3; ++k) {
        row[s].acc_mps2[k] = x.acc_mps2[k];
        row[s].gyr_rad_s[k] = x.gyr_rad_s[k];
      }
      row[s].quat_wxyz = {q.w(), q.x(), q.y(), q.z()};
    }
    if (i >= kWindowStart) {
      r.t_s.push_back(static_cast<double>(i) * 0.01);
      r.rows.push_back(row);
    }
  }
  host::PipelineOptions<double> po;
  po.preprocess.output_rate_hz = 20.0;
  // The hub's variant of the preprocessing: the fixed window, no time-offset search (docs/preprocessing.md).
  po.adapt.choose_window = false;
  po.adapt.estimate_time_offsets = false;
  const auto res = host::run_pipeline<double>(r, po);
  EXPECT_TRUE(res.has_value());
  std::array<double, 12> out{};
  out.fill(std::nan(""));
  if (res) {
    EXPECT_TRUE(res->result.ok()) << calib::to_string(res->result.status);
    const VecN<double, 12> x = res->result.lever.stacked();
    for (int k = 0; k < 12; ++k) {
      out[static_cast<std::size_t>(k)] = x(k);
    }
  }
  return out;
}

class HubGolden : public ::testing::Test {
 protected:
  void SetUp() override {
    bytes_ = read_bytes(kData + "/hub_window_34s_100hz.bin");
    auto r = firmware::sensing::ReplayRecording::parse(bytes_.data(), bytes_.size());
    ASSERT_TRUE(r.has_value());
    rec_ = std::make_unique<firmware::sensing::ReplayRecording>(*r);
  }
  std::vector<std::uint8_t> bytes_;
  std::unique_ptr<firmware::sensing::ReplayRecording> rec_;
};

TEST_F(HubGolden, HostPipelineOnTheRecordedWindowEqualsTheCommittedGolden) {
  const auto host = host_pipeline(*rec_);
  if (std::getenv("LEGCAL_UPDATE_GOLDEN") != nullptr) {
    std::ofstream f(kData + "/hub_window_golden.txt");
    f << "# lever arms (m) of the host pipeline on tests/data/hub_window_34s_100hz.bin, samples 300..3299\n"
      << "# (tests/firmware/hub_golden_test.cpp); regenerate only on purpose\nlever_m";
    char buf[32];
    for (const double v : host) {
      std::snprintf(buf, sizeof buf, " %.7f", v);
      f << buf;
    }
    f << "\n";
    GTEST_SKIP() << "golden rewritten";
  }
  const auto golden = read_golden();
  for (std::size_t k = 0; k < 12; ++k) {
    EXPECT_NEAR(host[k], golden[k], 1e-6) << "component " << k;
  }
  // The simulator's truth is independent of all of this. On this window the orientations come from the hub's own
  // 9D filter during type-1 gait, which is the accuracy limit (23 mm worst component, measured; README): the bound
  // only catches a gross failure, the golden above catches any change.
  double worst = 0.0;
  for (std::size_t k = 0; k < 12; ++k) {
    worst = std::max(worst, std::abs(host[k] - static_cast<double>(rec_->truth_lever_m()[k])));
  }
  EXPECT_LT(worst, 0.03);
  std::printf("host pipeline: worst component error against the truth %.2f mm\n", worst * 1e3);
}

class NullHid final : public hal::HidEndpoint {
 public:
  [[nodiscard]] hal::Result<void> send_report(Span<const std::uint8_t> r) noexcept override {
    (void)decoder.feed_report(r, [&](const proto::PacketView& p) {
      if (p.id == proto::MsgId::kLeverArms) {
        const auto m = proto::decode<proto::LeverArms>(p);
        ASSERT_TRUE(m.has_value());
        last = *m;
        ++lever_messages;
      }
    });
    return {};
  }
  [[nodiscard]] hal::Result<std::size_t> receive_report(Span<std::uint8_t> out) noexcept override {
    if (to_hub.empty()) {
      return std::size_t{0};
    }
    std::copy(to_hub.front().begin(), to_hub.front().end(), out.begin());
    to_hub.erase(to_hub.begin());
    return proto::kHidReportSize;
  }
  [[nodiscard]] bool connected() const noexcept override { return true; }
  proto::HidReportDecoder decoder{proto::kHidReportIdIn};
  std::vector<std::array<std::uint8_t, proto::kHidReportSize>> to_hub;
  proto::LeverArms last{};
  int lever_messages = 0;
};

class StepClock final : public hal::Clock {
 public:
  [[nodiscard]] std::uint64_t now_us() const noexcept override { return t_us; }
  void delay_us(std::uint32_t us) noexcept override { t_us += us; }
  std::uint64_t t_us = 0;
};

class NoStore final : public firmware::storage::LeverArmStore {
 public:
  [[nodiscard]] Expected<proto::LeverArms, firmware::storage::StoreError> load() noexcept override {
    return make_unexpected(firmware::storage::StoreError::kEmpty);
  }
  [[nodiscard]] Expected<void, firmware::storage::StoreError> store(const proto::LeverArms&) noexcept override {
    return {};
  }
  [[nodiscard]] Expected<void, firmware::storage::StoreError> erase_all() noexcept override { return {}; }
  [[nodiscard]] std::uint8_t invalid_slots() const noexcept override { return 0; }
};

TEST_F(HubGolden, FirmwareBuiltForTheHostMatchesTheGoldenWithinATenthOfAMillimetre) {
  StepClock clock;
  NullHid hid;
  firmware::link::HidLink link(hid);
  NoStore nv;
  auto recal = std::make_unique<firmware::app::Recalibrator>();
  firmware::sensing::ReplayImu a(*rec_, 0, clock);
  firmware::sensing::ReplayImu b(*rec_, 1, clock);
  firmware::sensing::ReplayImu c(*rec_, 2, clock);
  firmware::app::Hub hub(clock, {&a, &b, &c}, link, nv, *recal, firmware::app::BoardInfo{});
  hub.start();
  for (firmware::sensing::ReplayImu* i : {&a, &b, &c}) {
    i->rewind(hub.next_sample_us());
  }
  std::size_t instant = 0;
  auto step = [&] {
    clock.t_us = hub.next_sample_us();
    hub.tick();
    ++instant;
  };
  while (instant < kWindowStart) {
    step();
  }
  // The same command bytes the image injects.
  proto::Recalibrate rc;
  rc.window_length_ms = 30000;
  std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
  const auto n = proto::encode_frame(rc, 0, Span<std::uint8_t>(frame.data(), frame.size()));
  ASSERT_TRUE(n.has_value());
  std::array<std::uint8_t, proto::kHidReportSize> rep{};
  ASSERT_TRUE(proto::encode_hid_reports(proto::kHidReportIdOut, Span<const std::uint8_t>(frame.data(), *n),
                                        Span<std::uint8_t>(rep.data(), rep.size()))
                  .has_value());
  hid.to_hub.push_back(rep);
  while (recal->state() != firmware::app::RecalState::kReady && instant < rec_->count()) {
    step();
  }
  ASSERT_EQ(recal->state(), firmware::app::RecalState::kReady);
  // 30 s at 100 Hz give floor((3000 - 117) / 5) + 1 = 577 frames at 20 Hz (the filters' edges: 2 (8 + 50) + 1
  // samples), which need 117 + 576 * 5 = 2997 samples: the window is complete 3 samples before 30 s.
  EXPECT_EQ(instant, kWindowStart + 2997U);
  EXPECT_EQ(recal->window().size(), 577U);
  ASSERT_TRUE(recal->run_pending());
  step();
  ASSERT_EQ(hid.lever_messages, 1);
  const auto golden = read_golden();
  double worst = 0.0;
  for (std::size_t k = 0; k < 12; ++k) {
    worst = std::max(worst, std::abs(static_cast<double>(hid.last.lever_m[k]) - golden[k]));
  }
  EXPECT_LT(worst, 1e-4);
  std::printf("hub firmware on the host vs host pipeline: worst component %.1f um\n", worst * 1e6);
}

}  // namespace
}  // namespace legcal
