#include "legcal/daemon/http.hpp"

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include <fcntl.h>
#include <grp.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include "legcal/daemon/daemon.hpp"
#include "legcal/daemon/metrics.hpp"
#include "legcal/daemon/request.hpp"
#include "legcal/daemon/web_assets.hpp"
#include "legcal/link/link.hpp"
#include "legcal/session/session.hpp"

// Last: included before Eigen (through session.hpp), cpp-httplib's headers (with its pkg-config flags: OpenSSL,
// zlib, brotli) broke Eigen's product templates under clang.
#include <httplib.h>

namespace legcal::daemon {

using nlohmann::ordered_json;

namespace {
constexpr std::size_t kMaxBodyBytes = 4096;  // the largest body a route takes is {"window_s": N, "push": B}
constexpr const char* kMetricsType = "text/plain; version=0.0.4; charset=utf-8";
constexpr const char* kJsonType = "application/json";
constexpr int kEventIntervalMs = 500;
constexpr int kMaxEventStreams = 8;  // each open page holds one worker thread
constexpr int kWorkerThreads = kMaxEventStreams + 4;

// The page and its API come from this server only: no inline script, no other origin, no framing.
constexpr const char* kContentSecurityPolicy =
    "default-src 'none'; script-src 'self'; style-src 'self'; connect-src 'self'; img-src 'self' data:; "
    "base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

std::string random_token() {
  unsigned char bytes[32];
  std::size_t got = 0;
  while (got < sizeof(bytes)) {
    const ssize_t n = ::getrandom(bytes + got, sizeof(bytes) - got, 0);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      return "";
    }
    got += static_cast<std::size_t>(n);
  }
  static const char* kDigits = "0123456789abcdef";
  std::string s;
  for (const unsigned char b : bytes) {
    s.push_back(kDigits[b >> 4U]);
    s.push_back(kDigits[b & 0xFU]);
  }
  return s;
}

// The token file: a new random token at every start, readable by the daemon's user (and the socket's group when
// one is configured, as the control socket is), written to a temporary name and renamed so no reader sees half.
Expected<void, std::string> write_token(const std::string& path, const std::string& token,
                                        const std::string& group_name) {
  const std::string tmp = path + ".tmp";
  ::unlink(tmp.c_str());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    return make_unexpected("http: cannot create the token file '" + tmp + "': " + std::strerror(errno));
  }
  const std::string text = token + "\n";
  const bool wrote = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  bool shared = true;
  if (!group_name.empty()) {
    const group* g = ::getgrnam(group_name.c_str());
    shared = g != nullptr && ::fchown(fd, static_cast<uid_t>(-1), g->gr_gid) == 0 && ::fchmod(fd, 0640) == 0;
  }
  ::close(fd);
  if (!wrote || !shared || ::rename(tmp.c_str(), path.c_str()) != 0) {
    ::unlink(tmp.c_str());
    return make_unexpected("http: cannot write the token file '" + path + "'" +
                           (shared ? "" : " for group " + group_name));
  }
  return {};
}

bool same_text(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) {
    return false;
  }
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  }
  return diff == 0;
}

void json_error(httplib::Response& res, int status, const std::string& code, const std::string& message) {
  res.status = status;
  ordered_json j;
  j["ok"] = false;
  j["error"] = {{"code", code}, {"message", message}};
  res.set_content(j.dump(), kJsonType);
}

// A control-socket error code to its HTTP status.
int status_for(const std::string& code) {
  if (code == "unknown_device") {
    return 404;
  }
  if (code == "invalid_state") {
    return 409;
  }
  if (code == "bad_request" || code == "unknown_command" || code == "ambiguous_device") {
    return 400;
  }
  return 500;
}

}  // namespace

struct HttpServer::Impl {
  Impl(DeviceManager& d, ControlServer& c, HttpListen w, std::shared_ptr<spdlog::logger> l)
      : devices(d),
        control(c),
        where(std::move(w)),
        log(std::move(l)),
        metrics(static_cast<double>(link::unix_now_us()) * 1e-6) {}
  DeviceManager& devices;
  ControlServer& control;
  HttpListen where;
  std::shared_ptr<spdlog::logger> log;
  Metrics metrics;
  httplib::Server server;
  std::thread thread;
  std::string token;
  std::string token_path;
  std::atomic<int> streams{0};
  std::mutex mu;
  std::condition_variable cv;
  bool stopping = false;
  bool loopback = false;

