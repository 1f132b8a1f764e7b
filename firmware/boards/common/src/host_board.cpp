#include "legcal/firmware/boards/host_board.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include "legcal/firmware/storage/lever_arm_store.hpp"
#include "legcal/hal/linux/file_nv_storage.hpp"
#include "legcal/util/hex.hpp"

namespace legcal::firmware::boards {
namespace {

volatile std::sig_atomic_t g_stop = 0;

extern "C" void on_stop_signal(int /*signal*/) {
  g_stop = 1;
}

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a signal wakes the loop's poll() at once
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);  // the socket ports send with MSG_NOSIGNAL; this covers the rest
}

timespec to_timespec(std::uint64_t us) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(us / 1000000U);
  ts.tv_nsec = static_cast<long>((us % 1000000U) * 1000U);
  return ts;
}

/// mkdir -p, mode 0770 for what it creates (the socket directory is shared with legcald's group).
bool make_dirs(const std::string& dir, std::string* error) {
  std::string partial;
  std::size_t pos = 0;
  while (pos != std::string::npos) {
    pos = dir.find('/', pos + 1);
    partial = dir.substr(0, pos);
    if (partial.empty()) {
      continue;
    }
    if (::mkdir(partial.c_str(), 0770) != 0 && errno != EEXIST) {
      *error = "cannot create directory " + partial + ": " + std::strerror(errno);
      return false;
    }
  }
  return true;
}

std::string dirname_of(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos || slash == 0 ? std::string() : path.substr(0, slash);
}

}  // namespace

bool stop_requested() noexcept {
  return g_stop != 0;
}

// ---- clock ---------------------------------------------------------------------------------------------------

std::uint64_t HostClock::now_us() const noexcept {
  if (mode_ == TimeMode::kVirtual) {
    return virtual_us_;
  }
  const auto d = std::chrono::steady_clock::now() - origin_;
  const auto wall_us = std::chrono::duration_cast<std::chrono::microseconds>(d).count();
  if (speed_ == 1.0) {
    return static_cast<std::uint64_t>(wall_us);
  }
  return static_cast<std::uint64_t>(static_cast<double>(wall_us) * speed_);
}

std::uint64_t HostClock::wall_us(std::uint64_t hub_us) const noexcept {
  if (mode_ == TimeMode::kVirtual || speed_ == 1.0) {
    return hub_us;
  }
  return static_cast<std::uint64_t>(std::ceil(static_cast<double>(hub_us) / speed_));
}

void HostClock::delay_us(std::uint32_t us) noexcept {
  if (mode_ == TimeMode::kVirtual) {
    virtual_us_ += us;
    return;
  }
  // At least us of hub time: sleep_for may wake early on a signal, so sleep to the deadline.
  const std::uint64_t until = now_us() + us;
  for (std::uint64_t now = now_us(); now < until; now = now_us()) {
    std::this_thread::sleep_for(std::chrono::microseconds(wall_us(until - now)));
  }
}

void HostClock::advance_to(std::uint64_t t_us) noexcept {
  if (mode_ == TimeMode::kVirtual && t_us > virtual_us_) {
    virtual_us_ = t_us;
  }
}

// ---- paths -----------------------------------------------------------------------------------------------------

std::string default_sim_dir() {
  const char* xdg = std::getenv("XDG_RUNTIME_DIR");
  return xdg != nullptr && *xdg != '\0' ? std::string(xdg) + "/legcal/sim" : std::string("/run/legcal/sim");
}

std::uint64_t serial_from_seed(std::uint64_t seed) noexcept {
  return 0x4C43'0000'0000'0000ULL | (seed & 0x0000'FFFF'FFFF'FFFFULL);
}

std::string serial_hex(std::uint64_t serial) {
  char buf[kSerialHexDigits + 1];
  (void)legcal::serial_hex(serial, Span<char>(buf));
  return buf;
}

std::string default_socket_path(std::uint64_t serial, bool can) {
  return default_sim_dir() + "/" + serial_hex(serial) + (can ? ".can.sock" : ".hid.sock");
}

// ---- local socket port ---------------------------------------------------------------------------------------

