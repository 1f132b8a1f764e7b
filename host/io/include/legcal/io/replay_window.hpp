// Recordings in the forms the replay fake takes, turned into the hub window that the firmware's ReplayImu plays
// (firmware/sensing/include/legcal/firmware/sensing/replay_imu.hpp, "LCH1": the raw ICM-20948 counts the driver would read).
// Host-side only. The x-io import: xio_import.hpp.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "legcal/io/recording.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::io {

struct HubWindowStats {
  std::size_t samples = 0;
  unsigned rate_hz = 0;
  std::size_t clipped_values = 0;  ///< values outside the chip's range (+-16 g, +-2000 dps, +-4900 uT), saturated
  bool had_mag = false;            ///< false: the window's magnetometer reads zero (the hub's fusion then runs 6D)
};

/// The LCH1 window of a uniformly sampled recording (the CSV reader enforces uniform sampling). truth_lever_m:
/// l_mA, l_mB, l_nB, l_nC stored in the header (the board's --truth writes them back out); zeros when unknown.
[[nodiscard]] Expected<std::vector<std::uint8_t>, std::string> make_hub_window(
    const Recording& rec, const std::array<float, 12>& truth_lever_m, HubWindowStats* stats);

/// Reads any recording the replay fake accepts: a hub window (LCH1, returned as is), a recording file (.lcr, from
/// `legcal record` or `legcal import`) or a CSV recording; the two last are converted with make_hub_window.
[[nodiscard]] Expected<std::vector<std::uint8_t>, std::string> load_replay_window(
    const std::string& path, const std::array<float, 12>& truth_lever_m, HubWindowStats* stats);

/// l_mA, l_mB, l_nB, l_nC from a truth JSON (`legcal-lab simulate --truth` format).
[[nodiscard]] Expected<std::array<float, 12>, std::string> read_truth_lever_arms(const std::string& path);

}  // namespace legcal::io
