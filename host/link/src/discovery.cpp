#include "legcal/link/discovery.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <thread>

#include <dirent.h>
#include <fcntl.h>
#include <libusb-1.0/libusb.h>
#include <sys/inotify.h>
#include <sys/stat.h>
#include <unistd.h>

#include "legcal/link/hidapi.hpp"
#include "legcal/link/socketcan.hpp"

namespace legcal::link {

const char* to_string(TransportKind k) noexcept {
  switch (k) {
    case TransportKind::kSimHid: return "sim-hid";
    case TransportKind::kSimCan: return "sim-can";
    case TransportKind::kHidapi: return "usb-hid";
    case TransportKind::kSocketCan: return "socketcan";
  }
  return "unknown";
}

std::unique_ptr<Link> make_link(const DeviceSpec& spec, const LinkSettings& settings) {
  switch (spec.kind) {
    case TransportKind::kSimHid: return make_sim_hid_link(spec.path);
    case TransportKind::kSimCan: return make_sim_can_link(spec.path, settings.can_format);
    case TransportKind::kHidapi: return make_hidapi_link(settings.hid_backend, spec.path);
    case TransportKind::kSocketCan:
      return make_socketcan_link(spec.path, spec.can_node, settings.can_format == proto::CanFormat::kFd);
  }
  return nullptr;
}

namespace {

bool ends_with(const std::string& s, const char* suffix) {
  const std::size_t n = std::strlen(suffix);
  return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

// ---------------------------------------------------------------------------------------------------------------

class SimDirSource final : public DeviceSource {
 public:
  explicit SimDirSource(std::string dir) : dir_(std::move(dir)), inotify_(::inotify_init1(IN_NONBLOCK | IN_CLOEXEC)) {}

  void scan(std::vector<DeviceSpec>* present) override {
    watch();
    DIR* d = ::opendir(dir_.c_str());
    if (d == nullptr) {
      return;
    }
    while (const dirent* e = ::readdir(d)) {
      const std::string name = e->d_name;
      const bool hid = ends_with(name, ".hid.sock");
      const bool can = ends_with(name, ".can.sock");
      if (!hid && !can) {
        continue;
      }
      const std::string path = dir_ + "/" + name;
      struct stat st {};
      if (::stat(path.c_str(), &st) != 0 || !S_ISSOCK(st.st_mode)) {
        continue;
      }
      DeviceSpec s;
      s.key = "sim:" + path;
      s.kind = hid ? TransportKind::kSimHid : TransportKind::kSimCan;
      s.path = path;
      present->push_back(s);
    }
    ::closedir(d);
  }
  int wake_fd() const noexcept override { return inotify_.get(); }
  void drain() override {
    alignas(inotify_event) char buf[4096];
    while (::read(inotify_.get(), buf, sizeof(buf)) > 0) {
    }
  }
  std::string describe() const override { return "sim directory " + dir_; }

 private:
  // The directory may not exist when the daemon starts (the sim board creates it): retried on every scan.
  void watch() {
    if (watching_ || !inotify_.valid()) {
      return;
    }
    const int wd = ::inotify_add_watch(inotify_.get(), dir_.c_str(),
                                       IN_CREATE | IN_DELETE | IN_MOVED_FROM | IN_MOVED_TO | IN_DELETE_SELF);
    watching_ = wd >= 0;
  }
  std::string dir_;
  Fd inotify_;
  bool watching_ = false;
};

// ---------------------------------------------------------------------------------------------------------------

class UsbSource final : public DeviceSource {
 public:
  UsbSource(HidBackend backend, std::uint16_t vid, std::uint16_t pid) : backend_(backend), vid_(vid), pid_(pid) {
    // libusb's hotplug callback runs inside libusb_handle_events on its own thread; it only pokes a pipe that
    // the daemon's scan loop waits on, so enumeration stays on the scanning thread.
    int p[2] = {-1, -1};
    if (::pipe2(p, O_NONBLOCK | O_CLOEXEC) == 0) {
      wake_r_ = Fd(p[0]);
      wake_w_ = Fd(p[1]);
    }
    if (libusb_init(&ctx_) != 0) {
      ctx_ = nullptr;
      return;
    }
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) == 0) {
      return;
    }
    const int rc = libusb_hotplug_register_callback(
        ctx_, static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
        LIBUSB_HOTPLUG_NO_FLAGS, vid_, pid_, LIBUSB_HOTPLUG_MATCH_ANY, &UsbSource::on_hotplug, this, &handle_);
    if (rc != LIBUSB_SUCCESS) {
      return;
    }
    hotplug_ = true;
    thread_ = std::thread([this] {
      while (!stop_.load()) {
        timeval tv{0, 200000};
        libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
      }
    });
  }
  ~UsbSource() override {
    stop_.store(true);
    if (hotplug_) {
      libusb_hotplug_deregister_callback(ctx_, handle_);  // wakes handle_events
    }
    if (thread_.joinable()) {
      thread_.join();
    }
    if (ctx_ != nullptr) {
      libusb_exit(ctx_);
    }
  }
  UsbSource(const UsbSource&) = delete;
  UsbSource& operator=(const UsbSource&) = delete;

