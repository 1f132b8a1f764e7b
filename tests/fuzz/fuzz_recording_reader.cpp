// Input: a whole recording file. The host reader (header, record scan with resync and truncated tail) and the
// CSV export of whatever it finds.
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "legcal/io/rec_file.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto rec = legcal::io::parse_rec(legcal::Span<const std::uint8_t>(data, size));
  if (!rec) {
    return 0;
  }
  std::size_t accounted = rec->header.size + rec->scan.bytes_skipped + rec->scan.truncated_tail_bytes;
  for (const auto& f : rec->frames) {
    accounted += legcal::proto::kRecordOverhead + f.frame.size();
    const auto p = legcal::proto::parse_frame(legcal::Span<const std::uint8_t>(f.frame.data(), f.frame.size()));
    if (p) {
      (void)legcal::fuzz::decode_any(*p);
    }
  }
  if (accounted != size) {
    __builtin_trap();  // every byte is a header, a record, skipped, or the tail
  }
  legcal::io::ExportStats st;
  (void)legcal::io::rec_to_csv(*rec, &st);
  return 0;
}
