// A real USB device through the kernel's USB stack, in one guest: the gadget (libcomposite + usb_f_hid, our report
// descriptor, built by UsbHidGadget) on dummy_hcd's UDC is enumerated by the same kernel's usbcore and usbhid,
// which makes /dev/hidrawN. The hub side is GadgetHidEndpoint on /dev/hidg0; the host side is /dev/hidrawN opened
// directly (what hidapi-hidraw does). Set up by tests/hil/init for the hil.usb_gadget boot.
#include <array>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <unistd.h>

#include "hil_util.hpp"
#include "legcal/hal/linux/gadget_hid_endpoint.hpp"
#include "legcal/hal/linux/usb_hid_gadget.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/hid.hpp"

namespace legcal::hil {
namespace {

using hal::linux_port::GadgetHidEndpoint;
using hal::linux_port::UsbHidGadget;
using Report = std::array<std::uint8_t, proto::kHidReportSize>;

constexpr std::uint16_t kVid = 0x1209;
constexpr std::uint16_t kPid = 0x0001;

Report report_of(std::uint8_t id, std::uint32_t n) {
  Report r{};
  r[0] = id;
  r[1] = proto::kHidDataPerReport;
  std::memcpy(&r[2], &n, sizeof n);
  for (std::size_t i = 6; i < r.size(); ++i) {
    r[i] = static_cast<std::uint8_t>(n + i);
  }
  return r;
}

/// Blocking read of one report from fd, up to timeout_ms; returns its size, 0 on timeout, -1 on error.
ssize_t read_report(int fd, std::uint8_t* buf, std::size_t size, int timeout_ms) {
  pollfd p{fd, POLLIN, 0};
  const int n = ::poll(&p, 1, timeout_ms);
  if (n <= 0) {
    return n;
  }
  return ::read(fd, buf, size);
}

class HilUsbGadget : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!exists("/sys/kernel/config/usb_gadget") || !exists("/sys/class/udc")) {
      return;
    }
    hal::linux_port::UsbHidGadgetConfig cfg;
    cfg.report_descriptor =
        Span<const std::uint8_t>(proto::kHidReportDescriptor.data(), proto::kHidReportDescriptor.size());
    cfg.vendor_id = kVid;
    cfg.product_id = kPid;
    int err = 0;
    const double t0 = now_s();
    auto g = UsbHidGadget::create(cfg, &err);
    if (!g) {
      std::printf("[hil] UsbHidGadget::create: %s, errno %d (%s)\n", hal::to_string(g.error()), err,
                  std::strerror(err));
      return;
    }
    gadget_ = std::move(*g);
    if (!wait_until([] { return exists(gadget_->device_path()); }, 5.0)) {
      std::printf("[hil] %s did not appear\n", gadget_->device_path());
      return;
    }
    auto ep = GadgetHidEndpoint::open(gadget_->device_path(), gadget_->udc_state_path(), &err);
    if (!ep) {
      std::printf("[hil] GadgetHidEndpoint::open(%s): %s, errno %d\n", gadget_->device_path(),
                  hal::to_string(ep.error()), err);
      return;
    }
    device_ = std::move(*ep);
    host_fd_ = open_host_side();
    std::printf("[hil] gadget %s enumerated as %s in %.2f s, UDC state %s\n", gadget_->device_path(), hidraw_.c_str(),
                now_s() - t0, device_->connected() ? "configured" : "not configured");
  }
  static void TearDownTestSuite() {
    if (host_fd_ >= 0) {
      ::close(host_fd_);
    }
    host_fd_ = -1;
    device_.reset();
    gadget_.reset();
  }
  /// Waits for usbhid to make the hidraw node, opens it blocking.
  static int open_host_side() {
    hidraw_.clear();
    wait_until(
        [] {
          hidraw_ = find_hidraw(0x0003, kVid, kPid);
          return !hidraw_.empty() && exists(hidraw_);
        },
        10.0);
    return hidraw_.empty() ? -1 : ::open(hidraw_.c_str(), O_RDWR | O_CLOEXEC);
  }
  void SetUp() override { HIL_REQUIRE(device_ && host_fd_ >= 0, "a USB gadget on dummy_hcd with its hidraw node"); }

  /// Sends one report from the hub side, retrying while f_hid still holds the previous one.
  static bool device_send(const std::uint8_t* data, std::size_t size, std::uint32_t* busy = nullptr) {
    bool ok = false;
    wait_until(
        [&] {
          const auto r = device_->send_report(Span<const std::uint8_t>(data, size));
          if (!r && r.error() == hal::Error::kBusy) {
            if (busy != nullptr) {
              ++*busy;
            }
            return false;
          }
          EXPECT_TRUE(r.has_value()) << hal::to_string(r.error()) << " errno " << device_->last_errno();
          ok = r.has_value();
          return true;
        },
        5.0);
    return ok;
  }
  /// Receives one report on the hub side (up to 5 s); returns its size, 0 on timeout.
  static std::size_t device_receive(std::uint8_t* out, std::size_t size) {
    std::size_t got = 0;
    wait_until(
        [&] {
          const auto r = device_->receive_report(Span<std::uint8_t>(out, size));
          EXPECT_TRUE(r.has_value()) << " errno " << device_->last_errno();
          got = or_default(r, std::size_t{0});
          return got > 0 || !r;
        },
        5.0);
    return got;
  }

  static inline std::unique_ptr<UsbHidGadget> gadget_;
  static inline std::unique_ptr<GadgetHidEndpoint> device_;
  static inline std::string hidraw_;
  static inline int host_fd_ = -1;
};

