// Device arrival and removal, level-triggered: each source reports the set of hubs present now, and the daemon
// diffs that against its connections. An edge (libusb hotplug, inotify) only wakes the scan early, so a missed
// or coalesced event costs latency, never a device.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "legcal/link/links.hpp"
#include "legcal/link/local_socket.hpp"

namespace legcal::link {

enum class TransportKind : std::uint8_t { kSimHid, kSimCan, kHidapi, kSocketCan };
[[nodiscard]] const char* to_string(TransportKind k) noexcept;

struct DeviceSpec {
  std::string key;  ///< unique while present: "sim:/run/legcal/sim/a.hid.sock", "usb:/dev/hidraw3", "can:can0:5"
  TransportKind kind = TransportKind::kSimHid;
  std::string path;  ///< socket path, hidapi path or CAN interface name
  std::uint8_t can_node = 0;
};

struct LinkSettings {
  HidBackend hid_backend = HidBackend::kHidraw;
  proto::CanFormat can_format = proto::CanFormat::kFd;
};

[[nodiscard]] std::unique_ptr<Link> make_link(const DeviceSpec& spec, const LinkSettings& settings);

class DeviceSource {
 public:
  virtual ~DeviceSource() = default;
  /// Appends the devices present now.
  virtual void scan(std::vector<DeviceSpec>* present) = 0;
  /// A file descriptor that becomes readable when a rescan is worth doing (or -1): inotify, libusb.
  [[nodiscard]] virtual int wake_fd() const noexcept { return -1; }
  /// Consumes what made wake_fd readable.
  virtual void drain() {}
  [[nodiscard]] virtual std::string describe() const = 0;
};

/// Sim hubs: *.hid.sock and *.can.sock in a directory, watched with inotify (the directory may appear later).
[[nodiscard]] std::unique_ptr<DeviceSource> make_sim_dir_source(const std::string& dir);

/// USB hubs by VID/PID through hidapi's enumeration; libusb hotplug wakes the scan when the platform has it.
[[nodiscard]] std::unique_ptr<DeviceSource> make_usb_source(HidBackend backend, std::uint16_t vid, std::uint16_t pid);

/// Hubs on SocketCAN interfaces: a bus socket sees every hub -> host frame and probes node ids 1..63 with
/// GetDeviceInfo every probe_interval; a node is present while it was heard within 3 probe intervals.
[[nodiscard]] std::unique_ptr<DeviceSource> make_can_source(const std::vector<std::string>& interfaces,
                                                            std::chrono::milliseconds probe_interval);

}  // namespace legcal::link
