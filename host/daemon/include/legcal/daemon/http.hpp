// legcald's HTTP side (off by default; config key `http`, option --http): GET /metrics in the Prometheus text
// format, read from the device manager's sessions (legcal/daemon/metrics.hpp), and the dashboard (docs/dashboard.md):
// the page (host/daemon/web, embedded), GET /api/status and /api/events (server-sent events) with the control
// socket's status answer, and the write actions POST /api/devices/SERIAL/{calibrate,push,cancel}, which need the
// token legcald writes to STATE_DIR/http.token at each start. Every API call goes through the control server's
// handle_line, so its rules and its JSON are the socket's. The server is cpp-httplib's (Debian's libcpp-httplib):
// it parses the requests, with its header limits and a 4 KiB body limit here.
#pragma once

#include <memory>
#include <string>

#include <spdlog/logger.h>

#include "legcal/daemon/http_listen.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::daemon {

class DeviceManager;
class ControlServer;

class HttpServer {
 public:
  HttpServer(DeviceManager& devices, ControlServer& control, HttpListen where, std::shared_ptr<spdlog::logger> log);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  /// Writes a new token file and binds; the value is the port bound (the configured one, or the one picked for
  /// port 0).
  [[nodiscard]] Expected<int, std::string> listen();
  void start();
  void stop();
  /// Where listen() wrote the write token.
  [[nodiscard]] std::string token_path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace legcal::daemon
