// One error enum for the protocol layer (errors as values, like libcyphal's transport errors).
#pragma once

#include <cstdint>

namespace legcal::proto {

enum class Error : std::uint8_t {
  kBufferTooSmall,      ///< the caller's output buffer cannot hold the encoding
  kTruncated,           ///< the input ends before the structure it declares
  kBadCrc,              ///< checksum mismatch
  kBadLength,           ///< a length field is impossible (too long, or too short for the message's version)
  kBadMagic,            ///< sync bytes, magic or report id not the expected ones
  kUnknownMessage,      ///< message id not defined by this protocol version
  kUnsupportedVersion,  ///< message or record version older than the oldest this code reads (0 is never valid)
  kBadValue,            ///< a field holds a value outside its documented set (enum, non-finite float, id range)
};

[[nodiscard]] constexpr const char* to_string(Error e) noexcept {
  switch (e) {
    case Error::kBufferTooSmall: return "buffer_too_small";
    case Error::kTruncated: return "truncated";
    case Error::kBadCrc: return "bad_crc";
    case Error::kBadLength: return "bad_length";
    case Error::kBadMagic: return "bad_magic";
    case Error::kUnknownMessage: return "unknown_message";
    case Error::kUnsupportedVersion: return "unsupported_version";
    case Error::kBadValue: return "bad_value";
  }
  return "unknown";
}

}  // namespace legcal::proto
