#include "legcal/link/hidraw_sysfs.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>

#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>

namespace legcal::link {
namespace {

/// Hex digits of exactly `digits` characters at the front of *s, consumed; nullopt if not.
std::optional<std::uint32_t> take_hex(std::string_view* s, std::size_t digits) {
  if (s->size() < digits) {
    return std::nullopt;
  }
  std::uint32_t v = 0;
  const char* first = s->data();
  const char* last = first + digits;
  const auto r = std::from_chars(first, last, v, 16);
  if (r.ec != std::errc() || r.ptr != last) {
    return std::nullopt;
  }
  s->remove_prefix(digits);
  return v;
}

bool take_char(std::string_view* s, char c) {
  if (s->empty() || s->front() != c) {
    return false;
  }
  s->remove_prefix(1);
  return true;
}

/// The kernel writes HID_ID as "%04X:%08X:%08X" (drivers/hid/hid-core.c, hid_uevent).
bool parse_hid_id(std::string_view v, HidUevent* out) {
  const auto bus = take_hex(&v, 4);
  if (!bus || !take_char(&v, ':')) {
    return false;
  }
  const auto vid = take_hex(&v, 8);
  if (!vid || !take_char(&v, ':')) {
    return false;
  }
  const auto pid = take_hex(&v, 8);
  if (!pid || !v.empty() || *vid > 0xFFFFU || *pid > 0xFFFFU) {
    return false;
  }
  out->bus = static_cast<std::uint16_t>(*bus);
  out->vid = static_cast<std::uint16_t>(*vid);
  out->pid = static_cast<std::uint16_t>(*pid);
  return true;
}

/// Up to max_bytes of a file; nullopt when it cannot be opened or read (a node removed while we scan).
std::optional<std::string> read_file(const std::string& path, std::size_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return std::nullopt;
  }
  std::string out(max_bytes, '\0');
  std::size_t got = 0;
  bool ok = true;
  while (got < max_bytes) {
    const ssize_t n = ::read(fd, &out[got], max_bytes - got);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n < 0) {
      ok = false;
      break;
    }
    if (n == 0) {
      break;
    }
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (!ok) {
    return std::nullopt;
  }
  out.resize(got);
  return out;
}

bool is_hidraw_name(const char* name) {
  if (std::strncmp(name, "hidraw", 6) != 0 || name[6] == '\0') {
    return false;
  }
  for (const char* p = name + 6; *p != '\0'; ++p) {
    if (*p < '0' || *p > '9') {
      return false;
    }
  }
  return true;
}

// A uevent is a few hundred bytes; HID_MAX_DESCRIPTOR_SIZE is 4096.
constexpr std::size_t kMaxUeventBytes = 4096;
constexpr std::size_t kMaxDescriptorBytes = 4096;

}  // namespace

std::optional<HidUevent> parse_hid_uevent(std::string_view text) {
  HidUevent u;
  bool have_id = false;
  while (!text.empty()) {
    const std::size_t eol = text.find('\n');
    const std::string_view line = text.substr(0, eol);
    text.remove_prefix(eol == std::string_view::npos ? text.size() : eol + 1);
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos) {
      continue;
    }
    const std::string_view key = line.substr(0, eq);
    const std::string_view value = line.substr(eq + 1);
    if (key == "HID_ID") {
      have_id = parse_hid_id(value, &u);
      if (!have_id) {
        return std::nullopt;
      }
    } else if (key == "HID_UNIQ") {
      u.uniq.assign(value.data(), value.size());
    }
  }
  if (!have_id) {
    return std::nullopt;
  }
  return u;
}

std::optional<std::uint16_t> first_usage_page(Span<const std::uint8_t> d) {
  std::size_t i = 0;
  while (i < d.size()) {
    const std::uint8_t prefix = d[i];
    if (prefix == 0xFE) {  // long item: bDataSize, bLongItemTag, data
      if (i + 2 >= d.size()) {
        return std::nullopt;
      }
      i += 3U + d[i + 1];
      continue;
    }
    const std::size_t size = (prefix & 3U) == 3U ? 4U : (prefix & 3U);
    if (i + 1 + size > d.size()) {
      return std::nullopt;
    }
    // Usage Page is global item tag 0: type bits (3:2) = 01, tag bits (7:4) = 0000.
    if ((prefix & 0xFCU) == 0x04U && size > 0) {
      std::uint32_t v = 0;
      for (std::size_t k = 0; k < size; ++k) {
        v |= static_cast<std::uint32_t>(d[i + 1 + k]) << (8 * k);
      }
      return static_cast<std::uint16_t>(v & 0xFFFFU);
    }
    i += 1 + size;
  }
  return std::nullopt;
}

std::vector<HidDeviceEntry> scan_hidraw_sysfs(const std::string& class_dir, const std::string& dev_dir,
                                              std::uint16_t vid, std::uint16_t pid) {
  std::vector<std::string> names;
  if (DIR* dir = ::opendir(class_dir.c_str())) {
    while (const dirent* e = ::readdir(dir)) {
      if (is_hidraw_name(e->d_name)) {
        names.emplace_back(e->d_name);
      }
    }
    ::closedir(dir);
  }
  // readdir's order is the file system's; sorted by number, a scan lists the same devices in the same order.
  std::sort(names.begin(), names.end(), [](const std::string& a, const std::string& b) {
    return a.size() != b.size() ? a.size() < b.size() : a < b;
  });
  std::vector<HidDeviceEntry> out;
  for (const std::string& name : names) {
    std::string base = class_dir;
    base.append("/").append(name).append("/device/");
    const auto uevent_text = read_file(base + "uevent", kMaxUeventBytes);
    if (!uevent_text) {
      continue;
    }
    const auto uevent = parse_hid_uevent(*uevent_text);
    if (!uevent || (vid != 0 && uevent->vid != vid) || (pid != 0 && uevent->pid != pid)) {
      continue;
    }
    HidDeviceEntry e;
    e.path.append(dev_dir).append("/").append(name);
    e.vid = uevent->vid;
    e.pid = uevent->pid;
    e.serial = uevent->uniq;
    if (const auto desc = read_file(base + "report_descriptor", kMaxDescriptorBytes)) {
      const auto* bytes = reinterpret_cast<const std::uint8_t*>(desc->data());
      e.usage_page = first_usage_page(Span<const std::uint8_t>(bytes, desc->size())).value_or(0);
    }
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace legcal::link
