// The hub application: samples three IMUs from one clock, fuses each, streams SampleFrames, answers every
// command, keeps the lever arms in NV storage and runs on-hub recalibration. Board-independent: a board builds the
// ports, the drivers and one Hub, then calls tick() from its main loop and Recalibrator::run_pending() from a
// background context (see recal.hpp).
#pragma once

#include <array>
#include <cstdint>

#include "legcal/firmware/app/recal.hpp"
#include "legcal/firmware/link/link.hpp"
#include "legcal/firmware/sensing/imu.hpp"
#include "legcal/firmware/storage/lever_arm_store.hpp"
#include "legcal/fusion/fusion.hpp"
#include "legcal/hal/clock.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::firmware::app {

inline constexpr std::uint8_t kFwMajor = 0;
inline constexpr std::uint8_t kFwMinor = 1;
inline constexpr std::uint16_t kFwPatch = 0;

/// Facts of the board (one board header fills it in).
struct BoardInfo {
  std::uint64_t serial = 0;
  std::uint16_t hw_version = 0;
  std::array<std::uint8_t, kImuCount> imu_port{{0, 1, 2}};
  /// False on a board whose IMUs have no magnetometer (6-axis parts): the hub starts with it off and fuses 6D.
  bool mag_fitted = true;
};

struct HubStats {
  std::uint32_t samples = 0;
  std::uint32_t overruns = 0;     ///< sample instants skipped because tick() came too late
  std::uint32_t stale_reads = 0;  ///< a chip had no new sample at the instant (previous one reused)
  std::uint32_t commands = 0;
  std::uint32_t nacks = 0;
  std::uint32_t frames_not_sent = 0;  ///< SampleFrames the link could not take
  std::uint32_t recalibrations = 0;
  std::uint32_t internal_errors = 0;
  std::array<std::uint32_t, kImuCount> imu_errors{};
};

class Hub final : public link::PacketSink {
 public:
  static constexpr std::uint32_t kImuRetryPeriodUs = 1000000;  ///< a failed IMU is restarted at most this often
  static constexpr std::uint16_t kErrorEventAfter = 10;        ///< consecutive failed reads before an event

  Hub(hal::Clock& clock, const std::array<sensing::Imu*, kImuCount>& imus, link::Link& link,
      storage::LeverArmStore& store, Recalibrator& recal, const BoardInfo& board) noexcept;
  Hub(const Hub&) = delete;
  Hub& operator=(const Hub&) = delete;

  /// Starts the IMUs (a missing one is reported and retried, never fatal), loads the lever arms and schedules the
  /// first sample. Thread context.
  void start() noexcept;
  /// One pass of the main loop: link in and out, commands, the sample when due, a finished recalibration.
  void tick() noexcept;

  void on_packet(const proto::PacketView& packet) noexcept override;

  [[nodiscard]] bool streaming() const noexcept { return streaming_; }
  [[nodiscard]] bool reset_requested() const noexcept { return reset_requested_; }
  [[nodiscard]] const HubStats& stats() const noexcept { return stats_; }
  [[nodiscard]] const proto::LeverArms& lever_arms() const noexcept { return lever_; }
  [[nodiscard]] const proto::SetConfig& config() const noexcept { return config_; }
  [[nodiscard]] proto::DeviceInfo device_info() const noexcept;
  [[nodiscard]] std::uint64_t next_sample_us() const noexcept { return next_sample_us_; }
  [[nodiscard]] bool imu_present(std::size_t i) const noexcept { return imu_[i].present; }

 private:
  struct ImuSlot {
    sensing::Imu* imu = nullptr;
    bool present = false;
    std::uint64_t retry_at_us = 0;
    sensing::ImuReading last{};
    bool have_last = false;
    std::uint16_t bus_errors = 0;
    std::uint16_t clips = 0;
    std::uint16_t consecutive_errors = 0;
    Expected<fusion::OrientationFilter<float>, fusion::FusionError> filter =
        make_unexpected(fusion::FusionError::kBadParams);
  };

  void start_imu(std::size_t i) noexcept;
  void apply_config(const proto::SetConfig& c) noexcept;
  void sample() noexcept;
  void finish_recalibration() noexcept;
  void ack(const proto::PacketView& p) noexcept;
  void nack(const proto::PacketView& p, proto::NackReason reason, std::uint16_t detail = 0) noexcept;
  void event(proto::EventCode code, std::uint8_t imu, proto::Severity severity, std::int32_t value) noexcept;
  void log(proto::Severity level, const char* text) noexcept;
  /// Sends m; false when the link had no room for it (a busy host or bus: the link counts the drop).
  template <typename M>
  bool send(const M& m) noexcept;
  [[nodiscard]] std::uint32_t period_us() const noexcept { return 1000000U / config_.sample_rate_hz; }
  [[nodiscard]] std::uint32_t unix_time_s() const noexcept;

  hal::Clock& clock_;
  link::Link& link_;
  storage::LeverArmStore& store_;
  Recalibrator& recal_;
  BoardInfo board_;
  std::array<ImuSlot, kImuCount> imu_{};
  proto::SetConfig config_{};
  fusion::Params<float> fusion_params_{};
  proto::LeverArms lever_{};
  HubStats stats_{};
  std::uint64_t next_sample_us_ = 0;
  std::uint32_t sample_seq_ = 0;
  std::uint8_t pending_hub_flags_ = 0;  ///< one-shot flags for the next SampleFrame (overrun)
  std::uint32_t missed_instants_ = 0;   ///< sample instants skipped just before the next sample (fusion catch-up)
  /// A gap up to this many instants is bridged by holding the next sample through it in the fusion; a longer one
  /// restarts the filters (their orientation is unknown after it, and must not be streamed as valid).
  static constexpr std::uint32_t kFusionCatchUpInstants = 5;
  bool streaming_ = false;
  bool time_synced_ = false;
  bool reset_requested_ = false;
  bool internal_error_ = false;
  std::uint64_t sync_host_us_ = 0;
  std::uint64_t sync_hub_us_ = 0;
};

}  // namespace legcal::firmware::app
