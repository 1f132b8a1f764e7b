// Input: a sequence of HID reports, each 1 length byte (0..64) followed by that many bytes, as hidapi might
// deliver them (short, long, wrong id); every packet found is decoded as its message.
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "legcal/proto/hid.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace legcal::proto;
  HidReportDecoder dec(kHidReportIdIn);
  std::size_t pos = 0;
  std::size_t sink = 0;
  while (pos < size) {
    std::size_t n = data[pos++] % (kHidReportSize + 1);
    if (n > size - pos) {
      n = size - pos;
    }
    (void)dec.feed_report(legcal::Span<const std::uint8_t>(data + pos, n),
                          [&](const PacketView& p) { sink += legcal::fuzz::decode_any(p); });
    pos += n;
  }
  const StreamStats& st = dec.stream_stats();
  if (st.packets > st.seq.received) {
    __builtin_trap();
  }
  return sink == 0xFFFFFFFF ? 1 : 0;
}
