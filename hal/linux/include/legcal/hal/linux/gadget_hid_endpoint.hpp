// The HID function of a Linux USB gadget (/dev/hidgN, f_hid) as the hub's HID endpoint.
//
// f_hid passes bytes through unchanged: what is written is the interrupt IN payload, what is read is the interrupt
// OUT payload. Our report descriptor (proto/hid.hpp) numbers its reports (id 1 in, 2 out), so on the wire byte 0 of
// every report is its id, which is exactly the HidEndpoint contract: reports go to and come from /dev/hidgN as the
// 64 bytes [id, count, data...], with nothing added or stripped. The gadget's report_length must be 64.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "legcal/hal/hid_endpoint.hpp"

namespace legcal::hal::linux_port {

class GadgetHidEndpoint final : public HidEndpoint {
 public:
  /// Opens device (e.g. "/dev/hidg0") non-blocking. udc_state (optional, e.g. "/sys/class/udc/dummy_udc.0/state")
  /// is read by connected(); without it connected() only knows whether the last transfer found the link down.
  [[nodiscard]] static Expected<std::unique_ptr<GadgetHidEndpoint>, Error> open(const char* device,
                                                                                const char* udc_state = nullptr,
                                                                                int* errno_out = nullptr) noexcept;
  ~GadgetHidEndpoint();

  /// f_hid holds one IN report at a time: kBusy (EAGAIN) until the host has polled the previous one.
  [[nodiscard]] Result<void> send_report(Span<const std::uint8_t> report) noexcept override;
  [[nodiscard]] Result<std::size_t> receive_report(Span<std::uint8_t> out) noexcept override;
  [[nodiscard]] bool connected() const noexcept override;

  [[nodiscard]] int last_errno() const noexcept { return last_errno_; }

 private:
  static constexpr std::size_t kReportSize = 64;
  static constexpr std::size_t kMaxPathSize = 128;

  GadgetHidEndpoint(int fd, const char* udc_state) noexcept;

  int fd_;
  char udc_state_[kMaxPathSize] = {};
  bool link_up_ = true;
  int last_errno_ = 0;
};

}  // namespace legcal::hal::linux_port
