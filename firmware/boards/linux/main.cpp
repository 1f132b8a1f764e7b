// legcal-hub-linux: the hub application on a Linux-based hub, and in the HIL guest. The host link is SocketCAN
// (--can IFNAME), the HID function of a USB gadget (--hidg /dev/hidgN, or --usb-gadget UDC to create the gadget
// too), or a uhid device (--uhid); the IMUs are a replayed recording (--replay, what the HIL guest uses: the raw
// chip counts of tests/target/make_hub_window.py). The local socket of the sim board is accepted too, so the board
// can be exercised where there is neither a CAN interface nor a gadget. It carries no simulator: emulated IMUs on a
// simulated wearer are the sim board's (legcal-hub-sim).
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "legcal/firmware/boards/host_board.hpp"
#include "legcal/firmware/sensing/replay_imu.hpp"
#include "legcal/hal/linux/gadget_hid_endpoint.hpp"
#include "legcal/hal/linux/socket_can_port.hpp"
#include "legcal/hal/linux/uhid_endpoint.hpp"
#include "legcal/hal/linux/usb_hid_gadget.hpp"
#include "legcal/io/file.hpp"

namespace {

namespace firmware = legcal::firmware;
namespace hal = legcal::hal;
namespace proto = legcal::proto;

constexpr const char* kName = "legcal-hub-linux";
constexpr std::uint16_t kHwVersion = 0x0101;     // 1.1: the Linux hub
constexpr std::uint64_t kDefaultSerialSeed = 1;  // the serial without --serial (the sim board's for seed 1)

/// f_hid holds one IN report at a time (EAGAIN until the host has polled it), where the MCU's USB stack has an IN
/// FIFO: this queue stands in for that FIFO, so the two reports of a SampleFrame are not cut apart. The main loop
/// flushes it every millisecond while it is not empty (LinkPort::tx_pending).
class QueuedHidEndpoint final : public hal::HidEndpoint {
 public:
  static constexpr std::size_t kQueueReports = 64;

  explicit QueuedHidEndpoint(hal::HidEndpoint& inner) noexcept : inner_(inner) {}

  [[nodiscard]] hal::Result<void> send_report(legcal::Span<const std::uint8_t> report) noexcept override {
    if (report.empty() || report.size() > proto::kHidReportSize) {
      return legcal::make_unexpected(hal::Error::kInvalidArgument);
    }
    flush();
    if (count_ == kQueueReports) {
      return legcal::make_unexpected(hal::Error::kBusy);
    }
    Slot& s = queue_[(head_ + count_) % kQueueReports];
    s.size = report.size();
    std::copy(report.begin(), report.end(), s.bytes.begin());
    ++count_;
    flush();
    return {};
  }
  [[nodiscard]] hal::Result<std::size_t> receive_report(legcal::Span<std::uint8_t> out) noexcept override {
    flush();
    return inner_.receive_report(out);
  }
  [[nodiscard]] bool connected() const noexcept override { return inner_.connected(); }
  [[nodiscard]] bool pending() const noexcept { return count_ > 0; }

  void flush() noexcept {
    while (count_ > 0) {
      const Slot& s = queue_[head_];
      const auto sent = inner_.send_report(legcal::Span<const std::uint8_t>(s.bytes.data(), s.size));
      if (!sent && sent.error() == hal::Error::kBusy) {
        return;
      }
      // Sent, or the link is down: in both cases the report leaves the queue (stale data is not worth keeping).
      head_ = (head_ + 1) % kQueueReports;
      --count_;
    }
  }