/// What the Hub holds: a Link that forwards to the current one and accepts new hosts before each poll. Its
/// counters add up every link it has had.
class LocalSocketPort::ReplugLink final : public firmware::link::Link {
 public:
  explicit ReplugLink(LocalSocketPort& port) noexcept : port_(port) {}
  [[nodiscard]] std::uint8_t next_seq(proto::MsgId id) noexcept override { return port_.inner().next_seq(id); }
  [[nodiscard]] Expected<void, firmware::link::LinkError> send_packet(proto::MsgId id,
                                                                      Span<std::uint8_t> frame) noexcept override {
    return port_.inner().send_packet(id, frame);
  }
  void poll(firmware::link::PacketSink& sink) noexcept override {
    port_.accept();
    port_.inner().poll(sink);
  }
  [[nodiscard]] bool connected() const noexcept override { return port_.inner().connected(); }
  [[nodiscard]] const firmware::link::LinkStats& stats() const noexcept override {
    const firmware::link::LinkStats& now = port_.inner().stats();
    const firmware::link::LinkStats& e = port_.earlier_;
    total_.packets_sent = e.packets_sent + now.packets_sent;
    total_.packets_dropped = e.packets_dropped + now.packets_dropped;
    total_.packets_received = e.packets_received + now.packets_received;
    total_.rx_errors = e.rx_errors + now.rx_errors;
    total_.port_errors = e.port_errors + now.port_errors;
    return total_;
  }
  [[nodiscard]] std::uint8_t can_node_id() const noexcept override { return port_.inner().can_node_id(); }

 private:
  LocalSocketPort& port_;
  mutable firmware::link::LinkStats total_{};
};

LocalSocketPort::LocalSocketPort(const Settings& settings) : settings_(settings) {}
LocalSocketPort::~LocalSocketPort() = default;

std::unique_ptr<LocalSocketPort> LocalSocketPort::open(const Settings& settings, std::string* error) {
  const std::string dir = dirname_of(settings.path);
  if (!dir.empty() && !make_dirs(dir, error)) {
    return nullptr;
  }
  std::unique_ptr<LocalSocketPort> p(new LocalSocketPort(settings));
  const auto listening = p->server_.listen(settings.path);
  if (!listening) {
    *error = "cannot listen on " + settings.path + ": " + hal::to_string(listening.error()) +
             (listening.error() == hal::Error::kInvalidArgument ? " (path empty or longer than 107 bytes)" : "");
    return nullptr;
  }
  if (settings.can) {
    p->can_ = std::make_unique<hal::sim::SocketCanPort>(p->server_, settings.can_fd);
  } else {
    p->hid_ = std::make_unique<hal::sim::SocketHidEndpoint>(p->server_);
  }
  if (settings.faults.port_faults()) {
    if (settings.clock == nullptr) {
      *error = "fault injection needs the hub's clock";
      return nullptr;
    }
    if (settings.can) {
      p->faulty_can_ = std::make_unique<hal::sim::FaultyCanPort>(*p->can_, settings.faults, *settings.clock);
      p->faults_ = &p->faulty_can_->engine();
    } else {
      p->faulty_hid_ = std::make_unique<hal::sim::FaultyHidEndpoint>(*p->hid_, settings.faults, *settings.clock);
      p->faults_ = &p->faulty_hid_->engine();
    }
  }
  p->make_link();
  p->link_ = std::make_unique<ReplugLink>(*p);
  return p;
}

void LocalSocketPort::make_link() noexcept {
  if (settings_.can) {
    hal::CanPort& port = faulty_can_ ? static_cast<hal::CanPort&>(*faulty_can_) : *can_;
    can_link_ = std::make_unique<firmware::link::CanLink>(
        port, settings_.node_id, settings_.can_fd ? proto::CanFormat::kFd : proto::CanFormat::kClassic);
  } else {
    hal::HidEndpoint& ep = faulty_hid_ ? static_cast<hal::HidEndpoint&>(*faulty_hid_) : *hid_;
    hid_link_ = std::make_unique<firmware::link::HidLink>(ep);
  }
}

firmware::link::Link& LocalSocketPort::inner() noexcept {
  return can_link_ ? static_cast<firmware::link::Link&>(*can_link_) : static_cast<firmware::link::Link&>(*hid_link_);
}

firmware::link::Link& LocalSocketPort::link() noexcept {
  return *link_;
}

