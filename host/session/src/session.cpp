#include "legcal/session/session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace legcal::session {

using nlohmann::ordered_json;

const char* to_string(OpState s) noexcept {
  switch (s) {
    case OpState::kIdle: return "idle";
    case OpState::kCollecting: return "collecting";
    case OpState::kSolving: return "solving";
    case OpState::kPushing: return "pushing";
    case OpState::kVerifying: return "verifying";
    case OpState::kDone: return "done";
    case OpState::kFailed: return "failed";
  }
  return "unknown";
}

namespace {

double ms_between(std::uint64_t from_us, std::uint64_t to_us) {
  return from_us == 0 || to_us < from_us ? -1.0 : static_cast<double>(to_us - from_us) / 1000.0;
}

}  // namespace

Session::Session(std::uint64_t serial, SessionConfig config, std::unique_ptr<Solver> solver, const HistoryStore* store)
    : serial_(serial),
      config_(std::move(config)),
      solver_(std::move(solver)),
      commands_(CommandPolicy{config_.command_timeout_ms, config_.command_retries}),
      window_(config_.excitation_target, config_.pipeline.gate.max_2sigma_m, config_.max_interpolated_gap),
      drift_(config_.drift_watch),
      history_(serial_, store, config_.history_limit) {
  if (!history_.load_warning().empty()) {
    last_log_ = history_.load_warning();
  }
  next_op_id_ = history_.next_op_id();
  device_record_ = history_.current_record();
}

void Session::changed_locked() {
  ++change_;
  cv_.notify_all();
}

bool Session::connected() const {
  const std::lock_guard<std::mutex> lock(mu_);
  return link_ != nullptr;
}

std::optional<proto::DeviceInfo> Session::device_info() const {
  const std::lock_guard<std::mutex> lock(mu_);
  return info_;
}

void Session::attach(link::Link* link, const proto::DeviceInfo& info, std::uint64_t now_us) {
  const std::lock_guard<std::mutex> lock(mu_);
  link_ = link;
  link_name_ = link->describe();
  info_ = info;
  ++connections_;
  streaming_ = false;
  commands_.clear();
  commands_.enqueue(Command::kReadRecord);
  commands_.enqueue(Command::kStartStream);
  ingest_.restart_link(link != nullptr ? link->stats().lost_packets : 0);
  drift_.rearm();  // the suit may have been refitted while unplugged: the warm-up again
  clock_.reset();
  next_time_sync_us_ = now_us;
  start_stream_retry_us_ = 0;
  history_.set_device(info);
  if (op_state_ == OpState::kCollecting) {
    restart_window_locked("device reconnected");
  } else if (pending_start_ || (config_.calibrate_on_connect && op_state_ != OpState::kSolving)) {
    // A requested calibration keeps its window length and push choice; plug-in calibration takes the config's.
    if (!pending_start_) {
      op_id_ = next_op_id_++;
      op_kind_ = "calibration";
      op_push_ = config_.auto_push;
      op_window_s_ = config_.window_s;
      last_outcome_.reset();
    }
    pending_start_ = false;
    op_state_ = OpState::kCollecting;
    window_.reset_restarts();
    restart_window_locked("");
  }
  save_locked();
  changed_locked();
}

void Session::detach(std::uint64_t now_us, const std::string& why) {
  const std::lock_guard<std::mutex> lock(mu_);
  if (link_ != nullptr) {
    link_stats_ = link_->stats();
  }
  link_ = nullptr;
  streaming_ = false;
  commands_.clear();
  last_disconnect_ = why;
  if (op_state_ == OpState::kPushing || op_state_ == OpState::kVerifying) {
    finish_locked(OpState::kFailed, "disconnected", "device went away during the push: " + why, now_us);
  }
  changed_locked();
}