  void scan(std::vector<DeviceSpec>* present) override {
    const auto list = enumerate_hid(backend_, vid_, pid_);
    if (!list) {
      last_error_ = list.error().message;
      return;
    }
    for (const HidDeviceEntry& e : *list) {
      DeviceSpec s;
      s.key = "usb:" + e.path;
      s.kind = TransportKind::kHidapi;
      s.path = e.path;
      present->push_back(s);
    }
  }
  int wake_fd() const noexcept override { return wake_r_.get(); }
  void drain() override {
    char buf[64];
    while (::read(wake_r_.get(), buf, sizeof(buf)) > 0) {
    }
  }
  std::string describe() const override {
    char vp[32];
    std::snprintf(vp, sizeof(vp), "%04x:%04x", vid_, pid_);
    return std::string("USB ") + vp + " via hidapi-" + to_string(backend_) +
           (hotplug_ ? " (libusb hotplug)" : " (polled: no hotplug)") +
           (last_error_.empty() ? "" : " [" + last_error_ + "]");
  }

 private:
  static int LIBUSB_CALL on_hotplug(libusb_context*, libusb_device*, libusb_hotplug_event, void* user) {
    auto* self = static_cast<UsbSource*>(user);
    const char b = 1;
    (void)!::write(self->wake_w_.get(), &b, 1);
    return 0;  // stay registered
  }
  HidBackend backend_;
  std::uint16_t vid_;
  std::uint16_t pid_;
  libusb_context* ctx_ = nullptr;
  libusb_hotplug_callback_handle handle_{};
  bool hotplug_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  Fd wake_r_;
  Fd wake_w_;
  std::string last_error_;
};

// ---------------------------------------------------------------------------------------------------------------

class CanSource final : public DeviceSource {
 public:
  CanSource(std::vector<std::string> interfaces, std::chrono::milliseconds probe_interval)
      : probe_interval_(probe_interval) {
    for (std::string& i : interfaces) {
      Bus b;
      b.ifname = std::move(i);
      buses_.push_back(std::move(b));
    }
  }
  void scan(std::vector<DeviceSpec>* present) override {
    const auto now = std::chrono::steady_clock::now();
    for (Bus& b : buses_) {
      if (!b.sock.valid()) {
        auto s = open_can_socket(b.ifname, true, 0);
        if (!s) {
          b.error = s.error().message;
          continue;
        }
        b.sock = std::move(*s);
        b.error.clear();
      }
      listen(b, now);
      if (now - b.last_probe >= probe_interval_) {
        probe(b);
        b.last_probe = now;
      }
      for (const auto& [node, seen] : b.last_heard) {
        if (now - seen <= 3 * probe_interval_) {
          DeviceSpec s;
          s.key = "can:" + b.ifname + ":" + std::to_string(node);
          s.kind = TransportKind::kSocketCan;
          s.path = b.ifname;
          s.can_node = node;
          present->push_back(s);
        }
      }
    }
  }
  std::string describe() const override {
    std::string d = "CAN";
    for (const Bus& b : buses_) {
      d += " " + b.ifname + (b.error.empty() ? "" : " [" + b.error + "]");
    }
    return d;
  }

 private:
  struct Bus {
    std::string ifname;
    Fd sock;
    std::string error;
    std::chrono::steady_clock::time_point last_probe{};
    std::map<std::uint8_t, std::chrono::steady_clock::time_point> last_heard;
  };
  static void listen(Bus& b, std::chrono::steady_clock::time_point now) {
    proto::CanFrame f;
    for (int i = 0; i < 4096; ++i) {
      const auto got = can_socket_read(b.sock, &f, 0);
      if (!got) {
        b.sock.reset();  // interface gone: reopened on a later scan
        b.error = got.error().message;
        return;
      }
      if (!*got) {
        return;
      }
      const auto parts = proto::parse_can_id(f.id);
      if (parts && parts->direction == proto::Direction::kToHost) {
        b.last_heard[parts->node_id] = now;
      }
    }
  }
  static void probe(Bus& b) {
    std::array<std::uint8_t, proto::kMaxPacketSize> pkt{};
    const auto n = proto::encode_packet(proto::GetDeviceInfo{}, 0, Span<std::uint8_t>(pkt));
    if (!n) {
      return;
    }
    for (std::uint8_t node = proto::kMinNodeId; node <= proto::kMaxNodeId; ++node) {
      auto seg = proto::CanSegmenter::make(
          Span<const std::uint8_t>(pkt.data(), *n),
          proto::make_can_id(proto::CanPriority::kCommand, node, proto::Direction::kToHub), proto::CanFormat::kClassic);
      proto::CanFrame f;
      while (seg && seg->next(&f)) {
        if (!can_socket_write(b.sock, f)) {
          return;
        }
      }
    }
  }
  std::chrono::milliseconds probe_interval_;
  std::vector<Bus> buses_;
};

}  // namespace

std::unique_ptr<DeviceSource> make_sim_dir_source(const std::string& dir) {
  return std::make_unique<SimDirSource>(dir);
}
std::unique_ptr<DeviceSource> make_usb_source(HidBackend backend, std::uint16_t vid, std::uint16_t pid) {
  return std::make_unique<UsbSource>(backend, vid, pid);
}
std::unique_ptr<DeviceSource> make_can_source(const std::vector<std::string>& interfaces,
                                              std::chrono::milliseconds probe_interval) {
  return std::make_unique<CanSource>(interfaces, probe_interval);
}

}  // namespace legcal::link
