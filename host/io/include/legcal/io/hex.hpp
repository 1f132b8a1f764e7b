// The host's std::string forms of legcal/util/hex.hpp (records and frames in the control API and the state files,
// serials in file and socket names).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace legcal::io {

[[nodiscard]] std::string to_hex(const std::vector<std::uint8_t>& bytes);
/// False (out cleared) if the text is not an even number of hex digits.
[[nodiscard]] bool from_hex(std::string_view text, std::vector<std::uint8_t>* out);
/// A device serial as 16 hex digits, leading zeros kept.
[[nodiscard]] std::string serial_text(std::uint64_t serial);

}  // namespace legcal::io
