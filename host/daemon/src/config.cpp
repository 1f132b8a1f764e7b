#include "legcal/daemon/config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <unistd.h>

#include "legcal/daemon/client.hpp"

namespace legcal::daemon {
namespace {

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::string(v) : std::string();
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) {
    return "";
  }
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

using Setter = std::function<bool(const std::string& value, DaemonConfig& c, std::string* why)>;

bool parse_bool(const std::string& v, bool* out, std::string* why) {
  if (v == "true" || v == "yes" || v == "on" || v == "1") {
    *out = true;
    return true;
  }
  if (v == "false" || v == "no" || v == "off" || v == "0") {
    *out = false;
    return true;
  }
  *why = "expected true or false, got '" + v + "'";
  return false;
}

bool parse_uint(const std::string& v, unsigned long lo, unsigned long hi, unsigned long* out, std::string* why,
                int base = 10) {
  char* end = nullptr;
  errno = 0;
  const unsigned long x = std::strtoul(v.c_str(), &end, base);
  if (v.empty() || v[0] == '-' || end == nullptr || *end != '\0' || errno != 0 || x < lo || x > hi) {
    *why = "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'";
    return false;
  }
  *out = x;
  return true;
}

bool parse_double(const std::string& v, double lo, double hi, double* out, std::string* why) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end == nullptr || *end != '\0' || !std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream o;
    o << "expected a number in [" << lo << ", " << hi << "], got '" << v << "'";
    *why = o.str();
    return false;
  }
  *out = x;
  return true;
}

template <typename T>
Setter uint_key(T DaemonConfig::*field, unsigned long lo, unsigned long hi, int base = 10) {
  return [=](const std::string& v, DaemonConfig& c, std::string* why) {
    unsigned long x = 0;
    if (!parse_uint(v, lo, hi, &x, why, base)) {
      return false;
    }
    c.*field = static_cast<T>(x);
    return true;
  };
}

template <typename T>
Setter session_uint(T session::SessionConfig::*field, unsigned long lo, unsigned long hi) {
  return [=](const std::string& v, DaemonConfig& c, std::string* why) {
    unsigned long x = 0;
    if (!parse_uint(v, lo, hi, &x, why)) {
      return false;
    }
    c.session.*field = static_cast<T>(x);
    return true;
  };
}

Setter session_double(double session::SessionConfig::*field, double lo, double hi) {
  return [=](const std::string& v, DaemonConfig& c, std::string* why) {
    return parse_double(v, lo, hi, &(c.session.*field), why);
  };
}

Setter session_bool(bool session::SessionConfig::*field) {
  return
      [=](const std::string& v, DaemonConfig& c, std::string* why) { return parse_bool(v, &(c.session.*field), why); };
}

Setter path_key(std::string DaemonConfig::*field, bool allow_off) {
  return [=](const std::string& v, DaemonConfig& c, std::string* why) {
    if (allow_off && v == "off") {
      c.*field = "";
      return true;
    }
    if (v.empty() || v[0] != '/') {
      *why = "expected an absolute path, got '" + v + "'";
      return false;
    }
    c.*field = v;
    return true;
  };
}

