// legcal_daemon_bench: the host daemon's ingest and push figures (tools/run bench-daemon; release build).
//   1. ingest: HID reports -> HidReportDecoder -> Session (seq/time checks, window, excitation meter) on one
//      thread, frames per second;
//   2. load: legcald as its own process with N fake hubs (in this process) streaming at 100 Hz in real time,
//      legcald's CPU use over a steady interval (from /proc/<pid>/stat), as % of one core;
//   3. latency: window complete -> SetLeverArms acknowledged (and -> read-back verified), median and p99, from the
//      daemon's own timestamps in the history: one suit calibrating repeatedly, then N suits at once.
//   4. soak (--soak-hours H, alone): N suits for H hours of hub time at --soak-speed, a calibration per suit
//      every --soak-period; every acknowledged result checked in the history, before and after a restart;
//      memory sampled.
// usage: legcal_daemon_bench --legcald PATH [--suits 32] [--seconds 20] [--rounds 20] [--soak-hours H]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "fake_hub.hpp"
#include "legcal/daemon/client.hpp"
#include "legcal/link/link.hpp"
#include "legcal/proto/hid.hpp"
#include "legcal/session/session.hpp"
#include "legcal/sim/simulator.hpp"
#include "legcal/version.hpp"

namespace {

using nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

class NullSolver final : public legcal::session::Solver {
 public:
  void submit(legcal::io::Recording) override {}
  std::optional<legcal::session::SolveOutput> poll() override { return std::nullopt; }
};

class NullLink final : public legcal::link::Link {
 public:
  legcal::Expected<void, legcal::link::LinkFailure> open() override { return {}; }
  void close() noexcept override {}
  bool is_open() const noexcept override { return true; }
  legcal::Expected<void, legcal::link::LinkFailure> send_packet(legcal::Span<const std::uint8_t>) override {
    return {};
  }
  legcal::Expected<std::size_t, legcal::link::LinkFailure> poll(std::vector<legcal::link::Packet>*, int) override {
    return std::size_t{0};
  }
  legcal::link::LinkStats stats() const override { return {}; }
  std::string describe() const override { return "null"; }
};

double bench_ingest(std::size_t frames) {
  using namespace legcal;
  sim::SimConfig sc;
  sc.duration_s = 60.0;
  sc.noise = sim::consumer_mems(100.0);
  const sim::SimOutput sim = sim::simulate(sc);
  // Every frame's reports, encoded beforehand: the figure is the host's receive path only.
  std::vector<std::uint8_t> reports;
  for (std::size_t k = 0; k < frames; ++k) {
    proto::SampleFrame s;
    s.sample_seq = static_cast<std::uint32_t>(k);
    s.timestamp_us = 10000ULL * k;
    const auto& row = sim.rec.rows[k % sim.rec.size()];
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t c = 0; c < 3; ++c) {
        s.imu[i].acc_mps2[c] = static_cast<float>(row[i].acc_mps2[c]);
        s.imu[i].gyr_rad_s[c] = static_cast<float>(row[i].gyr_rad_s[c]);
        s.imu[i].mag_ut[c] = static_cast<float>(row[i].mag_ut[c]);
      }
      for (std::size_t c = 0; c < 4; ++c) {
        s.imu[i].quat_wxyz[c] = static_cast<float>(row[i].quat_wxyz[c]);
      }
      s.imu[i].flags = proto::kImuPresent | proto::kImuFusionValid | proto::kImuMagValid;
    }
    std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
    const auto fn = proto::encode_frame(s, static_cast<std::uint8_t>(k), Span<std::uint8_t>(frame));
    std::array<std::uint8_t, 5 * proto::kHidReportSize> r{};
    const auto rn = proto::encode_hid_reports(proto::kHidReportIdIn, Span<const std::uint8_t>(frame.data(), *fn),
                                              Span<std::uint8_t>(r));
    reports.insert(reports.end(), r.begin(), r.begin() + static_cast<std::ptrdiff_t>(*rn * proto::kHidReportSize));
  }
  session::SessionConfig cfg;
  cfg.window_s = 600.0;
  cfg.max_window_s = 1800.0;  // the window never completes here: ingest only
  session::Session s(1, cfg, std::make_unique<NullSolver>(), nullptr);
  NullLink link;
  proto::DeviceInfo info;
  info.serial = 1;
  info.sample_rate_hz = 100;
  info.imu_chip = {proto::ImuChip::kSimulated, proto::ImuChip::kSimulated, proto::ImuChip::kSimulated};
  info.imu_caps = {proto::kCapQuat | proto::kCapMag, proto::kCapQuat | proto::kCapMag,
                   proto::kCapQuat | proto::kCapMag};
  s.attach(&link, info, 0);
  proto::HidReportDecoder dec(proto::kHidReportIdIn);
  std::size_t delivered = 0;
  const auto t0 = Clock::now();
  for (std::size_t off = 0; off < reports.size(); off += proto::kHidReportSize) {
    (void)dec.feed_report(Span<const std::uint8_t>(reports.data() + off, proto::kHidReportSize),
                          [&](const proto::PacketView& v) {
                            s.on_packet(link::Packet::from_view(v, 0), 0);
                            ++delivered;
                          });
  }
  const double secs = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto st = s.status();
  if (delivered != frames || st["operation"]["frames"].get<std::size_t>() != frames) {
    std::fprintf(stderr, "ingest: %zu of %zu frames reached the window\n", st["operation"]["frames"].get<std::size_t>(),
                 frames);
    std::exit(1);
  }
  return static_cast<double>(frames) / secs;
}

