// legcald: the host daemon. Finds hubs (USB-HID, SocketCAN, sim sockets), calibrates them, pushes the lever arms
// back and keeps a history per device; a control socket serves the `legcal` CLI (host/daemon/README.md).
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <signal.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "legcal/daemon/config.hpp"
#include "legcal/daemon/daemon.hpp"
#include "legcal/daemon/http.hpp"
#include "legcal/version.hpp"

namespace {

struct Args {
  std::string config_path;
  std::string socket;
  std::string state_dir;
  std::string sim_dir;
  std::string log_level;
  std::string http;
  bool check_config = false;
};

int run(const Args& a) {
  using legcal::daemon::DaemonConfig;
  DaemonConfig cfg = legcal::daemon::default_config();
  if (!a.config_path.empty()) {
    auto loaded = legcal::daemon::load_config_file(a.config_path, cfg);
    if (!loaded) {
      std::fprintf(stderr, "legcald: %s\n", loaded.error().text(a.config_path).c_str());
      return 1;
    }
    cfg = *loaded;
  }
  // Command-line options override the file: each goes through the same validation as a file line.
  std::string overrides;
  const std::pair<const char*, const std::string*> opts[] = {{"control_socket", &a.socket},
                                                             {"state_dir", &a.state_dir},
                                                             {"sim_dir", &a.sim_dir},
                                                             {"log_level", &a.log_level},
                                                             {"http", &a.http}};
  for (const auto& [key, value] : opts) {
    if (!value->empty()) {
      overrides += std::string(key) + " = " + *value + "\n";
    }
  }
  auto merged = legcal::daemon::parse_config(overrides, cfg);
  if (!merged) {
    std::fprintf(stderr, "legcald: %s\n", merged.error().text("command line").c_str());
    return 1;
  }
  cfg = *merged;
  if (a.check_config) {
    std::fputs(legcal::daemon::config_to_text(cfg).c_str(), stdout);
    return 0;
  }

  auto log = spdlog::stderr_color_mt("legcald");
  log->set_level(spdlog::level::from_str(cfg.log_level));
  log->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");

  // Signals are taken by sigwait on this thread only; every thread started below inherits the mask.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  legcal::daemon::DeviceManager devices(cfg, log);
  legcal::daemon::ControlServer server(devices, log);
  const auto listening = server.listen();
  if (!listening) {
    log->error("{}", listening.error());
    return 1;
  }
  log->info("legcald listening on {} (state in {})", cfg.control_socket, cfg.state_dir);
  std::unique_ptr<legcal::daemon::HttpServer> http;
  if (!cfg.http.empty()) {
    const auto where = legcal::daemon::parse_http_listen(cfg.http);
    http = std::make_unique<legcal::daemon::HttpServer>(devices, server, **where, log);
    const auto bound = http->listen();
    if (!bound) {
      log->error("{}", bound.error());
      return 1;
    }
  }
  devices.start();
  server.start();
  if (http) {
    http->start();
  }
  int sig = 0;
  sigwait(&set, &sig);
  log->info("signal {}: stopping", sig);
  if (http) {
    http->stop();
  }
  server.stop();
  devices.stop();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "legcald: the legcal host daemon. Finds training-pants hubs on USB-HID, SocketCAN and the simulator's\n"
      "sockets, calibrates each one from a window of its motion, pushes the lever arms to it and verifies them by\n"
      "read-back, and keeps a history per device. The `legcal` CLI talks to it over the control socket.\n"
      "Runs in the foreground (systemd: Type=simple); SIGINT or SIGTERM stop it."};
  Args a;
  app.add_option("--config,-c", a.config_path, "configuration file (key = value; the keys: legcald(8))")
      ->check(CLI::ExistingFile);
  app.add_option("--socket", a.socket, "control socket path (overrides control_socket)");
  app.add_option("--state-dir", a.state_dir, "state directory for the result history (overrides state_dir)");
  app.add_option("--sim-dir", a.sim_dir, "directory watched for sim hub sockets, or 'off' (overrides sim_dir)");
  app.add_option("--log-level", a.log_level, "trace | debug | info | warn | error | off (overrides log_level)");
  app.add_option("--http", a.http,
                 "serve the dashboard (/) with its API and GET /metrics (Prometheus) on PORT (127.0.0.1), "
                 "ADDR:PORT or [ADDR6]:PORT, or 'off' (overrides http; default off); write actions need the "
                 "token in STATE_DIR/http.token, new at each start");
  app.add_flag("--check-config", a.check_config, "validate the configuration, print the effective one, exit");
  app.set_version_flag("--version", std::string("legcald ") + legcal::version::kString);
  CLI11_PARSE(app, argc, argv);
  return run(a);
}
