// legcal_device_bench: the device path's accuracy (tools/run bench-device; release build). The plug-in
// calibration as a user gets it: legcald (its own process, default settings but a 30 s window) and one
// legcal-hub-sim per case (the hub firmware with emulated ICM-20948s on a simulated wearer, virtual time: as fast as
// legcald reads, lossless, the same samples whatever the machine's load). Per case: the outcome legcald recorded,
// the pushed lever arms against the simulator's truth, the window restarts and the ingest counters.
//
// Cases: motions type 0, 1, 2 (the paper's) and realistic walking (--motion walk --preset realistic), each with
//   9d      the hub's 9D filter,
//   9d-mag  the same with magnetic-disturbance episodes (one per IMU per 30 s, 5 s of 30 uT),
//   6d      chips without magnetometers: the hub's 6D filter (magnetic disturbances cannot reach it),
// over --seeds seeds starting at --seed0 (default 5001: disjoint from the seeds of the tests and the demo, which
// are below 100).
//
// Figures per motion and condition: RMSE over the four lever arms in 3-D (as `legcal compare` prints it), median,
// p90 and max; the outcomes; and how many windows with RMSE > 1 cm were pushed and verified (legcald pushes only
// results it took as ok).
//
// usage: legcal_device_bench --legcald PATH --hub-sim PATH [--seeds 20] [--seed0 5001] [--jobs 2]
//        [--motions type0,type1,type2,walk] [--conditions 9d,9d-mag,6d] [--json FILE]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <fcntl.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include "legcal/daemon/client.hpp"
#include "legcal/io/hex.hpp"
#include "legcal/version.hpp"

