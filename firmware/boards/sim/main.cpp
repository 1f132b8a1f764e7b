// legcal-hub-sim: the whole hub as a host process. Three emulated ICM-20948s worn on the simulator's lower body,
// each behind the real driver on the SPI path, the real application (firmware::app::Hub), the real HID or CAN link
// code, and the A/B NV store on RAM or a file; the host side is a local SOCK_SEQPACKET socket that legcald discovers in
// its sim directory. See firmware/boards/common/include/legcal/firmware/boards/host_board.hpp for the main loop.
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "legcal/firmware/boards/emulated_imus.hpp"
#include "legcal/firmware/boards/host_board.hpp"
#include "legcal/sim/body_options.hpp"

namespace {

volatile std::sig_atomic_t g_slip_signal = 0;
extern "C" void on_slip_signal(int) {
  g_slip_signal = 1;
}

constexpr const char* kName = "legcal-hub-sim";
constexpr std::uint16_t kHwVersion = 0x0001;  // 0.1: the simulated board

int run(const legcal::firmware::boards::HubOptions& hub, const legcal::firmware::boards::EmulatorOptions& emu,
        const legcal::firmware::boards::SocketOptions& sock, const legcal::hal::sim::FaultConfig& faults) {
  using namespace legcal::firmware::boards;
  legcal::firmware::app::BoardInfo board;
  board.serial = hub.serial != 0 ? hub.serial : serial_from_seed(emu.seed);
  board.hw_version = kHwVersion;
  board.mag_fitted = emu.mag_fitted;

  HostClock clock(hub.time_mode(), hub.speed);
  EmulatedImus imus(emu, clock, hub.duration_s);
  if (!emu.truth_path.empty()) {
    std::string error;
    if (!imus.write_truth(emu.truth_path, &error)) {
      std::fprintf(stderr, "%s: %s\n", kName, error.c_str());
      return 2;
    }
  }
  std::string error;
  const auto nv = BoardNv::open(hub.nv_path, hub.refuse_lever_arms, &error);
  if (!nv) {
    std::fprintf(stderr, "%s: %s\n", kName, error.c_str());
    return 2;
  }
  LocalSocketPort::Settings s;
  s.can = !sock.can_socket.empty();
  s.path = s.can                      ? sock.can_socket
           : !sock.hid_socket.empty() ? sock.hid_socket
                                      : default_socket_path(board.serial, false);
  s.can_fd = sock.can_fd;
  s.node_id = static_cast<std::uint8_t>(sock.node_id);
  s.faults = faults;
  s.clock = &clock;
  const auto port = LocalSocketPort::open(s, &error);
  if (!port) {
    std::fprintf(stderr, "%s: %s\n", kName, error.c_str());
    return 2;
  }

  HubRunner::Hooks hooks;
  if (!emu.slip_on_signal.empty()) {
    (void)std::signal(SIGUSR1, on_slip_signal);
  }
  hooks.on_time = [&imus](std::uint64_t t_us) {
    imus.on_time(t_us);
    if (g_slip_signal != 0) {
      g_slip_signal = 0;
      if (imus.slip_now(t_us)) {
        std::fprintf(stderr, "%s: strap slip (SIGUSR1) at hub time %.3f s\n", kName, static_cast<double>(t_us) * 1e-6);
      }
    }
  };
  hooks.print_stats = [&imus]() { imus.print_stats(kName); };
  HubRunner runner(clock, imus.imus(), *port, nv->storage(), board, hooks);
  RunSettings rs;
  rs.board_name = kName;
  rs.description = imus.describe() + ", " + nv->describe();
  rs.duration_s = hub.duration_s;
  rs.print_stats = hub.stats;
  rs.stall = faults.stall;
  return runner.run(rs);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "legcal-hub-sim: the hub firmware as a host process (emulated IMUs on a simulated wearer, the real driver and "
      "application) serving USB-HID reports or CAN frames on a local socket"};
  legcal::firmware::boards::HubOptions hub;
  legcal::firmware::boards::EmulatorOptions emu;
  legcal::firmware::boards::SocketOptions sock;
  legcal::firmware::boards::add_socket_options(app, sock);
  legcal::firmware::boards::add_hub_options(app, hub);
  legcal::firmware::boards::add_emulator_options(app, emu);
  legcal::sim::BodyOptions body;
  legcal::sim::add_body_options(app, body);
  emu.configure_body = [&body](legcal::sim::SimConfig* c) { legcal::sim::apply_body_options(body, c); };
  legcal::firmware::boards::FaultOptions fault_options;
  legcal::firmware::boards::add_fault_options(app, fault_options);
  legcal::hal::sim::FaultConfig faults;
  try {
    app.parse(argc, argv);
    legcal::firmware::boards::check_hub_options(hub);
    std::string error;
    if (!legcal::firmware::boards::fault_config(fault_options, !sock.can_socket.empty(), &faults, &error)) {
      throw CLI::ValidationError("--fault", error);
    }
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    return run(hub, emu, sock, faults);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kName, e.what());
    return 2;
  }
}
