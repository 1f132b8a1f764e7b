// A simulated hub on the local transport (host/daemon/README.md): it listens on a *.hid.sock or *.can.sock,
// answers the protocol's commands and streams a simulated suit (tools/sim, known lever arms) as SampleFrames.
// Test knobs: a hub clock running faster than real time (tests need not wait 30 s for a window), Nacks, a
// corrupted read-back, a lost Ack, an unplug (socket closed and removed) and replug with a reboot.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "legcal/proto/messages.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal::fakehub {

enum class NackMode : std::uint8_t {
  kNone,    ///< every SetLeverArms is acked
  kAlways,  ///< every SetLeverArms is nacked (kStorageFailure)
  kOnce,    ///< the first SetLeverArms is nacked kBusy, later ones acked
  kRefuse,  ///< every SetLeverArms is nacked kInvalidState (not transient: no retry)
};

struct Options {
  std::string socket_path;  ///< flavour from the suffix: .hid.sock or .can.sock
  std::uint64_t serial = 0xCAFE0001;
  std::uint8_t can_node = 5;
  bool can_fd = true;
  double rate_hz = 100.0;
  double speed = 1.0;  ///< hub seconds per host second
  int motion_type = 0;
  std::uint64_t seed = 1;
  double sim_duration_s = 120.0;  ///< simulated data, played in a loop
  bool mems_noise = true;
  NackMode nack = NackMode::kNone;
  bool corrupt_readback = false;  ///< GetLeverArms returns the stored record with one lever arm changed
  bool drop_first_set = false;    ///< the first SetLeverArms gets no answer (as if lost)
  double unplug_after_s = -1.0;   ///< hub seconds after the first StartStream: unplug (close, remove the socket)
  double unplug_for_s = 1.0;      ///< host seconds unplugged, then replugged after a reboot
};

struct Stats {
  std::atomic<std::uint64_t> samples_sent{0};
  std::atomic<std::uint64_t> sets_received{0};
  std::atomic<std::uint64_t> connections{0};
  std::atomic<std::uint64_t> unplugs{0};
  std::atomic<std::uint64_t> sets_acked{0};         ///< SetLeverArms stored and acknowledged
  std::atomic<std::uint32_t> stored_generation{0};  ///< generation of the record it holds (0: none)
};

class FakeHub {
 public:
  explicit FakeHub(Options o);
  ~FakeHub();
  FakeHub(const FakeHub&) = delete;
  FakeHub& operator=(const FakeHub&) = delete;

  /// Simulates the suit and opens the socket; false with a message if either fails.
  [[nodiscard]] bool start(std::string* error);
  /// Runs until stop() (call from one thread; start() must have succeeded).
  void run();
  void stop() { stop_.store(true); }
  [[nodiscard]] const sim::Truth& truth() const;
  /// The truth as `legcal-lab simulate --truth` writes it (for `legcal compare`).
  [[nodiscard]] nlohmann::json truth_json() const;
  [[nodiscard]] const Stats& stats() const { return stats_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> stop_{false};
  Stats stats_;
};

}  // namespace legcal::fakehub
