// Three emulated ICM-20948s worn on the simulator's lower body, each behind the real driver on the real SPI path:
//   sim::LowerBodyModel -> MotionSource -> hal::sim::Icm20948Emulator -> SpiRegisterBridge ->
//   firmware::drivers::SpiImuBus
//   -> firmware::drivers::Icm20948.
// The body model is evaluated at hub time, from t = 0: the isolation phase (types 1, 2) first, then the main
// motion, which is a sum of sinusoids and so goes on for as long as the hub runs (past SimConfig::duration_s too;
// the duration only shapes the truth file's echo of the configuration).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>

#include "legcal/firmware/drivers/icm20948.hpp"
#include "legcal/firmware/drivers/spi_imu_bus.hpp"
#include "legcal/hal/clock.hpp"
#include "legcal/hal/sim/icm20948_emulator.hpp"
#include "legcal/hal/sim/motion_source.hpp"
#include "legcal/hal/sim/spi_register_bridge.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal::firmware::boards {

struct EmulatorOptions {
  int motion_type = 0;
  std::uint64_t seed = 1;
  std::string noise = "mems";
  std::string truth_path;
  std::string nak_imu;  ///< "A", "B" or "C": that chip stops answering (every access NAKs)
  double nak_from_s = 0.0;
  double nak_for_s = 0.0;  ///< 0: for good
  /// false: the chips have no magnetometer (AK09916 absent) and the board says so, so the hub fuses 6D.
  bool mag_fitted = true;
  /// Magnetic-disturbance episodes per IMU (steel racks, weight plates): each adds a field of mag_disturbance_ut
  /// in a random direction (G frame, fixed over the episode) to that chip's magnetometer for mag_disturbance_s,
  /// starting at a time drawn uniformly in [0, mag_disturbance_span_s - mag_disturbance_s] of hub time.
  int mag_disturbances = 0;
  double mag_disturbance_s = 5.0;
  double mag_disturbance_ut = 30.0;
  double mag_disturbance_span_s = 30.0;
  /// "IMU:DURATION:MM[:DEG]": a strap slip that starts when the process gets SIGUSR1 (the hub time of that moment),
  /// for tests that must slip after something the host did (the drift watch armed), whatever the machine's speed.
  std::string slip_on_signal;
  /// Applied to the body model's configuration after the options above (the sim board's motion and artefact
  /// options, legcal/sim/body_options.hpp); may throw std::invalid_argument.
  std::function<void(sim::SimConfig*)> configure_body;
};
void add_emulator_options(CLI::App& app, EmulatorOptions& o);

/// The body model as three motion sources, with per-IMU sensor errors that the emulator does not model (bias and
/// scale, drawn from the seed). One cached body state serves the three chips asking for the same instant.
class BodyMotion {
 public:
  /// One magnetic-disturbance episode of one IMU.
  struct MagEpisode {
    std::size_t imu = 0;
    double t0_s = 0.0;
    double t1_s = 0.0;
    Eigen::Vector3d field_G_ut = Eigen::Vector3d::Zero();
  };
  static constexpr std::size_t kMaxMagEpisodes = 64;

  BodyMotion(const sim::SimConfig& config, bool sensor_errors);
  /// Draws the episodes of options (its own stream of the seed; nothing else's draws change).
  void set_mag_disturbances(const EmulatorOptions& options);
  [[nodiscard]] const std::vector<MagEpisode>& mag_episodes() const noexcept { return episodes_; }
  /// Adds a slip to the body (the model is rebuilt with it; the motion before it is unchanged).
  void add_slip(const sim::StrapSlip& slip);
  BodyMotion(const BodyMotion&) = delete;
  BodyMotion& operator=(const BodyMotion&) = delete;

  /// Borrowed by the emulator: this object must outlive it.
  [[nodiscard]] hal::sim::MotionSource source(std::size_t imu) const noexcept;
  [[nodiscard]] const sim::LowerBodyModel& model() const noexcept { return model_; }
  [[nodiscard]] const sim::SimConfig& config() const noexcept { return config_; }

 private:
  struct Imu {
    const BodyMotion* body = nullptr;
    std::size_t index = 0;
    Eigen::Vector3d acc_bias_mps2 = Eigen::Vector3d::Zero();
    Eigen::Vector3d gyr_bias_rad_s = Eigen::Vector3d::Zero();
    Eigen::Vector3d acc_scale = Eigen::Vector3d::Ones();
    Eigen::Vector3d gyr_scale = Eigen::Vector3d::Ones();
  };
  static hal::sim::MotionSample sample(const void* context, std::uint64_t t_us);
  [[nodiscard]] const sim::BodyState& state_at(std::uint64_t t_us) const;

  sim::SimConfig config_;
  sim::LowerBodyModel model_;
  std::array<Imu, 3> imus_{};
  std::vector<MagEpisode> episodes_;
  mutable std::uint64_t cached_t_us_ = UINT64_MAX;
  mutable sim::BodyState cached_{};
};

/// The chips, their wires and their drivers. Not movable: the emulators hold the motion and the clock by
/// reference, the drivers hold the buses.
class EmulatedImus {
 public:
  /// Throws std::invalid_argument for a configuration the simulator rejects (from main(), before the hub runs).
  EmulatedImus(const EmulatorOptions& options, hal::Clock& clock, double duration_s);
  EmulatedImus(const EmulatedImus&) = delete;
  EmulatedImus& operator=(const EmulatedImus&) = delete;

  [[nodiscard]] std::array<firmware::sensing::Imu*, 3> imus() noexcept;
  /// Applies the fault schedule at hub time t_us (call after each tick).
  void on_time(std::uint64_t t_us) noexcept;
  /// Starts the --slip-on-signal slip now (hub time t_us); false when there is none or it already started.
  bool slip_now(std::uint64_t t_us);
  /// Writes the simulator's truth (legcal-lab simulate --truth format). False with *error on failure.
  [[nodiscard]] bool write_truth(const std::string& path, std::string* error) const;
  [[nodiscard]] std::string describe() const;
  void print_stats(const std::string& prefix) const;

 private:
  struct Chip {
    Chip(const hal::Clock& clock, hal::Clock& driver_clock, std::uint8_t cs)
        : emulator(clock), bridge(emulator, cs), bus(bridge, cs), driver(bus, driver_clock) {}
    hal::sim::Icm20948Emulator emulator;
    hal::sim::SpiRegisterBridge bridge;
    firmware::drivers::SpiImuBus bus;
    firmware::drivers::Icm20948 driver;
  };

  EmulatorOptions options_;
  std::unique_ptr<BodyMotion> body_;
  std::array<std::unique_ptr<Chip>, 3> chips_;
  bool slipped_on_signal_ = false;
  int nak_imu_ = -1;
  bool nak_active_ = false;
  bool nak_done_ = false;
};

}  // namespace legcal::firmware::boards