const std::map<std::string, Setter>& setters() {
  static const std::map<std::string, Setter> m = {
      {"control_socket", path_key(&DaemonConfig::control_socket, false)},
      {"socket_group",
       [](const std::string& v, DaemonConfig& c, std::string*) {
         c.socket_group = v;
         return true;
       }},
      {"socket_mode", uint_key(&DaemonConfig::socket_mode, 0, 0777, 8)},
      {"state_dir", path_key(&DaemonConfig::state_dir, false)},
      {"sim_dir", path_key(&DaemonConfig::sim_dir, true)},
      {"usb", [](const std::string& v, DaemonConfig& c, std::string* why) { return parse_bool(v, &c.usb, why); }},
      {"usb_vid", uint_key(&DaemonConfig::usb_vid, 1, 0xFFFF, 16)},
      {"usb_pid", uint_key(&DaemonConfig::usb_pid, 1, 0xFFFF, 16)},
      {"hid_backend",
       [](const std::string& v, DaemonConfig& c, std::string* why) {
         if (v == "hidraw" || v == "libusb") {
           c.hid_backend = v == "hidraw" ? link::HidBackend::kHidraw : link::HidBackend::kLibusb;
           return true;
         }
         *why = "expected hidraw or libusb, got '" + v + "'";
         return false;
       }},
      {"can_interfaces",
       [](const std::string& v, DaemonConfig& c, std::string* why) {
         c.can_interfaces.clear();
         std::stringstream ss(v);
         std::string item;
         while (std::getline(ss, item, ',')) {
           item = trim(item);
           if (item.empty() || item.size() >= 16) {
             *why = "expected a comma-separated list of interface names (under 16 characters each)";
             return false;
           }
           c.can_interfaces.push_back(item);
         }
         return true;
       }},
      {"can_fd", [](const std::string& v, DaemonConfig& c, std::string* why) { return parse_bool(v, &c.can_fd, why); }},
      {"can_probe_interval_ms", uint_key(&DaemonConfig::can_probe_interval_ms, 100, 600000)},
      {"scan_interval_ms", uint_key(&DaemonConfig::scan_interval_ms, 10, 60000)},
      {"max_clients", uint_key(&DaemonConfig::max_clients, 1, 1024)},
      {"max_request_bytes", uint_key(&DaemonConfig::max_request_bytes, 256, 1048576)},
      {"log_level",
       [](const std::string& v, DaemonConfig& c, std::string* why) {
         static const std::set<std::string> kLevels = {"trace", "debug", "info", "warn", "error", "off"};
         if (kLevels.count(v) == 0) {
           *why = "expected trace, debug, info, warn, error or off, got '" + v + "'";
           return false;
         }
         c.log_level = v;
         return true;
       }},
      {"window_s", session_double(&session::SessionConfig::window_s, 2.0, 600.0)},
      {"max_window_s", session_double(&session::SessionConfig::max_window_s, 2.0, 1800.0)},
      {"excitation_target", session_double(&session::SessionConfig::excitation_target, 0.0, 1.0)},
      {"calibrate_on_connect", session_bool(&session::SessionConfig::calibrate_on_connect)},
      {"auto_push", session_bool(&session::SessionConfig::auto_push)},
      {"command_timeout_ms", session_uint(&session::SessionConfig::command_timeout_ms, 10, 60000)},
      {"command_retries", session_uint(&session::SessionConfig::command_retries, 0, 20)},
      {"time_sync_interval_ms", session_uint(&session::SessionConfig::time_sync_interval_ms, 100, 600000)},
      {"max_interpolated_gap", session_uint(&session::SessionConfig::max_interpolated_gap, 0, 100)},
      {"history_limit", session_uint(&session::SessionConfig::history_limit, 1, 10000)},
      {"drift_watch",
       [](const std::string& v, DaemonConfig& c, std::string* why) {
         if (!session::parse_drift_policy(v, &c.session.drift_watch)) {
           *why = "expected notify, recalibrate or off, got '" + v + "'";
           return false;
         }
         return true;
       }},
  };
  return m;
}

}  // namespace

std::string default_control_socket() {
  return default_runtime_dir() + "/legcald.sock";
}

DaemonConfig default_config() {
  DaemonConfig c;
  c.control_socket = default_control_socket();
  c.sim_dir = default_runtime_dir() + "/sim";
  const std::string systemd_state = env("STATE_DIRECTORY");
  const std::string xdg_state = env("XDG_STATE_HOME");
  if (!systemd_state.empty()) {
    c.state_dir = systemd_state.substr(0, systemd_state.find(':'));
  } else if (!xdg_state.empty()) {
    c.state_dir = xdg_state + "/legcal";
  } else if (::geteuid() == 0 || env("HOME").empty()) {
    c.state_dir = "/var/lib/legcal";
  } else {
    c.state_dir = env("HOME") + "/.local/state/legcal";
  }
  return c;
}

std::string ConfigError::text(const std::string& file) const {
  std::string s = file;
  if (line > 0) {
    s += ":" + std::to_string(line);
  }
  s += ": ";
  if (!key.empty()) {
    s += "key '" + key + "': ";
  }
  return s + message;
}

