#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <set>

#include <grp.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "legcal/daemon/daemon.hpp"
#include "legcal/daemon/request.hpp"
#include "legcal/io/hex.hpp"
#include "legcal/io/rec_file.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/version.hpp"

namespace legcal::daemon {

using nlohmann::ordered_json;

namespace {

constexpr int kProgressIntervalMs = 250;

ordered_json error_json(const ordered_json& id, const std::string& code, const std::string& message) {
  ordered_json j;
  if (!id.is_null()) {
    j["id"] = id;
  }
  j["ok"] = false;
  j["error"] = {{"code", code}, {"message", message}};
  return j;
}

bool send_all(int fd, const std::string& s) {
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = ::send(fd, s.data() + done, s.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

ControlServer::ControlServer(DeviceManager& devices, std::shared_ptr<spdlog::logger> log)
    : devices_(devices), log_(std::move(log)) {}

ControlServer::~ControlServer() {
  stop();
}

Expected<void, std::string> ControlServer::listen() {
  const DaemonConfig& c = devices_.config();
  const std::string& path = c.control_socket;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof(addr.sun_path)) {
    return make_unexpected("control socket path too long: '" + path + "'");
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const std::size_t slash = path.find_last_of('/');
  if (slash != std::string::npos && slash > 0) {
    ::mkdir(path.substr(0, slash).c_str(), 0755);  // the runtime directory; systemd creates it when it is ours
  }
  // A socket file left by a crashed daemon is removed; one a live daemon answers on is not.
  const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (probe >= 0) {
    if (::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0) {
      ::close(probe);
      return make_unexpected("another legcald is listening on '" + path + "'");
    }
    ::close(probe);
  }
  ::unlink(path.c_str());
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) {
    return make_unexpected(std::string("socket: ") + std::strerror(errno));
  }
  // Created with no access for anyone else, then opened up to exactly the configured mode and group.
  const mode_t old = ::umask(0177);
  const int b = ::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr));
  ::umask(old);
  if (b != 0) {
    return make_unexpected("bind '" + path + "': " + std::strerror(errno));
  }
  if (!c.socket_group.empty()) {
    const group* g = ::getgrnam(c.socket_group.c_str());
    if (g == nullptr) {
      return make_unexpected("socket_group '" + c.socket_group + "': no such group");
    }
    if (::chown(path.c_str(), static_cast<uid_t>(-1), g->gr_gid) != 0) {
      return make_unexpected("chown '" + path + "' to group " + c.socket_group + ": " + std::strerror(errno));
    }
  }
  if (::chmod(path.c_str(), static_cast<mode_t>(c.socket_mode)) != 0) {
    return make_unexpected("chmod '" + path + "': " + std::strerror(errno));
  }
  if (::listen(listen_fd_, 16) != 0) {
    return make_unexpected(std::string("listen: ") + std::strerror(errno));
  }
  return {};
}

void ControlServer::start() {
  acceptor_ = std::thread([this] { accept_loop(); });
}

void ControlServer::stop() {
  if (stop_.exchange(true)) {
    return;
  }
  if (acceptor_.joinable()) {
    acceptor_.join();
  }
  std::map<int, std::thread> clients;
  {
    const std::lock_guard<std::mutex> lock(mu_);
    for (auto& [fd, t] : clients_) {
      ::shutdown(fd, SHUT_RDWR);
    }
    clients.swap(clients_);
  }
  for (auto& [fd, t] : clients) {
    t.join();
    ::close(fd);
  }
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(devices_.config().control_socket.c_str());
    listen_fd_ = -1;
  }
}

void ControlServer::accept_loop() {
  while (!stop_.load()) {
    {
      // Join client threads that have ended.
      std::vector<int> done;
      std::vector<std::thread> joinable;
      {
        const std::lock_guard<std::mutex> lock(mu_);
        done.swap(finished_);
        for (const int fd : done) {
          auto it = clients_.find(fd);
          if (it != clients_.end()) {
            joinable.push_back(std::move(it->second));
            clients_.erase(it);
          }
        }
      }
      for (std::size_t i = 0; i < joinable.size(); ++i) {
        joinable[i].join();
        ::close(done[i]);
      }
    }
    pollfd p{listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 200) <= 0) {
      continue;
    }
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) {
      continue;
    }
    const std::lock_guard<std::mutex> lock(mu_);
    if (clients_.size() >= devices_.config().max_clients) {
      (void)send_all(fd, error_json(nullptr, "busy", "too many clients").dump() + "\n");
      ::close(fd);
      continue;
    }
    clients_[fd] = std::thread([this, fd] {
      serve(fd);
      const std::lock_guard<std::mutex> l(mu_);
      finished_.push_back(fd);
    });
  }
}

