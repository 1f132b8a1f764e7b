// The calibration window being collected: the hub's samples as recording rows on a uniform time grid (a short gap
// filled by interpolation, a long one restarting the window), and the excitation meter fed with them.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "legcal/io/recording.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/session/excitation.hpp"

namespace legcal::session {

using ImuRows = std::array<io::ImuRow, io::kImuCount>;

/// A SampleFrame as recording rows (quaternions normalised). False when it cannot go in a window: an IMU is absent,
/// or the pipeline uses the hub's quaternions (`needs_hub_quat`) and an IMU's filter is not valid.
[[nodiscard]] bool sample_rows(const proto::SampleFrame& s, const proto::DeviceInfo& info, bool needs_hub_quat,
                               ImuRows* rows);

class WindowAssembler {
 public:
  /// `max_interpolated_gap`: the most lost samples filled in; a longer gap restarts the window.
  WindowAssembler(double excitation_target, double max_2sigma_m, std::uint32_t max_interpolated_gap);

  /// Empties the window for the device's IMUs (none known: no IMUs); a window that held samples counts as a
  /// restart for `why`.
  void restart(const std::optional<proto::DeviceInfo>& info, std::uint64_t serial, const std::string& why);
  /// Clears the restart count of the operation (a new calibration).
  void reset_restarts() noexcept { restarts_ = 0; }
  /// Drops the samples, nothing else (a cancelled calibration; a new one restarts the window).
  void discard() { window_ = io::Recording{}; }

  struct Added {
    enum class Kind : std::uint8_t {
      kFirst,       ///< the window's first sample (at t = 0)
      kAppended,    ///< appended after the gap's samples filled in
      kNotAfter,    ///< not after the window's last instant: dropped
      kGapTooLong,  ///< more than max_interpolated_gap samples missing before it: not taken (restart, add again)
    };
    Kind kind = Kind::kFirst;
    std::uint32_t missing = 0;   ///< samples missing before it (filled in when kAppended)
    bool meter_updated = false;  ///< the meter was evaluated (ten times a second of hub time)
  };
  /// Appends a sample taken at hub time timestamp_us by a hub at rate_hz.
  Added add(std::uint64_t timestamp_us, const ImuRows& rows, double rate_hz);

  [[nodiscard]] bool empty() const noexcept { return window_.t_s.empty(); }
  [[nodiscard]] double elapsed_s() const noexcept { return window_.t_s.empty() ? 0.0 : window_.t_s.back(); }
  [[nodiscard]] std::size_t frames() const noexcept { return window_.size(); }
  /// The meter's latest report.
  [[nodiscard]] const ExcitationReport& excitation() const noexcept { return excitation_; }
  /// The meter's report on the whole window (evaluated now if the meter has samples).
  const ExcitationReport& final_excitation();
  /// The window, leaving an empty one.
  [[nodiscard]] io::Recording take();

  [[nodiscard]] std::uint32_t restarts() const noexcept { return restarts_; }
  [[nodiscard]] const std::string& last_restart_reason() const noexcept { return last_restart_reason_; }
  /// Samples filled in by interpolation since the session began.
  [[nodiscard]] std::uint64_t interpolated() const noexcept { return interpolated_; }

 private:
  void append(double t_s, const ImuRows& rows);

  std::uint32_t max_interpolated_gap_;
  io::Recording window_;
  std::uint64_t start_ts_us_ = 0;
  ImuRows last_rows_{};
  ExcitationMeter meter_;
  ExcitationReport excitation_;
  std::uint64_t meter_next_ts_us_ = 0;
  std::uint32_t restarts_ = 0;
  std::string last_restart_reason_;
  std::uint64_t interpolated_ = 0;
};

}  // namespace legcal::session
