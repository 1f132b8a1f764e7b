// legcald's drift watch for one device: after a verified calibration, the live SampleFrames are checked against the
// lever arms the hub holds (common/drift: a running estimate of how far each IMU moved on its segment), and a strap
// slip is reported with the IMU that moved. The policy (SessionConfig::drift_watch) says what legcald does then:
// notify (report in status and history), recalibrate (also start a new calibration window), off (no watch).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "legcal/drift/drift_watch.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::session {

enum class DriftPolicy : std::uint8_t { kOff, kNotify, kRecalibrate };
[[nodiscard]] const char* to_string(DriftPolicy p) noexcept;
/// "off" | "notify" | "recalibrate"; false for anything else.
[[nodiscard]] bool parse_drift_policy(const std::string& text, DriftPolicy* out);

class DriftMonitor {
 public:
  explicit DriftMonitor(DriftPolicy policy = DriftPolicy::kNotify,
                        const drift::DriftParams<double>& params = drift::DriftParams<double>{})
      : policy_(policy), params_(params) {}

  /// Watches against this record (the one just verified on the hub) at the device's sample rate.
  void arm(const proto::LeverArms& record, double rate_hz);
  /// The same lever arms again from the start of the warm-up (a reconnect: the suit may have been refitted).
  void rearm();
  void disarm();
  [[nodiscard]] bool armed() const noexcept { return watch_.armed(); }

  /// One SampleFrame; missing = sample_seq steps lost before it (a gap restarts the gyro difference). Returns the
  /// report when this frame made the watch report a slip (once per arming).
  std::optional<nlohmann::ordered_json> on_sample(const proto::SampleFrame& s, std::uint32_t missing, double unix_s);

  /// `drift` in legcal status: policy, state, watched time, per IMU displacement estimate and its 1-sigma, the
  /// residual RMS per joint, and the last report.
  [[nodiscard]] nlohmann::ordered_json to_json() const;
  [[nodiscard]] DriftPolicy policy() const noexcept { return policy_; }

 private:
  DriftPolicy policy_;
  drift::DriftParams<double> params_;
  drift::DriftWatch<double> watch_;
  std::optional<proto::LeverArms> record_;
  double rate_hz_ = 100.0;
  std::uint32_t arms_ = 0;
  nlohmann::ordered_json last_report_;
};

}  // namespace legcal::session