void Session::send_locked(Command c, std::uint64_t now_us) {
  if (link_ == nullptr) {
    return;
  }
  Expected<std::uint8_t, link::LinkFailure> seq = link::fail(link::LinkError::kNotOpen, "");
  proto::MsgId cmd = proto::MsgId::kGetLeverArms;
  switch (c) {
    case Command::kReadRecord:
    case Command::kVerify:
      received_record_.reset();
      received_record_bytes_.clear();
      seq = link_->send(proto::GetLeverArms{});
      break;
    case Command::kStartStream:
      cmd = proto::MsgId::kStartStream;
      seq = link_->send(proto::StartStream{});
      break;
    case Command::kTimeSync:
      cmd = proto::MsgId::kTimeSync;
      seq = link_->send(proto::TimeSync{link::unix_now_us()});
      break;
    case Command::kPush:
      cmd = proto::MsgId::kSetLeverArms;
      seq = link_->send(proto::SetLeverArms{*pushing_});
      break;
  }
  if (seq) {
    commands_.sent(c, cmd, *seq, now_us);
  } else {
    commands_.sent(c, cmd, std::nullopt, now_us);
    link_error_ = seq.error().message;  // a failed send times out like a lost one; the poll sees a disconnect
  }
}

void Session::tick(std::uint64_t now_us) {
  std::unique_lock<std::mutex> lock(mu_);
  if (link_ != nullptr) {
    link_stats_ = link_->stats();
  }
  switch (commands_.due(now_us)) {
    case CommandChannel::Due::kResend: send_locked(commands_.in_flight()->command, now_us); break;
    case CommandChannel::Due::kGiveUp:
      complete_locked(*commands_.take(), Answer::kTimeout, nullptr, nullptr, now_us);
      break;
    case CommandChannel::Due::kNothing: break;
  }
  if (solver_ != nullptr && op_state_ == OpState::kSolving) {
    auto out = solver_->poll();
    if (out) {
      on_solved_locked(std::move(*out), now_us);
    }
  }
  if (pending_solve_) {
    pending_solve_ = false;
    if (op_state_ == OpState::kCollecting) {
      begin_solve_locked(now_us, "requested");
    }
  }
  if (link_ == nullptr) {
    return;
  }
  // A link without a notion of connection (CAN) does not say when the hub rebooted or was swapped: a stream that
  // goes silent is asked for again (the record re-read first, it may have changed), and the window starts over.
  constexpr std::uint64_t kStreamSilenceUs = 1500000;
  if (streaming_ && last_stream_rx_us_ != 0 && now_us > last_stream_rx_us_ + kStreamSilenceUs) {
    streaming_ = false;
    ++stream_restarts_;
    link_error_ = "stream silent for 1.5 s: asking for it again";
    commands_.enqueue(Command::kReadRecord);
    commands_.enqueue(Command::kStartStream);
    ingest_.restart_stream();
    clock_.reset();
    if (op_state_ == OpState::kCollecting) {
      restart_window_locked("stream went silent");
    }
    changed_locked();
  }
  if (!streaming_ && start_stream_retry_us_ != 0 && now_us >= start_stream_retry_us_) {
    start_stream_retry_us_ = 0;
    commands_.enqueue(Command::kStartStream);
  }
  if (streaming_ && now_us >= next_time_sync_us_ && !commands_.pending(Command::kTimeSync)) {
    commands_.enqueue(Command::kTimeSync);
    next_time_sync_us_ = now_us + 1000ULL * config_.time_sync_interval_ms;
  }
  if (const auto c = commands_.next()) {
    send_locked(*c, now_us);
  }
}