 private:
  struct Slot {
    std::array<std::uint8_t, proto::kHidReportSize> bytes{};
    std::size_t size = 0;
  };
  hal::HidEndpoint& inner_;
  std::array<Slot, kQueueReports> queue_{};
  std::size_t head_ = 0;
  std::size_t count_ = 0;
};

/// What --fault puts under the link, and the clock its schedule runs on.
struct Faults {
  hal::sim::FaultConfig config;
  const hal::Clock& clock;
};

/// SocketCAN or the USB gadget. Neither exposes its descriptor, so waiting is sleeping: to the next sample
/// instant, or 1 ms while the link still holds frames for the port.
class LinuxPort final : public firmware::boards::LinkPort {
 public:
  static std::unique_ptr<LinuxPort> open_can(const std::string& ifname, bool fd, std::uint8_t node_id,
                                             const Faults& faults, std::string* error) {
    int err = 0;
    auto port = hal::linux_port::SocketCanPort::open(ifname.c_str(), &err);
    if (!port) {
      *error = "cannot open CAN interface " + ifname + ": " + hal::to_string(port.error()) +
               (err != 0 ? std::string(" (") + std::strerror(err) + ")" : std::string());
      return nullptr;
    }
    if (fd && !(*port)->fd_capable()) {
      *error = "CAN interface " + ifname + " is not CAN FD capable (MTU is not 72); drop --can-fd";
      return nullptr;
    }
    std::unique_ptr<LinuxPort> p(new LinuxPort());
    p->can_ = std::move(*port);
    hal::CanPort* top = p->can_.get();
    if (faults.config.port_faults()) {
      p->faulty_can_ = std::make_unique<hal::sim::FaultyCanPort>(*p->can_, faults.config, faults.clock);
      p->faults_ = &p->faulty_can_->engine();
      top = p->faulty_can_.get();
    }
    p->can_link_ = std::make_unique<firmware::link::CanLink>(*top, node_id,
                                                             fd ? proto::CanFormat::kFd : proto::CanFormat::kClassic);
    p->description_ = std::string(fd ? "CAN FD" : "classic CAN") + " node " + std::to_string(node_id) + " on " + ifname;
    return p;
  }
  static std::unique_ptr<LinuxPort> open_hidg(const std::string& device, const std::string& udc_state,
                                              const Faults& faults, std::string* error) {
    int err = 0;
    auto ep =
        hal::linux_port::GadgetHidEndpoint::open(device.c_str(), udc_state.empty() ? nullptr : udc_state.c_str(), &err);
    if (!ep) {
      *error = "cannot open USB gadget HID " + device + ": " + hal::to_string(ep.error()) +
               (err != 0 ? std::string(" (") + std::strerror(err) + ")" : std::string());
      return nullptr;
    }
    std::unique_ptr<LinuxPort> p(new LinuxPort());
    p->gadget_ = std::move(*ep);
    hal::HidEndpoint* bottom = p->gadget_.get();
    if (faults.config.port_faults()) {
      // Under the IN FIFO: a slow host leaves reports in the FIFO, as a host polling the endpoint slowly does.
      p->faulty_hid_ = std::make_unique<hal::sim::FaultyHidEndpoint>(*p->gadget_, faults.config, faults.clock);
      p->faults_ = &p->faulty_hid_->engine();
      bottom = p->faulty_hid_.get();
    }
    p->queued_ = std::make_unique<QueuedHidEndpoint>(*bottom);
    p->hid_link_ = std::make_unique<firmware::link::HidLink>(*p->queued_);
    p->description_ = "USB-HID gadget " + device;
    return p;
  }

