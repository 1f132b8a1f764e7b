#include "legcal/session/session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <future>
#include <limits>
#include <sstream>

#include <sched.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include "legcal/io/file.hpp"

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

// A GetLeverArms Nacked busy (the hub's link had no room for the record) is asked again after this long: a CAN
// hub's queues drain in a few ms at 1 Mbit/s, and a slow host's in tens.
constexpr std::uint64_t kBusyRetryUs = 100000;

const char* nack_text(proto::NackReason r) {
  switch (r) {
    case proto::NackReason::kUnknownCommand: return "unknown_command";
    case proto::NackReason::kBadPayload: return "bad_payload";
    case proto::NackReason::kBadRecordCrc: return "bad_record_crc";
    case proto::NackReason::kOutOfRange: return "out_of_range";
    case proto::NackReason::kInvalidState: return "invalid_state";
    case proto::NackReason::kBusy: return "busy";
    case proto::NackReason::kStorageFailure: return "storage_failure";
    case proto::NackReason::kUnsupportedVersion: return "unsupported_version";
    case proto::NackReason::kInternalError: return "internal_error";
  }
  return "unknown";
}

/// What proto::first_out_of_bounds found, in words.
std::string bounds_text(std::uint16_t v) {
  static const char* const kNames[] = {"l_mA", "l_mB", "l_nB", "l_nC", "hip_axis_B", "knee_axis_B", "knee_axis_C"};
  if (v == 0 || v > 7) {
    return "out of bounds";
  }
  char text[96];
  if (v <= 4) {
    std::snprintf(text, sizeof text, "lever arm %s is longer than %.2f m", kNames[v - 1],
                  static_cast<double>(proto::kMaxLeverArmNorm_m));
  } else {
    std::snprintf(text, sizeof text, "axis %s is not a unit vector", kNames[v - 1]);
  }
  return text;
}

std::string to_hex(const std::vector<std::uint8_t>& b) {
  static const char* kDigits = "0123456789abcdef";
  std::string s;
  s.reserve(2 * b.size());
  for (const std::uint8_t v : b) {
    s.push_back(kDigits[v >> 4U]);
    s.push_back(kDigits[v & 0xFU]);
  }
  return s;
}

bool from_hex(const std::string& s, std::vector<std::uint8_t>* out) {
  if (s.size() % 2 != 0) {
    return false;
  }
  out->clear();
  for (std::size_t i = 0; i < s.size(); i += 2) {
    unsigned v = 0;
    if (std::sscanf(s.c_str() + i, "%2x", &v) != 1) {
      return false;
    }
    out->push_back(static_cast<std::uint8_t>(v));
  }
  return true;
}

std::vector<std::uint8_t> encode_record(const proto::LeverArms& r) {
  std::vector<std::uint8_t> b(proto::kLeverArmsSize);
  const auto n = proto::encode_payload(r, Span<std::uint8_t>(b));
  b.resize(n ? *n : 0);
  return b;
}

ordered_json vec3(const float* v) {
  return ordered_json::array({v[0], v[1], v[2]});
}

ordered_json nullable_vec3(const float* v) {
  ordered_json a = ordered_json::array();
  for (int i = 0; i < 3; ++i) {
    a.push_back(std::isfinite(v[i]) ? ordered_json(v[i]) : ordered_json(nullptr));
  }
  return a;
}

double ms_between(std::uint64_t from_us, std::uint64_t to_us) {
  return from_us == 0 || to_us < from_us ? -1.0 : static_cast<double>(to_us - from_us) / 1000.0;
}

class PipelineSolver final : public Solver {
 public:
  explicit PipelineSolver(const host::PipelineOptions<double>& o) : options_(o) {}
  void submit(io::Recording rec) override {
    future_ = std::async(std::launch::async, [opt = options_, r = std::move(rec)]() {
      // The solve is batch work: on a host with one free core (a small gateway, the HIL guest's one CPU) it must
      // not starve the connection threads reading the hubs (whose kernel queues overflow within a fraction of a
      // second: hidraw keeps 64 reports, hidapi's libusb backend 30) or a hub process on the same machine. This
      // thread only: SCHED_BATCH and nice 10, so the ingest threads win the CPU whenever they wake.
      sched_param sp{};
      (void)::sched_setscheduler(0, SCHED_BATCH, &sp);
      (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
      SolveOutput out;
      // A thread boundary: an exception escaping here would terminate the daemon, so it becomes a value.
      try {
        auto res = host::run_pipeline<double>(r, opt);
        if (!res) {
          out.error = res.error();
          return out;
        }
        out.input_ok = true;
        out.result = *res;
        out.json = host::result_to_json(out.result, opt);
      } catch (const std::exception& e) {
        out.error = std::string("solver failed: ") + e.what();
      }
      return out;
    });
  }
  std::optional<SolveOutput> poll() override {
    if (!future_.valid() || future_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
      return std::nullopt;
    }
    return future_.get();
  }

 private:
  host::PipelineOptions<double> options_;
  std::future<SolveOutput> future_;
};

}  // namespace

