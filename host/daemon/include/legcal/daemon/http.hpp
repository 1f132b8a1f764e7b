// legcald's HTTP side (off by default; config key `http`, option --http): GET /metrics in the Prometheus text
// format, read from the device manager's sessions (legcal/daemon/metrics.hpp). The server is cpp-httplib's
// (Debian's libcpp-httplib): it parses the requests, with its header limits and a 4 KiB body limit here.
#pragma once

#include <memory>
#include <string>

#include <spdlog/logger.h>

#include "legcal/daemon/http_listen.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::daemon {

class DeviceManager;

class HttpServer {
 public:
  HttpServer(DeviceManager& devices, HttpListen where, std::shared_ptr<spdlog::logger> log);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Binds; the value is the port bound (the configured one, or the one picked for port 0).
  [[nodiscard]] Expected<int, std::string> listen();
  void start();
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace legcal::daemon
