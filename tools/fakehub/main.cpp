// legcal_fake_hub: the simulated hub of the integration tests and the benchmark (fake_hub.hpp).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <signal.h>

#include "fake_hub.hpp"

int main(int argc, char** argv) {
  CLI::App app{"legcal_fake_hub: a simulated hub on the local transport, streaming a simulated suit"};
  legcal::fakehub::Options o;
  std::string nack = "none";
  std::string truth;
  std::string serial = "cafe0001";
  double exit_after_s = 0.0;
  app.add_option("--socket", o.socket_path, "socket to listen on (*.hid.sock or *.can.sock)")->required();
  app.add_option("--serial", serial, "device serial (hex)")->capture_default_str();
  app.add_option("--node", o.can_node, "CAN node id (CAN flavour)")->check(CLI::Range(1, 63))->capture_default_str();
  app.add_option("--rate", o.rate_hz, "sample rate (Hz)")
      ->check(CLI::IsMember({50.0, 100.0, 200.0, 400.0}))
      ->capture_default_str();
  app.add_option("--speed", o.speed, "hub seconds per real second")
      ->check(CLI::Range(0.1, 100.0))
      ->capture_default_str();
  app.add_option("--type", o.motion_type, "simulated motion type 0, 1, 2")
      ->check(CLI::Range(0, 2))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "simulator seed")->capture_default_str();
  app.add_option("--sim-duration", o.sim_duration_s, "seconds of simulated data (played in a loop)")
      ->check(CLI::Range(5.0, 3600.0))
      ->capture_default_str();
  app.add_flag("!--no-noise", o.mems_noise, "noise-free sensors (default: consumer MEMS)");
  app.add_option("--nack", nack, "SetLeverArms answers: none | always | once | refuse")
      ->check(CLI::IsMember({"none", "always", "once", "refuse"}))
      ->capture_default_str();
  app.add_flag("--corrupt-readback", o.corrupt_readback, "GetLeverArms returns a different record");
  app.add_flag("--drop-first-set", o.drop_first_set, "no answer to the first SetLeverArms");
  app.add_option("--unplug-after", o.unplug_after_s, "hub seconds after StartStream: unplug once");
  app.add_option("--unplug-for", o.unplug_for_s, "seconds unplugged before the replug")->capture_default_str();
  app.add_option("--truth", truth, "write the simulator's truth JSON here");
  app.add_option("--exit-after", exit_after_s, "exit after this many real seconds (0: run until SIGTERM)");
  CLI11_PARSE(app, argc, argv);
  o.serial = std::stoull(serial, nullptr, 16);
  o.nack = nack == "always"   ? legcal::fakehub::NackMode::kAlways
           : nack == "once"   ? legcal::fakehub::NackMode::kOnce
           : nack == "refuse" ? legcal::fakehub::NackMode::kRefuse
                              : legcal::fakehub::NackMode::kNone;

  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  legcal::fakehub::FakeHub hub(o);
  std::string error;
  if (!hub.start(&error)) {
    std::fprintf(stderr, "legcal_fake_hub: %s\n", error.c_str());
    return 1;
  }
  if (!truth.empty()) {
    std::ofstream(truth) << hub.truth_json().dump(2) << "\n";
  }
  std::thread runner([&] { hub.run(); });
  std::fprintf(stdout, "legcal_fake_hub: serving %s (serial %s)\n", o.socket_path.c_str(), serial.c_str());
  std::fflush(stdout);
  if (exit_after_s > 0.0) {
    timespec ts{static_cast<time_t>(exit_after_s), static_cast<long>((exit_after_s - std::floor(exit_after_s)) * 1e9)};
    (void)sigtimedwait(&set, nullptr, &ts);
  } else {
    int sig = 0;
    sigwait(&set, &sig);
  }
  hub.stop();
  runner.join();
  std::fprintf(stdout, "legcal_fake_hub: %llu samples, %llu SetLeverArms, %llu connections\n",
               static_cast<unsigned long long>(hub.stats().samples_sent.load()),
               static_cast<unsigned long long>(hub.stats().sets_received.load()),
               static_cast<unsigned long long>(hub.stats().connections.load()));
  return 0;
}