double cpu_seconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::istringstream f(s.substr(s.rfind(')') + 2));
  std::string field;
  double utime = 0;
  double stime = 0;
  for (int i = 3; i <= 15 && f >> field; ++i) {
    if (i == 14) {
      utime = std::stod(field);
    }
    if (i == 15) {
      stime = std::stod(field);
    }
  }
  return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

struct Daemon {
  pid_t pid = -1;
  std::string dir;
  std::string socket;
};

// Runs legcald on the daemon's config file (again, for a restart on the same state) and waits for its socket.
void spawn_legcald(const std::string& legcald, Daemon* d) {
  d->pid = ::fork();
  if (d->pid == 0) {
    const std::string conf = d->dir + "/legcald.conf";
    ::execl(legcald.c_str(), legcald.c_str(), "--config", conf.c_str(), static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  for (int i = 0; i < 100 && ::access(d->socket.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

Daemon start_daemon(const std::string& legcald, const std::string& extra) {
  Daemon d;
  char tmpl[] = "/tmp/legcal_bench_XXXXXX";
  d.dir = ::mkdtemp(tmpl);
  d.socket = d.dir + "/legcald.sock";
  (void)std::system(("mkdir -p '" + d.dir + "/sim' '" + d.dir + "/state'").c_str());
  std::ofstream(d.dir + "/legcald.conf") << "control_socket = " << d.socket << "\nstate_dir = " << d.dir
                                         << "/state\nsim_dir = " << d.dir
                                         << "/sim\nusb = false\nscan_interval_ms = 100\nlog_level = warn\n"
                                         << extra;
  spawn_legcald(legcald, &d);
  return d;
}

void stop_daemon(Daemon& d) {
  ::kill(d.pid, SIGTERM);
  int status = 0;
  ::waitpid(d.pid, &status, 0);
  (void)std::system(("rm -rf '" + d.dir + "'").c_str());
}

ordered_json ask(const Daemon& d, const ordered_json& req) {
  auto c = legcal::daemon::Client::connect(d.socket);
  if (!c || !c->send(req)) {
    return nullptr;
  }
  for (;;) {
    auto l = c->read(600000);
    if (!l) {
      return nullptr;
    }
    if (l->contains("ok")) {
      return *l;
    }
  }
}

int connected(const Daemon& d) {
  const ordered_json a = ask(d, {{"cmd", "devices"}});
  int n = 0;
  for (const auto& x : a["devices"]) {
    n += x.value("connected", false) ? 1 : 0;
  }
  return n;
}

struct Hubs {
  std::vector<std::unique_ptr<legcal::fakehub::FakeHub>> hubs;
  std::vector<std::thread> threads;
  void start(const Daemon& d, int n, double speed, std::uint64_t serial0) {
    for (int i = 0; i < n; ++i) {
      legcal::fakehub::Options o;
      o.socket_path = d.dir + "/sim/suit" + std::to_string(i) + (i % 2 == 0 ? ".hid.sock" : ".can.sock");
      o.serial = serial0 + static_cast<std::uint64_t>(i);
      o.seed = static_cast<std::uint64_t>(i + 1);
      o.speed = speed;
      o.sim_duration_s = 60.0;
      o.can_node = static_cast<std::uint8_t>(1 + i % 63);
      hubs.push_back(std::make_unique<legcal::fakehub::FakeHub>(o));
      std::string err;
      if (!hubs.back()->start(&err)) {
        std::fprintf(stderr, "fake hub: %s\n", err.c_str());
        std::exit(1);
      }
      threads.emplace_back([h = hubs.back().get()] { h->run(); });
    }
  }
  void stop() {
    for (auto& h : hubs) {
      h->stop();
    }
    for (auto& t : threads) {
      t.join();
    }
  }
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) {
    return -1.0;
  }
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(v.size() - 1), std::ceil(p * static_cast<double>(v.size())) - 1.0));
  return v[i];
}

// Latencies (window complete -> acked, -> verified) of every verified calibration in the daemon's history.
void collect(const Daemon& d, std::vector<double>* acked, std::vector<double>* verified, int* not_verified) {
  const ordered_json devs = ask(d, {{"cmd", "devices"}});
  for (const auto& x : devs["devices"]) {
    const ordered_json s = ask(d, {{"cmd", "show"}, {"device", x["id"]}});
    for (const auto& h : s["show"]["history"]) {
      if (h.value("outcome", "") == "verified") {
        acked->push_back(h["latency_ms"]["acked"].get<double>());
        verified->push_back(h["latency_ms"]["verified"].get<double>());
      } else {
        ++*not_verified;
      }
    }
  }
}

// Resident and peak memory of a process (kB), from /proc/<pid>/status.
std::pair<long, long> memory_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  long rss = -1;
  long hwm = -1;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) {
      rss = std::stol(line.substr(6));
    } else if (line.rfind("VmHWM:", 0) == 0) {
      hwm = std::stol(line.substr(6));
    }
  }
  return {rss, hwm};
}

