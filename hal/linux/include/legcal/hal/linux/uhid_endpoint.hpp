// A virtual HID device made through /dev/uhid, as a HidEndpoint: the device side of a hidraw device the kernel
// creates with our report descriptor. Host programs (hidapi-hidraw, or /dev/hidrawN opened directly) see it as a
// real HID device; the replay fake and the HIL tests play the hub with it. Needs the uhid module and root (or
// access to /dev/uhid); hid-generic binds the device and makes /dev/hidrawN.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "legcal/hal/hid_endpoint.hpp"
#include "legcal/util/span.hpp"

namespace legcal::hal::linux_port {

struct UhidConfig {
  const char* name = "legcal hub (uhid)";
  const char* uniq = "";                       ///< serial string hidapi reports (at most 63 characters)
  Span<const std::uint8_t> report_descriptor;  ///< e.g. proto::kHidReportDescriptor; copied by create()
  std::uint16_t bus = 0x03;                    ///< BUS_USB, so hidapi-hidraw lists it like the real hub
  std::uint32_t vendor_id = 0x1209;            ///< pid.codes
  std::uint32_t product_id = 0x0001;           ///< pid.codes test PID
  std::uint32_t version = 0x0100;
};

class UhidEndpoint final : public HidEndpoint {
 public:
  /// Opens /dev/uhid (uhid_path) non-blocking and creates the device (UHID_CREATE2). kInvalidArgument: no or too
  /// long a descriptor or name; kDisconnected: no /dev/uhid (module not loaded); kIo: another syscall failed.
  [[nodiscard]] static Expected<std::unique_ptr<UhidEndpoint>, Error> create(const UhidConfig& config,
                                                                             const char* uhid_path = "/dev/uhid",
                                                                             int* errno_out = nullptr) noexcept;
  /// Destroys the device (the host's hidraw readers then see it vanish) and closes /dev/uhid.
  ~UhidEndpoint();

  /// One input report (report id in byte 0), padded with zeros to 64 bytes (UHID_INPUT2). The kernel hands it to
  /// every open hidraw reader at once; with none open it is dropped, as a USB host that does not poll.
  [[nodiscard]] Result<void> send_report(Span<const std::uint8_t> report) noexcept override;
  /// The oldest output report the host wrote (report id in byte 0). Handles the other uhid events on the way:
  /// open/close (connected()), start/stop, and answers GET_REPORT/SET_REPORT with EIO (there are no feature
  /// reports), so a host asking for one fails at once instead of waiting for the kernel's timeout.
  [[nodiscard]] Result<std::size_t> receive_report(Span<std::uint8_t> out) noexcept override;
  /// True while a host program has the hidraw device open, as last seen by receive_report().
  [[nodiscard]] bool connected() const noexcept override { return open_count_ > 0; }

  [[nodiscard]] int last_errno() const noexcept { return last_errno_; }

 private:
  explicit UhidEndpoint(int fd) noexcept : fd_(fd) {}
  [[nodiscard]] Result<void> write_event(const void* event, std::size_t size) noexcept;

  int fd_;
  int open_count_ = 0;
  int last_errno_ = 0;
};

}  // namespace legcal::hal::linux_port
