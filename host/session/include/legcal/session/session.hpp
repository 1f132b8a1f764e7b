// One hub, from the host's side: handshake results, ingest with sequence-gap and time-jump detection, hub-to-host
// time alignment, the calibration window with its excitation meter, the solve, SetLeverArms with Ack and retry,
// read-back verification, and the result history under the state directory.
//
// A Session lives as long as the daemon and belongs to one device serial; a connection (one plug-in) attaches a
// Link to it and detaches it when the device goes away, so history, the current record and a pending calibration
// request survive an unplug. The window itself restarts after a reconnect: a bus-powered hub reboots when
// replugged and its sample clock restarts, so the samples on both sides of the gap do not share a time base.
//
// Threading: attach/on_packet/tick/detach are called by the device's connection thread, which is the only one to
// touch the Link; control calls (start_calibration, status, ...) come from any thread and only record requests,
// which the next tick carries out. One mutex guards the state; a condition variable tells followers about changes.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "legcal/host/calibration.hpp"
#include "legcal/io/recording.hpp"
#include "legcal/link/link.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/session/clock_sync.hpp"
#include "legcal/session/drift_monitor.hpp"
#include "legcal/session/excitation.hpp"

namespace legcal::session {

struct SessionConfig {
  double window_s = 30.0;            ///< calibration window (hub time)
  double max_window_s = 90.0;        ///< solve at this length even if the meter never says "enough"
  double excitation_target = 0.5;    ///< meter score each joint must reach before the window may end
  bool calibrate_on_connect = true;  ///< plug-in calibration: start a window when a hub attaches
  bool auto_push = true;             ///< push an ok result to the hub without being asked
  std::uint32_t command_timeout_ms = 500;
  std::uint32_t command_retries = 3;  ///< further attempts after a timeout or a transient Nack (busy, storage)
  std::uint32_t time_sync_interval_ms = 1000;
  std::uint32_t max_interpolated_gap = 5;  ///< lost samples filled by interpolation; a longer gap restarts the window
  std::size_t history_limit = 50;          ///< history entries kept per device
  /// After a verified calibration: watch the stream for a strap slip and notify, also recalibrate, or not watch.
  DriftPolicy drift_watch = DriftPolicy::kNotify;
  host::PipelineOptions<double> pipeline{};
};

/// The solver behind a session: run_pipeline on a worker thread in the daemon, a canned answer in unit tests.
struct SolveOutput {
  bool input_ok = false;
  std::string error;  ///< input problem when !input_ok
  host::PipelineResult<double> result;
  nlohmann::ordered_json json;  ///< host::result_to_json of the result
};
class Solver {
 public:
  virtual ~Solver() = default;
  virtual void submit(io::Recording rec) = 0;
  /// The result once the last submit has finished.
  [[nodiscard]] virtual std::optional<SolveOutput> poll() = 0;
};
/// host::run_pipeline on its own thread (one solve at a time per session).
[[nodiscard]] std::unique_ptr<Solver> make_pipeline_solver(const host::PipelineOptions<double>& options);

/// Reads and writes the per-device state file (state_dir/<serial as 16 hex digits>.json) atomically.
class HistoryStore {
 public:
  explicit HistoryStore(std::string state_dir) : dir_(std::move(state_dir)) {}
  /// The stored document, or an empty object if there is none; a file that does not parse is moved aside to
  /// .corrupt (and reported in *warning) rather than overwritten.
  [[nodiscard]] nlohmann::ordered_json load(std::uint64_t serial, std::string* warning) const;
  [[nodiscard]] bool save(std::uint64_t serial, const nlohmann::ordered_json& doc, std::string* error) const;
  [[nodiscard]] std::string path_for(std::uint64_t serial) const;
  [[nodiscard]] const std::string& dir() const noexcept { return dir_; }