void Session::on_packet(const link::Packet& p, std::uint64_t now_us) {
  const std::lock_guard<std::mutex> lock(mu_);
  if (!taps_.empty()) {
    std::vector<std::uint8_t> frame;
    p.to_frame(&frame);
    for (const auto& tap : taps_) {
      const std::lock_guard<std::mutex> tl(tap->mu);
      if (tap->frames.size() >= tap->max_queued) {
        ++tap->dropped;
        continue;
      }
      tap->frames.emplace_back(p.rx_us, frame);
      tap->cv.notify_one();
    }
  }
  switch (p.id) {
    case proto::MsgId::kSampleFrame: {
      const auto s = link::decode<proto::SampleFrame>(p);
      if (!s) {
        ++bad_messages_;
        return;
      }
      last_stream_rx_us_ = now_us;
      on_sample_locked(*s, now_us);
      return;
    }
    case proto::MsgId::kAck:
    case proto::MsgId::kNack: {
      proto::MsgId cmd{};
      std::uint8_t seq = 0;
      std::optional<proto::Ack> ack;
      std::optional<proto::Nack> nack;
      if (p.id == proto::MsgId::kAck) {
        auto a = link::decode<proto::Ack>(p);
        if (!a) {
          ++bad_messages_;
          return;
        }
        ack = *a;
        cmd = a->command;
        seq = a->command_seq;
      } else {
        auto n = link::decode<proto::Nack>(p);
        if (!n) {
          ++bad_messages_;
          return;
        }
        nack = *n;
        cmd = n->command;
        seq = n->command_seq;
      }
      const std::optional<Attempts> answered = commands_.answer(cmd, seq);
      if (!answered) {
        ++stray_answers_;  // an answer to a command given up on, or to another host's
        return;
      }
      complete_locked(*answered, ack ? Answer::kAck : Answer::kNack, ack ? &*ack : nullptr, nack ? &*nack : nullptr,
                      now_us);
      return;
    }
    case proto::MsgId::kLeverArms: {
      const auto payload = p.payload();
      const std::size_t n = std::min(payload.size(), proto::kLeverArmsSize);
      received_record_bytes_.assign(payload.begin(), payload.begin() + n);
      const auto r = link::decode<proto::LeverArms>(p);
      if (r) {
        received_record_ = *r;
      } else {
        received_record_.reset();
        ++bad_messages_;
      }
      return;
    }
    case proto::MsgId::kDeviceInfo: {
      const auto d = link::decode<proto::DeviceInfo>(p);
      if (d && d->serial == serial_) {
        info_ = *d;
      } else {
        ++bad_messages_;
      }
      return;
    }
    case proto::MsgId::kEvent: ++events_; return;
    case proto::MsgId::kLog: {
      const auto l = link::decode<proto::Log>(p);
      if (l) {
        last_log_.assign(l->text.data(), std::min<std::size_t>(l->text_len, proto::kMaxLogText));
      }
      return;
    }
    default: return;
  }
}