TEST_F(HilUsbGadget, ReportDescriptorReachesTheHost) {
  // usbhid read the descriptor from the device; the kernel shows it in sysfs byte for byte.
  const std::string name = hidraw_.substr(hidraw_.rfind('/') + 1);
  FILE* f = std::fopen(("/sys/class/hidraw/" + name + "/device/report_descriptor").c_str(), "rb");
  ASSERT_NE(f, nullptr);
  std::array<std::uint8_t, 256> desc{};
  const std::size_t n = std::fread(desc.data(), 1, desc.size(), f);
  std::fclose(f);
  ASSERT_EQ(n, proto::kHidReportDescriptor.size());
  EXPECT_TRUE(std::equal(proto::kHidReportDescriptor.begin(), proto::kHidReportDescriptor.end(), desc.begin()));
  EXPECT_TRUE(device_->connected());
}

TEST_F(HilUsbGadget, ReportsBothWays) {
  for (std::uint32_t i = 0; i < 8; ++i) {
    const Report in = report_of(proto::kHidReportIdIn, i);
    ASSERT_TRUE(device_send(in.data(), in.size()));
    Report got{};
    ASSERT_EQ(read_report(host_fd_, got.data(), got.size(), 5000), static_cast<ssize_t>(got.size()));
    EXPECT_EQ(got, in);

    const Report out = report_of(proto::kHidReportIdOut, 1000 + i);
    ASSERT_EQ(::write(host_fd_, out.data(), out.size()), static_cast<ssize_t>(out.size())) << std::strerror(errno);
    Report dev{};
    ASSERT_EQ(device_receive(dev.data(), dev.size()), dev.size());
    EXPECT_EQ(dev, out);
  }
  // A buffer shorter than the report: the report is dropped with kInvalidArgument.
  const Report out = report_of(proto::kHidReportIdOut, 7);
  ASSERT_EQ(::write(host_fd_, out.data(), out.size()), static_cast<ssize_t>(out.size()));
  std::array<std::uint8_t, 16> small{};
  hal::Result<std::size_t> r = std::size_t{0};
  wait_until(
      [&] {
        r = device_->receive_report(Span<std::uint8_t>(small.data(), small.size()));
        return !r || *r > 0;
      },
      5.0);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error(), hal::Error::kInvalidArgument);
}

