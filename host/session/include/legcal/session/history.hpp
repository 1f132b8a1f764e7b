// A device's persistent state: the state file (HistoryStore) and the document in it (History): the device as last
// seen, the record it holds, the highest generation handed out, the finished operations and the drift reports.
//
// The document:
//   {"serial": "<16 hex digits>", "history": [entry, ...], "device": {...}, "current": record_json,
//    "last_generation": n, "drift_reports": [...]}
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "legcal/proto/messages.hpp"

namespace legcal::session {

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

/// One device's document, loaded from the store (if any) when made and saved to it on save().
class History {
 public:
  /// Keeps at most `limit` history entries and drift reports (the oldest go first). A null store keeps the
  /// document in memory only.
  History(std::uint64_t serial, const HistoryStore* store, std::size_t limit);

  /// Why the stored document was not used (empty if it was, or there was none).
  [[nodiscard]] const std::string& load_warning() const noexcept { return load_warning_; }
  /// One past the highest operation id on file, so ids stay unique across daemon restarts (1 if none).
  [[nodiscard]] std::uint64_t next_op_id() const;
  /// The record the device was last known to hold, as stored; nullopt if none or it does not decode.
  [[nodiscard]] std::optional<proto::LeverArms> current_record() const;
  void set_current(const proto::LeverArms& r);
  void set_device(const proto::DeviceInfo& d);
  /// The highest generation handed out for this device (0 if none).
  [[nodiscard]] std::uint32_t last_generation() const;
  void set_last_generation(std::uint32_t generation);
  void append(nlohmann::ordered_json entry);
  void append_drift_report(nlohmann::ordered_json report);
  /// The finished operations, oldest first.
  [[nodiscard]] const nlohmann::ordered_json& entries() const { return doc_["history"]; }
  /// The entry of operation `op`; nullopt if it is not (or no longer) in the history.
  [[nodiscard]] std::optional<nlohmann::ordered_json> find(std::uint64_t op) const;
  /// The record of the newest entry with a solve result whose record decodes with status ok.
  [[nodiscard]] std::optional<proto::LeverArms> latest_ok_record() const;
  /// Writes the document to the store; false (and why) if it could not. True without a store.
  [[nodiscard]] bool save(std::string* error) const;

 private:
  std::uint64_t serial_;
  const HistoryStore* store_;
  std::size_t limit_;
  std::string load_warning_;
  nlohmann::ordered_json doc_;
};

}  // namespace legcal::session
