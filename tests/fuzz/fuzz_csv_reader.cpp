// Input: a CSV recording (host/io read_csv); what parses is written and read again, and must give the same rows.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "legcal/io/csv.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  const auto rec = legcal::io::read_csv(in);
  if (!rec) {
    return 0;
  }
  std::ostringstream out;
  legcal::io::write_csv(*rec, out);
  std::istringstream again(out.str());
  const auto back = legcal::io::read_csv(again);
  if (!back || back->size() != rec->size() || back->t_s != rec->t_s) {
    __builtin_trap();
  }
  return 0;
}
