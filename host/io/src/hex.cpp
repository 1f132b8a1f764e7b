#include "legcal/io/hex.hpp"

#include "legcal/util/hex.hpp"

namespace legcal::io {

std::string to_hex(const std::vector<std::uint8_t>& bytes) {
  std::string s(2 * bytes.size(), '0');
  (void)hex_encode(Span<const std::uint8_t>(bytes.data(), bytes.size()), Span<char>(s.data(), s.size()));
  return s;
}

bool from_hex(std::string_view text, std::vector<std::uint8_t>* out) {
  out->assign(text.size() / 2, 0);
  const long n = hex_decode(Span<const char>(text.data(), text.size()), Span<std::uint8_t>(*out));
  if (n < 0) {
    out->clear();
    return false;
  }
  return true;
}

std::string serial_text(std::uint64_t serial) {
  char buf[kSerialHexDigits + 1];
  (void)serial_hex(serial, Span<char>(buf));
  return buf;
}

}  // namespace legcal::io