 private:
  std::string dir_;
};

/// Frames a `record` client asked for; filled by the connection thread, drained by the client's thread.
struct FrameTap {
  std::mutex mu;
  std::condition_variable cv;
  std::deque<std::pair<std::uint64_t, std::vector<std::uint8_t>>> frames;  ///< (host rx us, wire frame)
  std::size_t dropped = 0;  ///< frames not queued because the client fell behind
  std::size_t max_queued = 20000;
};

enum class OpState : std::uint8_t { kIdle, kCollecting, kSolving, kPushing, kVerifying, kDone, kFailed };
[[nodiscard]] const char* to_string(OpState s) noexcept;

/// Hex of a record's 150-byte encoding (its form in files and the control API).
[[nodiscard]] std::string record_hex(const proto::LeverArms& r);
[[nodiscard]] nlohmann::ordered_json record_to_json(const proto::LeverArms& r);
[[nodiscard]] nlohmann::ordered_json device_info_to_json(const proto::DeviceInfo& d);
[[nodiscard]] std::string serial_text(std::uint64_t serial);
/// The record a solve gives: source host, generation after the given one, lever arms, 1-sigma (NaN where
/// unobservable) and axes.
[[nodiscard]] proto::LeverArms make_record(const host::PipelineResult<double>& r, std::uint32_t generation,
                                           std::uint32_t created_unix_s);

class Session {
 public:
  Session(std::uint64_t serial, SessionConfig config, std::unique_ptr<Solver> solver, const HistoryStore* store);
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  // --- connection thread -------------------------------------------------------------------------------------
  /// A connection found this device (its DeviceInfo came): reads the stored record, starts streaming, and
  /// starts a window if configured or requested.
  void attach(link::Link* link, const proto::DeviceInfo& info, std::uint64_t now_us);
  void on_packet(const link::Packet& p, std::uint64_t now_us);
  /// Timeouts, retries, time sync, finished solves, requests from control calls. Call every few ms.
  void tick(std::uint64_t now_us);
  void detach(std::uint64_t now_us, const std::string& why);

  // --- any thread --------------------------------------------------------------------------------------------
  /// Starts a new window (restarting any running one); returns the operation id. window_s 0 = configured.
  std::uint64_t start_calibration(double window_s, bool push);
  /// Ends the running window now and solves it. False (and why) when no window is collecting.
  bool solve_now(std::string* why);
  /// Pushes the newest ok result again (operation id), or returns 0 and why.
  std::uint64_t push_latest(std::string* why);
  void cancel();
  [[nodiscard]] nlohmann::ordered_json status() const;
  /// Current record (as last read from the hub) and the history.
  [[nodiscard]] nlohmann::ordered_json show() const;
  /// Progress or outcome of an operation (by id); null if unknown.
  [[nodiscard]] nlohmann::ordered_json operation(std::uint64_t id) const;
  /// Blocks until the state changes after `seen` or timeout; returns the new change counter.
  std::uint64_t wait_change(std::uint64_t seen, int timeout_ms) const;
  void add_tap(const std::shared_ptr<FrameTap>& tap);
  void remove_tap(const std::shared_ptr<FrameTap>& tap);

  [[nodiscard]] std::uint64_t serial() const noexcept { return serial_; }
  [[nodiscard]] bool connected() const;
  [[nodiscard]] std::optional<proto::DeviceInfo> device_info() const;

 private:
  enum class Purpose : std::uint8_t { kReadRecord, kStartStream, kTimeSync, kPush, kVerify };
  struct Outstanding {
    Purpose purpose = Purpose::kTimeSync;
    proto::MsgId cmd = proto::MsgId::kTimeSync;
    std::vector<std::uint8_t> seqs;  ///< every attempt's link seq: an Ack to an earlier attempt also counts
    std::uint64_t sent_us = 0;
    std::uint64_t deadline_us = 0;
    std::uint32_t attempts = 0;
  };
  enum class Answer : std::uint8_t { kAck, kNack, kTimeout };

  void changed_locked();
  void send_locked(Purpose p, std::uint64_t now_us);
  void complete_locked(Answer a, const proto::Ack* ack, const proto::Nack* nack, std::uint64_t now_us);
  /// For a read of the record: a Nack busy with attempts left keeps o outstanding, sent again after a pause (the
  /// hub's link had no room for the record). True when it did so.
  bool retry_when_busy_locked(const Outstanding& o, Answer a, const proto::Nack* nack, std::uint64_t now_us);
  void on_sample_locked(const proto::SampleFrame& s, std::uint64_t now_us);
  void restart_window_locked(const std::string& why);
  /// Counts a sample_seq gap of `missing` samples (0: none) by cause; hub_flags of the frame after it.
  void attribute_gap_locked(std::uint32_t missing, std::uint8_t hub_flags);
  /// The drift watch's share of a sample (outside calibration windows) and the policy's action on a report.
  void drift_sample_locked(const proto::SampleFrame& s, std::uint32_t missing, std::uint64_t now_us);
  void start_calibration_locked(double window_s, bool push);
  void append_row_locked(double t_s, const std::array<io::ImuRow, io::kImuCount>& row);
  void begin_solve_locked(std::uint64_t now_us, const char* trigger);
  void on_solved_locked(SolveOutput out, std::uint64_t now_us);
  void begin_push_locked(const proto::LeverArms& rec, std::uint64_t now_us);
  void finish_locked(OpState final_state, const std::string& outcome, const std::string& message, std::uint64_t now_us);
  void save_locked();
  [[nodiscard]] nlohmann::ordered_json progress_locked() const;
  [[nodiscard]] nlohmann::ordered_json excitation_json_locked() const;

