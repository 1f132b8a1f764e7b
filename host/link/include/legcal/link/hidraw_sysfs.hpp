// The hidraw bus scan, read from sysfs by us rather than by hidapi-hidraw's hid_enumerate.
//
// Why: hidapi 0.13.1 (Debian 12) passes a device's uevent text from udev_device_get_sysattr_value straight to
// strlen. That text is NULL when the device is removed between the directory listing and the read, which is
// exactly when legcald scans (an unplug wakes the scan at once): the daemon died with a SEGV in strlen under
// hid_enumerate. Here every file is read with plain open/read, and a node whose files vanish mid-read is skipped.
// Opening, reading and writing a device stay with hidapi (hid_open_path on /dev/hidrawN).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "legcal/link/hidapi.hpp"
#include "legcal/util/span.hpp"

namespace legcal::link {

/// The fields of a HID device's uevent (/sys/class/hidraw/hidrawN/device/uevent) that the scan needs.
struct HidUevent {
  std::uint16_t bus = 0;  ///< BUS_USB = 0x0003, BUS_BLUETOOTH = 0x0005, ...
  std::uint16_t vid = 0;
  std::uint16_t pid = 0;
  std::string uniq;  ///< HID_UNIQ: the USB serial string, or empty
};

/// Parses "KEY=value" lines; nullopt unless HID_ID is present and well formed ("%04X:%08X:%08X", with vendor and
/// product ids that fit 16 bits).
[[nodiscard]] std::optional<HidUevent> parse_hid_uevent(std::string_view text);

/// The value of the first Usage Page item of a HID report descriptor (short items 0x05/0x06/0x07, long items
/// skipped); nullopt when the descriptor has none before it ends or is cut inside an item.
[[nodiscard]] std::optional<std::uint16_t> first_usage_page(Span<const std::uint8_t> descriptor);

/// The hidraw nodes under class_dir (normally /sys/class/hidraw) whose ids match; vid or pid 0 matches any. Each
/// entry's path is dev_dir + "/hidrawN". A node whose uevent cannot be read (removed while scanning) is skipped;
/// usage_page is 0 when the report descriptor has no Usage Page or cannot be read.
[[nodiscard]] std::vector<HidDeviceEntry> scan_hidraw_sysfs(const std::string& class_dir, const std::string& dev_dir,
                                                            std::uint16_t vid, std::uint16_t pid);

}  // namespace legcal::link
