// legcald's configuration: a key = value file (host/daemon/README.md lists every key). Parsing is strict: an
// unknown key, a repeated key or a value outside its range is an error naming the line and the key.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "legcal/link/links.hpp"
#include "legcal/proto/hid.hpp"
#include "legcal/session/session.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::daemon {

struct DaemonConfig {
  std::string control_socket;  ///< default: $XDG_RUNTIME_DIR/legcal/legcald.sock, else /run/legcal/legcald.sock
  std::string socket_group;    ///< group owning the control socket (empty: the daemon's own)
  unsigned socket_mode = 0660;
  std::string state_dir;  ///< default: $STATE_DIRECTORY, $XDG_STATE_HOME/legcal, /var/lib/legcal (root) or
                          ///< ~/.local/state/legcal
  std::string sim_dir;    ///< default: $XDG_RUNTIME_DIR/legcal/sim, else /run/legcal/sim; "off" disables
  bool usb = true;
  std::uint16_t usb_vid = proto::kUsbVendorId;  ///< the hub's USB ids (host/daemon/README.md)
  std::uint16_t usb_pid = proto::kUsbProductId;
  link::HidBackend hid_backend = link::HidBackend::kHidraw;
  std::vector<std::string> can_interfaces;
  bool can_fd = true;
  std::uint32_t can_probe_interval_ms = 5000;
  std::uint32_t scan_interval_ms = 500;
  std::uint32_t max_clients = 16;
  std::uint32_t max_request_bytes = 4096;
  std::string log_level = "info";
  std::string http;  ///< "" (off), else HOST:PORT of the HTTP server (/metrics; legcal/daemon/http.hpp)
  session::SessionConfig session;
};

/// Defaults resolved from the environment (see DaemonConfig).
[[nodiscard]] DaemonConfig default_config();
[[nodiscard]] std::string default_control_socket();

struct ConfigError {
  std::size_t line = 0;  ///< 1-based; 0 when not about a line
  std::string key;
  std::string message;
  [[nodiscard]] std::string text(const std::string& file) const;
};

/// Parses config text over `base` (so defaults and command-line overrides layer).
[[nodiscard]] Expected<DaemonConfig, ConfigError> parse_config(const std::string& text, DaemonConfig base);
[[nodiscard]] Expected<DaemonConfig, ConfigError> load_config_file(const std::string& path, DaemonConfig base);
/// The effective configuration in the file's own syntax (legcald --check-config prints it).
[[nodiscard]] std::string config_to_text(const DaemonConfig& c);

}  // namespace legcal::daemon