void Session::complete_locked(const Attempts& o, Answer a, const proto::Ack* ack, const proto::Nack* nack,
                              std::uint64_t now_us) {
  switch (o.command) {
    case Command::kReadRecord:
      if (a == Answer::kAck && received_record_) {
        device_record_ = *received_record_;
        history_.set_current(*device_record_);
        save_locked();
      } else {
        (void)retry_when_busy_locked(o, a, nack, now_us);
      }
      break;
    case Command::kStartStream:
      if (a == Answer::kAck) {
        streaming_ = true;
        last_stream_rx_us_ = now_us;
      } else {
        start_stream_retry_us_ = now_us + 1000000ULL;
        link_error_ = a == Answer::kNack ? std::string("StartStream nacked: ") + nack_text(nack->reason)
                                         : "StartStream not answered";
      }
      break;
    case Command::kTimeSync:
      if (a == Answer::kAck) {
        (void)clock_.add(o.sent_us, now_us, ack->hub_time_us);
      }
      break;
    case Command::kPush:
      if (a == Answer::kAck) {
        t_acked_us_ = now_us;
        op_state_ = OpState::kVerifying;
        commands_.enqueue_first(Command::kVerify);
      } else if (a == Answer::kNack &&
                 (nack->reason == proto::NackReason::kBusy || nack->reason == proto::NackReason::kStorageFailure) &&
                 commands_.may_retry(o)) {
        // Transient on the hub's side: the same record again, as after a timeout.
        commands_.resume(o);
        send_locked(Command::kPush, now_us);
      } else if (a == Answer::kNack) {
        finish_locked(OpState::kFailed, "nack",
                      std::string("hub refused SetLeverArms: ") + nack_text(nack->reason) +
                          (nack->reason == proto::NackReason::kOutOfRange ? ", " + bounds_text(nack->detail) : "") +
                          " (detail " + std::to_string(nack->detail) + ", after " + std::to_string(o.attempts) +
                          " attempts)",
                      now_us);
      } else {
        finish_locked(OpState::kFailed, "timeout",
                      "no answer to SetLeverArms after " + std::to_string(o.attempts) + " attempts", now_us);
      }
      break;
    case Command::kVerify:
      if (retry_when_busy_locked(o, a, nack, now_us)) {
        // asked again once the hub's queues had time to drain
      } else if (a == Answer::kAck && received_record_bytes_ == pushing_bytes_) {
        device_record_ = *pushing_;
        history_.set_current(*device_record_);
        drift_.arm(*device_record_, info_ && info_->sample_rate_hz > 0 ? info_->sample_rate_hz : 100.0);
        finish_locked(OpState::kDone, "verified", "", now_us);
      } else if (a == Answer::kAck && received_record_bytes_.empty() && commands_.may_retry(o)) {
        // The Ack came but the LeverArms record before it did not (lost or damaged on the wire): that is no
        // evidence of a mismatch, so read back again, as after a timeout.
        commands_.resume(o);
        send_locked(Command::kVerify, now_us);
      } else if (a == Answer::kAck) {
        finish_locked(OpState::kFailed, "readback_mismatch",
                      received_record_bytes_.empty() ? std::string("GetLeverArms was acked without a LeverArms record")
                                                     : "GetLeverArms returned " + io::to_hex(received_record_bytes_) +
                                                           ", pushed " + io::to_hex(pushing_bytes_),
                      now_us);
      } else {
        finish_locked(OpState::kFailed, "verify_failed",
                      a == Answer::kNack ? std::string("GetLeverArms nacked: ") + nack_text(nack->reason)
                                         : "no answer to GetLeverArms",
                      now_us);
      }
      break;
  }
  changed_locked();
}

bool Session::retry_when_busy_locked(const Attempts& o, Answer a, const proto::Nack* nack, std::uint64_t now_us) {
  if (a != Answer::kNack || nack->reason != proto::NackReason::kBusy || !commands_.may_retry(o)) {
    return false;
  }
  commands_.resume_after_busy(o, now_us);  // tick() sends it again at the deadline, as after a timeout
  return true;
}

void Session::on_sample_locked(const proto::SampleFrame& s, std::uint64_t now_us) {
  const double rate_hz = info_ && info_->sample_rate_hz > 0 ? info_->sample_rate_hz : 100.0;
  const SampleStep step = ingest_.push(
      s, rate_hz, link_ != nullptr ? std::optional<std::uint64_t>(link_->stats().lost_packets) : std::nullopt);
  if (!step.take) {
    return;
  }
  if (op_state_ != OpState::kCollecting) {
    drift_sample_locked(s, step.time_jump ? 1U : step.missing);
  }
  if (op_state_ != OpState::kCollecting || !info_) {
    return;
  }
  ImuRows rows{};
  const bool needs_hub_quat = config_.pipeline.orientation != host::OrientationSource::kSmoothed;
  if (!sample_rows(s, *info_, needs_hub_quat, &rows)) {
    ++unusable_samples_;
    return;  // seen by the next usable sample as a gap in the window
  }
  if (step.time_jump && !window_.empty()) {
    restart_window_locked("hub clock jumped");
  }
  const WindowAssembler::Added added = window_.add(s.timestamp_us, rows, rate_hz);
  if (added.kind == WindowAssembler::Added::Kind::kGapTooLong) {
    const std::string& cause = ingest_.last_gap_cause();
    restart_window_locked(std::to_string(added.missing) + " samples missing" +
                          (cause.empty() ? std::string() : " (" + cause + ")"));
    (void)window_.add(s.timestamp_us, rows, rate_hz);  // the first of the new window
    return;
  }
  if (added.kind != WindowAssembler::Added::Kind::kAppended) {
    return;
  }
  if (added.meter_updated) {
    changed_locked();
  }
  const double elapsed = window_.elapsed_s();
  const ExcitationReport& x = window_.excitation();
  const bool meter_ok = x.available ? x.sufficient() : true;
  if (elapsed >= op_window_s_ && meter_ok) {
    begin_solve_locked(now_us, "window_complete");
  } else if (elapsed >= std::max(config_.max_window_s, op_window_s_)) {
    begin_solve_locked(now_us, "max_window");
  }
}

