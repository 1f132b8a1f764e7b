// legcald's HTTP side (off by default; config key `http`, option --http): GET /metrics in the Prometheus text
// format, read from the device manager's sessions (legcal/daemon/metrics.hpp). The server is cpp-httplib's
// (Debian's libcpp-httplib): it parses the requests, with its header limits and a 4 KiB body limit here.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <spdlog/logger.h>

#include "legcal/util/expected.hpp"

namespace legcal::daemon {

class DeviceManager;

struct HttpListen {
  std::string host = "127.0.0.1";
  int port = 0;  ///< 0: any free port (the log names it)
};

/// The `http` value: "" or "off" (no HTTP server); "PORT" or ":PORT" (127.0.0.1:PORT); "IPV4:PORT";
/// "[IPV6]:PORT". Hosts are numeric addresses only; an error says what is wrong.
[[nodiscard]] Expected<std::optional<HttpListen>, std::string> parse_http_listen(const std::string& spec);
/// HOST:PORT ([HOST]:PORT for IPv6), as parse_http_listen reads it back.
[[nodiscard]] std::string to_string(const HttpListen& l);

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
