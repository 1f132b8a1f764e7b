// A USB device with one HID function, built in configfs (libcomposite + usb_f_hid) and bound to a UDC: on a board
// with a device controller it is the hub's USB interface; in the HIL guest dummy_hcd's UDC connects it to the same
// kernel's USB host side, where usbhid turns it into /dev/hidrawN. The device side is GadgetHidEndpoint on
// device_path(). Needs root and configfs mounted at /sys/kernel/config.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "legcal/hal/error.hpp"
#include "legcal/util/span.hpp"

namespace legcal::hal::linux_port {

struct UsbHidGadgetConfig {
  const char* name = "legcal";        ///< directory under /sys/kernel/config/usb_gadget
  std::uint16_t vendor_id = 0x1209;   ///< pid.codes
  std::uint16_t product_id = 0x0001;  ///< pid.codes test PID
  const char* manufacturer = "legcal";
  const char* product = "legcal hub";
  const char* serial = "0001";
  Span<const std::uint8_t> report_descriptor;  ///< e.g. proto::kHidReportDescriptor
  std::size_t report_length = 64;              ///< bytes per interrupt transfer (wMaxPacketSize)
  const char* udc = nullptr;                   ///< UDC name (/sys/class/udc); nullptr: the first one there
  const char* configfs = "/sys/kernel/config";
};

class UsbHidGadget {
 public:
  /// Creates the gadget and binds it. kInvalidArgument: bad config or names too long; kDisconnected: no UDC;
  /// kBusy: a gadget of this name exists already; kIo: a configfs write failed (*errno_out says why). On failure
  /// whatever was created is removed again.
  [[nodiscard]] static Expected<std::unique_ptr<UsbHidGadget>, Error> create(const UsbHidGadgetConfig& config,
                                                                             int* errno_out = nullptr) noexcept;
  /// Unbinds the gadget (the host sees a disconnect) and removes it from configfs.
  ~UsbHidGadget();
  UsbHidGadget(const UsbHidGadget&) = delete;
  UsbHidGadget& operator=(const UsbHidGadget&) = delete;

  /// The function's character device, /dev/hidgN (N from the function's dev attribute; devtmpfs or udev makes it).
  [[nodiscard]] const char* device_path() const noexcept { return device_; }
  /// /sys/class/udc/<udc>/state, for GadgetHidEndpoint::open's udc_state.
  [[nodiscard]] const char* udc_state_path() const noexcept { return udc_state_; }
  /// Unbinds (false) or binds again (true) without removing the gadget: a cable pull and re-plug.
  [[nodiscard]] Result<void> set_bound(bool bound) noexcept;

 private:
  static constexpr std::size_t kPathSize = 256;
  static constexpr std::size_t kNameSize = 64;
  UsbHidGadget() noexcept = default;
  void remove() noexcept;

  char gadget_[kPathSize] = {};  ///< /sys/kernel/config/usb_gadget/<name>
  char udc_[kNameSize] = {};
  char device_[kPathSize] = {};
  char udc_state_[kPathSize] = {};
  bool bound_ = false;
};

}  // namespace legcal::hal::linux_port