  /// The control socket's answer to one request: the same JSON as the CLI gets (the last line; the commands
  /// used here answer in one line).
  ordered_json control_answer(const ordered_json& request) { return control_line(request.dump()); }
  ordered_json control_line(const std::string& request) {
    std::string last;
    control.handle_line(request, [&](const std::string& line) {
      last = line;
      return true;
    });
    return ordered_json::parse(last, nullptr, false);
  }

  void answer(httplib::Response& res, const ordered_json& a) {
    if (a.is_discarded() || !a.is_object()) {
      json_error(res, 500, "internal", "no answer from the control server");
      return;
    }
    if (!a.value("ok", false)) {
      const std::string code = a.contains("error") ? a["error"].value("code", std::string("internal")) : "internal";
      res.status = status_for(code);
    }
    res.set_content(a.dump(), kJsonType);
  }

  /// Requests whose Origin header is present must come from this server's own page (a cross-site page cannot set
  /// the Authorization header without a CORS preflight, which this server never grants; this is a second lock).
  bool origin_ok(const httplib::Request& req) const {
    if (!req.has_header("Origin")) {
      return true;
    }
    return req.get_header_value("Origin") == "http://" + req.get_header_value("Host");
  }

  /// On a loopback address, only requests naming this server by a loopback name: a page of another site whose
  /// name an attacker points at 127.0.0.1 (DNS rebinding) sends its own name as Host and is refused. On another
  /// address (the config's choice) any name may reach the server, so there is no list to check against.
  bool host_ok(const httplib::Request& req) const {
    if (!loopback) {
      return true;
    }
    const std::string host = req.get_header_value("Host");
    const std::string port = ":" + std::to_string(where.port);
    for (const char* name : {"127.0.0.1", "localhost", "[::1]"}) {
      if (host == std::string(name) + port) {
        return true;
      }
    }
    return false;
  }

  bool authorised(const httplib::Request& req, httplib::Response& res) const {
    if (!origin_ok(req)) {
      json_error(res, 403, "forbidden", "cross-origin request");
      return false;
    }
    const std::string auth = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (auth.compare(0, prefix.size(), prefix) != 0 || !same_text(auth.substr(prefix.size()), token)) {
      res.set_header("WWW-Authenticate", "Bearer realm=\"legcald\"");
      json_error(res, 401, "unauthorized", "write actions need the token of " + token_path);
      return false;
    }
    return true;
  }
};

HttpServer::HttpServer(DeviceManager& devices, ControlServer& control, HttpListen where,
                       std::shared_ptr<spdlog::logger> log)
    : impl_(std::make_unique<Impl>(devices, control, std::move(where), std::move(log))) {}

HttpServer::~HttpServer() {
  stop();
}

std::string HttpServer::token_path() const {
  return impl_->token_path;
}