void Session::drift_sample_locked(const proto::SampleFrame& s, std::uint32_t missing) {
  const auto report = drift_.on_sample(s, missing, static_cast<double>(link::unix_now_us()) * 1e-6);
  if (!report) {
    return;
  }
  last_log_ = "drift watch: IMU " + (*report)["imu"].get<std::string>() + " moved " +
              std::to_string(static_cast<int>(std::lround((*report)["distance_mm"].get<double>()))) +
              " mm on its segment (policy " + to_string(drift_.policy()) + ")";
  history_.append_drift_report(*report);
  save_locked();
  if (drift_.policy() == DriftPolicy::kRecalibrate && op_state_ != OpState::kSolving &&
      op_state_ != OpState::kPushing && op_state_ != OpState::kVerifying) {
    start_calibration_locked(0.0, config_.auto_push);
  }
  changed_locked();
}

void Session::restart_window_locked(const std::string& why) {
  window_.restart(info_, serial_, why);
  changed_locked();
}

void Session::begin_solve_locked(std::uint64_t now_us, const char* trigger) {
  t_complete_us_ = now_us;
  t_solved_us_ = 0;
  t_acked_us_ = 0;
  op_trigger_ = trigger;
  op_frames_ = window_.frames();
  op_elapsed_s_ = window_.elapsed_s();
  op_excitation_ = window_.final_excitation();
  op_state_ = OpState::kSolving;
  solved_.reset();
  solver_->submit(window_.take());
  changed_locked();
}

void Session::on_solved_locked(SolveOutput out, std::uint64_t now_us) {
  t_solved_us_ = now_us;
  solved_ = std::move(out);
  if (!solved_->input_ok) {
    finish_locked(OpState::kFailed, "solve_failed", solved_->error, now_us);
    return;
  }
  const calib::CalibResult<double>& r = solved_->result.result;
  if (!r.ok()) {
    finish_locked(OpState::kFailed, "not_ok",
                  std::string("calibration status ") + calib::to_string(r.status) + ": not pushed", now_us);
    return;
  }
  if (!solved_->result.gate.ok()) {
    // Only a result whose every joint the gate calls ok goes to the hub (calib/gate.hpp); the verdicts are in the
    // history entry.
    const calib::GateResult<double>& g = solved_->result.gate;
    finish_locked(OpState::kFailed, "not_ok",
                  std::string("gate: hip ") + calib::to_string(g.hip.verdict) + " (" + calib::to_string(g.hip.reason) +
                      "), knee " + calib::to_string(g.knee.verdict) + " (" + calib::to_string(g.knee.reason) +
                      "): not pushed",
                  now_us);
    return;
  }
  const std::uint32_t gen = next_generation_locked() - 1;
  const auto created = static_cast<std::uint32_t>(link::unix_now_us() / 1000000ULL);
  if (!op_push_) {
    unpushed_ = make_record(solved_->result, gen + 1, created);  // in the history, for a later `legcal push`
    finish_locked(OpState::kDone, "solved", "not pushed (push disabled)", now_us);
    return;
  }
  if (op_trigger_ == "max_window" && op_excitation_.available && !op_excitation_.sufficient()) {
    // A window that never met the excitation target is solved (the result is kept in the history) but not put on
    // the device automatically: the solver's own checks cannot tell a poorly excited window from a good one
    // reliably enough to overwrite lever arms the suit already has. `legcal push` sends it on purpose.
    char text[160];
    std::snprintf(text, sizeof text,
                  "excitation stayed below the target for max_window_s (hip %.2f, knee %.2f < %.2f): not pushed",
                  op_excitation_.hip.score, op_excitation_.knee.score, config_.excitation_target);
    unpushed_ = make_record(solved_->result, gen + 1, created);
    finish_locked(OpState::kDone, "low_excitation", text, now_us);
    return;
  }
  const proto::LeverArms rec = make_record(solved_->result, gen + 1, created);
  if (const std::uint16_t v = proto::first_out_of_bounds(rec); v != 0) {
    // The hub would Nack it too; saying so here names the vector and keeps the device's record untouched.
    finish_locked(OpState::kFailed, "out_of_bounds", bounds_text(v) + ": not pushed", now_us);
    return;
  }
  begin_push_locked(rec, now_us);
}

