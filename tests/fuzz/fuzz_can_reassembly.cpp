// Input: a sequence of CAN frames, each id (u16 LE), flags (bit 0: FD), len, then up to len data bytes; frames of
// any identifier, length and order go into one reassembler with 3 slots (so eviction is exercised too).
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "legcal/proto/can.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace legcal::proto;
  CanReassembler<3> re;
  std::size_t pos = 0;
  std::size_t sink = 0;
  while (size - pos >= 4) {
    CanFrame f;
    f.id = static_cast<std::uint16_t>((data[pos] | (data[pos + 1] << 8)) & 0x7FF);
    f.format = (data[pos + 2] & 1) != 0 ? CanFormat::kFd : CanFormat::kClassic;
    const std::size_t want = data[pos + 3] % (kCanFdMax + 1);
    pos += 4;
    const std::size_t n = want < size - pos ? want : size - pos;
    for (std::size_t i = 0; i < n; ++i) {
      f.data[i] = data[pos + i];
    }
    f.len = static_cast<std::uint8_t>(want);  // may claim more than was given: the rest of data[] is 0
    pos += n;
    re.push(f, [&](const CanPacket& p) {
      if (p.from.node_id < kMinNodeId || p.from.node_id > kMaxNodeId || p.packet.size > kMaxPacketSize) {
        __builtin_trap();
      }
      sink += legcal::fuzz::decode_any(p.packet);
    });
  }
  return sink == 0xFFFFFFFF ? 1 : 0;
}
