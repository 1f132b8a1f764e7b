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
//
// The Session keeps the orchestration (the connection, the operation's lifecycle, the status) and owns one room a
// job: CommandChannel (queue, retries, timeouts), SampleIngest (sequence gaps, clock jumps), WindowAssembler (the
// window and its meter), History (the state file's document), a Solver (the pipeline worker); the JSON forms are in
// status_json.hpp and the record's in record.hpp.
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
#include "legcal/io/hex.hpp"
#include "legcal/io/recording.hpp"
#include "legcal/link/link.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/session/clock_sync.hpp"
#include "legcal/session/command_channel.hpp"
#include "legcal/session/drift_monitor.hpp"
#include "legcal/session/excitation.hpp"
#include "legcal/session/history.hpp"
#include "legcal/session/ingest.hpp"
#include "legcal/session/record.hpp"
#include "legcal/session/solver.hpp"
#include "legcal/session/status_json.hpp"
#include "legcal/session/window.hpp"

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
  /// The hub streams raw gyro, accelerometer and magnetometer with every sample: the window's orientations come
  /// from the host smoother, not from the hub's causal filter (its drift on gait biases the lever arms).
  host::PipelineOptions<double> pipeline = [] {
    host::PipelineOptions<double> o;
    o.orientation = host::OrientationSource::kSmoothed;
    return o;
  }();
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

/// A device serial as 16 hex digits (the daemon's name for a device).
using io::serial_text;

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
  enum class Answer : std::uint8_t { kAck, kNack, kTimeout };

  void changed_locked();
  void send_locked(Command c, std::uint64_t now_us);
  void complete_locked(const Attempts& o, Answer a, const proto::Ack* ack, const proto::Nack* nack,
                       std::uint64_t now_us);
  /// For a read of the record: a Nack busy with attempts left keeps the command in flight, sent again after a
  /// pause (the hub's link had no room for the record). True when it did so.
  bool retry_when_busy_locked(const Attempts& o, Answer a, const proto::Nack* nack, std::uint64_t now_us);
  void on_sample_locked(const proto::SampleFrame& s, std::uint64_t now_us);
  void restart_window_locked(const std::string& why);
  /// The drift watch's share of a sample (outside calibration windows) and the policy's action on a report.
  void drift_sample_locked(const proto::SampleFrame& s, std::uint32_t missing);
  void start_calibration_locked(double window_s, bool push);
  void begin_solve_locked(std::uint64_t now_us, const char* trigger);
  void on_solved_locked(SolveOutput out, std::uint64_t now_us);
  /// The generation after the highest the device holds or was handed out.
  [[nodiscard]] std::uint32_t next_generation_locked() const;
  void begin_push_locked(const proto::LeverArms& rec, std::uint64_t now_us);
  void finish_locked(OpState final_state, const std::string& outcome, const std::string& message, std::uint64_t now_us);
  void save_locked();
  [[nodiscard]] nlohmann::ordered_json progress_locked() const;

  const std::uint64_t serial_;
  const SessionConfig config_;
  std::unique_ptr<Solver> solver_;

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
  CommandChannel commands_;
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
  SampleIngest ingest_;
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
  WindowAssembler window_;
  DriftMonitor drift_;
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
  History history_;
};

}  // namespace legcal::session