std::unique_ptr<Solver> make_pipeline_solver(const host::PipelineOptions<double>& options) {
  return std::make_unique<PipelineSolver>(options);
}

std::string serial_text(std::uint64_t serial) {
  char buf[20];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(serial));
  return buf;
}

std::string record_hex(const proto::LeverArms& r) {
  return to_hex(encode_record(r));
}

ordered_json record_to_json(const proto::LeverArms& r) {
  ordered_json j;
  j["generation"] = r.generation;
  j["created_unix_s"] = r.created_unix_s;
  j["source"] = r.source == proto::LeverSource::kHost    ? "host"
                : r.source == proto::LeverSource::kOnHub ? "hub"
                                                         : "default";
  j["method"] = r.method <= static_cast<std::uint8_t>(calib::Method::kAuto)
                    ? calib::to_string(static_cast<calib::Method>(r.method))
                    : "unknown";
  j["status"] = r.status <= static_cast<std::uint8_t>(calib::CalibStatus::kOrientationContradictsGyro)
                    ? calib::to_string(static_cast<calib::CalibStatus>(r.status))
                    : "unknown";
  const char* names[] = {"l_mA", "l_mB", "l_nB", "l_nC"};
  ordered_json std_j;
  for (std::size_t i = 0; i < 4; ++i) {
    j[names[i]] = vec3(&r.lever_m[3 * i]);
    std_j[names[i]] = nullable_vec3(&r.std_m[3 * i]);
  }
  j["std"] = std_j;
  j["hip_axis_B"] = vec3(r.hip_axis_B.data());
  j["knee_axis_B"] = vec3(r.knee_axis_B.data());
  j["knee_axis_C"] = vec3(r.knee_axis_C.data());
  j["record_hex"] = record_hex(r);
  return j;
}

ordered_json device_info_to_json(const proto::DeviceInfo& d) {
  ordered_json j;
  j["serial"] = serial_text(d.serial);
  j["hw_version"] = std::to_string(d.hw_version >> 8U) + "." + std::to_string(d.hw_version & 0xFFU);
  j["fw_version"] = std::to_string(d.fw_major) + "." + std::to_string(d.fw_minor) + "." + std::to_string(d.fw_patch);
  j["protocol_version"] = d.protocol_version;
  ordered_json imus = ordered_json::array();
  for (std::size_t i = 0; i < proto::kImuCount; ++i) {
    imus.push_back({{"role", std::string(1, io::kImuLetters[i])},
                    {"chip", static_cast<int>(d.imu_chip[i])},
                    {"port", d.imu_port[i]},
                    {"mag", (d.imu_caps[i] & proto::kCapMag) != 0},
                    {"quat", (d.imu_caps[i] & proto::kCapQuat) != 0}});
  }
  j["imus"] = imus;
  j["sample_rate_hz"] = d.sample_rate_hz;
  j["acc_range_g"] = d.acc_range_g;
  j["gyr_range_dps"] = d.gyr_range_dps;
  j["can_node_id"] = d.can_node_id;
  return j;
}

proto::LeverArms make_record(const host::PipelineResult<double>& pr, std::uint32_t generation,
                             std::uint32_t created_unix_s) {
  const calib::CalibResult<double>& r = pr.result;
  proto::LeverArms rec;
  rec.generation = generation;
  rec.created_unix_s = created_unix_s;
  rec.source = proto::LeverSource::kHost;
  rec.method = static_cast<std::uint8_t>(r.method);
  rec.status = static_cast<std::uint8_t>(r.status);
  const VecN<double, 12> l = r.lever.stacked();
  const VecN<double, 12> s = r.std_m.stacked();
  for (int i = 0; i < 12; ++i) {
    rec.lever_m[static_cast<std::size_t>(i)] = static_cast<float>(l(i));
    // The record's "unobservable" is NaN; the solver's is +inf (or the convention's excluded direction).
    rec.std_m[static_cast<std::size_t>(i)] =
        std::isfinite(s(i)) ? static_cast<float>(s(i)) : std::numeric_limits<float>::quiet_NaN();
  }
  for (int i = 0; i < 3; ++i) {
    rec.hip_axis_B[static_cast<std::size_t>(i)] = static_cast<float>(r.hip_axis_b(i));
    rec.knee_axis_B[static_cast<std::size_t>(i)] = static_cast<float>(r.knee_axis_b(i));
    rec.knee_axis_C[static_cast<std::size_t>(i)] = static_cast<float>(r.knee_axis_c(i));
  }
  return rec;
}

