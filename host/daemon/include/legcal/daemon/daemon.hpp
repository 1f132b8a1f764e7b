// legcald's two halves: the device manager (discovery, one connection thread per attached hub, one Session per
// device serial) and the control server (Unix socket, one JSON object per line; host/daemon/README.md).
//
// Why a thread per device: hidapi's reads block (its libusb backend offers no pollable descriptor), a device
// that stalls must not stall the others, and a solve runs on its own worker so ingest never waits for it. At
// 100 Hz a connection thread wakes ~50 times a second; 32 suits are 32 mostly idle threads.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <spdlog/logger.h>

#include "legcal/daemon/config.hpp"
#include "legcal/link/discovery.hpp"
#include "legcal/session/session.hpp"

namespace legcal::daemon {

class DeviceManager {
 public:
  DeviceManager(DaemonConfig config, std::shared_ptr<spdlog::logger> log);
  ~DeviceManager();
  DeviceManager(const DeviceManager&) = delete;
  DeviceManager& operator=(const DeviceManager&) = delete;

  void start();
  void stop();

  [[nodiscard]] std::vector<std::shared_ptr<session::Session>> sessions() const;
  /// A session by serial (16 hex digits) or a unique prefix of it; with an empty id, the only connected device.
  [[nodiscard]] std::shared_ptr<session::Session> find(const std::string& id, std::string* code,
                                                       std::string* why) const;
  [[nodiscard]] nlohmann::ordered_json sources_json() const;
  [[nodiscard]] const DaemonConfig& config() const noexcept { return config_; }
  /// Passes of the device scan so far: one per `scan_interval_ms` when nothing happens, more only when a source or
  /// a finished connection wakes it (an idle daemon that counts faster is spinning).
  [[nodiscard]] std::uint64_t scan_passes() const noexcept { return scan_passes_.load(); }

 private:
  struct Connection {
    link::DeviceSpec spec;
    std::thread thread;
    std::atomic<bool> done{false};
  };
  void scan_loop();
  void run_connection(Connection* c);
  std::shared_ptr<session::Session> session_for(std::uint64_t serial);

  DaemonConfig config_;
  std::shared_ptr<spdlog::logger> log_;
  session::HistoryStore store_;
  std::vector<std::unique_ptr<link::DeviceSource>> sources_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> scan_passes_{0};
  std::thread scanner_;
  mutable std::mutex mu_;
  std::map<std::uint64_t, std::shared_ptr<session::Session>> sessions_;
  std::map<std::string, std::unique_ptr<Connection>> connections_;
  std::map<std::string, std::chrono::steady_clock::time_point> retry_after_;
  int wake_pipe_[2] = {-1, -1};
};

class ControlServer {
 public:
  ControlServer(DeviceManager& devices, std::shared_ptr<spdlog::logger> log);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  /// Binds the socket (mode and group from the config); an error names the path and the cause.
  [[nodiscard]] Expected<void, std::string> listen();
  void start();
  void stop();

  /// One request line to its response lines (the last one has "ok"); emit is called for each line, and a false
  /// return (the client went away) ends a streaming request. Public for the unit tests.
  void handle_line(const std::string& line, const std::function<bool(const std::string&)>& emit);

 private:
  void accept_loop();
  void serve(int fd);

  DeviceManager& devices_;
  std::shared_ptr<spdlog::logger> log_;
  int listen_fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread acceptor_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<int, std::thread> clients_;
  std::vector<int> finished_;
};

}  // namespace legcal::daemon