void LocalSocketPort::accept() noexcept {
  if (faults_ != nullptr) {
    // An injected disconnect is an unplug: the host's connection closes and the socket file goes, as a hidraw node
    // does; after it the board listens again and the host's next connection is a replug.
    const bool unplugged = faults_->unplugged();
    if (unplugged && server_.listening()) {
      server_.unlisten();
    } else if (!unplugged && !server_.listening()) {
      (void)server_.listen(settings_.path);  // on failure, tried again on the next poll
    }
  }
  server_.poll_accept();
  if (server_.connections() == connections_seen_) {
    return;
  }
  connections_seen_ = server_.connections();
  const firmware::link::LinkStats& old = inner().stats();
  earlier_.packets_sent += old.packets_sent;
  earlier_.packets_dropped += old.packets_dropped;
  earlier_.packets_received += old.packets_received;
  earlier_.rx_errors += old.rx_errors;
  earlier_.port_errors += old.port_errors;
  make_link();
}

void LocalSocketPort::wait_input(std::uint64_t timeout_us) noexcept {
  std::array<pollfd, 2> fds{};
  nfds_t n = 0;
  for (const int fd : {server_.listen_fd(), server_.peer_fd()}) {
    if (fd >= 0) {
      fds[n].fd = fd;
      fds[n].events = POLLIN;
      ++n;
    }
  }
  const timespec ts = to_timespec(timeout_us);
  (void)::ppoll(fds.data(), n, &ts, nullptr);
}

bool LocalSocketPort::wait_writable(std::uint64_t timeout_us) noexcept {
  if (!server_.connected()) {
    return true;  // nothing to send to: the link drops the packets, and counts them
  }
  pollfd fd{};
  fd.fd = server_.peer_fd();
  fd.events = POLLOUT;
  const timespec ts = to_timespec(timeout_us);
  // A SOCK_SEQPACKET peer is writable while its send buffer is less than a quarter full (unix_writable), which is
  // room for far more than one SampleFrame.
  return ::ppoll(&fd, 1, &ts, nullptr) == 1 && (fd.revents & POLLOUT) != 0;
}

std::string LocalSocketPort::describe() const {
  const std::string faults =
      faults_ != nullptr ? " (faults: " + hal::sim::describe(settings_.faults) + ")" : std::string();
  if (settings_.can) {
    return std::string(settings_.can_fd ? "CAN FD" : "classic CAN") + " node " + std::to_string(settings_.node_id) +
           " on local socket " + settings_.path + faults;
  }
  return "HID on local socket " + settings_.path + faults;
}

bool LocalSocketPort::fault_holds_time() const noexcept {
  if (faults_ == nullptr) {
    return false;
  }
  const std::uint64_t now = faults_->now_us();
  const hal::sim::FaultConfig& c = faults_->config();
  return c.disconnect.contains(now) || c.bus_off.contains(now) || (server_.connected() && faults_->throttled());
}

const hal::sim::FaultCounters* LocalSocketPort::fault_counters() const noexcept {
  return faults_ != nullptr ? &faults_->counters() : nullptr;
}

// ---- NV ----------------------------------------------------------------------------------------------------------

/// A flash whose write-protect pin is asserted: reads work, every erase and program fails.
class BoardNv::WriteProtected final : public hal::NvStorage {
 public:
  explicit WriteProtected(hal::NvStorage& inner) noexcept : inner_(inner) {}
  [[nodiscard]] std::size_t size_bytes() const noexcept override { return inner_.size_bytes(); }
  [[nodiscard]] std::size_t sector_size() const noexcept override { return inner_.sector_size(); }
  [[nodiscard]] std::size_t program_unit() const noexcept override { return inner_.program_unit(); }
  [[nodiscard]] hal::Result<void> read(std::size_t address, Span<std::uint8_t> out) noexcept override {
    return inner_.read(address, out);
  }
  [[nodiscard]] hal::Result<void> erase_sector(std::size_t /*address*/) noexcept override {
    return make_unexpected(hal::Error::kIo);
  }
  [[nodiscard]] hal::Result<void> program(std::size_t /*address*/,
                                          Span<const std::uint8_t> /*data*/) noexcept override {
    return make_unexpected(hal::Error::kIo);
  }

 private:
  hal::NvStorage& inner_;
};

BoardNv::BoardNv() = default;
BoardNv::~BoardNv() = default;