  const std::uint64_t serial_;
  const SessionConfig config_;
  std::unique_ptr<Solver> solver_;
  const HistoryStore* store_;

  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::uint64_t change_ = 0;

  // Connection.
  link::Link* link_ = nullptr;
  std::optional<proto::DeviceInfo> info_;
  std::string link_name_;
  std::uint32_t connections_ = 0;
  std::string last_disconnect_;
  bool streaming_ = false;
  std::deque<Purpose> queue_;
  std::optional<Outstanding> outstanding_;
  std::optional<proto::LeverArms> received_record_;  ///< the last LeverArms message (GetLeverArms answer)
  std::optional<proto::LeverArms> device_record_;    ///< what the hub holds, as last read or verified
  link::LinkStats link_stats_{};                     ///< snapshot taken by the connection thread
  std::string link_error_;
  std::vector<std::uint8_t> received_record_bytes_;
  std::uint64_t next_time_sync_us_ = 0;
  std::uint64_t start_stream_retry_us_ = 0;
  std::uint64_t last_stream_rx_us_ = 0;  ///< host time of the last SampleFrame (or of the StartStream Ack)
  std::uint32_t stream_restarts_ = 0;    ///< times the stream went silent and StartStream was sent again

  // Ingest.
  proto::SeqTracker<std::uint32_t> sample_seq_{};
  bool have_last_sample_ = false;
  std::uint32_t last_seq_ = 0;
  std::uint64_t last_ts_us_ = 0;
  std::uint64_t samples_ = 0;
  std::uint64_t lost_samples_ = 0;
  // Where each sample_seq gap came from: the hub skipped the instants (the frame after the gap says overrun), the
  // link lost packets meanwhile (its sequence gaps: wire, kernel or host queue), or neither: the hub had the
  // sample but its link had no room for it (the hub's frames_not_sent).
  std::uint64_t lost_overrun_ = 0;
  std::uint64_t lost_link_ = 0;
  std::uint64_t lost_unsent_ = 0;
  std::uint64_t lost_packets_seen_ = 0;  ///< the link's lost_packets at the previous sample
  std::string last_gap_cause_;
  std::uint64_t interpolated_samples_ = 0;
  std::uint64_t time_jumps_ = 0;
  std::uint64_t late_samples_ = 0;
  std::uint64_t unusable_samples_ = 0;  ///< an IMU absent or its fusion not valid
  std::uint64_t bad_messages_ = 0;
  std::uint64_t stray_answers_ = 0;
  std::uint64_t events_ = 0;
  std::string last_log_;
  ClockSync clock_;

  // Operation (calibration or push).
  std::uint64_t op_id_ = 0;
  std::uint64_t next_op_id_ = 1;
  OpState op_state_ = OpState::kIdle;
  bool op_push_ = true;
  double op_window_s_ = 30.0;
  bool pending_start_ = false;  ///< a calibration waits for a connection
  bool pending_solve_ = false;
  std::uint32_t window_restarts_ = 0;
  std::string last_restart_reason_;
  io::Recording window_;
  std::uint64_t window_start_ts_us_ = 0;
  std::array<io::ImuRow, io::kImuCount> last_row_{};
  ExcitationMeter meter_;
  DriftMonitor drift_;
  ExcitationReport excitation_;
  std::uint64_t meter_next_ts_us_ = 0;
  std::optional<SolveOutput> solved_;
  std::optional<proto::LeverArms> pushing_;
  std::optional<proto::LeverArms> unpushed_;  ///< a solved record kept out of the device (history only)
  std::vector<std::uint8_t> pushing_bytes_;
  std::uint64_t t_complete_us_ = 0;
  std::uint64_t t_solved_us_ = 0;
  std::uint64_t t_acked_us_ = 0;
  std::string op_kind_ = "calibration";
  std::string op_trigger_;
  std::size_t op_frames_ = 0;
  double op_elapsed_s_ = 0.0;
  ExcitationReport op_excitation_;
  std::optional<nlohmann::ordered_json> last_outcome_;

  std::vector<std::shared_ptr<FrameTap>> taps_;

  // Persistent (state file).
  nlohmann::ordered_json doc_;
};

}  // namespace legcal::session
