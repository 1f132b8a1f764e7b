// /metrics: legcald's counters in the Prometheus text exposition format (version 0.0.4), names prefixed legcal_.
// An adapter over what the sessions already report (Session::status, Session::show): per device the link and the
// ingest counters; calibrations by outcome and the push latency are folded in from each device's history as
// entries appear (each entry once, by device and operation id), counting only those finished since `since_unix_s`
// (legcald's start), so they behave as Prometheus counters.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace legcal::session {
class Session;
}

namespace legcal::daemon {

struct DeviceSnapshot {
  nlohmann::ordered_json status;  ///< Session::status()
  nlohmann::ordered_json show;    ///< Session::show() (its "history")
};

class Metrics {
 public:
  explicit Metrics(double since_unix_s) : since_unix_s_(since_unix_s) {}

  /// Upper bounds (seconds) of the push latency histogram's buckets (+Inf besides).
  static constexpr std::array<double, 9> kLatencyBuckets_s = {0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0};

  /// Folds new history entries in and renders the exposition.
  [[nodiscard]] std::string render(const std::vector<DeviceSnapshot>& devices);
  [[nodiscard]] std::string render(const std::vector<std::shared_ptr<session::Session>>& sessions);

 private:
  void fold_locked(const std::string& serial, const nlohmann::ordered_json& history);

  double since_unix_s_;
  std::mutex mu_;
  std::set<std::string> seen_;                                             ///< "serial/op" of every entry folded in
  std::map<std::string, std::uint64_t> outcomes_;                          ///< calibrations by outcome
  std::array<std::uint64_t, kLatencyBuckets_s.size()> latency_buckets_{};  ///< not cumulative
  std::uint64_t latency_count_ = 0;
  double latency_sum_s_ = 0.0;
};

}  // namespace legcal::daemon