// An accelerated soak: N suits streaming at 100 Hz with the hub clock `speed` times real time, each asked for a
// calibration every `period_s` of hub time, for `hours` of hub time. Then: every result a hub acknowledged is in
// the daemon's history as verified, the daemon's current record is the one each hub holds, and both survive a
// daemon restart. Memory sampled throughout. Returns the exit code.
int soak(const std::string& legcald, int suits, double hours, double speed, double period_s) {
  Daemon d =
      start_daemon(legcald, "window_s = 30\nmax_window_s = 120\ncalibrate_on_connect = false\nhistory_limit = 10000\n");
  Hubs h;
  h.start(d, suits, speed, 0x4000);
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (connected(d) < suits && Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  std::vector<std::string> ids;
  const ordered_json devices = ask(d, {{"cmd", "devices"}});  // kept: a range-for over a temporary's member dangles
  for (const auto& x : devices["devices"]) {
    ids.push_back(x["id"].get<std::string>());
  }
  if (static_cast<int>(ids.size()) != suits) {
    std::fprintf(stderr, "soak: %zu of %d suits connected\n", ids.size(), suits);
    h.stop();
    stop_daemon(d);
    return 1;
  }
  const double wall_s = hours * 3600.0 / speed;
  const long rss0 = memory_kb(d.pid).first;
  std::printf(
      "soak: %d suits, %.2f h of hub time at %.0fx (%.0f s wall), a calibration per suit every %.0f s; "
      "legcald RSS %ld kB at start\n",
      suits, hours, speed, wall_s, period_s, rss0);
  std::fflush(stdout);
  const double c0 = cpu_seconds(d.pid);
  const auto t0 = Clock::now();
  std::vector<double> next_s(ids.size());
  for (std::size_t i = 0; i < ids.size(); ++i) {
    next_s[i] = period_s * static_cast<double>(i) / static_cast<double>(ids.size());  // staggered
  }
  long rss_peak = rss0;
  int requested = 0;
  int refused = 0;
  double next_report_s = 0.0;
  for (;;) {
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    if (wall >= wall_s) {
      break;
    }
    const double hub_s = wall * speed;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      if (hub_s >= next_s[i] && hub_s + 30.0 < hours * 3600.0) {
        const ordered_json a = ask(d, {{"cmd", "calibrate"}, {"device", ids[i]}, {"push", true}});
        a.value("ok", false) ? ++requested : ++refused;
        next_s[i] += period_s;
      }
    }
    if (wall >= next_report_s) {
      const auto [rss, hwm] = memory_kb(d.pid);
      rss_peak = std::max(rss_peak, rss);
      std::printf("  hub time %5.1f min: %d calibrations requested (%d refused), legcald RSS %ld kB (peak %ld kB)\n",
                  hub_s / 60.0, requested, refused, rss, hwm);
      std::fflush(stdout);
      next_report_s += 30.0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Let the last windows finish and be pushed.
  const auto settle = Clock::now() + std::chrono::seconds(120);
  for (;;) {
    bool busy = false;
    const ordered_json status = ask(d, {{"cmd", "status"}});
    for (const auto& st : status["status"]) {
      const std::string state = st["operation"].value("state", "idle");
      busy = busy || state == "collecting" || state == "solving" || state == "pushing" || state == "verifying";
    }
    if (!busy || Clock::now() > settle) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  const double cpu = cpu_seconds(d.pid) - c0;
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  const auto [rss1, hwm1] = memory_kb(d.pid);
  std::uint64_t samples = 0;
  std::uint64_t lost = 0;
  const ordered_json final_status = ask(d, {{"cmd", "status"}});
  for (const auto& st : final_status["status"]) {
    samples += st["ingest"]["samples"].get<std::uint64_t>();
    lost += st["ingest"]["lost"].get<std::uint64_t>();
  }
  // Every acknowledged result accounted for, before and after a daemon restart.
  std::map<std::string, int> outcomes;
  auto audit = [&](const char* when, int* verified_total, int* other_total) {
    int mismatches = 0;
    *verified_total = 0;
    *other_total = 0;
    outcomes.clear();
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const ordered_json s = ask(d, {{"cmd", "show"}, {"device", ids[i]}})["show"];
      int verified = 0;
      for (const auto& e : s["history"]) {
        (e.value("outcome", "") == "verified" ? verified : *other_total) += 1;
        const std::string o = e.value("outcome", "?");
        ++outcomes[o == "verified" ? o : o + " (" + e.value("message", "").substr(0, 120) + ")"];
      }
      *verified_total += verified;
      const auto& hub = h.hubs[i]->stats();
      const std::uint64_t acked = hub.sets_acked.load();
      const std::uint32_t gen = s["current"].is_object() ? s["current"].value("generation", 0U) : 0U;
      if (static_cast<std::uint64_t>(verified) != acked || gen != hub.stored_generation.load()) {
        ++mismatches;
        std::printf("  %s: suit %s: hub acked %llu (holds generation %u), daemon verified %d (current %u)\n", when,
                    ids[i].c_str(), static_cast<unsigned long long>(acked), hub.stored_generation.load(), verified,
                    gen);
      }
    }
    return mismatches;
  };
  int verified = 0;
  int other = 0;
  const int bad_before = audit("before restart", &verified, &other);
  ::kill(d.pid, SIGTERM);
  int status = 0;
  ::waitpid(d.pid, &status, 0);
  const bool clean_exit = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  // The same state directory, a new legcald: the history must be what it was.
  spawn_legcald(legcald, &d);
  const auto reconnect = Clock::now() + std::chrono::seconds(60);
  while (connected(d) < suits && Clock::now() < reconnect) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  int verified_after = 0;
  int other_after = 0;
  const int bad_after = audit("after restart", &verified_after, &other_after);
  std::printf(
      "soak result: %.2f h of hub time in %.0f s; %llu samples, %llu lost; legcald %.1f %% of one core; "
      "%d calibrations requested (%d refused while busy), %d verified, %d other outcomes; acknowledged "
      "results missing or different: %d before and %d after a restart (%d verified after); legcald RSS "
      "%ld kB at start, peak sampled %ld kB, %ld kB at end, high-water %ld kB; first legcald exit: %s\n",
      hours, wall, static_cast<unsigned long long>(samples), static_cast<unsigned long long>(lost), 100.0 * cpu / wall,
      requested, refused, verified, other, bad_before, bad_after, verified_after, rss0, std::max(rss_peak, rss1), rss1,
      hwm1, clean_exit ? "clean (status 0)" : "NOT clean");
  for (const auto& [what, n] : outcomes) {
    std::printf("  outcome %s: %d\n", what.c_str(), n);
  }
  std::fflush(stdout);
  h.stop();
  stop_daemon(d);
  return bad_before == 0 && bad_after == 0 && verified_after == verified && clean_exit && verified > 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"legcal_daemon_bench: legcald ingest rate, CPU with N suits at 100 Hz, push latency"};
  app.set_version_flag("--version", std::string("legcal_daemon_bench ") + legcal::version::kString);
  std::string legcald;
  int suits = 32;
  double seconds = 20.0;
  int rounds = 20;
  std::size_t frames = 50000;
  app.add_option("--legcald", legcald, "the legcald executable")->required()->check(CLI::ExistingFile);
  app.add_option("--suits", suits, "simulated suits for the load and latency runs")->capture_default_str();
  app.add_option("--seconds", seconds, "measured interval of the load run")->capture_default_str();
  app.add_option("--rounds", rounds, "calibrations of the single-suit latency run")->capture_default_str();
  app.add_option("--frames", frames, "frames of the ingest run")->capture_default_str();
  double soak_hours = 0.0;
  double soak_speed = 6.0;
  double soak_period_s = 300.0;
  app.add_option("--soak-hours", soak_hours,
                 "run only the soak: this many hours of hub time (an accelerated hour: --soak-hours 1)");
  app.add_option("--soak-speed", soak_speed, "soak: hub seconds per real second")->capture_default_str();
  app.add_option("--soak-period", soak_period_s, "soak: hub seconds between calibrations of a suit")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  ::signal(SIGPIPE, SIG_IGN);
  if (soak_hours > 0.0) {
    return soak(legcald, suits, soak_hours, soak_speed, soak_period_s);
  }

  const double fps = bench_ingest(frames);
  std::printf("ingest (one thread: HID reports -> decoder -> session window + excitation meter): %.0f frames/s\n", fps);
  std::fflush(stdout);

  {
    // Windows longer than the run: pure ingest and time sync, no solves.
    Daemon d = start_daemon(legcald, "window_s = 600\nmax_window_s = 600\n");
    Hubs h;
    h.start(d, suits, 1.0, 0x1000);
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (connected(d) < suits && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    const int n = connected(d);
    std::this_thread::sleep_for(std::chrono::seconds(2));
    const double c0 = cpu_seconds(d.pid);
    const auto t0 = Clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    const double c1 = cpu_seconds(d.pid);
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const ordered_json st = ask(d, {{"cmd", "status"}});
    std::uint64_t lost = 0;
    std::uint64_t samples = 0;
    for (const auto& s : st["status"]) {
      lost += s["ingest"]["lost"].get<std::uint64_t>();
      samples += s["ingest"]["samples"].get<std::uint64_t>();
    }
    std::printf(
        "load: %d suits at 100 Hz (half HID, half CAN FD, local transport): legcald %.1f %% of one core "
        "(%.2f s CPU in %.1f s), %llu samples, %llu lost\n",
        n, 100.0 * (c1 - c0) / wall, c1 - c0, wall, static_cast<unsigned long long>(samples),
        static_cast<unsigned long long>(lost));
    std::fflush(stdout);
    h.stop();
    stop_daemon(d);
  }

  {
    // One suit, hub clock 10x: a 10 s window every ~1 s of real time, calibrated over and over.
    Daemon d = start_daemon(legcald, "window_s = 10\nmax_window_s = 60\ncalibrate_on_connect = false\n");
    Hubs h;
    h.start(d, 1, 10.0, 0x2000);
    while (connected(d) < 1) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    for (int r = 0; r < rounds; ++r) {
      (void)ask(d, {{"cmd", "calibrate"}, {"follow", true}});
    }
    std::vector<double> acked;
    std::vector<double> verified;
    int bad = 0;
    collect(d, &acked, &verified, &bad);
    std::printf(
        "latency, 1 suit, %zu calibrations of 10 s windows (%d not verified): window complete -> acked "
        "median %.0f ms, p99 %.0f ms; -> verified median %.0f ms, p99 %.0f ms\n",
        acked.size(), bad, percentile(acked, 0.5), percentile(acked, 0.99), percentile(verified, 0.5),
        percentile(verified, 0.99));
    std::fflush(stdout);
    h.stop();
    stop_daemon(d);
  }

  {
    // N suits plugged in together at 100 Hz real time: their 10 s windows complete within a second of each
    // other, so N solves compete for the cores.
    Daemon d = start_daemon(legcald, "window_s = 10\nmax_window_s = 60\n");
    Hubs h;
    h.start(d, suits, 1.0, 0x3000);
    std::vector<std::thread> waiters;
    const auto deadline = Clock::now() + std::chrono::seconds(30);
    while (connected(d) < suits && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    const ordered_json devs = ask(d, {{"cmd", "devices"}});
    for (const auto& x : devs["devices"]) {
      waiters.emplace_back([&d, id = x["id"].get<std::string>()] {
        (void)ask(d, {{"cmd", "calibrate"}, {"device", id}, {"attach", true}, {"follow", true}});
      });
    }
    for (auto& w : waiters) {
      w.join();
    }
    std::vector<double> acked;
    std::vector<double> verified;
    int bad = 0;
    collect(d, &acked, &verified, &bad);
    std::printf(
        "latency, %d suits at once, 10 s windows (%d not verified): window complete -> acked median %.0f "
        "ms, p99 %.0f ms; -> verified median %.0f ms, p99 %.0f ms\n",
        suits, bad, percentile(acked, 0.5), percentile(acked, 0.99), percentile(verified, 0.5),
        percentile(verified, 0.99));
    h.stop();
    stop_daemon(d);
  }
  return 0;
}
