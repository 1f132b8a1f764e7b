#include "legcal/link/hidapi.hpp"

#include <atomic>
#include <cstring>
#include <mutex>

#include <dlfcn.h>
#include <hidapi/hidapi.h>

#include "legcal/link/hidraw_sysfs.hpp"
#include "legcal/proto/hid.hpp"

namespace legcal::link {
namespace {

struct Loaded {
  HidApi api{};
  bool ok = false;
  std::string error;
};

template <typename F>
bool bind(void* handle, const char* name, F* out, std::string* error) {
  void* sym = ::dlsym(handle, name);
  if (sym == nullptr) {
    *error = std::string("symbol ") + name + " missing";
    return false;
  }
  static_assert(sizeof(F) == sizeof(void*), "function pointer size");
  std::memcpy(out, &sym, sizeof(sym));  // POSIX guarantees the object <-> function pointer round trip
  return true;
}

Loaded load(HidBackend backend) {
  Loaded l;
  const char* lib = backend == HidBackend::kHidraw ? "libhidapi-hidraw.so.0" : "libhidapi-libusb.so.0";
  void* h = ::dlopen(lib, RTLD_NOW | RTLD_LOCAL);
  if (h == nullptr) {
    const char* e = ::dlerror();
    l.error = std::string("cannot load ") + lib + ": " + (e != nullptr ? e : "?");
    return l;
  }
  HidApi& a = l.api;
  const bool ok = bind(h, "hid_init", &a.init, &l.error) && bind(h, "hid_exit", &a.exit, &l.error) &&
                  bind(h, "hid_enumerate", &a.enumerate, &l.error) &&
                  bind(h, "hid_free_enumeration", &a.free_enumeration, &l.error) &&
                  bind(h, "hid_open_path", &a.open_path, &l.error) && bind(h, "hid_write", &a.write, &l.error) &&
                  bind(h, "hid_read_timeout", &a.read_timeout, &l.error) && bind(h, "hid_close", &a.close, &l.error) &&
                  bind(h, "hid_error", &a.error, &l.error);
  if (!ok || a.init() != 0) {
    if (ok) {
      l.error = std::string(lib) + ": hid_init failed";
    }
    return l;  // the handle stays open: unloading a half-initialised hidapi is not worth the risk
  }
  l.ok = true;
  return l;
}

std::string narrow(const wchar_t* w) {
  std::string s;
  for (; w != nullptr && *w != 0; ++w) {
    s.push_back(*w < 128 ? static_cast<char>(*w) : '?');
  }
  return s;
}

/// hidapi devices open in this process, per backend, and the lock that keeps an open from racing a re-init (see
/// enumerate_hid).
std::atomic<int> g_open_devices[2] = {0, 0};
std::mutex g_reinit;
int backend_index(HidBackend b) {
  return b == HidBackend::kHidraw ? 0 : 1;
}

class HidapiTransport final : public ReportTransport {
 public:
  HidapiTransport(const HidApi* api, HidBackend backend, std::string path)
      : api_(api), backend_(backend), path_(std::move(path)) {}
  ~HidapiTransport() override { close(); }
  Expected<void, LinkFailure> open() override {
    // hidapi's global error string (hid_error(NULL)) is freed and replaced by every hid_init, hid_enumerate and
    // failed hid_open_path in the process: read it under the same lock, or another thread's bus scan may free it
    // mid-read (a reopen failing right after an unplug while the manager scans the bus).
    std::string why;
    {
      const std::lock_guard<std::mutex> lock(g_reinit);
      dev_ = api_->open_path(path_.c_str());
      if (dev_ != nullptr) {
        ++g_open_devices[backend_index(backend_)];
      } else {
        why = narrow(api_->error(nullptr));
      }
    }
    if (dev_ == nullptr) {
      return fail(LinkError::kOpenFailed, "hid_open_path '" + path_ + "' failed: " + why +
                                              " (permission? see host/daemon/dist/70-legcal.rules)");
    }
    return {};
  }
  void close() noexcept override {
    if (dev_ != nullptr) {
      api_->close(dev_);
      dev_ = nullptr;
      --g_open_devices[backend_index(backend_)];
    }
  }
  bool is_open() const noexcept override { return dev_ != nullptr; }
  Expected<void, LinkFailure> write(Span<const std::uint8_t> report) override {
    const int n = api_->write(dev_, report.data(), report.size());
    if (n < 0) {
      // hidapi reports an unplugged device only as a failed call; the next read confirms it.
      return fail(LinkError::kDisconnected, "hid_write: " + narrow(api_->error(dev_)));
    }
    return {};
  }
  Expected<std::size_t, LinkFailure> read(Span<std::uint8_t> buf, int timeout_ms) override {
    const int n = api_->read_timeout(dev_, buf.data(), buf.size(), timeout_ms);
    if (n < 0) {
      return fail(LinkError::kDisconnected, "hid_read: " + narrow(api_->error(dev_)));
    }
    return static_cast<std::size_t>(n);
  }
  std::string describe() const override { return std::string(to_string(backend_)) + ":" + path_; }

