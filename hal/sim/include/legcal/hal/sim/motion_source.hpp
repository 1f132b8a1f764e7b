// What an emulated IMU senses: the true specific force, angular rate and magnetic field in the chip's frame (the
// accel/gyro axes of its datasheet) at a time. A function pointer + context, so the lower-body simulator, a
// recording player or a test's struct can all feed an emulator without heap or virtual inheritance.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace legcal::hal::sim {

struct MotionSample {
  std::array<double, 3> specific_force_mps2{0.0, 0.0, 9.80665};  ///< at rest, Z up: +1 g on Z
  std::array<double, 3> angular_rate_rad_s{};
  std::array<double, 3> field_ut{20.0, 0.0, -40.0};  ///< a mid-latitude Earth field
  double temperature_c = 25.0;
};

struct MotionSource {
  using Fn = MotionSample (*)(const void* context, std::uint64_t t_us);
  Fn fn = nullptr;
  const void* context = nullptr;  ///< borrowed: must outlive every emulator that holds this source

  /// The sample at t_us; a default-constructed source gives MotionSample{} (at rest).
  [[nodiscard]] MotionSample at(std::uint64_t t_us) const { return fn != nullptr ? fn(context, t_us) : MotionSample{}; }
};

/// The same sample at every time.
struct ConstantMotion {
  MotionSample sample;
  [[nodiscard]] MotionSource source() const {
    return {[](const void* c, std::uint64_t) { return static_cast<const ConstantMotion*>(c)->sample; }, this};
  }
};

/// mean + amplitude * sin(2 pi f t) on every channel, one frequency.
struct SinusoidalMotion {
  MotionSample mean;
  std::array<double, 3> acc_amplitude_mps2{};
  std::array<double, 3> gyr_amplitude_rad_s{};
  std::array<double, 3> mag_amplitude_ut{};
  double frequency_hz = 1.0;

  [[nodiscard]] MotionSample at(std::uint64_t t_us) const {
    const double s = std::sin(2.0 * 3.141592653589793 * frequency_hz * static_cast<double>(t_us) * 1e-6);
    MotionSample m = mean;
    for (std::size_t i = 0; i < 3; ++i) {
      m.specific_force_mps2[i] += acc_amplitude_mps2[i] * s;
      m.angular_rate_rad_s[i] += gyr_amplitude_rad_s[i] * s;
      m.field_ut[i] += mag_amplitude_ut[i] * s;
    }
    return m;
  }
  [[nodiscard]] MotionSource source() const {
    return {[](const void* c, std::uint64_t t) { return static_cast<const SinusoidalMotion*>(c)->at(t); }, this};
  }
};

}  // namespace legcal::hal::sim
