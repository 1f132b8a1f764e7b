#include "legcal/session/clock_sync.hpp"

#include <algorithm>
#include <cmath>

namespace legcal::session {

bool ClockSync::add(std::uint64_t host_send_us, std::uint64_t host_recv_us, std::uint64_t hub_us) {
  const std::uint64_t rtt = host_recv_us >= host_send_us ? host_recv_us - host_send_us : 0;
  const double mid = 0.5 * (static_cast<double>(host_send_us) + static_cast<double>(host_recv_us));
  const double hub = static_cast<double>(hub_us);
  last_rtt_us_ = rtt;
  bool continuous = true;
  if (samples_.size() >= 2) {
    // Tolerance: the round trip bounds where the hub's instant lies, plus a margin for drift between samples.
    const double predicted = hub0_ + slope_ * (mid - host0_);
    const double tolerance = 5000.0 + static_cast<double>(rtt);
    if (std::fabs(hub - predicted) > tolerance) {
      samples_.clear();
      slope_ = 1.0;
      ++jumps_;
      continuous = false;
    }
  } else if (samples_.size() == 1 && hub < samples_.back().hub_us) {
    samples_.clear();
    ++jumps_;
    continuous = false;
  }
  samples_.push_back(Sample{mid, hub, rtt});
  if (samples_.size() > kMaxSamples) {
    samples_.pop_front();
  }
  fit();
  return continuous;
}

void ClockSync::fit() {
  min_rtt_us_ = samples_.front().rtt_us;
  for (const Sample& s : samples_) {
    min_rtt_us_ = std::min(min_rtt_us_, s.rtt_us);
  }
  // Samples delayed by a slow round trip carry less information; keep those within twice the best one.
  const std::uint64_t limit = 2 * min_rtt_us_ + 200;
  double n = 0.0;
  double sx = 0.0;
  double sy = 0.0;
  const double x0 = samples_.back().host_us;
  const double y0 = samples_.back().hub_us;
  for (const Sample& s : samples_) {
    if (s.rtt_us <= limit) {
      n += 1.0;
      sx += s.host_us - x0;
      sy += s.hub_us - y0;
    }
  }
  const double mx = sx / n;
  const double my = sy / n;
  double sxx = 0.0;
  double sxy = 0.0;
  for (const Sample& s : samples_) {
    if (s.rtt_us <= limit) {
      sxx += (s.host_us - x0 - mx) * (s.host_us - x0 - mx);
      sxy += (s.host_us - x0 - mx) * (s.hub_us - y0 - my);
    }
  }
  // A slope needs a spread in time: below 100 ms of it the clocks are taken to run at the same rate.
  slope_ = (n >= 2.0 && sxx > 1e10) ? sxy / sxx : 1.0;
  host0_ = x0 + mx;
  hub0_ = y0 + my;
}

double ClockSync::hub_to_host_us(std::uint64_t hub_us) const noexcept {
  if (samples_.empty()) {
    return static_cast<double>(hub_us);
  }
  return host0_ + (static_cast<double>(hub_us) - hub0_) / slope_;
}

double ClockSync::offset_us() const noexcept {
  if (samples_.empty()) {
    return 0.0;
  }
  const double x = samples_.back().host_us;
  return hub0_ + slope_ * (x - host0_) - x;
}

}  // namespace legcal::session
