#include <algorithm>
#include <cctype>
#include <chrono>
#include <set>

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include "legcal/daemon/daemon.hpp"

namespace legcal::daemon {
namespace {

constexpr int kPollMs = 10;
constexpr int kHandshakeAttempts = 4;
constexpr std::uint64_t kHandshakeTimeoutUs = 300000;

// GetDeviceInfo until the DeviceInfo comes (a hub already streaming, or one still booting, may need a retry).
Expected<proto::DeviceInfo, std::string> handshake(link::Link& l, std::vector<link::Packet>* early) {
  for (int attempt = 0; attempt < kHandshakeAttempts; ++attempt) {
    const auto sent = l.send(proto::GetDeviceInfo{});
    if (!sent) {
      return make_unexpected(sent.error().message);
    }
    const std::uint64_t deadline = link::mono_now_us() + kHandshakeTimeoutUs;
    while (link::mono_now_us() < deadline) {
      std::vector<link::Packet> got;
      const auto n = l.poll(&got, kPollMs);
      if (!n) {
        return make_unexpected(n.error().message);
      }
      for (std::size_t i = 0; i < got.size(); ++i) {
        if (got[i].id == proto::MsgId::kDeviceInfo) {
          const auto info = link::decode<proto::DeviceInfo>(got[i]);
          if (info) {
            early->assign(got.begin() + static_cast<std::ptrdiff_t>(i) + 1, got.end());
            return *info;
          }
        }
      }
    }
  }
  return make_unexpected(std::string("no DeviceInfo in answer to GetDeviceInfo"));
}

}  // namespace

DeviceManager::DeviceManager(DaemonConfig config, std::shared_ptr<spdlog::logger> log)
    : config_(std::move(config)), log_(std::move(log)), store_(config_.state_dir) {
  if (::pipe2(wake_pipe_, O_CLOEXEC | O_NONBLOCK) != 0) {
    wake_pipe_[0] = wake_pipe_[1] = -1;
  }
  if (!config_.sim_dir.empty()) {
    sources_.push_back(link::make_sim_dir_source(config_.sim_dir));
  }
  if (config_.usb) {
    sources_.push_back(link::make_usb_source(config_.hid_backend, config_.usb_vid, config_.usb_pid));
  }
  if (!config_.can_interfaces.empty()) {
    sources_.push_back(
        link::make_can_source(config_.can_interfaces, std::chrono::milliseconds(config_.can_probe_interval_ms)));
  }
}

DeviceManager::~DeviceManager() {
  stop();
  for (const int fd : wake_pipe_) {
    if (fd >= 0) {
      ::close(fd);
    }
  }
}

void DeviceManager::start() {
  for (const auto& s : sources_) {
    log_->info("watching {}", s->describe());
  }
  scanner_ = std::thread([this] { scan_loop(); });
}

void DeviceManager::stop() {
  if (stop_.exchange(true)) {
    return;
  }
  if (wake_pipe_[1] >= 0) {
    const char b = 1;
    (void)!::write(wake_pipe_[1], &b, 1);
  }
  if (scanner_.joinable()) {
    scanner_.join();
  }
  std::map<std::string, std::unique_ptr<Connection>> conns;
  {
    const std::lock_guard<std::mutex> lock(mu_);
    conns.swap(connections_);
  }
  for (auto& [key, c] : conns) {
    if (c->thread.joinable()) {
      c->thread.join();
    }
  }
}

std::shared_ptr<session::Session> DeviceManager::session_for(std::uint64_t serial) {
  const std::lock_guard<std::mutex> lock(mu_);
  auto it = sessions_.find(serial);
  if (it != sessions_.end()) {
    return it->second;
  }
  auto s = std::make_shared<session::Session>(serial, config_.session,
                                              session::make_pipeline_solver(config_.session.pipeline), &store_);
  sessions_[serial] = s;
  return s;
}

void DeviceManager::scan_loop() {
  while (!stop_.load()) {
    std::vector<pollfd> fds;
    fds.push_back(pollfd{wake_pipe_[0], POLLIN, 0});
    for (const auto& s : sources_) {
      if (s->wake_fd() >= 0) {
        fds.push_back(pollfd{s->wake_fd(), POLLIN, 0});
      }
    }
    (void)::poll(fds.data(), fds.size(), static_cast<int>(config_.scan_interval_ms));
    scan_passes_.fetch_add(1);
    if (stop_.load()) {
      break;
    }
    if ((fds[0].revents & POLLIN) != 0) {
      // A finished connection pokes the pipe to be reaped now; left unread it would keep poll() from ever
      // sleeping again (legcald spun a core after the first device went away).
      char buf[64];
      while (::read(wake_pipe_[0], buf, sizeof buf) > 0) {
      }
    }
    for (const auto& s : sources_) {
      s->drain();
    }
    std::vector<link::DeviceSpec> present;
    for (const auto& s : sources_) {
      s->scan(&present);
    }
    const auto now = std::chrono::steady_clock::now();
    std::vector<std::unique_ptr<Connection>> finished;
    {
      const std::lock_guard<std::mutex> lock(mu_);
      for (auto it = connections_.begin(); it != connections_.end();) {
        if (it->second->done.load()) {
          finished.push_back(std::move(it->second));
          it = connections_.erase(it);
        } else {
          ++it;
        }
      }
      for (const link::DeviceSpec& spec : present) {
        if (connections_.count(spec.key) != 0) {
          continue;
        }
        const auto r = retry_after_.find(spec.key);
        if (r != retry_after_.end() && now < r->second) {
          continue;
        }
        retry_after_[spec.key] = now + std::chrono::seconds(1);
        auto c = std::make_unique<Connection>();
        c->spec = spec;
        Connection* raw = c.get();
        c->thread = std::thread([this, raw] { run_connection(raw); });
        connections_[spec.key] = std::move(c);
      }
    }
    for (auto& c : finished) {
      c->thread.join();
    }
  }
}

void DeviceManager::run_connection(Connection* c) {
  const link::LinkSettings settings{config_.hid_backend,
                                    config_.can_fd ? proto::CanFormat::kFd : proto::CanFormat::kClassic};
  std::unique_ptr<link::Link> l = link::make_link(c->spec, settings);
  const auto opened = l->open();
  if (!opened) {
    log_->debug("{}: {}", c->spec.key, opened.error().message);
    c->done.store(true);
    return;
  }
  std::vector<link::Packet> packets;
  const auto info = handshake(*l, &packets);
  if (!info) {
    log_->warn("{}: handshake failed: {}", l->describe(), info.error());
    c->done.store(true);
    return;
  }
  std::shared_ptr<session::Session> s = session_for(info->serial);
  if (s->connected()) {
    // One device on two links at once (USB and CAN): the first one keeps it.
    log_->warn("{}: device {} is already attached on another link; ignored", l->describe(),
               session::serial_text(info->serial));
    c->done.store(true);
    return;
  }
  log_->info("{}: device {} attached (fw {}.{}.{}, {} Hz)", l->describe(), session::serial_text(info->serial),
             info->fw_major, info->fw_minor, info->fw_patch, info->sample_rate_hz);
  s->attach(l.get(), *info, link::mono_now_us());
  std::string why = "daemon stopping";
  while (!stop_.load()) {
    for (const link::Packet& p : packets) {
      s->on_packet(p, p.rx_us);
    }
    packets.clear();
    s->tick(link::mono_now_us());
    const auto n = l->poll(&packets, kPollMs);
    if (!n) {
      if (n.error().code == link::LinkError::kDisconnected || n.error().code == link::LinkError::kNotOpen) {
        why = n.error().message;
        break;
      }
      log_->warn("{}: {}", l->describe(), n.error().message);
    }
  }
  s->detach(link::mono_now_us(), why);
  l->close();
  log_->info("{}: device {} detached: {}", c->spec.key, session::serial_text(info->serial), why);
  {
    // Reconnect at once when the device is still (or again) present: a replug is not a failure.
    const std::lock_guard<std::mutex> lock(mu_);
    retry_after_.erase(c->spec.key);
  }
  c->done.store(true);
  if (wake_pipe_[1] >= 0) {
    const char b = 1;
    (void)!::write(wake_pipe_[1], &b, 1);
  }
}

std::vector<std::shared_ptr<session::Session>> DeviceManager::sessions() const {
  const std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::shared_ptr<session::Session>> v;
  for (const auto& [serial, s] : sessions_) {
    v.push_back(s);
  }
  return v;
}

std::shared_ptr<session::Session> DeviceManager::find(const std::string& id, std::string* code,
                                                      std::string* why) const {
  const auto all = sessions();
  std::string want;
  for (const char ch : id) {
    want.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(ch))));
  }
  // A serial is 16 hex digits; it may be given with or without its leading zeros, or as a unique prefix.
  const auto matches = [&](std::uint64_t serial) {
    const std::string full = session::serial_text(serial);
    const std::string stripped = full.substr(std::min(full.find_first_not_of('0'), full.size() - 1));
    return full.compare(0, want.size(), want) == 0 || stripped.compare(0, want.size(), want) == 0;
  };
  std::vector<std::shared_ptr<session::Session>> match;
  for (const auto& s : all) {
    if (id.empty() ? s->connected() : matches(s->serial())) {
      match.push_back(s);
    }
  }
  if (match.size() == 1) {
    return match.front();
  }
  if (match.empty()) {
    *code = "unknown_device";
    *why = id.empty() ? "no device connected" : "no device '" + id + "'";
  } else {
    *code = "ambiguous_device";
    *why = id.empty() ? std::to_string(match.size()) + " devices connected: give --device"
                      : "'" + id + "' matches " + std::to_string(match.size()) + " devices";
  }
  return nullptr;
}

nlohmann::ordered_json DeviceManager::sources_json() const {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const auto& s : sources_) {
    a.push_back(s->describe());
  }
  return a;
}

}  // namespace legcal::daemon
