#include "legcal/session/ingest.hpp"

#include <algorithm>
#include <cmath>

namespace legcal::session {

void SampleIngest::restart_stream() noexcept {
  seq_.reset();
  have_last_ = false;
}

void SampleIngest::restart_link(std::uint64_t link_lost_packets) noexcept {
  restart_stream();
  lost_packets_seen_ = link_lost_packets;
}

SampleStep SampleIngest::push(const proto::SampleFrame& s, double rate_hz,
                              std::optional<std::uint64_t> link_lost_packets) {
  ++counters_.samples;
  SampleStep step;
  const proto::SeqVerdict v = seq_.push(s.sample_seq);
  if (v == proto::SeqVerdict::kDuplicate) {
    return step;
  }
  if (v == proto::SeqVerdict::kLate) {
    ++counters_.late;  // older than one already in the window: it cannot go in
    return step;
  }
  step.take = true;
  const double period_us = 1e6 / rate_hz;
  if (have_last_) {
    const std::uint32_t dseq = s.sample_seq - last_seq_;
    step.missing = dseq - 1U;
    counters_.lost += dseq - 1U;
    attribute_gap(dseq - 1U, s.hub_flags, link_lost_packets);
    const double dt = static_cast<double>(s.timestamp_us) - static_cast<double>(last_ts_us_);
    const double expected = static_cast<double>(dseq) * period_us;
    // The sample clock must advance by one period per sequence step; otherwise the hub's clock jumped (reset,
    // reboot, a TimeSync applied to the sample clock) and times on either side cannot share a window.
    if (dt <= 0.0 || std::fabs(dt - expected) > 0.5 * period_us) {
      step.time_jump = true;
      ++counters_.time_jumps;
    }
  }
  have_last_ = true;
  last_seq_ = s.sample_seq;
  last_ts_us_ = s.timestamp_us;
  return step;
}

void SampleIngest::attribute_gap(std::uint32_t missing, std::uint8_t hub_flags,
                                 std::optional<std::uint64_t> link_lost_packets) {
  // The link's sequence gaps since the previous sample (read at every sample, so a loss long ago is not blamed).
  const std::uint64_t link_lost = link_lost_packets.value_or(lost_packets_seen_);
  const std::uint64_t on_link = std::min<std::uint64_t>(missing, link_lost - std::min(link_lost, lost_packets_seen_));
  lost_packets_seen_ = link_lost;
  if (missing == 0) {
    return;
  }
  if ((hub_flags & proto::kHubSampleOverrun) != 0) {
    counters_.lost_overrun += missing;
    last_gap_cause_ = "hub overrun";
  } else if (on_link > 0) {
    counters_.lost_link += on_link;
    counters_.lost_unsent += missing - on_link;
    last_gap_cause_ = on_link == missing ? "lost on the link" : "lost on the link and not sent by the hub";
  } else {
    counters_.lost_unsent += missing;
    last_gap_cause_ = "not sent by the hub";
  }
}

}  // namespace legcal::session