  /// Creates a USB gadget with the hub's ids and HID function (configfs, bound to udc or the first UDC), then
  /// serves its /dev/hidgN: what a Linux hub with a device-mode USB port does, and what the HIL guest does on
  /// dummy_hcd. The gadget is removed when the board exits.
  static std::unique_ptr<LinuxPort> open_usb_gadget(const std::string& udc, const std::string& serial,
                                                    const Faults& faults, std::string* error) {
    hal::linux_port::UsbHidGadgetConfig cfg;
    cfg.vendor_id = proto::kUsbVendorId;
    cfg.product_id = proto::kUsbProductId;
    cfg.serial = serial.c_str();
    cfg.udc = udc.empty() ? nullptr : udc.c_str();
    cfg.report_descriptor =
        legcal::Span<const std::uint8_t>(proto::kHidReportDescriptor.data(), proto::kHidReportDescriptor.size());
    int err = 0;
    auto g = hal::linux_port::UsbHidGadget::create(cfg, &err);
    if (!g) {
      *error = std::string(
                   "cannot create the USB gadget (configfs mounted on /sys/kernel/config, libcomposite and "
                   "usb_f_hid loaded, a UDC present?): ") +
               hal::to_string(g.error()) + (err != 0 ? std::string(" (") + std::strerror(err) + ")" : std::string());
      return nullptr;
    }
    const std::string device = (*g)->device_path();
    const std::string state = (*g)->udc_state_path();
    // devtmpfs (or udev) makes the node a moment after the bind.
    for (int i = 0; i < 500 && ::access(device.c_str(), R_OK | W_OK) != 0; ++i) {
      const timespec ts{0, 10'000'000};
      (void)::nanosleep(&ts, nullptr);
    }
    auto p = open_hidg(device, state, faults, error);
    if (p) {
      p->gadget_owner_ = std::move(*g);
      p->description_ = "USB-HID gadget " + device + " (VID:PID 1209:4c43, created on " + state + ")";
    }
    return p;
  }
  /// A uhid device with the hub's ids and report descriptor: host programs see a hidraw device (bus USB).
  static std::unique_ptr<LinuxPort> open_uhid(const std::string& serial, const Faults& faults, std::string* error) {
    hal::linux_port::UhidConfig cfg;
    cfg.name = "legcal hub (uhid)";
    cfg.uniq = serial.c_str();
    cfg.vendor_id = proto::kUsbVendorId;
    cfg.product_id = proto::kUsbProductId;
    cfg.report_descriptor =
        legcal::Span<const std::uint8_t>(proto::kHidReportDescriptor.data(), proto::kHidReportDescriptor.size());
    int err = 0;
    auto ep = hal::linux_port::UhidEndpoint::create(cfg, "/dev/uhid", &err);
    if (!ep) {
      *error = std::string("cannot create the uhid device (uhid module loaded, /dev/uhid writable?): ") +
               hal::to_string(ep.error()) + (err != 0 ? std::string(" (") + std::strerror(err) + ")" : std::string());
      return nullptr;
    }
    std::unique_ptr<LinuxPort> p(new LinuxPort());
    p->uhid_ = std::move(*ep);
    hal::HidEndpoint* top = p->uhid_.get();
    if (faults.config.port_faults()) {
      p->faulty_hid_ = std::make_unique<hal::sim::FaultyHidEndpoint>(*p->uhid_, faults.config, faults.clock);
      p->faults_ = &p->faulty_hid_->engine();
      top = p->faulty_hid_.get();
    }
    p->hid_link_ = std::make_unique<firmware::link::HidLink>(*top);
    p->description_ = "uhid device (VID:PID 1209:4c43, serial " + serial + ")";
    return p;
  }

  [[nodiscard]] firmware::link::Link& link() noexcept override {
    return can_link_ ? static_cast<firmware::link::Link&>(*can_link_) : static_cast<firmware::link::Link&>(*hid_link_);
  }
  [[nodiscard]] bool host_connected() const noexcept override {
    return can_link_ ? can_link_->connected() : uhid_ ? uhid_->connected() : gadget_->connected();
  }
  [[nodiscard]] bool tx_pending() const noexcept override {
    return can_link_ ? can_link_->queued_frames() > 0 : queued_ ? queued_->pending() : false;
  }
  void wait_input(std::uint64_t timeout_us) noexcept override {
    const std::uint64_t us = tx_pending() && timeout_us > kFlushUs ? kFlushUs : timeout_us;
    const timespec ts{static_cast<time_t>(us / 1000000U), static_cast<long>((us % 1000000U) * 1000U)};
    (void)::nanosleep(&ts, nullptr);
    if (queued_) {
      queued_->flush();
    }
  }
  [[nodiscard]] bool wait_writable(std::uint64_t timeout_us) noexcept override {
    if (tx_pending()) {
      wait_input(timeout_us);
    }
    return !tx_pending();
  }
  [[nodiscard]] std::string describe() const override {
    return faults_ != nullptr ? description_ + " (faults: " + hal::sim::describe(faults_->config()) + ")"
                              : description_;
  }
  [[nodiscard]] bool fault_holds_time() const noexcept override {
    if (faults_ == nullptr) {
      return false;
    }
    const std::uint64_t now = faults_->now_us();
    const hal::sim::FaultConfig& c = faults_->config();
    // After a bus-off the link says disconnected until a frame goes out, and in virtual time only a sample sends one.
    return c.disconnect.contains(now) || c.bus_off.contains(now) || faults_->throttled() ||
           (can_link_ && !can_link_->connected());
  }
  [[nodiscard]] const hal::sim::FaultCounters* fault_counters() const noexcept override {
    return faults_ != nullptr ? &faults_->counters() : nullptr;
  }