// ---------------------------------------------------------------------------------------------------------------

std::string HistoryStore::path_for(std::uint64_t serial) const {
  return dir_ + "/" + serial_text(serial) + ".json";
}

ordered_json HistoryStore::load(std::uint64_t serial, std::string* warning) const {
  const std::string path = path_for(serial);
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return ordered_json::object();
  }
  std::stringstream ss;
  ss << in.rdbuf();
  ordered_json doc = ordered_json::parse(ss.str(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("history") || !doc["history"].is_array()) {
    const std::string aside = path + ".corrupt";
    std::rename(path.c_str(), aside.c_str());
    if (warning != nullptr) {
      *warning = "state file '" + path + "' does not parse; moved to '" + aside + "'";
    }
    return ordered_json::object();
  }
  return doc;
}

bool HistoryStore::save(std::uint64_t serial, const ordered_json& doc, std::string* error) const {
  ::mkdir(dir_.c_str(), 0750);
  return io::write_text_file_atomic(path_for(serial), doc.dump(2) + "\n", error);
}

// ---------------------------------------------------------------------------------------------------------------

Session::Session(std::uint64_t serial, SessionConfig config, std::unique_ptr<Solver> solver, const HistoryStore* store)
    : serial_(serial),
      config_(std::move(config)),
      solver_(std::move(solver)),
      store_(store),
      meter_(config_.excitation_target),
      drift_(config_.drift_watch) {
  std::string warning;
  if (store_ != nullptr) {
    doc_ = store_->load(serial_, &warning);
  }
  if (!doc_.is_object() || doc_.empty()) {
    doc_ = ordered_json::object();
    doc_["serial"] = serial_text(serial_);
    doc_["history"] = ordered_json::array();
  }
  if (!warning.empty()) {
    last_log_ = warning;
  }
  // The highest operation id on file, so ids stay unique across daemon restarts.
  for (const auto& h : doc_["history"]) {
    if (h.contains("op") && h["op"].is_number_unsigned()) {
      next_op_id_ = std::max(next_op_id_, h["op"].get<std::uint64_t>() + 1);
    }
  }
  if (doc_.contains("current") && doc_["current"].contains("record_hex")) {
    std::vector<std::uint8_t> b;
    if (from_hex(doc_["current"]["record_hex"].get<std::string>(), &b)) {
      auto r = proto::decode_payload<proto::LeverArms>(1, Span<const std::uint8_t>(b));
      if (r) {
        device_record_ = *r;
      }
    }
  }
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
  outstanding_.reset();
  queue_.clear();
  queue_.push_back(Purpose::kReadRecord);
  queue_.push_back(Purpose::kStartStream);
  sample_seq_.reset();
  have_last_sample_ = false;
  lost_packets_seen_ = link != nullptr ? link->stats().lost_packets : 0;
  drift_.rearm();  // the suit may have been refitted while unplugged: the warm-up again
  clock_.reset();
  next_time_sync_us_ = now_us;
  start_stream_retry_us_ = 0;
  doc_["device"] = device_info_to_json(info);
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
    window_restarts_ = 0;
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
  outstanding_.reset();
  queue_.clear();
  last_disconnect_ = why;
  if (op_state_ == OpState::kPushing || op_state_ == OpState::kVerifying) {
    finish_locked(OpState::kFailed, "disconnected", "device went away during the push: " + why, now_us);
  }
  changed_locked();
}

void Session::send_locked(Purpose p, std::uint64_t now_us) {
  if (link_ == nullptr) {
    return;
  }
  Expected<std::uint8_t, link::LinkFailure> seq = link::fail(link::LinkError::kNotOpen, "");
  proto::MsgId cmd = proto::MsgId::kGetLeverArms;
  switch (p) {
    case Purpose::kReadRecord:
    case Purpose::kVerify:
      received_record_.reset();
      received_record_bytes_.clear();
      seq = link_->send(proto::GetLeverArms{});
      break;
    case Purpose::kStartStream:
      cmd = proto::MsgId::kStartStream;
      seq = link_->send(proto::StartStream{});
      break;
    case Purpose::kTimeSync:
      cmd = proto::MsgId::kTimeSync;
      seq = link_->send(proto::TimeSync{link::unix_now_us()});
      break;
    case Purpose::kPush:
      cmd = proto::MsgId::kSetLeverArms;
      seq = link_->send(proto::SetLeverArms{*pushing_});
      break;
  }
  if (!outstanding_ || outstanding_->purpose != p) {
    outstanding_ = Outstanding{};
    outstanding_->purpose = p;
    outstanding_->cmd = cmd;
  }
  Outstanding& o = *outstanding_;
  ++o.attempts;
  o.sent_us = now_us;
  o.deadline_us = now_us + 1000ULL * config_.command_timeout_ms;
  if (seq) {
    o.seqs.push_back(*seq);
  } else {
    link_error_ = seq.error().message;  // a failed send times out like a lost one; the poll sees a disconnect
  }
}