Expected<int, std::string> HttpServer::listen() {
  Impl& m = *impl_;
  const DaemonConfig& cfg = m.devices.config();
  m.token = random_token();
  if (m.token.empty()) {
    return make_unexpected(std::string("http: no random bytes for the token: ") + std::strerror(errno));
  }
  ::mkdir(cfg.state_dir.c_str(), 0750);
  m.token_path = cfg.state_dir + "/http.token";
  const auto wrote = write_token(m.token_path, m.token, cfg.socket_group);
  if (!wrote) {
    return make_unexpected(wrote.error());
  }

  m.loopback = m.where.host == "::1" || m.where.host.compare(0, 4, "127.") == 0;
  m.server.set_pre_routing_handler([&m](const httplib::Request& req, httplib::Response& res) {
    if (m.host_ok(req)) {
      return httplib::Server::HandlerResponse::Unhandled;
    }
    json_error(res, 421, "misdirected", "this server answers to 127.0.0.1, localhost or [::1] only");
    return httplib::Server::HandlerResponse::Handled;
  });
  m.server.new_task_queue = [] { return new httplib::ThreadPool(kWorkerThreads); };
  m.server.set_payload_max_length(kMaxBodyBytes);
  m.server.set_read_timeout(5, 0);
  m.server.set_write_timeout(5, 0);
  m.server.set_default_headers({{"X-Content-Type-Options", "nosniff"},
                                {"Cache-Control", "no-store"},
                                {"Referrer-Policy", "no-referrer"},
                                {"Content-Security-Policy", kContentSecurityPolicy}});
  m.server.Get("/metrics", [&m](const httplib::Request&, httplib::Response& res) {
    res.set_content(m.metrics.render(m.devices.sessions()), kMetricsType);
  });
  for (const WebAsset& a : web_assets()) {
    // cpp-httplib's routes are regular expressions: the file name's dots matched literally.
    std::string path;
    for (const char* c = a.path; *c != '\0'; ++c) {
      path += *c == '.' ? std::string("\\.") : std::string(1, *c);
    }
    const auto serve = [a](const httplib::Request&, httplib::Response& res) {
      res.set_content(reinterpret_cast<const char*>(a.data), a.size, a.content_type);
    };
    m.server.Get(path, serve);
    if (std::string(a.path) == "/index.html") {
      m.server.Get("/", serve);
    }
  }
  m.server.Get("/api/status", [&m](const httplib::Request&, httplib::Response& res) {
    m.answer(res, m.control_answer({{"cmd", "status"}}));
  });
  m.server.Get(R"(/api/devices/([0-9a-fA-F]{1,16})/history)",
               [&m](const httplib::Request& req, httplib::Response& res) {
                 m.answer(res, m.control_answer({{"cmd", "show"}, {"device", req.matches[1].str()}}));
               });
  m.server.Get("/api/events", [&m](const httplib::Request&, httplib::Response& res) {
    if (m.streams.fetch_add(1) >= kMaxEventStreams) {
      m.streams.fetch_sub(1);
      json_error(res, 503, "busy", "too many open event streams");
      return;
    }
    res.set_chunked_content_provider(
        "text/event-stream",
        [&m](std::size_t, httplib::DataSink& sink) {
          const std::string event = "data: " + m.control_answer({{"cmd", "status"}}).dump() + "\n\n";
          if (!sink.write(event.data(), event.size())) {
            return false;
          }
          std::unique_lock<std::mutex> lock(m.mu);
          if (m.cv.wait_for(lock, std::chrono::milliseconds(kEventIntervalMs), [&m] { return m.stopping; })) {
            sink.done();
          }
          return true;
        },
        [&m](bool) { m.streams.fetch_sub(1); });
  });
  // Write actions: the control socket's own commands, with its rules; only the keys named here from the body.
  m.server.Post(R"(/api/devices/([0-9a-fA-F]{1,16})/(calibrate|push|cancel))",
                [&m](const httplib::Request& req, httplib::Response& res) {
                  if (!m.authorised(req, res)) {
                    return;
                  }
                  const std::string cmd = req.matches[2].str();
                  const auto line = http_action_line(cmd, req.matches[1].str(), req.body);
                  if (!line) {
                    json_error(res, 400, line.error().code, line.error().message);
                    return;
                  }
                  m.log->info("http: {} {} from {}", cmd, req.matches[1].str(), req.remote_addr);
                  m.answer(res, m.control_line(*line));
                });
  m.server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
    if (res.body.empty()) {
      res.set_content(std::to_string(res.status) + "\n", "text/plain; charset=utf-8");
    }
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
  m.log->info("http listening on {} (the dashboard at /, GET /metrics; write token in {})", to_string(m.where),
              m.token_path);
  return port;
}

void HttpServer::start() {
  Impl& m = *impl_;
  m.thread = std::thread([&m] { m.server.listen_after_bind(); });
}

void HttpServer::stop() {
  Impl& m = *impl_;
  {
    const std::lock_guard<std::mutex> lock(m.mu);
    m.stopping = true;
  }
  m.cv.notify_all();
  if (m.thread.joinable()) {
    m.server.stop();
    m.thread.join();
  }
}

}  // namespace legcal::daemon