 private:
  static constexpr std::uint64_t kFlushUs = 1000;  // a full-speed interrupt endpoint's polling interval
  LinuxPort() = default;

  std::unique_ptr<hal::linux_port::UsbHidGadget> gadget_owner_;  ///< declared first: removed after its endpoint
  std::unique_ptr<hal::linux_port::SocketCanPort> can_;
  std::unique_ptr<hal::linux_port::UhidEndpoint> uhid_;
  std::unique_ptr<hal::linux_port::GadgetHidEndpoint> gadget_;
  std::unique_ptr<QueuedHidEndpoint> queued_;
  std::unique_ptr<hal::sim::FaultyCanPort> faulty_can_;
  std::unique_ptr<hal::sim::FaultyHidEndpoint> faulty_hid_;
  hal::sim::FaultEngine* faults_ = nullptr;
  std::unique_ptr<firmware::link::CanLink> can_link_;
  std::unique_ptr<firmware::link::HidLink> hid_link_;
  std::string description_;
};

/// A recorded window as the three IMUs; sample 0 plays at the hub's first sample instant, the last one holds.
class ReplayImus {
 public:
  static std::unique_ptr<ReplayImus> open(const std::string& path, const hal::Clock& clock, std::string* error) {
    std::ifstream f(path, std::ios::binary);
    if (!f) {
      *error = "cannot read replay file " + path;
      return nullptr;
    }
    std::unique_ptr<ReplayImus> r(new ReplayImus());
    r->bytes_.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    auto rec = firmware::sensing::ReplayRecording::parse(r->bytes_.data(), r->bytes_.size());
    if (!rec) {
      const firmware::sensing::ReplayError e = rec.error();
      *error = path + ": " +
               (e == firmware::sensing::ReplayError::kBadMagic    ? "not a hub window (magic LCH1, 128-byte header)"
                : e == firmware::sensing::ReplayError::kTruncated ? "truncated (fewer samples than the header says)"
                                                                  : "bad sample rate");
      return nullptr;
    }
    r->rec_ = std::make_unique<firmware::sensing::ReplayRecording>(*rec);
    for (std::size_t s = 0; s < 3; ++s) {
      r->imus_[s] = std::make_unique<firmware::sensing::ReplayImu>(*r->rec_, s, clock);
    }
    r->path_ = path;
    return r;
  }
  [[nodiscard]] std::array<firmware::sensing::Imu*, 3> imus() noexcept {
    return {imus_[0].get(), imus_[1].get(), imus_[2].get()};
  }
  /// True once hub time has reached the last sample's instant (the board checks after each tick, so that sample
  /// has gone out).
  [[nodiscard]] bool finished(std::uint64_t t_us) const noexcept {
    return t_us >= origin_us_ + static_cast<std::uint64_t>(rec_->count() - 1U) * 1000000ULL / rec_->rate_hz();
  }
  void rewind(std::uint64_t origin_us) noexcept {
    origin_us_ = origin_us;
    for (auto& i : imus_) {
      i->rewind(origin_us);
    }
  }
  [[nodiscard]] bool write_truth(const std::string& path, std::string* error) const {
    const auto& l = rec_->truth_lever_m();
    nlohmann::json j;
    const char* keys[] = {"l_mA", "l_mB", "l_nB", "l_nC"};
    for (std::size_t k = 0; k < 4; ++k) {
      j[keys[k]] = {l[3 * k], l[3 * k + 1], l[3 * k + 2]};
    }
    j["source"] = "replay header of " + path_;
    return legcal::io::write_text_file_atomic(path, j.dump(2) + "\n", error);
  }
  [[nodiscard]] std::string describe() const {
    return "replay of " + path_ + " (" + std::to_string(rec_->count()) + " samples at " +
           std::to_string(rec_->rate_hz()) + " Hz)";
  }

