// Input: one length byte n, then n bytes of a hidraw node's uevent text, then the rest as its report descriptor:
// the two parsers legcald's hidraw bus scan applies to what sysfs holds (host/link/src/hidraw_sysfs.cpp).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "legcal/link/hidraw_sysfs.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace legcal::link;
  if (size == 0) {
    return 0;
  }
  const std::size_t n = data[0] < size - 1 ? data[0] : size - 1;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), n);
  if (const auto u = parse_hid_uevent(text)) {
    // What parses must print in the kernel's format and parse again to the same fields.
    char line[64];
    std::snprintf(line, sizeof line, "HID_ID=%04X:%08X:%08X\n", static_cast<unsigned>(u->bus),
                  static_cast<unsigned>(u->vid), static_cast<unsigned>(u->pid));
    const auto again = parse_hid_uevent(std::string(line) + "HID_UNIQ=" + u->uniq + "\n");
    if (!again || again->bus != u->bus || again->vid != u->vid || again->pid != u->pid || again->uniq != u->uniq ||
        u->uniq.size() > text.size()) {
      __builtin_trap();
    }
  }
  const legcal::Span<const std::uint8_t> desc(data + 1 + n, size - 1 - n);
  const auto page = first_usage_page(desc);
  // A whole Usage item in front changes nothing: the parser steps over complete items.
  std::vector<std::uint8_t> prefixed = {0x09, 0x01};
  prefixed.insert(prefixed.end(), desc.begin(), desc.end());
  if (first_usage_page(legcal::Span<const std::uint8_t>(prefixed.data(), prefixed.size())) != page) {
    __builtin_trap();
  }
  return 0;
}