void ControlServer::serve(int fd) {
  const std::size_t limit = devices_.config().max_request_bytes;
  std::string buf;
  char chunk[4096];
  bool alive = true;
  while (alive && !stop_.load()) {
    pollfd p{fd, POLLIN, 0};
    const int r = ::poll(&p, 1, 200);
    if (r == 0) {
      continue;
    }
    if (r < 0 && errno == EINTR) {
      continue;
    }
    const ssize_t n = r < 0 ? -1 : ::recv(fd, chunk, sizeof(chunk), 0);
    if (n <= 0) {
      break;
    }
    buf.append(chunk, static_cast<std::size_t>(n));
    std::size_t nl = 0;
    while (alive && (nl = buf.find('\n')) != std::string::npos) {
      const std::string line = buf.substr(0, nl);
      buf.erase(0, nl + 1);
      if (line.size() + 1 > limit) {
        (void)send_all(
            fd, error_json(nullptr, "too_large", "request over " + std::to_string(limit) + " bytes").dump() + "\n");
        alive = false;
        break;
      }
      handle_line(line, [&](const std::string& out) { return send_all(fd, out + "\n"); });
    }
    if (buf.size() > limit) {
      // No newline within the limit: the rest of this line cannot be trusted to end, so the connection ends.
      (void)send_all(
          fd, error_json(nullptr, "too_large", "request over " + std::to_string(limit) + " bytes").dump() + "\n");
      break;
    }
  }
  ::shutdown(fd, SHUT_RDWR);
}