TEST_F(HilUsbGadget, ProtocolFramesSplitIntoReportsBothWays) {
  // Hub to host: SampleFrames (114-byte frames, 2 reports each), decoded by the host-side report decoder.
  proto::HidReportDecoder host_decoder(proto::kHidReportIdIn);
  std::uint32_t samples = 0;
  for (std::uint32_t seq = 0; seq < 10; ++seq) {
    std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
    const auto n = proto::encode_frame(test_sample(seq), static_cast<std::uint8_t>(seq),
                                       Span<std::uint8_t>(frame.data(), frame.size()));
    ASSERT_TRUE(n.has_value());
    std::array<std::uint8_t, 8 * proto::kHidReportSize> reports{};
    const auto k = proto::encode_hid_reports(proto::kHidReportIdIn, Span<const std::uint8_t>(frame.data(), *n),
                                             Span<std::uint8_t>(reports.data(), reports.size()));
    ASSERT_TRUE(k.has_value());
    for (std::size_t r = 0; r < *k; ++r) {
      ASSERT_TRUE(device_send(&reports[r * proto::kHidReportSize], proto::kHidReportSize));
      Report got{};
      ASSERT_EQ(read_report(host_fd_, got.data(), got.size(), 5000), static_cast<ssize_t>(got.size()));
      ASSERT_TRUE(host_decoder
                      .feed_report(Span<const std::uint8_t>(got.data(), got.size()),
                                   [&](const proto::PacketView& p) {
                                     const auto m = proto::decode<proto::SampleFrame>(p);
                                     ASSERT_TRUE(m.has_value());
                                     EXPECT_EQ(m->sample_seq, seq);
                                     EXPECT_EQ(m->imu[1].flags, test_sample(seq).imu[1].flags);
                                     ++samples;
                                   })
                      .has_value());
    }
  }
  EXPECT_EQ(samples, 10U);

  // Host to hub: SetLeverArms (the longest command, 3 reports), decoded by the hub-side decoder.
  proto::HidReportDecoder hub_decoder(proto::kHidReportIdOut);
  proto::SetLeverArms cmd;
  for (std::size_t i = 0; i < cmd.record.lever_m.size(); ++i) {
    cmd.record.lever_m[i] = 0.01F * static_cast<float>(i);
  }
  cmd.record.generation = 42;
  std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
  const auto n = proto::encode_frame(cmd, 3, Span<std::uint8_t>(frame.data(), frame.size()));
  ASSERT_TRUE(n.has_value());
  std::array<std::uint8_t, 8 * proto::kHidReportSize> reports{};
  const auto k = proto::encode_hid_reports(proto::kHidReportIdOut, Span<const std::uint8_t>(frame.data(), *n),
                                           Span<std::uint8_t>(reports.data(), reports.size()));
  ASSERT_TRUE(k.has_value());
  int commands = 0;
  for (std::size_t r = 0; r < *k; ++r) {
    ASSERT_EQ(::write(host_fd_, &reports[r * proto::kHidReportSize], proto::kHidReportSize),
              static_cast<ssize_t>(proto::kHidReportSize));
    Report dev{};
    ASSERT_EQ(device_receive(dev.data(), dev.size()), dev.size());
    ASSERT_TRUE(hub_decoder
                    .feed_report(Span<const std::uint8_t>(dev.data(), dev.size()),
                                 [&](const proto::PacketView& p) {
                                   const auto m = proto::decode<proto::SetLeverArms>(p);
                                   ASSERT_TRUE(m.has_value());
                                   EXPECT_EQ(m->record.generation, 42U);
                                   EXPECT_EQ(m->record.lever_m, cmd.record.lever_m);
                                   ++commands;
                                 })
                    .has_value());
  }
  EXPECT_EQ(*k, 3U);
  EXPECT_EQ(commands, 1);
}

TEST_F(HilUsbGadget, Throughput) {
  constexpr std::uint32_t kReports = 1000;
  // Hub to host: the host reads in its own thread, as the daemon's hidapi reader does.
  std::atomic<std::uint32_t> received{0};
  std::atomic<std::uint32_t> wrong{0};
  std::thread reader([&] {
    Report got{};
    while (received < kReports) {
      const ssize_t n = read_report(host_fd_, got.data(), got.size(), 3000);
      if (n <= 0) {
        break;
      }
      std::uint32_t v = 0;
      std::memcpy(&v, &got[2], sizeof v);
      wrong += v == received ? 0U : 1U;
      ++received;
    }
  });
  std::uint32_t busy = 0;
  double start = now_s();
  for (std::uint32_t i = 0; i < kReports; ++i) {
    const Report in = report_of(proto::kHidReportIdIn, i);
    if (!device_send(in.data(), in.size(), &busy)) {
      break;
    }
  }
  reader.join();
  double s = now_s() - start;
  EXPECT_EQ(received.load(), kReports);
  EXPECT_EQ(wrong.load(), 0U);
  std::printf("[hil] USB gadget hub->host: %u reports in %.3f s = %.0f reports/s (%.1f kB/s), %u busy retries\n",
              received.load(), s, received / s, received * 64 / s / 1e3, busy);

  // Host to hub: the host writes in its own thread (each write waits for the interrupt OUT transfer).
  std::atomic<std::uint32_t> written{0};
  std::thread writer([&] {
    for (std::uint32_t i = 0; i < kReports; ++i) {
      const Report out = report_of(proto::kHidReportIdOut, i);
      if (::write(host_fd_, out.data(), out.size()) != static_cast<ssize_t>(out.size())) {
        break;
      }
      ++written;
    }
  });
  start = now_s();
  std::uint32_t got_reports = 0;
  std::uint32_t out_of_order = 0;
  while (got_reports < kReports) {
    Report dev{};
    if (device_receive(dev.data(), dev.size()) != dev.size()) {
      break;
    }
    std::uint32_t v = 0;
    std::memcpy(&v, &dev[2], sizeof v);
    out_of_order += v == got_reports ? 0U : 1U;
    ++got_reports;
  }
  writer.join();
  s = now_s() - start;
  EXPECT_EQ(written.load(), kReports);
  EXPECT_EQ(got_reports, kReports);
  EXPECT_EQ(out_of_order, 0U);
  std::printf("[hil] USB gadget host->hub: %u reports in %.3f s = %.0f reports/s (%.1f kB/s)\n", got_reports, s,
              got_reports / s, got_reports * 64 / s / 1e3);
}

}  // namespace
}  // namespace legcal::hil
