// UhidEndpoint: a HID device made through /dev/uhid with our report descriptor, talked to through /dev/hidrawN
// opened directly, as hidapi-hidraw does (the replay fake plays the hub this way). Set up by tests/hil/init for
// the hil.uhid boot (modules uhid and hid-generic).
#include <array>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/hidraw.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "hil_util.hpp"
#include "legcal/hal/linux/uhid_endpoint.hpp"
#include "legcal/link/hidapi.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/hid.hpp"

namespace legcal::hil {
namespace {

using hal::linux_port::UhidEndpoint;
using Report = std::array<std::uint8_t, proto::kHidReportSize>;

constexpr std::uint32_t kVid = 0x1209;
constexpr std::uint32_t kPid = 0x0001;

Report report_of(std::uint8_t id, std::uint32_t n) {
  Report r{};
  r[0] = id;
  r[1] = proto::kHidDataPerReport;
  std::memcpy(&r[2], &n, sizeof n);
  for (std::size_t i = 6; i < r.size(); ++i) {
    r[i] = static_cast<std::uint8_t>(3 * n + i);
  }
  return r;
}

ssize_t read_report(int fd, std::uint8_t* buf, std::size_t size, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  const int n = ::poll(&p, 1, timeout_ms);
  return n <= 0 ? n : ::read(fd, buf, size);
}

std::unique_ptr<UhidEndpoint> make_device(const char* uniq = "HIL0001") {
  hal::linux_port::UhidConfig cfg;
  cfg.report_descriptor =
      Span<const std::uint8_t>(proto::kHidReportDescriptor.data(), proto::kHidReportDescriptor.size());
  cfg.vendor_id = kVid;
  cfg.product_id = kPid;
  cfg.uniq = uniq;
  int err = 0;
  auto d = UhidEndpoint::create(cfg, "/dev/uhid", &err);
  EXPECT_TRUE(d.has_value()) << hal::to_string(d.error()) << " errno " << err;
  return d ? std::move(*d) : nullptr;
}

/// Waits for hid-generic to bind the uhid device and opens its hidraw node; -1 when it does not come.
int open_hidraw(std::string* path) {
  wait_until(
      [&] {
        *path = find_hidraw(0x0003, kVid, kPid);
        return !path->empty() && exists(*path);
      },
      5.0);
  return path->empty() ? -1 : ::open(path->c_str(), O_RDWR | O_CLOEXEC);
}

/// Receives one output report on the device side (handling the other uhid events), up to 5 s.
std::size_t device_receive(UhidEndpoint& dev, std::uint8_t* out, std::size_t size) {
  std::size_t got = 0;
  wait_until(
      [&] {
        const auto r = dev.receive_report(Span<std::uint8_t>(out, size));
        EXPECT_TRUE(r.has_value()) << "errno " << dev.last_errno();
        got = or_default(r, std::size_t{0});
        return got > 0 || !r;
      },
      5.0);
  return got;
}

TEST(HilUhid, ReportsBothWaysThroughHidraw) {
  HIL_REQUIRE(exists("/dev/uhid"), "/dev/uhid (module uhid)");
  auto dev = make_device();
  ASSERT_TRUE(dev);
  std::string path;
  const int fd = open_hidraw(&path);
  ASSERT_GE(fd, 0) << "no hidraw node for the uhid device";
  // The open reaches the device as UHID_OPEN (seen on the next receive).
  std::array<std::uint8_t, 64> none{};
  ASSERT_TRUE(dev->receive_report(Span<std::uint8_t>(none.data(), none.size())).has_value());
  EXPECT_TRUE(dev->connected());
  for (std::uint32_t i = 0; i < 8; ++i) {
    const Report in = report_of(proto::kHidReportIdIn, i);
    ASSERT_TRUE(dev->send_report(Span<const std::uint8_t>(in.data(), in.size())).has_value());
    Report got{};
    ASSERT_EQ(read_report(fd, got.data(), got.size(), 5000), static_cast<ssize_t>(got.size()));
    EXPECT_EQ(got, in);
    const Report out = report_of(proto::kHidReportIdOut, 100 + i);
    ASSERT_EQ(::write(fd, out.data(), out.size()), static_cast<ssize_t>(out.size())) << std::strerror(errno);
    Report back{};
    ASSERT_EQ(device_receive(*dev, back.data(), back.size()), back.size());
    EXPECT_EQ(back, out);
  }
  // A short input report is padded to the descriptor's 64 bytes.
  const std::uint8_t short_report[] = {proto::kHidReportIdIn, 2, 0xAB, 0xCD};
  ASSERT_TRUE(dev->send_report(Span<const std::uint8_t>(short_report, sizeof short_report)).has_value());
  Report got{};
  ASSERT_EQ(read_report(fd, got.data(), got.size(), 5000), static_cast<ssize_t>(got.size()));
  EXPECT_EQ(got[3], 0xCD);
  EXPECT_EQ(got[4], 0);
  // There are no feature reports: the device answers GET_FEATURE with an error at once.
  std::array<std::uint8_t, 65> feature{};
  feature[0] = 3;
  std::atomic<bool> done{false};
  int feature_rc = 0;
  std::thread host([&] {
    feature_rc = ::ioctl(fd, HIDIOCGFEATURE(feature.size()), feature.data());
    done = true;
  });
  wait_until(
      [&] {
        (void)dev->receive_report(Span<std::uint8_t>(none.data(), none.size()));
        return done.load();
      },
      5.0);
  host.join();
  EXPECT_LT(feature_rc, 0);
  ::close(fd);
  ASSERT_TRUE(dev->receive_report(Span<std::uint8_t>(none.data(), none.size())).has_value());
  EXPECT_FALSE(dev->connected());
}

TEST(HilUhid, ProtocolFramesAndDisconnect) {
  HIL_REQUIRE(exists("/dev/uhid"), "/dev/uhid (module uhid)");
  auto dev = make_device();
  ASSERT_TRUE(dev);
  std::string path;
  const int fd = open_hidraw(&path);
  ASSERT_GE(fd, 0);
  // Hub to host: SampleFrames, 2 reports each.
  proto::HidReportDecoder host_decoder(proto::kHidReportIdIn);
  int samples = 0;
  constexpr std::uint32_t kFrames = 500;
  const double start = now_s();
  for (std::uint32_t seq = 0; seq < kFrames; ++seq) {
    std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
    const auto n = proto::encode_frame(test_sample(seq), static_cast<std::uint8_t>(seq),
                                       Span<std::uint8_t>(frame.data(), frame.size()));
    ASSERT_TRUE(n.has_value());
    std::array<std::uint8_t, 8 * proto::kHidReportSize> reports{};
    const auto k = proto::encode_hid_reports(proto::kHidReportIdIn, Span<const std::uint8_t>(frame.data(), *n),
                                             Span<std::uint8_t>(reports.data(), reports.size()));
    ASSERT_TRUE(k.has_value());
    for (std::size_t r = 0; r < *k; ++r) {
      ASSERT_TRUE(dev->send_report(Span<const std::uint8_t>(&reports[r * proto::kHidReportSize], proto::kHidReportSize))
                      .has_value());
      Report got{};
      ASSERT_EQ(read_report(fd, got.data(), got.size(), 5000), static_cast<ssize_t>(got.size()));
      ASSERT_TRUE(host_decoder
                      .feed_report(Span<const std::uint8_t>(got.data(), got.size()),
                                   [&](const proto::PacketView& p) {
                                     const auto m = proto::decode<proto::SampleFrame>(p);
                                     ASSERT_TRUE(m.has_value());
                                     EXPECT_EQ(m->sample_seq, seq);
                                     ++samples;
                                   })
                      .has_value());
    }
  }
  const double s = now_s() - start;
  EXPECT_EQ(samples, static_cast<int>(kFrames));
  EXPECT_EQ(host_decoder.hid_stats().bad_reports, 0U);
  std::printf("[hil] uhid hub->host: %u SampleFrames (%u reports) in %.3f s = %.0f reports/s, lock-step\n", kFrames,
              host_decoder.hid_stats().reports, s, host_decoder.hid_stats().reports / s);

  // Host to hub: a SetLeverArms command (3 reports).
  proto::SetLeverArms cmd;
  cmd.record.generation = 7;
  cmd.record.lever_m[11] = -0.25F;
  std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
  const auto n = proto::encode_frame(cmd, 1, Span<std::uint8_t>(frame.data(), frame.size()));
  ASSERT_TRUE(n.has_value());
  std::array<std::uint8_t, 8 * proto::kHidReportSize> reports{};
  const auto k = proto::encode_hid_reports(proto::kHidReportIdOut, Span<const std::uint8_t>(frame.data(), *n),
                                           Span<std::uint8_t>(reports.data(), reports.size()));
  ASSERT_TRUE(k.has_value());
  proto::HidReportDecoder hub_decoder(proto::kHidReportIdOut);
  int commands = 0;
  for (std::size_t r = 0; r < *k; ++r) {
    ASSERT_EQ(::write(fd, &reports[r * proto::kHidReportSize], proto::kHidReportSize),
              static_cast<ssize_t>(proto::kHidReportSize));
    Report back{};
    ASSERT_EQ(device_receive(*dev, back.data(), back.size()), back.size());
    ASSERT_TRUE(hub_decoder
                    .feed_report(Span<const std::uint8_t>(back.data(), back.size()),
                                 [&](const proto::PacketView& p) {
                                   const auto m = proto::decode<proto::SetLeverArms>(p);
                                   ASSERT_TRUE(m.has_value());
                                   EXPECT_EQ(m->record.generation, 7U);
                                   EXPECT_EQ(m->record.lever_m[11], -0.25F);
                                   ++commands;
                                 })
                    .has_value());
  }
  EXPECT_EQ(commands, 1);

  // The device goes away (a replay fake's "disconnect"): the host's reader sees the node fail and vanish.
  dev.reset();
  Report got{};
  const ssize_t r = read_report(fd, got.data(), got.size(), 2000);
  EXPECT_LT(r, 0);
  ::close(fd);
  EXPECT_TRUE(wait_until([&] { return !exists(path); }, 5.0)) << path << " still there";
}

// legcald's hidraw bus scan while hub devices come and go as fast as the kernel makes them. hidapi 0.13.1's
// hid_enumerate crashed here (strlen of the NULL uevent of a device removed mid-scan: hidraw_sysfs.hpp); the scan
// legcald uses must neither crash nor list anything but the hub's ids, and must see the devices that stay a while.
TEST(HilUhid, HidrawScanSurvivesDevicesVanishingMidScan) {
  HIL_REQUIRE(exists("/dev/uhid"), "/dev/uhid (module uhid)");
  const auto none_listed = [] {
    const auto list = link::enumerate_hid(link::HidBackend::kHidraw, kVid, kPid);
    return list && list->empty();
  };
  ASSERT_TRUE(wait_until(none_listed, 5.0)) << "an earlier case's device is still listed";
  constexpr int kDevices = 150;
  std::atomic<bool> done{false};
  std::atomic<int> created{0};
  std::thread churn([&] {
    std::mt19937 rng(20261218U);
    std::uniform_int_distribution<int> hold_ms(0, 30);
    for (int i = 0; i < kDevices; ++i) {
      char uniq[16];
      std::snprintf(uniq, sizeof uniq, "CHURN%03d", i);
      if (auto dev = make_device(uniq)) {
        ++created;
        std::this_thread::sleep_for(std::chrono::milliseconds(hold_ms(rng)));
      }  // destroyed here: UHID_DESTROY removes the hidraw node while the other thread scans
    }
    done = true;
  });
  long scans = 0;
  long seen = 0;
  long errors = 0;
  std::string first_error;
  while (!done.load()) {
    const auto list = link::enumerate_hid(link::HidBackend::kHidraw, kVid, kPid);
    ++scans;
    if (!list) {
      ++errors;
      first_error = list.error().message;
      continue;
    }
    for (const link::HidDeviceEntry& e : *list) {
      EXPECT_EQ(e.path.rfind("/dev/hidraw", 0), 0U) << e.path;
      EXPECT_EQ(e.vid, kVid);
      EXPECT_EQ(e.pid, kPid);
      EXPECT_EQ(e.serial.rfind("CHURN", 0), 0U) << e.serial;
      ++seen;
    }
  }
  churn.join();
  std::printf("[hil] hidraw churn: %d of %d devices made, %ld scans, %ld listings, %ld errors\n", created.load(),
              kDevices, scans, seen, errors);
  EXPECT_EQ(created.load(), kDevices);
  EXPECT_EQ(errors, 0) << first_error;
  EXPECT_GT(seen, 0) << "no scan ever saw a device";
  // Once the last device is gone, no scan lists it.
  EXPECT_TRUE(wait_until(none_listed, 5.0));
}

}  // namespace
}  // namespace legcal::hil
