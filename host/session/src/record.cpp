#include "legcal/session/record.hpp"

#include <cstdio>

#include "legcal/calib/lever_record.hpp"
#include "legcal/io/hex.hpp"

namespace legcal::session {

proto::LeverArms make_record(const host::PipelineResult<double>& pr, std::uint32_t generation,
                             std::uint32_t created_unix_s) {
  return calib::lever_record(pr.result, proto::LeverSource::kHost, generation, created_unix_s);
}

std::vector<std::uint8_t> encode_record(const proto::LeverArms& r) {
  std::vector<std::uint8_t> b(proto::kLeverArmsSize);
  const auto n = proto::encode_payload(r, Span<std::uint8_t>(b));
  b.resize(n ? *n : 0);
  return b;
}

std::string record_hex(const proto::LeverArms& r) {
  return io::to_hex(encode_record(r));
}

std::optional<proto::LeverArms> record_from_hex(const std::string& hex) {
  std::vector<std::uint8_t> b;
  if (!io::from_hex(hex, &b)) {
    return std::nullopt;
  }
  auto r = proto::decode_payload<proto::LeverArms>(1, Span<const std::uint8_t>(b));
  if (!r) {
    return std::nullopt;
  }
  return *r;
}

std::string bounds_text(std::uint16_t v) {
  static const char* const kNames[] = {"l_mA", "l_mB", "l_nB", "l_nC", "hip_axis_B", "knee_axis_B", "knee_axis_C"};
  if (v == 0 || v > 7) {
    return "out of bounds";
  }
  char text[96];
  if (v <= 4) {
    std::snprintf(text, sizeof text, "lever arm %s is longer than %.2f m", kNames[v - 1],
                  static_cast<double>(proto::kMaxLeverArmNorm_m));
  } else {
    std::snprintf(text, sizeof text, "axis %s is not a unit vector", kNames[v - 1]);
  }
  return text;
}

const char* nack_text(proto::NackReason r) noexcept {
  switch (r) {
    case proto::NackReason::kUnknownCommand: return "unknown_command";
    case proto::NackReason::kBadPayload: return "bad_payload";
    case proto::NackReason::kBadRecordCrc: return "bad_record_crc";
    case proto::NackReason::kOutOfRange: return "out_of_range";
    case proto::NackReason::kInvalidState: return "invalid_state";
    case proto::NackReason::kBusy: return "busy";
    case proto::NackReason::kStorageFailure: return "storage_failure";
    case proto::NackReason::kUnsupportedVersion: return "unsupported_version";
    case proto::NackReason::kInternalError: return "internal_error";
  }
  return "unknown";
}

}  // namespace legcal::session