std::uint32_t Session::next_generation_locked() const {
  return std::max(device_record_ ? device_record_->generation : 0U, history_.last_generation()) + 1;
}

void Session::begin_push_locked(const proto::LeverArms& rec, std::uint64_t now_us) {
  pushing_ = rec;
  pushing_bytes_ = encode_record(rec);
  history_.set_last_generation(rec.generation);
  if (link_ == nullptr) {
    finish_locked(OpState::kFailed, "disconnected", "device not connected: not pushed (use `legcal push` later)",
                  now_us);
    return;
  }
  op_state_ = OpState::kPushing;
  commands_.enqueue_first(Command::kPush);
  changed_locked();
}

void Session::finish_locked(OpState final_state, const std::string& outcome, const std::string& message,
                            std::uint64_t now_us) {
  op_state_ = final_state;
  ordered_json e;
  e["op"] = op_id_;
  e["kind"] = op_kind_;
  e["finished_unix_s"] = static_cast<double>(link::unix_now_us()) * 1e-6;
  e["outcome"] = outcome;
  e["ok"] = outcome == "verified" || outcome == "solved";
  e["message"] = message;
  if (op_kind_ == "calibration") {
    e["trigger"] = op_trigger_;
    e["window_s"] = op_elapsed_s_;
    e["frames"] = op_frames_;
    e["window_restarts"] = window_.restarts();
    // What the window lost on the way: restarts (a long gap, a hub restart, a clock jump) and the samples filled
    // in or skipped; a calibration never ends without saying so.
    e["dropped"] = {{"window_restarts", window_.restarts()},
                    {"last_restart_reason", window_.last_restart_reason()},
                    {"interpolated_samples", window_.interpolated()},
                    {"unusable_samples", unusable_samples_},
                    {"time_jumps", ingest_.counters().time_jumps}};
    e["excitation"] = {{"hip", op_excitation_.hip.score}, {"knee", op_excitation_.knee.score}};
  }
  const bool pushed = pushing_.has_value() &&
                      (final_state == OpState::kDone || outcome == "nack" || outcome == "timeout" ||
                       outcome == "readback_mismatch" || outcome == "verify_failed" || outcome == "disconnected");
  e["pushed"] = pushed && link_ != nullptr;
  e["acked"] = t_acked_us_ != 0;
  e["verified"] = outcome == "verified";
  if (pushing_) {
    e["record"] = record_to_json(*pushing_);
  } else if (unpushed_) {
    e["record"] = record_to_json(*unpushed_);
  }
  unpushed_.reset();
  e["latency_ms"] = {{"solve", ms_between(t_complete_us_, t_solved_us_)},
                     {"acked", ms_between(t_complete_us_, t_acked_us_)},
                     {"verified", outcome == "verified" ? ms_between(t_complete_us_, now_us) : -1.0}};
  if (solved_ && solved_->input_ok) {
    e["result"] = solved_->json;
    const calib::GateResult<double>& g = solved_->result.gate;
    e["verdict"] = {{"hip", calib::to_string(g.hip.verdict)},
                    {"hip_reason", calib::to_string(g.hip.reason)},
                    {"knee", calib::to_string(g.knee.verdict)},
                    {"knee_reason", calib::to_string(g.knee.reason)}};
  } else if (op_kind_ == "calibration") {
    e["verdict"] = {{"hip", "not_solved"}, {"hip_reason", outcome}, {"knee", "not_solved"}, {"knee_reason", outcome}};
  }
  history_.append(e);
  last_outcome_ = e;
  pushing_.reset();
  save_locked();
  changed_locked();
}