void Session::tick(std::uint64_t now_us) {
  std::unique_lock<std::mutex> lock(mu_);
  if (link_ != nullptr) {
    link_stats_ = link_->stats();
  }
  if (outstanding_ && now_us >= outstanding_->deadline_us) {
    if (outstanding_->attempts <= config_.command_retries) {
      send_locked(outstanding_->purpose, now_us);
    } else {
      complete_locked(Answer::kTimeout, nullptr, nullptr, now_us);
    }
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
    queue_.push_back(Purpose::kReadRecord);
    queue_.push_back(Purpose::kStartStream);
    sample_seq_.reset();
    have_last_sample_ = false;
    clock_.reset();
    if (op_state_ == OpState::kCollecting) {
      restart_window_locked("stream went silent");
    }
    changed_locked();
  }
  if (!streaming_ && start_stream_retry_us_ != 0 && now_us >= start_stream_retry_us_) {
    start_stream_retry_us_ = 0;
    queue_.push_back(Purpose::kStartStream);
  }
  const bool sync_queued = std::find(queue_.begin(), queue_.end(), Purpose::kTimeSync) != queue_.end() ||
                           (outstanding_ && outstanding_->purpose == Purpose::kTimeSync);
  if (streaming_ && now_us >= next_time_sync_us_ && !sync_queued) {
    queue_.push_back(Purpose::kTimeSync);
    next_time_sync_us_ = now_us + 1000ULL * config_.time_sync_interval_ms;
  }
  if (!outstanding_ && !queue_.empty()) {
    const Purpose p = queue_.front();
    queue_.pop_front();
    send_locked(p, now_us);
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
      if (!outstanding_ || outstanding_->cmd != cmd ||
          std::find(outstanding_->seqs.begin(), outstanding_->seqs.end(), seq) == outstanding_->seqs.end()) {
        ++stray_answers_;  // an answer to a command given up on, or to another host's
        return;
      }
      complete_locked(ack ? Answer::kAck : Answer::kNack, ack ? &*ack : nullptr, nack ? &*nack : nullptr, now_us);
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

void Session::complete_locked(Answer a, const proto::Ack* ack, const proto::Nack* nack, std::uint64_t now_us) {
  const Outstanding o = *outstanding_;
  outstanding_.reset();
  switch (o.purpose) {
    case Purpose::kReadRecord:
      if (a == Answer::kAck && received_record_) {
        device_record_ = *received_record_;
        doc_["current"] = record_to_json(*device_record_);
        save_locked();
      } else {
        (void)retry_when_busy_locked(o, a, nack, now_us);
      }
      break;
    case Purpose::kStartStream:
      if (a == Answer::kAck) {
        streaming_ = true;
        last_stream_rx_us_ = now_us;
      } else {
        start_stream_retry_us_ = now_us + 1000000ULL;
        link_error_ = a == Answer::kNack ? std::string("StartStream nacked: ") + nack_text(nack->reason)
                                         : "StartStream not answered";
      }
      break;
    case Purpose::kTimeSync:
      if (a == Answer::kAck) {
        (void)clock_.add(o.sent_us, now_us, ack->hub_time_us);
      }
      break;
    case Purpose::kPush:
      if (a == Answer::kAck) {
        t_acked_us_ = now_us;
        op_state_ = OpState::kVerifying;
        queue_.push_front(Purpose::kVerify);
      } else if (a == Answer::kNack &&
                 (nack->reason == proto::NackReason::kBusy || nack->reason == proto::NackReason::kStorageFailure) &&
                 o.attempts <= config_.command_retries) {
        // Transient on the hub's side: the same record again, as after a timeout.
        outstanding_ = o;
        send_locked(Purpose::kPush, now_us);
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
    case Purpose::kVerify:
      if (retry_when_busy_locked(o, a, nack, now_us)) {
        // asked again once the hub's queues had time to drain
      } else if (a == Answer::kAck && received_record_bytes_ == pushing_bytes_) {
        device_record_ = *pushing_;
        doc_["current"] = record_to_json(*device_record_);
        drift_.arm(*device_record_, info_ && info_->sample_rate_hz > 0 ? info_->sample_rate_hz : 100.0);
        finish_locked(OpState::kDone, "verified", "", now_us);
      } else if (a == Answer::kAck && received_record_bytes_.empty() && o.attempts <= config_.command_retries) {
        // The Ack came but the LeverArms record before it did not (lost or damaged on the wire): that is no
        // evidence of a mismatch, so read back again, as after a timeout.
        outstanding_ = o;
        send_locked(Purpose::kVerify, now_us);
      } else if (a == Answer::kAck) {
        finish_locked(OpState::kFailed, "readback_mismatch",
                      received_record_bytes_.empty() ? std::string("GetLeverArms was acked without a LeverArms record")
                                                     : "GetLeverArms returned " + to_hex(received_record_bytes_) +
                                                           ", pushed " + to_hex(pushing_bytes_),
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

bool Session::retry_when_busy_locked(const Outstanding& o, Answer a, const proto::Nack* nack, std::uint64_t now_us) {
  if (a != Answer::kNack || nack->reason != proto::NackReason::kBusy || o.attempts > config_.command_retries) {
    return false;
  }
  outstanding_ = o;  // tick() sends it again at the deadline, as after a timeout
  outstanding_->deadline_us = now_us + kBusyRetryUs;
  return true;
}

void Session::on_sample_locked(const proto::SampleFrame& s, std::uint64_t now_us) {
  ++samples_;
  const proto::SeqVerdict v = sample_seq_.push(s.sample_seq);
  if (v == proto::SeqVerdict::kDuplicate) {
    return;
  }
  if (v == proto::SeqVerdict::kLate) {
    ++late_samples_;  // older than one already in the window: it cannot go in
    return;
  }
  const double rate_hz = info_ && info_->sample_rate_hz > 0 ? info_->sample_rate_hz : 100.0;
  const double period_us = 1e6 / rate_hz;
  bool time_jump = false;
  std::uint32_t missing_seq = 0;
  if (have_last_sample_) {
    const std::uint32_t dseq = s.sample_seq - last_seq_;
    missing_seq = dseq - 1U;
    lost_samples_ += dseq - 1U;
    attribute_gap_locked(dseq - 1U, s.hub_flags);
    const double dt = static_cast<double>(s.timestamp_us) - static_cast<double>(last_ts_us_);
    const double expected = static_cast<double>(dseq) * period_us;
    // The sample clock must advance by one period per sequence step; otherwise the hub's clock jumped (reset,
    // reboot, a TimeSync applied to the sample clock) and times on either side cannot share a window.
    if (dt <= 0.0 || std::fabs(dt - expected) > 0.5 * period_us) {
      time_jump = true;
      ++time_jumps_;
    }
  }
  have_last_sample_ = true;
  last_seq_ = s.sample_seq;
  last_ts_us_ = s.timestamp_us;
  if (op_state_ != OpState::kCollecting) {
    drift_sample_locked(s, time_jump ? 1U : missing_seq, now_us);
  }
  if (op_state_ != OpState::kCollecting || !info_) {
    return;
  }
  std::array<io::ImuRow, io::kImuCount> row{};
  bool usable = true;
  for (std::size_t i = 0; i < proto::kImuCount; ++i) {
    const proto::ImuSample& m = s.imu[i];
    const std::uint8_t caps = info_->imu_caps[i];
    usable = usable && (m.flags & proto::kImuPresent) != 0 &&
             ((caps & proto::kCapQuat) == 0 || (m.flags & proto::kImuFusionValid) != 0);
    io::ImuRow& r = row[i];
    for (std::size_t k = 0; k < 3; ++k) {
      r.acc_mps2[k] = m.acc_mps2[k];
      r.gyr_rad_s[k] = m.gyr_rad_s[k];
      r.mag_ut[k] = m.mag_ut[k];
    }
    const double qn = std::sqrt(double(m.quat_wxyz[0]) * m.quat_wxyz[0] + double(m.quat_wxyz[1]) * m.quat_wxyz[1] +
                                double(m.quat_wxyz[2]) * m.quat_wxyz[2] + double(m.quat_wxyz[3]) * m.quat_wxyz[3]);
    for (std::size_t k = 0; k < 4; ++k) {
      // Q14 rounding leaves |q| a little off 1; the CSV contract wants unit quaternions.
      r.quat_wxyz[k] = qn > 0.5 ? m.quat_wxyz[k] / qn : (k == 0 ? 1.0 : 0.0);
    }
  }
  if (!usable) {
    ++unusable_samples_;
    return;  // seen by the next usable sample as a gap in the window
  }
  if (time_jump && !window_.t_s.empty()) {
    restart_window_locked("hub clock jumped");
  }
  if (window_.t_s.empty()) {
    window_start_ts_us_ = s.timestamp_us;
    append_row_locked(0.0, row);
    return;
  }
  const double t_s = static_cast<double>(s.timestamp_us - window_start_ts_us_) * 1e-6;
  const double last_t = window_.t_s.back();
  const long steps = std::lround((t_s - last_t) * rate_hz);
  if (steps <= 0) {
    return;
  }
  const auto missing = static_cast<std::uint32_t>(steps - 1);
  if (missing > config_.max_interpolated_gap) {
    restart_window_locked(std::to_string(missing) + " samples missing" +
                          (last_gap_cause_.empty() ? std::string() : " (" + last_gap_cause_ + ")"));
    window_start_ts_us_ = s.timestamp_us;
    append_row_locked(0.0, row);
    return;
  }
  // A short gap: linear interpolation (normalised for the quaternion) keeps the sampling uniform, which the
  // fixed-step filters of the pipeline need.
  for (std::uint32_t k = 1; k <= missing; ++k) {
    const double f = static_cast<double>(k) / static_cast<double>(missing + 1);
    std::array<io::ImuRow, io::kImuCount> mid{};
    for (std::size_t i = 0; i < io::kImuCount; ++i) {
      const io::ImuRow& a = last_row_[i];
      const io::ImuRow& b = row[i];
      double dot = 0.0;
      for (std::size_t c = 0; c < 4; ++c) {
        dot += a.quat_wxyz[c] * b.quat_wxyz[c];
      }
      const double sign = dot < 0.0 ? -1.0 : 1.0;
      double n = 0.0;
      for (std::size_t c = 0; c < 3; ++c) {
        mid[i].acc_mps2[c] = a.acc_mps2[c] + f * (b.acc_mps2[c] - a.acc_mps2[c]);
        mid[i].gyr_rad_s[c] = a.gyr_rad_s[c] + f * (b.gyr_rad_s[c] - a.gyr_rad_s[c]);
        mid[i].mag_ut[c] = a.mag_ut[c] + f * (b.mag_ut[c] - a.mag_ut[c]);
      }
      for (std::size_t c = 0; c < 4; ++c) {
        mid[i].quat_wxyz[c] = a.quat_wxyz[c] + f * (sign * b.quat_wxyz[c] - a.quat_wxyz[c]);
        n += mid[i].quat_wxyz[c] * mid[i].quat_wxyz[c];
      }
      for (std::size_t c = 0; c < 4; ++c) {
        mid[i].quat_wxyz[c] /= std::sqrt(n);
      }
    }
    append_row_locked(last_t + static_cast<double>(k) / rate_hz, mid);
    ++interpolated_samples_;
  }
  append_row_locked(last_t + static_cast<double>(missing + 1) / rate_hz, row);

  // The meter is evaluated ten times a second of hub time, not per sample (a few 6x6 eigen-solves).
  if (s.timestamp_us >= meter_next_ts_us_) {
    meter_next_ts_us_ = s.timestamp_us + 100000;
    if (excitation_.available || meter_.samples() > 0) {
      excitation_ = meter_.evaluate();
    }
    changed_locked();
  }
  const double elapsed = window_.t_s.back();
  const bool meter_ok = excitation_.available ? excitation_.sufficient() : true;
  if (elapsed >= op_window_s_ && meter_ok) {
    begin_solve_locked(now_us, "window_complete");
  } else if (elapsed >= std::max(config_.max_window_s, op_window_s_)) {
    begin_solve_locked(now_us, "max_window");
  }
}

void Session::attribute_gap_locked(std::uint32_t missing, std::uint8_t hub_flags) {
  // The link's sequence gaps since the previous sample (read at every sample, so a loss long ago is not blamed).
  const std::uint64_t link_lost = link_ != nullptr ? link_->stats().lost_packets : lost_packets_seen_;
  const std::uint64_t on_link = std::min<std::uint64_t>(missing, link_lost - std::min(link_lost, lost_packets_seen_));
  lost_packets_seen_ = link_lost;
  if (missing == 0) {
    return;
  }
  if ((hub_flags & proto::kHubSampleOverrun) != 0) {
    lost_overrun_ += missing;
    last_gap_cause_ = "hub overrun";
  } else if (on_link > 0) {
    lost_link_ += on_link;
    lost_unsent_ += missing - on_link;
    last_gap_cause_ = on_link == missing ? "lost on the link" : "lost on the link and not sent by the hub";
  } else {
    lost_unsent_ += missing;
    last_gap_cause_ = "not sent by the hub";
  }
}

void Session::drift_sample_locked(const proto::SampleFrame& s, std::uint32_t missing, std::uint64_t now_us) {
  (void)now_us;
  const auto report = drift_.on_sample(s, missing, static_cast<double>(link::unix_now_us()) * 1e-6);
  if (!report) {
    return;
  }
  last_log_ = "drift watch: IMU " + (*report)["imu"].get<std::string>() + " moved " +
              std::to_string(static_cast<int>(std::lround((*report)["distance_mm"].get<double>()))) +
              " mm on its segment (policy " + to_string(drift_.policy()) + ")";
  doc_["drift_reports"].push_back(*report);
  while (doc_["drift_reports"].size() > config_.history_limit) {
    doc_["drift_reports"].erase(doc_["drift_reports"].begin());
  }
  save_locked();
  if (drift_.policy() == DriftPolicy::kRecalibrate && op_state_ != OpState::kSolving &&
      op_state_ != OpState::kPushing && op_state_ != OpState::kVerifying) {
    start_calibration_locked(0.0, config_.auto_push);
  }
  changed_locked();
}

void Session::append_row_locked(double t_s, const std::array<io::ImuRow, io::kImuCount>& row) {
  window_.t_s.push_back(t_s);
  window_.rows.push_back(row);
  last_row_ = row;
  if (window_.has_quat[0] && window_.has_quat[1] && window_.has_quat[2]) {
    meter_.add(t_s, row);
  }
}

void Session::restart_window_locked(const std::string& why) {
  if (!window_.t_s.empty()) {
    ++window_restarts_;
    last_restart_reason_ = why;
  }
  window_ = io::Recording{};
  for (std::size_t i = 0; i < io::kImuCount && info_; ++i) {
    window_.has_imu[i] = info_->imu_chip[i] != proto::ImuChip::kNone;
    window_.has_mag[i] = (info_->imu_caps[i] & proto::kCapMag) != 0;
    window_.has_quat[i] = (info_->imu_caps[i] & proto::kCapQuat) != 0;
  }
  window_.comments.push_back(" legcald window of device " + serial_text(serial_));
  meter_.reset();
  excitation_ = ExcitationReport{};
  excitation_.available = window_.has_quat[0] && window_.has_quat[1] && window_.has_quat[2];
  meter_next_ts_us_ = 0;
  changed_locked();
}

void Session::begin_solve_locked(std::uint64_t now_us, const char* trigger) {
  t_complete_us_ = now_us;
  t_solved_us_ = 0;
  t_acked_us_ = 0;
  op_trigger_ = trigger;
  op_frames_ = window_.size();
  op_elapsed_s_ = window_.t_s.empty() ? 0.0 : window_.t_s.back();
  if (excitation_.available && meter_.samples() > 0) {
    excitation_ = meter_.evaluate();
  }
  op_excitation_ = excitation_;
  op_state_ = OpState::kSolving;
  solved_.reset();
  solver_->submit(std::move(window_));
  window_ = io::Recording{};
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
  std::uint32_t gen = device_record_ ? device_record_->generation : 0;
  if (doc_.contains("last_generation") && doc_["last_generation"].is_number_unsigned()) {
    gen = std::max(gen, doc_["last_generation"].get<std::uint32_t>());
  }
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

void Session::begin_push_locked(const proto::LeverArms& rec, std::uint64_t now_us) {
  pushing_ = rec;
  pushing_bytes_ = encode_record(rec);
  doc_["last_generation"] = rec.generation;
  if (link_ == nullptr) {
    finish_locked(OpState::kFailed, "disconnected", "device not connected: not pushed (use `legcal push` later)",
                  now_us);
    return;
  }
  op_state_ = OpState::kPushing;
  queue_.push_front(Purpose::kPush);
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
    e["window_restarts"] = window_restarts_;
    // What the window lost on the way: restarts (a long gap, a hub restart, a clock jump) and the samples filled
    // in or skipped; a calibration never ends without saying so.
    e["dropped"] = {{"window_restarts", window_restarts_},
                    {"last_restart_reason", last_restart_reason_},
                    {"interpolated_samples", interpolated_samples_},
                    {"unusable_samples", unusable_samples_},
                    {"time_jumps", time_jumps_}};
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
  doc_["history"].push_back(e);
  while (doc_["history"].size() > config_.history_limit) {
    doc_["history"].erase(doc_["history"].begin());
  }
  last_outcome_ = e;
  pushing_.reset();
  save_locked();
  changed_locked();
}

void Session::save_locked() {
  if (store_ == nullptr) {
    return;
  }
  std::string error;
  if (!store_->save(serial_, doc_, &error)) {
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
  window_restarts_ = 0;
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
  const auto& h = doc_["history"];
  for (auto it = h.rbegin(); it != h.rend(); ++it) {
    if (!it->contains("record") || !it->contains("result")) {
      continue;
    }
    std::vector<std::uint8_t> b;
    if (!from_hex((*it)["record"]["record_hex"].get<std::string>(), &b)) {
      continue;
    }
    auto rec = proto::decode_payload<proto::LeverArms>(1, Span<const std::uint8_t>(b));
    if (!rec || rec->status != static_cast<std::uint8_t>(calib::CalibStatus::kOk)) {
      continue;
    }
    if (const std::uint16_t v = proto::first_out_of_bounds(*rec); v != 0) {
      *why = "latest solved result is out of physical bounds (" + bounds_text(v) + ")";
      return 0;
    }
    std::uint32_t gen = device_record_ ? device_record_->generation : 0;
    if (doc_.contains("last_generation")) {
      gen = std::max(gen, doc_["last_generation"].get<std::uint32_t>());
    }
    rec->generation = gen + 1;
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
    window_ = io::Recording{};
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

ordered_json Session::excitation_json_locked() const {
  ordered_json j;
  j["available"] = excitation_.available;
  const auto joint = [](const JointExcitation& x) {
    return ordered_json{{"score", x.score},
                        {"sufficient", x.sufficient},
                        {"rms_rate_rad_s", x.rms_rate_rad_s},
                        {"axis_spread", x.axis_spread},
                        {"weakest", x.weakest},
                        {"hint", x.hint}};
  };
  j["hip"] = joint(excitation_.hip);
  j["knee"] = joint(excitation_.knee);
  j["knee_hinge"] = excitation_.knee_hinge;
  j["knee_hinge_fraction"] = excitation_.knee_hinge_fraction;
  j["target"] = config_.excitation_target;
  return j;
}

ordered_json Session::progress_locked() const {
  ordered_json j;
  j["op"] = op_id_;
  j["kind"] = op_kind_;
  j["state"] = to_string(op_state_);
  j["window_s"] = op_window_s_;
  j["max_window_s"] = std::max(config_.max_window_s, op_window_s_);
  const bool collecting = op_state_ == OpState::kCollecting;
  j["elapsed_s"] = collecting ? (window_.t_s.empty() ? 0.0 : window_.t_s.back()) : op_elapsed_s_;
  j["frames"] = collecting ? window_.size() : op_frames_;
  j["window_restarts"] = window_restarts_;
  j["last_restart_reason"] = last_restart_reason_;
  j["push"] = op_push_;
  j["excitation"] = excitation_json_locked();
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
  j["ingest"] = {{"samples", samples_},
                 {"lost", lost_samples_},
                 {"lost_overrun", lost_overrun_},
                 {"lost_link", lost_link_},
                 {"lost_unsent", lost_unsent_},
                 {"interpolated", interpolated_samples_},
                 {"time_jumps", time_jumps_},
                 {"late", late_samples_},
                 {"unusable", unusable_samples_},
                 {"bad_messages", bad_messages_},
                 {"stray_answers", stray_answers_},
                 {"events", events_},
                 {"stream_restarts", stream_restarts_}};
  j["link_stats"] = {{"packets_rx", link_stats_.packets_rx},
                     {"packets_tx", link_stats_.packets_tx},
                     {"units_rx", link_stats_.units_rx},
                     {"units_tx", link_stats_.units_tx},
                     {"bad_units", link_stats_.bad_units},
                     {"bad_crc", link_stats_.bad_crc},
                     {"lost_packets", link_stats_.lost_packets},
                     {"duplicates", link_stats_.duplicates},
                     {"late", link_stats_.late},
                     {"kernel_drops", link_stats_.kernel_drops}};
  j["time_sync"] = {{"valid", clock_.valid()},         {"offset_us", clock_.offset_us()},
                    {"drift_ppm", clock_.drift_ppm()}, {"min_rtt_us", clock_.min_rtt_us()},
                    {"samples", clock_.samples()},     {"jumps", clock_.jumps()}};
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
  j["history"] = doc_["history"];
  return j;
}

ordered_json Session::operation(std::uint64_t id) const {
  const std::lock_guard<std::mutex> lock(mu_);
  if (id == op_id_) {
    return progress_locked();
  }
  for (const auto& h : doc_["history"]) {
    if (h.contains("op") && h["op"] == id) {
      return ordered_json{{"op", id}, {"state", h["ok"].get<bool>() ? "done" : "failed"}, {"outcome", h}};
    }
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
