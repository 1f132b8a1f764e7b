// Hub-to-host time alignment from TimeSync round trips (messages.hpp: the Ack's hub_time_us is the hub clock
// when the command was handled). Each round trip gives the hub clock against the midpoint of the host's send and
// receive times, uncertain by half the round trip; a least-squares line through the recent samples with the
// shortest round trips gives offset and drift. A sample far off the line is a hub clock jump (reboot, reset).
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>

namespace legcal::session {

class ClockSync {
 public:
  static constexpr std::size_t kMaxSamples = 32;

  /// One round trip; host times on the monotonic clock. Returns false when it was taken as a clock jump (the
  /// estimate then restarts from this sample).
  bool add(std::uint64_t host_send_us, std::uint64_t host_recv_us, std::uint64_t hub_us);
  void reset() { *this = ClockSync{}; }

  [[nodiscard]] bool valid() const noexcept { return !samples_.empty(); }
  /// Host monotonic time (us) of a hub timestamp.
  [[nodiscard]] double hub_to_host_us(std::uint64_t hub_us) const noexcept;
  /// Hub clock minus host clock at the newest sample (us).
  [[nodiscard]] double offset_us() const noexcept;
  /// Hub clock rate relative to the host's, in parts per million (0 with fewer than two samples).
  [[nodiscard]] double drift_ppm() const noexcept { return (slope_ - 1.0) * 1e6; }
  [[nodiscard]] std::uint64_t min_rtt_us() const noexcept { return min_rtt_us_; }
  [[nodiscard]] std::uint64_t last_rtt_us() const noexcept { return last_rtt_us_; }
  [[nodiscard]] std::size_t samples() const noexcept { return samples_.size(); }
  [[nodiscard]] std::uint32_t jumps() const noexcept { return jumps_; }

 private:
  struct Sample {
    double host_us;
    double hub_us;
    std::uint64_t rtt_us;
  };
  void fit();
  std::deque<Sample> samples_;
  double host0_ = 0.0;  ///< fit origin (host)
  double hub0_ = 0.0;   ///< hub at host0 on the fitted line
  double slope_ = 1.0;  ///< d hub / d host
  std::uint64_t min_rtt_us_ = 0;
  std::uint64_t last_rtt_us_ = 0;
  std::uint32_t jumps_ = 0;
};

}  // namespace legcal::session
