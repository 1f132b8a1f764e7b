// Named conditions: the orientation sources a recording's quaternions come from, and the `realistic` preset.
#pragma once

#include <cstdint>
#include <string>

#include "legcal/sim/simulator.hpp"

namespace legcal::sim {

/// Where a recording's orientations come from, as error models on the true orientation.
enum class OrientationSource : std::uint8_t {
  kTrue,          ///< exact orientations
  k9d,            ///< 9D fusion, common heading: 1 deg/min tilt drift, N(0, 2 deg) heading offset per IMU
  k6d,            ///< 6D fusion: the same tilt drift, heading offsets uniform over +-180 deg, heading drift
  kMagDisturbed,  ///< 9D with magnetic-disturbance episodes pulling each IMU's heading
};

[[nodiscard]] const char* to_string(OrientationSource s) noexcept;
[[nodiscard]] bool parse_orientation_source(const std::string& name, OrientationSource* out);

/// Sets the orientation-error fields of `noise` (and the magnetometer episodes) for the source; the sensor errors
/// stay as they are. duration_s sets the number of episodes of kMagDisturbed (one per IMU per 30 s started).
void apply_orientation_source(OrientationSource source, double duration_s, NoiseConfig* noise);

/// The real-body artefacts at their default magnitudes: soft tissue, wobble, impacts, and a knee off its hinge by a
/// fraction drawn per seed in [0.03, 0.25] (bone-pin knees are about 3 % off; the IMU-level knees of the real
/// recordings look like 3-35 %; not for a 3-DOF knee). Slips stay as configured.
void apply_realistic_body(BodyConfig* config);

/// The recording part of the preset: consumer-MEMS sensor errors with 9D orientation errors, and sample-time offsets
/// of up to +-5 ms with clock drift of up to +-50 ppm per IMU.
void apply_realistic_recording(SimConfig* config);

/// `legcal-lab simulate --preset realistic`: apply_realistic_body and apply_realistic_recording.
void apply_realistic(SimConfig* config);

}  // namespace legcal::sim
