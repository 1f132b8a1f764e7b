// The session's commands to the hub, one at a time: a queue, the command in flight with every attempt's link
// sequence number, its deadline, and the retry policy (a timeout or a transient refusal sends the same command
// again, up to `retries` further attempts). The channel does not send: the session sends the command it is given
// and tells the channel with sent().
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "legcal/proto/messages.hpp"

namespace legcal::session {

/// Why the session talks to the hub.
enum class Command : std::uint8_t { kReadRecord, kStartStream, kTimeSync, kPush, kVerify };

struct CommandPolicy {
  std::uint32_t timeout_ms = 500;  ///< an attempt not answered by then is sent again or given up
  std::uint32_t retries = 3;       ///< further attempts after the first
  /// A refusal "busy" (the hub's link had no room for the answer) is asked again after this long: a CAN hub's
  /// queues drain in a few ms at 1 Mbit/s, and a slow host's in tens.
  std::uint64_t busy_retry_us = 100000;
};

/// The command in flight.
struct Attempts {
  Command command = Command::kTimeSync;
  proto::MsgId msg = proto::MsgId::kTimeSync;
  std::vector<std::uint8_t> seqs;  ///< every attempt's link seq: an answer to an earlier attempt also counts
  std::uint64_t sent_us = 0;       ///< host time of the latest attempt
  std::uint64_t deadline_us = 0;
  std::uint32_t attempts = 0;
};

class CommandChannel {
 public:
  explicit CommandChannel(CommandPolicy policy) : policy_(policy) {}

  /// Forgets the queue and the command in flight (a new connection, or none).
  void clear();
  /// Queues a command behind the others, or ahead of them.
  void enqueue(Command c) { queue_.push_back(c); }
  void enqueue_first(Command c) { queue_.push_front(c); }
  /// Whether the command is queued or in flight.
  [[nodiscard]] bool pending(Command c) const;
  /// The command to send now (taken off the queue); nullopt while one is in flight or none is queued.
  [[nodiscard]] std::optional<Command> next();

  /// One attempt of `c` went out as `msg` with link sequence `seq` (nullopt: the send failed; it times out like a
  /// lost one). A command other than the one in flight starts afresh.
  void sent(Command c, proto::MsgId msg, std::optional<std::uint8_t> seq, std::uint64_t now_us);

  enum class Due : std::uint8_t { kNothing, kResend, kGiveUp };
  /// At the deadline of the command in flight: send it again while attempts are left, else give up (take()).
  [[nodiscard]] Due due(std::uint64_t now_us) const;
  [[nodiscard]] const std::optional<Attempts>& in_flight() const noexcept { return in_flight_; }
  /// The command in flight, no longer in flight.
  [[nodiscard]] std::optional<Attempts> take();
  /// An Ack or Nack to `msg` with `seq`: the command in flight it answers, taken; nullopt for a stray answer (to a
  /// command given up on, or to another host's).
  [[nodiscard]] std::optional<Attempts> answer(proto::MsgId msg, std::uint8_t seq);

  /// Whether a command answered after these attempts may be tried again.
  [[nodiscard]] bool may_retry(const Attempts& a) const noexcept { return a.attempts <= policy_.retries; }
  /// Puts an answered command back in flight, to be sent again now (the caller sends it).
  void resume(Attempts a) { in_flight_ = std::move(a); }
  /// Puts an answered command back in flight to be sent again after the busy pause (due() says when).
  void resume_after_busy(Attempts a, std::uint64_t now_us);

 private:
  CommandPolicy policy_;
  std::deque<Command> queue_;
  std::optional<Attempts> in_flight_;
};

}  // namespace legcal::session