std::unique_ptr<BoardNv> BoardNv::open(const std::string& path, bool write_protected, std::string* error) {
  std::unique_ptr<BoardNv> nv(new BoardNv());
  nv->path_ = path;
  if (path.empty()) {
    // Two 4 KB sectors, as on the MCU image: the A/B slot store takes one sector per slot.
    nv->ram_ = std::make_unique<hal::sim::FlashEmulator>(hal::sim::FlashGeometry{8192, 4096, 8});
    nv->top_ = nv->ram_.get();
  } else {
    int err = 0;
    auto file = hal::linux_port::FileNvStorage::open(path.c_str(), hal::linux_port::FileNvGeometry{}, &err);
    if (!file) {
      *error = "cannot use " + path + " as NV storage: " + hal::to_string(file.error()) +
               (file.error() == hal::Error::kInvalidArgument ? " (a file of another size?)"
                : err != 0                                   ? std::string(" (") + std::strerror(err) + ")"
                                                             : std::string());
      return nullptr;
    }
    nv->file_ = std::move(*file);
    nv->top_ = nv->file_.get();
  }
  if (write_protected) {
    nv->protected_ = std::make_unique<WriteProtected>(*nv->top_);
    nv->top_ = nv->protected_.get();
  }
  return nv;
}

std::string BoardNv::describe() const {
  std::string s = path_.empty() ? std::string("NV in RAM") : "NV file " + path_;
  if (protected_) {
    s += " (write-protected: lever-arm stores fail)";
  }
  return s;
}

// ---- options -------------------------------------------------------------------------------------------------

void add_hub_options(CLI::App& app, HubOptions& o) {
  app.add_option("--time", o.time,
                 "real: the loop sleeps to each sample instant; virtual: the clock jumps to each instant, as fast as "
                 "the host reads, and stands still while no host is connected or it has not sent its first command")
      ->check(CLI::IsMember({"real", "virtual"}))
      ->capture_default_str();
  app.add_option("--speed", o.speed,
                 "Real time only: hub time runs this many times faster than the wall clock (now_us scales; the "
                 "loop's sleeps and the driver's waits shrink by the factor). The stream keeps the sample grid of "
                 "hub time, so a host sees speed times the sample rate")
      ->check(CLI::Range(kMinSpeed, kMaxSpeed))
      ->capture_default_str();
  app.add_option("--duration", o.duration_s, "Exit after this many seconds of hub time (0 = until SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--serial", o.serial, "Device serial reported in DeviceInfo (default: derived from --seed)");
  app.add_option("--nv", o.nv_path,
                 "File holding the NV flash (lever arms survive restarts; created when missing). Default: RAM");
  app.add_flag("--refuse-lever-arms", o.refuse_lever_arms,
               "Write-protect the NV flash: SetLeverArms is Nacked with kStorageFailure");
  app.add_flag("--stats", o.stats, "Print hub, link and driver counters on exit");
}

void check_hub_options(const HubOptions& o) {
  if (o.time_mode() == TimeMode::kVirtual && o.speed != 1.0) {
    throw CLI::ValidationError("--speed", "applies to --time real only (virtual time runs as fast as the host reads)");
  }
}

void add_can_options(CLI::App& app, SocketOptions& o) {
  app.add_flag("--can-fd", o.can_fd, "CAN FD frames (64 bytes) instead of classic CAN");
  app.add_option("--node-id", o.node_id, "CAN node id of the hub")->check(CLI::Range(1, 63))->capture_default_str();
}

void add_socket_options(CLI::App& app, SocketOptions& o, bool sim_board) {
  auto* hid = app.add_option(
      "--hid-socket", o.hid_socket,
      sim_board ? "Serve USB-HID reports on this local socket (default: " + default_sim_dir() + "/<serial>.hid.sock)"
                : std::string("Serve USB-HID reports on this local socket (the sim transport)"));
  auto* can = app.add_option("--can-socket", o.can_socket, "Serve CAN frames on this local socket instead");
  hid->excludes(can);
  if (sim_board) {
    add_can_options(app, o);
  }
}

// ---- faults ----------------------------------------------------------------------------------------------------