 private:
  const HidApi* api_;
  HidBackend backend_;
  std::string path_;
  hid_device* dev_ = nullptr;
};

}  // namespace

Expected<const HidApi*, LinkFailure> load_hidapi(HidBackend backend) {
  static std::mutex mu;
  static Loaded hidraw;
  static Loaded libusb;
  static bool tried[2] = {false, false};
  const std::lock_guard<std::mutex> lock(mu);
  const int i = backend == HidBackend::kHidraw ? 0 : 1;
  Loaded& l = i == 0 ? hidraw : libusb;
  if (!tried[i]) {
    l = load(backend);
    tried[i] = true;
  }
  if (!l.ok) {
    return fail(LinkError::kUnavailable, l.error);
  }
  return static_cast<const HidApi*>(&l.api);
}

Expected<std::vector<HidDeviceEntry>, LinkFailure> enumerate_hid(HidBackend backend, std::uint16_t vid,
                                                                 std::uint16_t pid) {
  const auto api = load_hidapi(backend);
  if (!api) {
    return make_unexpected(api.error());
  }
  // usage_page is 0 where the report descriptor could not be read; such an interface is kept.
  const auto ours = [](std::uint16_t usage_page) { return usage_page == 0 || usage_page == proto::kHidUsagePage; };
  std::vector<HidDeviceEntry> out;
  if (backend == HidBackend::kHidraw) {
    // Not hid_enumerate: hidapi 0.13.1's crashes on a device removed mid-scan (hidraw_sysfs.hpp says how).
    for (HidDeviceEntry& e : scan_hidraw_sysfs("/sys/class/hidraw", "/dev", vid, pid)) {
      if (ours(e.usage_page)) {
        out.push_back(std::move(e));
      }
    }
    return out;
  }
  const std::lock_guard<std::mutex> lock(g_reinit);
  if (backend == HidBackend::kLibusb && g_open_devices[1].load() == 0) {
    // libusb keeps its device list from udev's hotplug events: on a host without udevd (a container, the HIL
    // guest) a device plugged in after hid_init() is never listed. While nothing is open, a fresh context reads
    // the bus again. (With a device open, a second one shows up only where udevd runs.)
    (void)(*api)->exit();
    (void)(*api)->init();
  }
  hid_device_info* list = (*api)->enumerate(vid, pid);
  for (const hid_device_info* d = list; d != nullptr; d = d->next) {
    if (!ours(d->usage_page)) {
      continue;
    }
    HidDeviceEntry e;
    e.path = d->path != nullptr ? d->path : "";
    e.vid = d->vendor_id;
    e.pid = d->product_id;
    e.serial = narrow(d->serial_number);
    e.usage_page = d->usage_page;
    out.push_back(e);
  }
  (*api)->free_enumeration(list);
  return out;
}

std::unique_ptr<Link> make_hidapi_link(HidBackend backend, const std::string& path) {
  class Unavailable final : public ReportTransport {
   public:
    explicit Unavailable(LinkFailure f) : f_(std::move(f)) {}
    Expected<void, LinkFailure> open() override { return make_unexpected(f_); }
    void close() noexcept override {}
    bool is_open() const noexcept override { return false; }
    Expected<void, LinkFailure> write(Span<const std::uint8_t>) override { return make_unexpected(f_); }
    Expected<std::size_t, LinkFailure> read(Span<std::uint8_t>, int) override { return make_unexpected(f_); }
    std::string describe() const override { return "hidapi (unavailable)"; }

   private:
    LinkFailure f_;
  };
  const auto api = load_hidapi(backend);
  if (!api) {
    return std::make_unique<HidLink>(std::make_unique<Unavailable>(api.error()));
  }
  return std::make_unique<HidLink>(std::make_unique<HidapiTransport>(*api, backend, path));
}

}  // namespace legcal::link
