// The sample stream's bookkeeping: duplicates and late frames by sample_seq, the samples lost in each gap and
// where they were lost, and jumps of the hub's sample clock.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "legcal/proto/frame.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::session {

struct IngestCounters {
  std::uint64_t samples = 0;  ///< every SampleFrame, duplicates and late ones included
  std::uint64_t lost = 0;     ///< sample_seq steps skipped
  // Where each gap came from: the hub skipped the instants (the frame after the gap says overrun), the link lost
  // packets meanwhile (its sequence gaps: wire, kernel or host queue), or neither: the hub had the sample but its
  // link had no room for it (the hub's frames_not_sent).
  std::uint64_t lost_overrun = 0;
  std::uint64_t lost_link = 0;
  std::uint64_t lost_unsent = 0;
  std::uint64_t time_jumps = 0;
  std::uint64_t late = 0;  ///< older than one already taken
};

/// What one sample is, against the ones before it.
struct SampleStep {
  bool take = false;          ///< false for a duplicate or a late sample
  std::uint32_t missing = 0;  ///< sample_seq steps skipped before it
  bool time_jump = false;     ///< the sample clock did not advance by one period per step
};

class SampleIngest {
 public:
  /// A new stream: the next sample is the first.
  void restart_stream() noexcept;
  /// A new stream on a new link, whose count of lost packets is `link_lost_packets` now.
  void restart_link(std::uint64_t link_lost_packets) noexcept;
  /// Classifies a sample of a hub at rate_hz; `link_lost_packets` is the link's count now (nullopt without a link:
  /// no new losses are blamed on it).
  SampleStep push(const proto::SampleFrame& s, double rate_hz, std::optional<std::uint64_t> link_lost_packets);
  [[nodiscard]] const IngestCounters& counters() const noexcept { return counters_; }
  /// The cause of the latest gap, in words ("hub overrun", "lost on the link", ...); empty before the first.
  [[nodiscard]] const std::string& last_gap_cause() const noexcept { return last_gap_cause_; }

 private:
  void attribute_gap(std::uint32_t missing, std::uint8_t hub_flags, std::optional<std::uint64_t> link_lost);

  proto::SeqTracker<std::uint32_t> seq_{};
  bool have_last_ = false;
  std::uint32_t last_seq_ = 0;
  std::uint64_t last_ts_us_ = 0;
  std::uint64_t lost_packets_seen_ = 0;  ///< the link's lost_packets at the previous sample
  IngestCounters counters_;
  std::string last_gap_cause_;
};

}  // namespace legcal::session