 private:
  ReplayImus() = default;
  std::vector<std::uint8_t> bytes_;
  std::unique_ptr<firmware::sensing::ReplayRecording> rec_;
  std::array<std::unique_ptr<firmware::sensing::ReplayImu>, 3> imus_;
  std::string path_;
  std::uint64_t origin_us_ = 0;
};

struct LinuxOptions {
  std::string can_ifname;
  std::string hidg;
  std::string usb_gadget;  ///< UDC name, or "auto" for the first one
  bool uhid = false;
  std::string udc_state;
  std::string replay;
  std::string truth_path;
};

int run(const firmware::boards::HubOptions& hub, const firmware::boards::SocketOptions& sock, const LinuxOptions& lo,
        const hal::sim::FaultConfig& fault_config) {
  firmware::app::BoardInfo board;
  board.serial = hub.serial != 0 ? hub.serial : firmware::boards::serial_from_seed(kDefaultSerialSeed);
  board.hw_version = kHwVersion;
  firmware::boards::HostClock clock(hub.time_mode(), hub.speed);
  std::string error;

  const std::unique_ptr<ReplayImus> replay = ReplayImus::open(lo.replay, clock, &error);
  if (!replay) {
    std::fprintf(stderr, "%s: %s\n", kName, error.c_str());
    return 2;
  }
  const std::array<firmware::sensing::Imu*, 3> imus = replay->imus();
  const std::string imu_text = replay->describe();
  if (!lo.truth_path.empty()) {
    if (!replay->write_truth(lo.truth_path, &error)) {
      std::fprintf(stderr, "%s: %s\n", kName, error.c_str());
      return 2;
    }
  }
  const auto nv = firmware::boards::BoardNv::open(hub.nv_path, hub.refuse_lever_arms, &error);
  if (!nv) {
    std::fprintf(stderr, "%s: %s\n", kName, error.c_str());
    return 2;
  }

  std::unique_ptr<firmware::boards::LinkPort> port;
  const auto node = static_cast<std::uint8_t>(sock.node_id);
  const Faults faults{fault_config, clock};
  if (!lo.can_ifname.empty()) {
    port = LinuxPort::open_can(lo.can_ifname, sock.can_fd, node, faults, &error);
  } else if (!lo.hidg.empty()) {
    port = LinuxPort::open_hidg(lo.hidg, lo.udc_state, faults, &error);
  } else if (!lo.usb_gadget.empty()) {
    port = LinuxPort::open_usb_gadget(lo.usb_gadget == "auto" ? std::string() : lo.usb_gadget,
                                      firmware::boards::serial_hex(board.serial), faults, &error);
  } else if (lo.uhid) {
    port = LinuxPort::open_uhid(firmware::boards::serial_hex(board.serial), faults, &error);
  } else {
    firmware::boards::LocalSocketPort::Settings s;
    s.can = !sock.can_socket.empty();
    s.path = s.can ? sock.can_socket : sock.hid_socket;
    s.can_fd = sock.can_fd;
    s.node_id = node;
    s.faults = fault_config;
    s.clock = &clock;
    port = firmware::boards::LocalSocketPort::open(s, &error);
  }
  if (!port) {
    std::fprintf(stderr, "%s: %s\n", kName, error.c_str());
    return 2;
  }

  firmware::boards::HubRunner::Hooks hooks;
  ReplayImus* r = replay.get();
  hooks.on_start = [r](firmware::app::Hub& h) { r->rewind(h.next_sample_us()); };
  // The recording's last sample is not held for ever: a frozen sample with a non-zero rate is motion no body makes,
  // and a host that calibrated on it would solve garbage. At the end of the recording the device goes away.
  hooks.finished = [r](std::uint64_t t_us) { return r->finished(t_us); };
  firmware::boards::HubRunner runner(clock, imus, *port, nv->storage(), board, hooks);
  firmware::boards::RunSettings rs;
  rs.board_name = kName;
  rs.description = imu_text + ", " + nv->describe();
  rs.duration_s = hub.duration_s;
  rs.print_stats = hub.stats;
  rs.stall = fault_config.stall;
  return runner.run(rs);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "legcal-hub-linux: the hub firmware on a Linux hub or the HIL guest, on SocketCAN or a USB gadget's HID "
      "function, with replayed IMUs"};
  firmware::boards::HubOptions hub;
  firmware::boards::SocketOptions sock;
  LinuxOptions lo;
  auto* can = app.add_option("--can", lo.can_ifname, "SocketCAN interface of the host link (e.g. can0, vcan0)");
  auto* hidg = app.add_option("--hidg", lo.hidg, "USB gadget HID device of the host link (e.g. /dev/hidg0)");
  app.add_option("--udc-state", lo.udc_state,
                 "UDC state file for --hidg (e.g. /sys/class/udc/dummy_udc.0/state), so a host detach is seen")
      ->needs(hidg);
  auto* gadget = app.add_option("--usb-gadget", lo.usb_gadget,
                                "Create a USB gadget with the hub's ids and serve its HID function; the value is the "
                                "UDC (a name in /sys/class/udc, e.g. dummy_udc.0) or 'auto' for the first one");
  auto* uhid =
      app.add_flag("--uhid", lo.uhid, "Serve a uhid device with the hub's ids (host programs see a USB hidraw device)");
  firmware::boards::add_can_options(app, sock);
  firmware::boards::add_socket_options(app, sock, false);
  auto* hid_socket = app.get_option("--hid-socket");
  auto* can_socket = app.get_option("--can-socket");
  can->excludes(hidg)->excludes(hid_socket)->excludes(can_socket)->excludes(gadget)->excludes(uhid);
  hidg->excludes(hid_socket)->excludes(can_socket)->excludes(gadget)->excludes(uhid);
  gadget->excludes(hid_socket)->excludes(can_socket)->excludes(uhid);
  uhid->excludes(hid_socket)->excludes(can_socket);
  app.add_option(
         "--replay", lo.replay,
         "Replay this hub window (tests/target/make_hub_window.py format, or `legcal replay FILE`) as the IMUs; "
         "the board stops at its end")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--truth", lo.truth_path,
                 "Write the replayed window's true lever arms (its header) to this JSON file");
  firmware::boards::add_hub_options(app, hub);
  firmware::boards::FaultOptions fault_options;
  firmware::boards::add_fault_options(app, fault_options);
  hal::sim::FaultConfig faults;
  try {
    app.parse(argc, argv);
    if (lo.can_ifname.empty() && lo.hidg.empty() && lo.usb_gadget.empty() && !lo.uhid && sock.hid_socket.empty() &&
        sock.can_socket.empty()) {
      throw CLI::RequiredError(
          "a host link: --can IFNAME, --hidg DEVICE, --usb-gadget UDC, --uhid, --hid-socket PATH or --can-socket PATH");
    }
    std::string error;
    const bool can_link = !lo.can_ifname.empty() || !sock.can_socket.empty();
    if (!firmware::boards::fault_config(fault_options, can_link, &faults, &error)) {
      throw CLI::ValidationError("--fault", error);
    }
    firmware::boards::check_hub_options(hub);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return run(hub, sock, lo, faults);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kName, e.what());
    return 2;
  }
}