namespace {

using nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

struct Case {
  std::string motion;     ///< type0 | type1 | type2 | walk
  std::string condition;  ///< 9d | 9d-mag | 6d
  std::uint64_t seed = 0;
  std::uint64_t serial = 0;
};

struct Result {
  Case c;
  std::string outcome = "no_outcome";
  std::string status;  ///< the solver's result status
  std::string message;
  double rmse_m = NAN;
  double knee_perp_rmse_m = NAN;  ///< RMSE with the knee vectors' along-axis component left out (legcal-lab eval)
  int window_restarts = 0;
  std::string last_restart_reason;
  std::uint64_t samples = 0;
  std::uint64_t lost = 0;
  std::uint64_t interpolated = 0;
  double wall_s = 0.0;
};

struct Daemon {
  pid_t pid = -1;
  std::string dir;
  std::string socket;
};

Daemon start_daemon(const std::string& legcald) {
  Daemon d;
  char tmpl[] = "/tmp/legcal_device_bench_XXXXXX";
  d.dir = ::mkdtemp(tmpl);
  d.socket = d.dir + "/legcald.sock";
  (void)std::system(("mkdir -p '" + d.dir + "/sim' '" + d.dir + "/state'").c_str());
  std::ofstream(d.dir + "/legcald.conf") << "control_socket = " << d.socket << "\nstate_dir = " << d.dir
                                         << "/state\nsim_dir = " << d.dir
                                         << "/sim\nusb = false\nscan_interval_ms = 100\nlog_level = warn\n"
                                         << "window_s = 30\n";
  d.pid = ::fork();
  if (d.pid == 0) {
    const std::string conf = d.dir + "/legcald.conf";
    const std::string log = d.dir + "/legcald.log";
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ::execl(legcald.c_str(), legcald.c_str(), "--config", conf.c_str(), static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  for (int i = 0; i < 200 && ::access(d.socket.c_str(), F_OK) != 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return d;
}

void stop_daemon(Daemon& d) {
  ::kill(d.pid, SIGTERM);
  int status = 0;
  ::waitpid(d.pid, &status, 0);
  (void)std::system(("rm -rf '" + d.dir + "'").c_str());
}

/// One request, its final line (the one holding "ok"); null when the daemon does not answer in time.
ordered_json ask(const Daemon& d, const ordered_json& req, int timeout_ms = 30000) {
  auto c = legcal::daemon::Client::connect(d.socket);
  if (!c || !c->send(req)) {
    return nullptr;
  }
  for (;;) {
    auto l = c->read(timeout_ms);
    if (!l) {
      return nullptr;
    }
    if (l->contains("ok")) {
      return *l;
    }
  }
}

pid_t spawn_hub(const std::string& hub_sim, const Daemon& d, const Case& c, const std::string& truth) {
  std::vector<std::string> args = {hub_sim,
                                   "--hid-socket",
                                   d.dir + "/sim/" + legcal::io::serial_text(c.serial) + ".hid.sock",
                                   "--serial",
                                   "0x" + legcal::io::serial_text(c.serial),
                                   "--time",
                                   "virtual",
                                   "--seed",
                                   std::to_string(c.seed),
                                   "--noise",
                                   "mems",
                                   "--truth",
                                   truth};
  if (c.motion == "walk") {
    args.insert(args.end(), {"--motion", "walk", "--preset", "realistic"});
  } else {
    args.insert(args.end(), {"--type", c.motion.substr(4)});
  }
  if (c.condition == "6d") {
    args.emplace_back("--no-mag");
  } else if (c.condition == "9d-mag") {
    args.insert(args.end(), {"--mag-disturbances", "1"});
  }
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string log = d.dir + "/" + legcal::io::serial_text(c.serial) + ".hub.log";
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    std::vector<char*> argv;
    for (std::string& a : args) {
      argv.push_back(a.data());
    }
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    std::_Exit(127);
  }
  return pid;
}

bool vec3(const nlohmann::json& j, const char* key, Eigen::Vector3d* v) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    if (!j[key][static_cast<std::size_t>(i)].is_number()) {
      return false;
    }
    (*v)(i) = j[key][static_cast<std::size_t>(i)].get<double>();
  }
  return true;
}

// RMSE over the four vectors in 3-D, and with the knee vectors' along-axis component left out.
bool rmse_against_truth(const nlohmann::json& result, const std::string& truth_path, double* rmse_m, double* perp_m) {
  std::ifstream in(truth_path);
  nlohmann::json truth = nlohmann::json::parse(in, nullptr, false);
  if (truth.is_discarded()) {
    return false;
  }
  const char* keys[] = {"l_mA", "l_mB", "l_nB", "l_nC"};
  Eigen::Vector3d ax_b;
  Eigen::Vector3d ax_c;
  const bool axes = vec3(truth, "knee_axis_B", &ax_b) && vec3(truth, "knee_axis_C", &ax_c);
  double s3 = 0.0;
  double sp = 0.0;
  for (int k = 0; k < 4; ++k) {
    Eigen::Vector3d e;
    Eigen::Vector3d t;
    if (!vec3(result, keys[k], &e) || !vec3(truth, keys[k], &t)) {
      return false;
    }
    const Eigen::Vector3d d = e - t;
    s3 += d.squaredNorm();
    if (k >= 2 && axes) {
      const Eigen::Vector3d a = (k == 2 ? ax_b : ax_c).normalized();
      sp += (d - d.dot(a) * a).squaredNorm();
    } else {
      sp += d.squaredNorm();
    }
  }
  *rmse_m = std::sqrt(s3 / 4.0);
  *perp_m = std::sqrt(sp / 4.0);
  return true;
}

Result run_case(const std::string& hub_sim, const Daemon& d, const Case& c, double timeout_s) {
  Result r;
  r.c = c;
  const auto t0 = Clock::now();
  const std::string truth = d.dir + "/" + legcal::io::serial_text(c.serial) + ".truth.json";
  const pid_t hub = spawn_hub(hub_sim, d, c, truth);
  const std::string id = legcal::io::serial_text(c.serial);
  // Wait for the device, then follow the calibration legcald opened on connection to its end.
  bool seen = false;
  while (!seen && Clock::now() - t0 < std::chrono::duration<double>(timeout_s)) {
    const ordered_json a = ask(d, {{"cmd", "devices"}});
    if (a.is_object() && a.contains("devices")) {
      for (const auto& x : a["devices"]) {
        seen = seen || (x.value("id", "") == id && x.value("connected", false));
      }
    }
    if (!seen) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  if (seen) {
    const ordered_json f = ask(d, {{"cmd", "calibrate"}, {"device", id}, {"attach", true}, {"follow", true}},
                               static_cast<int>(timeout_s * 1000.0));
    if (f.is_object() && f.contains("outcome") && f["outcome"].is_object()) {
      const auto& o = f["outcome"];
      r.outcome = o.value("outcome", "?");
      r.message = o.value("message", "");
      if (o.contains("result") && o["result"].is_object()) {
        r.status = o["result"].value("status", "?");
        (void)rmse_against_truth(o["result"], truth, &r.rmse_m, &r.knee_perp_rmse_m);
      }
    }
    const ordered_json s = ask(d, {{"cmd", "status"}, {"device", id}});
    if (s.is_object() && s.contains("status") && !s["status"].empty()) {
      const auto& st = s["status"][0];
      r.samples = st["ingest"].value("samples", 0ULL);
      r.lost = st["ingest"].value("lost", 0ULL);
      r.interpolated = st["ingest"].value("interpolated", 0ULL);
      r.window_restarts = st["operation"].value("window_restarts", 0);
      r.last_restart_reason = st["operation"].value("last_restart_reason", "");
    }
  } else {
    r.outcome = "not_connected";
  }
  ::kill(hub, SIGTERM);
  int status = 0;
  ::waitpid(hub, &status, 0);
  r.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) {
    return NAN;
  }
  std::sort(v.begin(), v.end());
  const double x = p * static_cast<double>(v.size() - 1);  // linear between order statistics
  const auto i = static_cast<std::size_t>(std::floor(x));
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (x - static_cast<double>(i)) * (v[j] - v[i]);
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string x;
  while (std::getline(in, x, ',')) {
    if (!x.empty()) {
      out.push_back(x);
    }
  }
  return out;
}

ordered_json to_json(const Result& r) {
  auto num = [](double v) { return std::isfinite(v) ? ordered_json(v) : ordered_json(nullptr); };
  return {{"motion", r.c.motion},
          {"condition", r.c.condition},
          {"seed", r.c.seed},
          {"outcome", r.outcome},
          {"status", r.status},
          {"message", r.message},
          {"rmse_m", num(r.rmse_m)},
          {"knee_perp_rmse_m", num(r.knee_perp_rmse_m)},
          {"window_restarts", r.window_restarts},
          {"last_restart_reason", r.last_restart_reason},
          {"samples", r.samples},
          {"lost", r.lost},
          {"interpolated", r.interpolated},
          {"wall_s", r.wall_s}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"legcal_device_bench: plug-in calibration accuracy through legcald and legcal-hub-sim"};
  app.set_version_flag("--version", std::string("legcal_device_bench ") + legcal::version::kString);
  std::string legcald;
  std::string hub_sim;
  int seeds = 20;
  std::uint64_t seed0 = 5001;
  int jobs = 2;
  std::string motions = "type0,type1,type2,walk";
  std::string conditions = "9d,9d-mag,6d";
  std::string json_path;
  double timeout_s = 300.0;
  app.add_option("--legcald", legcald, "legcald executable")->required();
  app.add_option("--hub-sim", hub_sim, "legcal-hub-sim executable")->required();
  app.add_option("--seeds", seeds, "Seeds per motion and condition")->check(CLI::Range(1, 1000))->capture_default_str();
  app.add_option("--seed0", seed0, "First seed")->capture_default_str();
  app.add_option("--jobs", jobs, "Hubs calibrating at once")->check(CLI::Range(1, 8))->capture_default_str();
  app.add_option("--motions", motions, "Comma-separated: type0, type1, type2, walk")->capture_default_str();
  app.add_option("--conditions", conditions, "Comma-separated: 9d, 9d-mag, 6d")->capture_default_str();
  app.add_option("--json", json_path, "Write every case's result to this file");
  app.add_option("--timeout", timeout_s, "Wall seconds per case")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  for (const std::string& m : split(motions)) {
    if (m != "type0" && m != "type1" && m != "type2" && m != "walk") {
      std::fprintf(stderr, "unknown motion '%s'\n", m.c_str());
      return 2;
    }
  }
  for (const std::string& c : split(conditions)) {
    if (c != "9d" && c != "9d-mag" && c != "6d") {
      std::fprintf(stderr, "unknown condition '%s'\n", c.c_str());
      return 2;
    }
  }
  ::signal(SIGPIPE, SIG_IGN);

  std::vector<Case> cases;
  for (const std::string& m : split(motions)) {
    for (const std::string& c : split(conditions)) {
      for (int k = 0; k < seeds; ++k) {
        Case x;
        x.motion = m;
        x.condition = c;
        x.seed = seed0 + static_cast<std::uint64_t>(k);
        x.serial = 0xDE'0000'0000ULL + cases.size() + 1;
        cases.push_back(x);
      }
    }
  }
  Daemon d = start_daemon(legcald);
  if (::access(d.socket.c_str(), F_OK) != 0) {
    std::fprintf(stderr, "legcald did not create its socket\n");
    return 1;
  }
  std::printf("device bench: %zu cases (%s x %s x %d seeds from %llu), %d at once, legcald window 30 s\n", cases.size(),
              motions.c_str(), conditions.c_str(), seeds, static_cast<unsigned long long>(seed0), jobs);
  std::fflush(stdout);
  const auto t0 = Clock::now();
  std::vector<Result> results(cases.size());
  std::atomic<std::size_t> next{0};
  std::mutex print;
  std::vector<std::thread> workers;
  for (int w = 0; w < jobs; ++w) {
    workers.emplace_back([&] {
      for (std::size_t i = next++; i < cases.size(); i = next++) {
        results[i] = run_case(hub_sim, d, cases[i], timeout_s);
        const Result& r = results[i];
        std::lock_guard<std::mutex> lock(print);
        std::printf("  %-6s %-7s seed %5llu: %-15s status %-24s RMSE %7.2f mm  restarts %d%s%s  lost %llu  %.1f s\n",
                    r.c.motion.c_str(), r.c.condition.c_str(), static_cast<unsigned long long>(r.c.seed),
                    r.outcome.c_str(), r.status.c_str(), 1e3 * r.rmse_m, r.window_restarts,
                    r.last_restart_reason.empty() ? "" : " last: ", r.last_restart_reason.c_str(),
                    static_cast<unsigned long long>(r.lost), r.wall_s);
        std::fflush(stdout);
      }
    });
  }
  for (auto& t : workers) {
    t.join();
  }
  stop_daemon(d);
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();

  std::printf("\n%-6s %-7s %4s %8s %8s %8s %8s %9s %8s %8s %12s\n", "motion", "fusion", "n", "median", "p90", "max",
              "perp-med", "verified", "refused", "other", "wrong-ok");
  std::printf("%-6s %-7s %4s %8s %8s %8s %8s %9s %8s %8s %12s\n", "", "", "", "mm", "mm", "mm", "mm", "", "", "",
              "(>1 cm)");
  for (const std::string& m : split(motions)) {
    for (const std::string& c : split(conditions)) {
      std::vector<double> e;
      std::vector<double> p;
      int n = 0;
      int verified = 0;
      int not_ok = 0;
      int wrong_ok = 0;
      for (const Result& r : results) {
        if (r.c.motion != m || r.c.condition != c) {
          continue;
        }
        ++n;
        if (std::isfinite(r.rmse_m)) {
          e.push_back(1e3 * r.rmse_m);
          p.push_back(1e3 * r.knee_perp_rmse_m);
        }
        if (r.outcome == "verified") {
          ++verified;
          wrong_ok += r.rmse_m > 0.01 ? 1 : 0;
        } else if (r.outcome == "not_ok" || r.outcome == "low_excitation" || r.outcome == "out_of_bounds") {
          ++not_ok;
        }
      }
      const double mx = e.empty() ? NAN : *std::max_element(e.begin(), e.end());
      std::printf("%-6s %-7s %4d %8.2f %8.2f %8.2f %8.2f %9d %8d %8d %6d of %3d\n", m.c_str(), c.c_str(), n,
                  percentile(e, 0.5), percentile(e, 0.9), mx, percentile(p, 0.5), verified, not_ok,
                  n - verified - not_ok, wrong_ok, verified);
    }
  }
  std::printf("\n%zu cases in %.0f s wall\n", cases.size(), wall);
  if (!json_path.empty()) {
    ordered_json all = ordered_json::array();
    for (const Result& r : results) {
      all.push_back(to_json(r));
    }
    std::ofstream(json_path) << ordered_json{{"seed0", seed0}, {"seeds", seeds}, {"cases", all}}.dump(1) << "\n";
  }
  return 0;
}