void Session::save_locked() {
  std::string error;
  if (!history_.save(&error)) {
    last_log_ = "cannot save state: " + error;
  }
}

// --- control ---------------------------------------------------------------------------------------------------

std::uint64_t Session::start_calibration(double window_s, bool push) {
  const std::lock_guard<std::mutex> lock(mu_);
  start_calibration_locked(window_s, push);
  return op_id_;
}

void Session::start_calibration_locked(double window_s, bool push) {
  op_id_ = next_op_id_++;
  op_kind_ = "calibration";
  op_push_ = push;
  op_window_s_ = window_s > 0.0 ? window_s : config_.window_s;
  window_.reset_restarts();
  last_outcome_.reset();
  pushing_.reset();
  solved_.reset();
  t_acked_us_ = 0;
  if (link_ == nullptr) {
    pending_start_ = true;
    op_state_ = OpState::kIdle;
  } else {
    op_state_ = OpState::kCollecting;
    restart_window_locked("");
  }
  drift_.disarm();  // the lever arms are being replaced: watched again once the new ones are verified
  changed_locked();
}

bool Session::solve_now(std::string* why) {
  const std::lock_guard<std::mutex> lock(mu_);
  if (op_state_ != OpState::kCollecting) {
    *why = std::string("no window is collecting (state ") + to_string(op_state_) + ")";
    return false;
  }
  pending_solve_ = true;
  return true;
}

std::uint64_t Session::push_latest(std::string* why) {
  const std::lock_guard<std::mutex> lock(mu_);
  if (link_ == nullptr) {
    *why = "device not connected";
    return 0;
  }
  if (op_state_ == OpState::kCollecting || op_state_ == OpState::kSolving || op_state_ == OpState::kPushing ||
      op_state_ == OpState::kVerifying) {
    *why = std::string("busy: ") + to_string(op_state_);
    return 0;
  }
  std::optional<proto::LeverArms> rec = history_.latest_ok_record();
  if (rec) {
    if (const std::uint16_t v = proto::first_out_of_bounds(*rec); v != 0) {
      *why = "latest solved result is out of physical bounds (" + bounds_text(v) + ")";
      return 0;
    }
    rec->generation = next_generation_locked();
    rec->created_unix_s = static_cast<std::uint32_t>(link::unix_now_us() / 1000000ULL);
    op_id_ = next_op_id_++;
    op_kind_ = "push";
    last_outcome_.reset();
    solved_.reset();
    t_complete_us_ = link::mono_now_us();
    t_solved_us_ = 0;
    t_acked_us_ = 0;
    begin_push_locked(*rec, t_complete_us_);
    return op_id_;
  }
  *why = "no ok result in the history to push";
  return 0;
}

void Session::cancel() {
  const std::lock_guard<std::mutex> lock(mu_);
  pending_start_ = false;
  if (op_state_ == OpState::kCollecting || op_state_ == OpState::kSolving) {
    window_.discard();
    op_state_ = OpState::kIdle;
    ordered_json e = {{"op", op_id_}, {"kind", op_kind_}, {"outcome", "cancelled"}, {"ok", false}};
    last_outcome_ = e;
  }
  changed_locked();
}