Expected<DaemonConfig, ConfigError> parse_config(const std::string& text, DaemonConfig c) {
  std::istringstream in(text);
  std::string raw;
  std::size_t line = 0;
  std::set<std::string> seen;
  while (std::getline(in, raw)) {
    ++line;
    const std::string s = trim(raw);
    if (s.empty() || s[0] == '#') {
      continue;
    }
    const auto eq = s.find('=');
    if (eq == std::string::npos) {
      return make_unexpected(ConfigError{line, "", "expected 'key = value', got '" + s + "'"});
    }
    const std::string key = trim(s.substr(0, eq));
    const std::string value = trim(s.substr(eq + 1));
    const auto it = setters().find(key);
    if (it == setters().end()) {
      return make_unexpected(ConfigError{line, key, "unknown key (host/daemon/README.md lists the keys)"});
    }
    if (!seen.insert(key).second) {
      return make_unexpected(ConfigError{line, key, "given twice"});
    }
    std::string why;
    if (!it->second(value, c, &why)) {
      return make_unexpected(ConfigError{line, key, why});
    }
  }
  if (c.session.max_window_s < c.session.window_s) {
    return make_unexpected(ConfigError{0, "max_window_s", "must be at least window_s"});
  }
  return c;
}

Expected<DaemonConfig, ConfigError> load_config_file(const std::string& path, DaemonConfig base) {
  std::ifstream in(path);
  if (!in) {
    return make_unexpected(ConfigError{0, "", "cannot read the file"});
  }
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), std::move(base));
}

std::string config_to_text(const DaemonConfig& c) {
  std::ostringstream o;
  char hex[16];
  o << "control_socket = " << c.control_socket << "\n";
  o << "socket_group = " << c.socket_group << "\n";
  std::snprintf(hex, sizeof(hex), "%04o", c.socket_mode);
  o << "socket_mode = " << hex << "\n";
  o << "state_dir = " << c.state_dir << "\n";
  o << "sim_dir = " << (c.sim_dir.empty() ? "off" : c.sim_dir) << "\n";
  o << "usb = " << (c.usb ? "true" : "false") << "\n";
  std::snprintf(hex, sizeof(hex), "%04x", c.usb_vid);
  o << "usb_vid = " << hex << "\n";
  std::snprintf(hex, sizeof(hex), "%04x", c.usb_pid);
  o << "usb_pid = " << hex << "\n";
  o << "hid_backend = " << link::to_string(c.hid_backend) << "\n";
  o << "can_interfaces = ";
  for (std::size_t i = 0; i < c.can_interfaces.size(); ++i) {
    o << (i > 0 ? "," : "") << c.can_interfaces[i];
  }
  o << "\n";
  o << "can_fd = " << (c.can_fd ? "true" : "false") << "\n";
  o << "can_probe_interval_ms = " << c.can_probe_interval_ms << "\n";
  o << "scan_interval_ms = " << c.scan_interval_ms << "\n";
  o << "max_clients = " << c.max_clients << "\n";
  o << "max_request_bytes = " << c.max_request_bytes << "\n";
  o << "log_level = " << c.log_level << "\n";
  const session::SessionConfig& s = c.session;
  o << "window_s = " << s.window_s << "\n";
  o << "max_window_s = " << s.max_window_s << "\n";
  o << "excitation_target = " << s.excitation_target << "\n";
  o << "calibrate_on_connect = " << (s.calibrate_on_connect ? "true" : "false") << "\n";
  o << "auto_push = " << (s.auto_push ? "true" : "false") << "\n";
  o << "command_timeout_ms = " << s.command_timeout_ms << "\n";
  o << "command_retries = " << s.command_retries << "\n";
  o << "time_sync_interval_ms = " << s.time_sync_interval_ms << "\n";
  o << "max_interpolated_gap = " << s.max_interpolated_gap << "\n";
  o << "history_limit = " << s.history_limit << "\n";
  o << "drift_watch = " << session::to_string(s.drift_watch) << "\n";
  return o.str();
}

}  // namespace legcal::daemon
