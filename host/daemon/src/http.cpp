#include "legcal/daemon/http.hpp"

#include <thread>

#include "legcal/daemon/daemon.hpp"
#include "legcal/daemon/metrics.hpp"
#include "legcal/link/link.hpp"
#include "legcal/session/session.hpp"

// Last: included before Eigen (through session.hpp), cpp-httplib's headers (with its pkg-config flags: OpenSSL,
// zlib, brotli) broke Eigen's product templates under clang.
#include <httplib.h>

namespace legcal::daemon {

namespace {
constexpr std::size_t kMaxBodyBytes = 4096;  // no route takes a body yet
constexpr const char* kMetricsType = "text/plain; version=0.0.4; charset=utf-8";
}  // namespace

struct HttpServer::Impl {
  Impl(DeviceManager& d, HttpListen w, std::shared_ptr<spdlog::logger> l)
      : devices(d), where(std::move(w)), log(std::move(l)), metrics(static_cast<double>(link::unix_now_us()) * 1e-6) {}
  DeviceManager& devices;
  HttpListen where;
  std::shared_ptr<spdlog::logger> log;
  Metrics metrics;
  httplib::Server server;
  std::thread thread;
};

HttpServer::HttpServer(DeviceManager& devices, HttpListen where, std::shared_ptr<spdlog::logger> log)
    : impl_(std::make_unique<Impl>(devices, std::move(where), std::move(log))) {}

HttpServer::~HttpServer() {
  stop();
}

Expected<int, std::string> HttpServer::listen() {
  Impl& m = *impl_;
  m.server.set_payload_max_length(kMaxBodyBytes);
  m.server.set_read_timeout(5, 0);
  m.server.set_write_timeout(5, 0);
  m.server.Get("/metrics", [&m](const httplib::Request&, httplib::Response& res) {
    res.set_content(m.metrics.render(m.devices.sessions()), kMetricsType);
  });
  m.server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    res.set_content(std::to_string(res.status) + "\n", "text/plain; charset=utf-8");
  });
  int port = m.where.port;
  if (port == 0) {
    port = m.server.bind_to_any_port(m.where.host);
  } else if (!m.server.bind_to_port(m.where.host, port)) {
    port = -1;
  }
  if (port < 0) {
    return make_unexpected("http: cannot listen on " + to_string(m.where) + " (address in use or not local?)");
  }
  m.where.port = port;
  m.log->info("http listening on {} (GET /metrics)", to_string(m.where));
  return port;
}

void HttpServer::start() {
  Impl& m = *impl_;
  m.thread = std::thread([&m] { m.server.listen_after_bind(); });
}

void HttpServer::stop() {
  Impl& m = *impl_;
  if (m.thread.joinable()) {
    m.server.stop();
    m.thread.join();
  }
}

}  // namespace legcal::daemon
