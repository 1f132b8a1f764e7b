// hidapi, both backends in one process. libhidapi-hidraw and libhidapi-libusb export the same symbol names, so
// linking both would bind every call to whichever the loader finds first; each backend is therefore opened with
// dlopen(RTLD_LOCAL) and its functions looked up on its own handle, and the config picks one at run time.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "legcal/link/links.hpp"
#include "legcal/util/expected.hpp"

struct hid_device_;
struct hid_device_info;

namespace legcal::link {

struct HidApi {
  int (*init)();
  int (*exit)();
  hid_device_info* (*enumerate)(unsigned short, unsigned short);
  void (*free_enumeration)(hid_device_info*);
  hid_device_* (*open_path)(const char*);
  int (*write)(hid_device_*, const unsigned char*, std::size_t);
  int (*read_timeout)(hid_device_*, unsigned char*, std::size_t, int);
  void (*close)(hid_device_*);
  const wchar_t* (*error)(hid_device_*);
};

/// The backend's function table, loaded once per process (thread-safe); kUnavailable if the library is missing.
[[nodiscard]] Expected<const HidApi*, LinkFailure> load_hidapi(HidBackend backend);

struct HidDeviceEntry {
  std::string path;  ///< for hid_open_path (hidraw: /dev/hidrawN; libusb: bus-port:config.interface)
  std::uint16_t vid = 0;
  std::uint16_t pid = 0;
  std::string serial;  ///< the USB serial string (may be empty)
  std::uint16_t usage_page = 0;
};

/// The hub's HID interfaces present now (vendor usage page 0xFF00 only, where the backend reports usages).
[[nodiscard]] Expected<std::vector<HidDeviceEntry>, LinkFailure> enumerate_hid(HidBackend backend, std::uint16_t vid,
                                                                               std::uint16_t pid);

}  // namespace legcal::link
