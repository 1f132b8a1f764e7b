#include "legcal/session/command_channel.hpp"

#include <algorithm>

namespace legcal::session {

void CommandChannel::clear() {
  queue_.clear();
  in_flight_.reset();
}

bool CommandChannel::pending(Command c) const {
  return std::find(queue_.begin(), queue_.end(), c) != queue_.end() || (in_flight_ && in_flight_->command == c);
}

std::optional<Command> CommandChannel::next() {
  if (in_flight_ || queue_.empty()) {
    return std::nullopt;
  }
  const Command c = queue_.front();
  queue_.pop_front();
  return c;
}

void CommandChannel::sent(Command c, proto::MsgId msg, std::optional<std::uint8_t> seq, std::uint64_t now_us) {
  if (!in_flight_ || in_flight_->command != c) {
    in_flight_ = Attempts{};
    in_flight_->command = c;
    in_flight_->msg = msg;
  }
  Attempts& a = *in_flight_;
  ++a.attempts;
  a.sent_us = now_us;
  a.deadline_us = now_us + 1000ULL * policy_.timeout_ms;
  if (seq) {
    a.seqs.push_back(*seq);
  }
}

CommandChannel::Due CommandChannel::due(std::uint64_t now_us) const {
  if (!in_flight_ || now_us < in_flight_->deadline_us) {
    return Due::kNothing;
  }
  return may_retry(*in_flight_) ? Due::kResend : Due::kGiveUp;
}

std::optional<Attempts> CommandChannel::take() {
  std::optional<Attempts> a = std::move(in_flight_);
  in_flight_.reset();
  return a;
}

std::optional<Attempts> CommandChannel::answer(proto::MsgId msg, std::uint8_t seq) {
  if (!in_flight_ || in_flight_->msg != msg ||
      std::find(in_flight_->seqs.begin(), in_flight_->seqs.end(), seq) == in_flight_->seqs.end()) {
    return std::nullopt;
  }
  return take();
}

void CommandChannel::resume_after_busy(Attempts a, std::uint64_t now_us) {
  a.deadline_us = now_us + policy_.busy_retry_us;
  in_flight_ = std::move(a);
}

}  // namespace legcal::session