void add_fault_options(CLI::App& app, FaultOptions& o) {
  app.add_option("--fault", o.specs,
                 "Inject faults on the host link (repeatable; comma-separated KIND=VALUE): drop=P, corrupt=P, dup=P, "
                 "reorder=P (probability per report/frame sent to the host), stall=T:D, disconnect=T:D, bus-off=T:D "
                 "(CAN only; at hub time T s for D s), slow-host=N (the host takes N reports/frames per second). "
                 "See firmware/README.md")
      ->check(CLI::Validator(
          [](std::string& spec) {
            hal::sim::FaultConfig scratch;
            std::string error;
            return hal::sim::parse_fault_spec(spec, &scratch, &error) ? std::string() : error;
          },
          "SPEC"));
  app.add_option("--fault-seed", o.seed, "Seed of the fault draws (the same seed gives the same faults)")
      ->capture_default_str();
}

bool fault_config(const FaultOptions& o, bool can, hal::sim::FaultConfig* config, std::string* error) {
  *config = hal::sim::FaultConfig{};
  for (const std::string& spec : o.specs) {
    if (!hal::sim::parse_fault_spec(spec, config, error)) {
      return false;
    }
  }
  if (config->bus_off.scheduled() && !can) {
    *error = "'bus-off' applies to a CAN link only (this hub serves USB-HID)";
    return false;
  }
  config->seed = o.seed;
  return true;
}

// ---- runner ----------------------------------------------------------------------------------------------------

HubRunner::HubRunner(HostClock& clock, const std::array<firmware::sensing::Imu*, kImuCount>& imus, LinkPort& port,
                     hal::NvStorage& nv, const firmware::app::BoardInfo& board, Hooks hooks)
    : clock_(clock),
      imus_(imus),
      port_(port),
      board_(board),
      hooks_(std::move(hooks)),
      nv_(std::make_unique<firmware::storage::NvLeverArmStore>(nv)),
      recal_(std::make_unique<firmware::app::Recalibrator>()) {}

HubRunner::~HubRunner() = default;

void HubRunner::build_hub() {
  hub_.reset();
  hub_ = std::make_unique<firmware::app::Hub>(clock_, imus_, port_.link(), *nv_, *recal_, board_);
  hub_->start();
  if (hooks_.on_start) {
    hooks_.on_start(*hub_);
  }
}