void ControlServer::handle_line(const std::string& line, const std::function<bool(const std::string&)>& emit) {
  const auto req = parse_request(line);
  if (!req) {
    log_->debug("bad request: {}", req.error().message);
    (void)emit(error_json(nullptr, req.error().code, req.error().message).dump());
    return;
  }
  const Request& r = *req;
  auto reply = [&](ordered_json j) {
    ordered_json out;
    if (!r.id.is_null()) {
      out["id"] = r.id;
    }
    out["ok"] = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      out[it.key()] = *it;
    }
    return emit(out.dump());
  };
  auto event = [&](const char* name, ordered_json j) {
    ordered_json out;
    if (!r.id.is_null()) {
      out["id"] = r.id;
    }
    out["event"] = name;
    for (auto it = j.begin(); it != j.end(); ++it) {
      out[it.key()] = *it;
    }
    return emit(out.dump());
  };
  auto error = [&](const std::string& code, const std::string& msg) { (void)emit(error_json(r.id, code, msg).dump()); };

  if (r.cmd == "version") {
    (void)reply({{"daemon", "legcald"},
                 {"version", legcal::version::kString},
                 {"protocol_version", proto::kProtocolVersion},
                 {"sources", devices_.sources_json()},
                 {"scan_passes", devices_.scan_passes()}});
    return;
  }
  if (r.cmd == "devices") {
    ordered_json a = ordered_json::array();
    for (const auto& s : devices_.sessions()) {
      const ordered_json st = s->status();
      ordered_json d;
      d["id"] = st["serial"];
      d["connected"] = st["connected"];
      d["link"] = st["link"];
      d["state"] = st["operation"]["state"];
      if (st.contains("device")) {
        d["fw_version"] = st["device"]["fw_version"];
        d["sample_rate_hz"] = st["device"]["sample_rate_hz"];
      }
      d["samples"] = st["ingest"]["samples"];
      d["calibrated"] = !st["current"].is_null() && st["current"]["source"] != "default";
      a.push_back(d);
    }
    (void)reply({{"devices", a}});
    return;
  }
  const std::string device = r.args.contains("device") ? r.args["device"].get<std::string>() : "";
  if (r.cmd == "status" && device.empty()) {
    ordered_json a = ordered_json::array();
    for (const auto& s : devices_.sessions()) {
      a.push_back(s->status());
    }
    (void)reply({{"status", a}});
    return;
  }
  std::string code;
  std::string why;
  const std::shared_ptr<session::Session> s = devices_.find(device, &code, &why);
  if (s == nullptr) {
    error(code, why);
    return;
  }
  if (r.cmd == "status") {
    (void)reply({{"status", ordered_json::array({s->status()})}});
    return;
  }
  if (r.cmd == "show") {
    (void)reply({{"show", s->show()}});
    return;
  }
  if (r.cmd == "solve") {
    if (!s->solve_now(&why)) {
      error("invalid_state", why);
      return;
    }
    (void)reply({{"device", session::serial_text(s->serial())}});
    return;
  }
  if (r.cmd == "cancel") {
    s->cancel();
    (void)reply({{"device", session::serial_text(s->serial())}});
    return;
  }

  // Operations: calibrate and push, optionally followed to their outcome.
  if (r.cmd == "calibrate" || r.cmd == "push") {
    std::uint64_t op = 0;
    const bool follow = r.args.value("follow", false);
    if (r.cmd == "calibrate") {
      const bool attach = r.args.value("attach", false);
      const ordered_json st = s->status();
      const std::string state = st["operation"]["state"].get<std::string>();
      if (attach && (state == "collecting" || state == "solving" || state == "pushing" || state == "verifying" ||
                     st["operation"]["waiting_for_device"].get<bool>())) {
        op = st["operation"]["op"].get<std::uint64_t>();
      } else if (attach && st["operation"]["op"].get<std::uint64_t>() != 0) {
        op = st["operation"]["op"].get<std::uint64_t>();  // already finished: its outcome is reported at once
      } else {
        op = s->start_calibration(r.args.value("window_s", 0.0),
                                  r.args.value("push", devices_.config().session.auto_push));
      }
    } else {
      op = s->push_latest(&why);
      if (op == 0) {
        error("invalid_state", why);
        return;
      }
    }
    const std::string serial = session::serial_text(s->serial());
    if (!follow) {
      (void)reply({{"device", serial}, {"op", op}});
      return;
    }
    std::uint64_t seen = 0;
    auto last_emit = std::chrono::steady_clock::now() - std::chrono::seconds(1);
    while (!stop_.load()) {
      const ordered_json o = s->operation(op);
      if (o.is_null()) {
        error("internal", "operation " + std::to_string(op) + " vanished");
        return;
      }
      if (o.contains("outcome")) {
        const ordered_json& outcome = o["outcome"];
        (void)reply({{"device", serial}, {"op", op}, {"outcome", outcome}});
        return;
      }
      const auto now = std::chrono::steady_clock::now();
      if (now - last_emit >= std::chrono::milliseconds(kProgressIntervalMs)) {
        ordered_json p = o;
        p["device"] = serial;
        p["connected"] = s->connected();
        if (!event("progress", p)) {
          return;  // the client went away; the operation goes on
        }
        last_emit = now;
      }
      seen = s->wait_change(seen, kProgressIntervalMs);
    }
    return;
  }

  if (r.cmd == "record") {
    const auto info = s->device_info();
    if (!info) {
      error("not_connected", "the device has not been connected since the daemon started");
      return;
    }
    std::vector<std::uint8_t> info_bytes(proto::kMaxPayloadSize);
    const auto n = proto::encode_payload(*info, Span<std::uint8_t>(info_bytes));
    info_bytes.resize(n ? *n : 0);
    if (!event("header", {{"device", session::serial_text(s->serial())},
                          {"device_info_version", proto::MessageTraits<proto::DeviceInfo>::kVersion},
                          {"device_info_hex", io::to_hex(info_bytes)},
                          {"start_unix_us", link::unix_now_us()},
                          {"start_mono_us", link::mono_now_us()}})) {
      return;
    }
    auto tap = std::make_shared<session::FrameTap>();
    s->add_tap(tap);
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::microseconds(static_cast<long long>(r.args["duration_s"].get<double>() * 1e6));
    std::size_t frames = 0;
    bool alive = true;
    while (alive && !stop_.load() && std::chrono::steady_clock::now() < end) {
      std::deque<std::pair<std::uint64_t, std::vector<std::uint8_t>>> batch;
      {
        std::unique_lock<std::mutex> lock(tap->mu);
        tap->cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return !tap->frames.empty(); });
        batch.swap(tap->frames);
      }
      for (const auto& [rx, frame] : batch) {
        if (!event("frame", {{"rx_us", rx}, {"frame", io::to_hex(frame)}})) {
          alive = false;
          break;
        }
        ++frames;
      }
    }
    s->remove_tap(tap);
    if (alive) {
      (void)reply({{"device", session::serial_text(s->serial())}, {"frames", frames}, {"dropped", tap->dropped}});
    }
    return;
  }
  error("unknown_command", "unknown cmd '" + r.cmd + "'");
}

}  // namespace legcal::daemon