std::uint64_t Session::wait_change(std::uint64_t seen, int timeout_ms) const {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return change_ != seen; });
  return change_;
}

ordered_json Session::progress_locked() const {
  ordered_json j;
  j["op"] = op_id_;
  j["kind"] = op_kind_;
  j["state"] = to_string(op_state_);
  j["window_s"] = op_window_s_;
  j["max_window_s"] = std::max(config_.max_window_s, op_window_s_);
  const bool collecting = op_state_ == OpState::kCollecting;
  j["elapsed_s"] = collecting ? window_.elapsed_s() : op_elapsed_s_;
  j["frames"] = collecting ? window_.frames() : op_frames_;
  j["window_restarts"] = window_.restarts();
  j["last_restart_reason"] = window_.last_restart_reason();
  j["push"] = op_push_;
  j["excitation"] = excitation_to_json(window_.excitation(), config_.excitation_target);
  j["waiting_for_device"] = pending_start_;
  if (last_outcome_ && (*last_outcome_)["op"] == op_id_) {
    j["outcome"] = *last_outcome_;
  }
  return j;
}

ordered_json Session::status() const {
  const std::lock_guard<std::mutex> lock(mu_);
  ordered_json j;
  j["serial"] = serial_text(serial_);
  j["connected"] = link_ != nullptr;
  j["link"] = link_name_;
  j["streaming"] = streaming_;
  j["connections"] = connections_;
  j["last_disconnect"] = last_disconnect_;
  j["link_error"] = link_error_;
  if (info_) {
    j["device"] = device_info_to_json(*info_);
  }
  const IngestCounters& in = ingest_.counters();
  j["ingest"] = {{"samples", in.samples},
                 {"lost", in.lost},
                 {"lost_overrun", in.lost_overrun},
                 {"lost_link", in.lost_link},
                 {"lost_unsent", in.lost_unsent},
                 {"interpolated", window_.interpolated()},
                 {"time_jumps", in.time_jumps},
                 {"late", in.late},
                 {"unusable", unusable_samples_},
                 {"bad_messages", bad_messages_},
                 {"stray_answers", stray_answers_},
                 {"events", events_},
                 {"stream_restarts", stream_restarts_}};
  j["link_stats"] = link_stats_to_json(link_stats_);
  j["time_sync"] = time_sync_to_json(clock_);
  j["operation"] = progress_locked();
  j["current"] = device_record_ ? record_to_json(*device_record_) : ordered_json(nullptr);
  j["last_log"] = last_log_;
  j["drift"] = drift_.to_json();
  return j;
}

ordered_json Session::show() const {
  const std::lock_guard<std::mutex> lock(mu_);
  ordered_json j;
  j["serial"] = serial_text(serial_);
  j["connected"] = link_ != nullptr;
  j["current"] = device_record_ ? record_to_json(*device_record_) : ordered_json(nullptr);
  j["history"] = history_.entries();
  return j;
}

ordered_json Session::operation(std::uint64_t id) const {
  const std::lock_guard<std::mutex> lock(mu_);
  if (id == op_id_) {
    return progress_locked();
  }
  if (const auto h = history_.find(id)) {
    return ordered_json{{"op", id}, {"state", (*h)["ok"].get<bool>() ? "done" : "failed"}, {"outcome", *h}};
  }
  return nullptr;
}

void Session::add_tap(const std::shared_ptr<FrameTap>& tap) {
  const std::lock_guard<std::mutex> lock(mu_);
  taps_.push_back(tap);
}

void Session::remove_tap(const std::shared_ptr<FrameTap>& tap) {
  const std::lock_guard<std::mutex> lock(mu_);
  taps_.erase(std::remove(taps_.begin(), taps_.end(), tap), taps_.end());
}

}  // namespace legcal::session
