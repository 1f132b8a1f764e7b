// The lever-arm record from the host's side: built from a solve, encoded to the 150 bytes the hub stores (and
// their hex, its form in the state file and the control API), and the hub's refusals in words.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "legcal/host/calibration.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::session {

/// The record a solve gives: source host, the given generation, lever arms, 1-sigma (NaN where unobservable) and
/// axes.
[[nodiscard]] proto::LeverArms make_record(const host::PipelineResult<double>& r, std::uint32_t generation,
                                           std::uint32_t created_unix_s);
/// The record's wire encoding (empty if it does not encode).
[[nodiscard]] std::vector<std::uint8_t> encode_record(const proto::LeverArms& r);
/// Hex of a record's 150-byte encoding (its form in files and the control API).
[[nodiscard]] std::string record_hex(const proto::LeverArms& r);
/// The record behind record_hex text; nullopt if the text is not hex or does not decode.
[[nodiscard]] std::optional<proto::LeverArms> record_from_hex(const std::string& hex);
/// What proto::first_out_of_bounds found, in words.
[[nodiscard]] std::string bounds_text(std::uint16_t first_out_of_bounds);
[[nodiscard]] const char* nack_text(proto::NackReason r) noexcept;

}  // namespace legcal::session