int HubRunner::run(const RunSettings& settings) {
  install_signal_handlers();
  const char* name = settings.board_name.c_str();
  if (!nv_->usable()) {
    std::fprintf(stderr, "%s: the NV storage cannot hold two lever-arm slots\n", name);
    return 2;
  }
  const bool virtual_time = clock_.mode() == TimeMode::kVirtual;
  char speed[32] = "";
  if (!virtual_time && clock_.speed() != 1.0) {
    std::snprintf(speed, sizeof speed, " (x%g)", clock_.speed());
  }
  std::fprintf(stderr, "%s: serial %s, %s, %s time%s, %s\n", name, serial_hex(board_.serial).c_str(),
               port_.describe().c_str(), virtual_time ? "virtual" : "real", speed, settings.description.c_str());

  // Real time: the solve takes seconds (under the sanitizers, tens of seconds), so it runs beside the sampler.
  std::atomic<bool> worker_stop{false};
  std::thread worker;
  if (!virtual_time) {
    worker = std::thread([this, &worker_stop]() {
      while (!worker_stop.load(std::memory_order_relaxed)) {
        if (!recal_->run_pending()) {
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
      }
    });
  }

  build_hub();
  const std::uint64_t end_us =
      settings.duration_s > 0.0 ? static_cast<std::uint64_t>(settings.duration_s * 1e6 + 0.5) : UINT64_MAX;
  bool was_connected = false;
  std::uint32_t heard_mark = 0;  ///< packets received when the host was last seen absent (virtual time)
  bool stalled = false;
  constexpr std::uint64_t kIdleWaitUs = 100000;
  while (!stop_requested()) {
    hub_->tick();
    const std::uint64_t now = clock_.now_us();
    if (hooks_.on_time) {
      hooks_.on_time(now);
    }
    if (settings.stall.scheduled() && !stalled && now >= settings.stall.start_us && now < end_us) {
      // --fault stall: the main loop blocks (a hung flash erase, an interrupt storm). Nothing is sampled, sent or
      // answered meanwhile; the next tick finds the sample instants it missed and reports them as an overrun.
      stalled = true;
      ++stalls_;
      const std::uint64_t until = settings.stall.end_us();
      std::fprintf(stderr, "%s: fault: main loop stalled at hub time %.3f s until %.3f s\n", name,
                   static_cast<double>(now) * 1e-6, static_cast<double>(until) * 1e-6);
      if (virtual_time) {
        clock_.advance_to(until);
      } else {
        for (std::uint64_t t = clock_.now_us(); t < until && !stop_requested(); t = clock_.now_us()) {
          std::this_thread::sleep_for(
              std::chrono::microseconds(std::min<std::uint64_t>(clock_.wall_us(until - t), kIdleWaitUs)));
        }
      }
      continue;
    }
    const bool connected = port_.host_connected();
    if (connected != was_connected) {
      std::fprintf(stderr, "%s: host %s at hub time %.3f s\n", name, connected ? "connected" : "disconnected",
                   static_cast<double>(now) * 1e-6);
      was_connected = connected;
    }
    if (hub_->reset_requested()) {
      ++resets_;
      std::fprintf(stderr, "%s: reset requested, restarting the application\n", name);
      build_hub();
      continue;
    }
    if (virtual_time) {
      if (recal_->state() == firmware::app::RecalState::kReady) {
        (void)recal_->run_pending();
        continue;  // the next tick hands the result over at the same instant
      }
      if (now >= end_us || (hooks_.finished && hooks_.finished(now))) {
        break;
      }
      if (port_.fault_holds_time()) {
        clock_.advance_to(hub_->next_sample_us());  // an unplugged or throttled link does not stop the hub's clock
        continue;
      }
      if (!connected) {
        heard_mark = port_.link().stats().packets_received;
        port_.wait_input(kIdleWaitUs);  // hub time stands still until a host is there
        continue;
      }
      if (port_.link().stats().packets_received == heard_mark) {
        // ... and until it has said something: what follows its first command (the stream's timestamps, scheduled
        // faults) must not depend on how quickly the host process got to send it.
        port_.wait_input(kIdleWaitUs);
        continue;
      }
      if (port_.tx_pending() || !port_.wait_writable(0)) {
        (void)port_.wait_writable(kIdleWaitUs);  // the next tick drains the link's queue
        continue;
      }
      clock_.advance_to(hub_->next_sample_us());
    } else {
      if (now >= end_us || (hooks_.finished && hooks_.finished(now))) {
        break;
      }
      const std::uint64_t next = hub_->next_sample_us();
      if (next > now) {
        port_.wait_input(clock_.wall_us(next - now));
      }
    }
  }

  worker_stop.store(true, std::memory_order_relaxed);
  if (worker.joinable()) {
    worker.join();
  }
  std::fprintf(stderr, "%s: stopped at hub time %.3f s (%s)\n", name, static_cast<double>(clock_.now_us()) * 1e-6,
               stop_requested()                                      ? "signal"
               : hooks_.finished && hooks_.finished(clock_.now_us()) ? "end of the recording"
                                                                     : "duration reached");
  if (settings.print_stats) {
    print_stats(settings);
  }
  return 0;
}

void HubRunner::print_stats(const RunSettings& settings) const {
  const char* name = settings.board_name.c_str();
  const firmware::app::HubStats& s = hub_->stats();
  std::fprintf(stderr,
               "%s: hub: samples %u overruns %u stale_reads %u commands %u nacks %u frames_not_sent %u "
               "recalibrations %u internal_errors %u imu_errors %u/%u/%u resets %u\n",
               name, s.samples, s.overruns, s.stale_reads, s.commands, s.nacks, s.frames_not_sent, s.recalibrations,
               s.internal_errors, s.imu_errors[0], s.imu_errors[1], s.imu_errors[2], resets_);
  const firmware::link::LinkStats& l = port_.link().stats();
  std::fprintf(stderr, "%s: link: packets_sent %u packets_dropped %u packets_received %u rx_errors %u port_errors %u\n",
               name, l.packets_sent, l.packets_dropped, l.packets_received, l.rx_errors, l.port_errors);
  if (port_.fault_counters() != nullptr || settings.stall.scheduled()) {
    hal::sim::FaultCounters c = port_.fault_counters() != nullptr ? *port_.fault_counters() : hal::sim::FaultCounters{};
    c.stalls = stalls_;
    std::fprintf(stderr, "%s: faults: %s\n", name, hal::sim::format_counters(c).c_str());
  }
  if (hooks_.print_stats) {
    hooks_.print_stats();
  }
}

}  // namespace legcal::firmware::boards
