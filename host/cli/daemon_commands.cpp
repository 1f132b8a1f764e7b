// `legcal devices | status | calibrate (without --input) | push | show | record`: clients of legcald's control
// socket (host/daemon/README.md). Exit status: 0 success; 1 error (daemon unreachable, unknown device, bad
// request); 3 calibrated but the result is not to be trusted (not pushed); 4 the push or its read-back failed.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>
#include <unistd.h>

#include "commands.hpp"
#include "legcal/daemon/client.hpp"
#include "legcal/io/hex.hpp"
#include "legcal/io/rec_file.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::cli {

using nlohmann::ordered_json;

namespace {

constexpr int kExitError = 1;
constexpr int kExitNotOk = 3;
constexpr int kExitPushFailed = 4;

struct Common {
  std::string socket;
  std::string device;
  bool json = false;
};

void add_common(CLI::App* cmd, Common* c, bool with_device) {
  cmd->add_option("--socket", c->socket, "legcald's control socket (default: $LEGCAL_SOCKET or the daemon's)");
  if (with_device) {
    cmd->add_option("--device,-d", c->device, "device serial or a unique prefix (default: the only connected one)");
  }
  cmd->add_flag("--json", c->json, "print the daemon's JSON answer (one object) instead of text");
}

int fail(const char* cmd, const std::string& msg) {
  std::fprintf(stderr, "legcal %s: %s\n", cmd, msg.c_str());
  return kExitError;
}

// Sends one request; returns the final answer (the line with "ok"), passing event lines to on_event.
Expected<ordered_json, std::string> request(const Common& c, ordered_json req,
                                            const std::function<void(const ordered_json&)>& on_event = {}) {
  auto client = daemon::Client::connect(c.socket.empty() ? daemon::default_socket_path() : c.socket);
  if (!client) {
    return make_unexpected(client.error());
  }
  if (!c.device.empty()) {
    req["device"] = c.device;
  }
  auto sent = client->send(req);
  if (!sent) {
    return make_unexpected(sent.error());
  }
  for (;;) {
    auto line = client->read(-1);
    if (!line) {
      return make_unexpected(line.error());
    }
    if (line->contains("ok")) {
      return *line;
    }
    if (on_event) {
      on_event(*line);
    }
  }
}

// Prints the error of a not-ok answer; true if the answer was ok.
bool answer_ok(const char* cmd, const ordered_json& a) {
  if (a.value("ok", false)) {
    return true;
  }
  std::fprintf(stderr, "legcal %s: %s (%s)\n", cmd, a["error"].value("message", "?").c_str(),
               a["error"].value("code", "?").c_str());
  return false;
}

std::string fmt_vec(const ordered_json& v, double scale = 1000.0) {
  char buf[96];
  if (!v.is_array() || v.size() != 3) {
    return "-";
  }
  std::string s = "[";
  for (std::size_t i = 0; i < 3; ++i) {
    if (v[i].is_null()) {
      std::snprintf(buf, sizeof(buf), "%s%8s", i ? " " : "", "n/a");
    } else {
      std::snprintf(buf, sizeof(buf), "%s%8.1f", i ? " " : "", v[i].get<double>() * scale);
    }
    s += buf;
  }
  return s + "]";
}

void print_record(const ordered_json& r) {
  if (r.is_null()) {
    std::printf("  (none)\n");
    return;
  }
  std::printf("  generation %u, source %s, method %s, status %s\n", r["generation"].get<unsigned>(),
              r["source"].get<std::string>().c_str(), r["method"].get<std::string>().c_str(),
              r["status"].get<std::string>().c_str());
  for (const char* k : {"l_mA", "l_mB", "l_nB", "l_nC"}) {
    std::printf("  %s = %s mm   +-2 sigma %s mm\n", k, fmt_vec(r[k]).c_str(), fmt_vec(r["std"][k], 2000.0).c_str());
  }
}

// The solver's result (host::result_to_json): each lever arm with +-2 sigma and its joint's verdict.
void print_result(const ordered_json& r) {
  const bool gated = r.contains("gate");
  for (const char* k : {"l_mA", "l_mB", "l_nB", "l_nC"}) {
    if (!r.contains(k)) {
      continue;
    }
    const char* joint = k[2] == 'm' ? "hip" : "knee";
    std::printf("  %s = %s mm   +-2 sigma %s mm   %s\n", k, fmt_vec(r[k]).c_str(), fmt_vec(r["std"][k], 2000.0).c_str(),
                gated ? r["gate"][joint].value("verdict", "?").c_str() : "");
  }
  if (gated) {
    for (const char* joint : {"hip", "knee"}) {
      const ordered_json& g = r["gate"][joint];
      std::printf("  %-4s %s%s%s%s%s\n", joint, g.value("verdict", "?").c_str(),
                  g.value("reason", "none") == "none" ? "" : ": ",
                  g.value("reason", "none") == "none" ? "" : g.value("reason", "").c_str(),
                  g.value("hint", "").empty() ? "" : "; ", g.value("hint", "").c_str());
    }
  }
}

std::string bar(double score, double target) {
  constexpr int kWidth = 20;
  const int filled = static_cast<int>(std::lround(std::min(1.0, std::max(0.0, score)) * kWidth));
  const int mark = static_cast<int>(std::lround(target * kWidth));
  std::string s = "[";
  for (int i = 0; i < kWidth; ++i) {
    s += i == mark && i >= filled ? '|' : (i < filled ? '#' : '-');
  }
  return s + "]";
}

// Live progress of a calibration on stderr: redrawn in place on a terminal, one line per second otherwise.
class ProgressView {
 public:
  explicit ProgressView(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO) != 0) {}
  void show(const ordered_json& p) {
    if (quiet_) {
      return;
    }
    const auto now = std::chrono::steady_clock::now();
    if (!tty_ && now - last_ < std::chrono::seconds(1)) {
      return;
    }
    last_ = now;
    const ordered_json& ex = p["excitation"];
    const double target = ex.value("target", 0.5);
    char head[256];
    std::snprintf(head, sizeof(head), "device %s  %-10s %6.1f / %.1f s  %zu frames%s%s", p.value("device", "?").c_str(),
                  p.value("state", "?").c_str(), p.value("elapsed_s", 0.0), p.value("window_s", 0.0),
                  p.value("frames", std::size_t{0}), p.value("connected", true) ? "" : "  (device unplugged: waiting)",
                  p.value("window_restarts", 0) > 0 ? ("  restarts " + std::to_string(p["window_restarts"].get<int>()) +
                                                       " (" + p.value("last_restart_reason", "") + ")")
                                                          .c_str()
                                                    : "");
    std::string lines = head;
    lines += "\n";
    if (!ex.value("available", false)) {
      lines += "  excitation meter unavailable (the hub sends no orientations): solving at the window's end\n";
    } else {
      for (const char* j : {"hip", "knee"}) {
        const ordered_json& e = ex[j];
        char l[256];
        std::snprintf(l, sizeof(l), "  %-5s %s %4.2f  %s\n", j, bar(e.value("score", 0.0), target).c_str(),
                      e.value("score", 0.0),
                      e.value("sufficient", false) ? "ok" : ("-> " + e.value("hint", std::string())).c_str());
        lines += l;
      }
    }
    if (tty_ && drawn_ > 0) {
      std::fprintf(stderr, "\033[%dA", drawn_);
    }
    drawn_ = 0;
    std::size_t pos = 0;
    while (pos < lines.size()) {
      const std::size_t nl = lines.find('\n', pos);
      std::fprintf(stderr, "%s%s\n", tty_ ? "\033[K" : "", lines.substr(pos, nl - pos).c_str());
      ++drawn_;
      pos = nl + 1;
    }
    std::fflush(stderr);
  }

 private:
  bool quiet_;
  bool tty_;
  int drawn_ = 0;
  std::chrono::steady_clock::time_point last_{};
};

int outcome_exit(const ordered_json& outcome) {
  const std::string o = outcome.value("outcome", "");
  if (o == "verified" || o == "solved") {
    return 0;
  }
  if (o == "not_ok" || o == "solve_failed" || o == "low_excitation" || o == "out_of_bounds") {
    return kExitNotOk;
  }
  return o == "cancelled" ? kExitError : kExitPushFailed;
}

void print_outcome(const ordered_json& o) {
  std::printf("%s %s: %s%s%s\n", o.value("kind", "operation").c_str(), std::to_string(o.value("op", 0)).c_str(),
              o.value("outcome", "?").c_str(), o.value("message", "").empty() ? "" : ": ",
              o.value("message", "").c_str());
  if (o.contains("result") && o["result"].contains("gate")) {
    print_result(o["result"]);
  } else if (o.contains("record")) {
    print_record(o["record"]);
  }
  if (o.contains("latency_ms")) {
    std::printf("  window complete -> solved %.0f ms, -> acked %.0f ms, -> verified %.0f ms\n",
                o["latency_ms"].value("solve", -1.0), o["latency_ms"].value("acked", -1.0),
                o["latency_ms"].value("verified", -1.0));
  }
}

}  // namespace

int run_daemon_calibrate(const std::string& socket, const std::string& device, double window_s, bool no_push,
                         bool attach, bool json, bool quiet) {
  Common c{socket, device, json};
  ordered_json req = {{"cmd", "calibrate"}, {"follow", true}};
  if (window_s > 0.0) {
    req["window_s"] = window_s;
  }
  if (no_push) {
    req["push"] = false;
  }
  if (attach) {
    req["attach"] = true;
  }
  ProgressView view(quiet || json);
  const auto a = request(c, req, [&](const ordered_json& ev) {
    if (ev.value("event", "") == "progress") {
      view.show(ev);
    }
  });
  if (!a) {
    return fail("calibrate", a.error());
  }
  if (!answer_ok("calibrate", *a)) {
    return kExitError;
  }
  if (json) {
    std::printf("%s\n", a->dump(2).c_str());
  } else {
    print_outcome((*a)["outcome"]);
  }
  return outcome_exit((*a)["outcome"]);
}

void add_daemon_commands(CLI::App& app) {
  {
    auto c = std::make_shared<Common>();
    auto wait_for = std::make_shared<int>(0);
    auto timeout_s = std::make_shared<double>(10.0);
    CLI::App* cmd = app.add_subcommand("devices", "List the hubs legcald knows (connected or seen since it started)");
    add_common(cmd, c.get(), false);
    cmd->add_option("--wait-for", *wait_for, "wait until this many devices are connected")->check(CLI::Range(0, 1000));
    cmd->add_option("--timeout", *timeout_s, "seconds to wait with --wait-for")->capture_default_str();
    cmd->callback([c, wait_for, timeout_s]() {
      const auto deadline =
          std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long long>(*timeout_s * 1000.0));
      for (;;) {
        const auto a = request(*c, {{"cmd", "devices"}});
        if (!a) {
          std::exit(fail("devices", a.error()));
        }
        if (!answer_ok("devices", *a)) {
          std::exit(kExitError);
        }
        int connected = 0;
        for (const auto& d : (*a)["devices"]) {
          connected += d.value("connected", false) ? 1 : 0;
        }
        if (connected < *wait_for && std::chrono::steady_clock::now() < deadline) {
          std::this_thread::sleep_for(std::chrono::milliseconds(100));
          continue;
        }
        if (c->json) {
          std::printf("%s\n", a->dump(2).c_str());
        } else {
          std::printf("%-18s %-10s %-11s %-10s %s\n", "DEVICE", "CONNECTED", "STATE", "CALIBRATED", "LINK");
          for (const auto& d : (*a)["devices"]) {
            std::printf("%-18s %-10s %-11s %-10s %s\n", d.value("id", "?").c_str(),
                        d.value("connected", false) ? "yes" : "no", d.value("state", "?").c_str(),
                        d.value("calibrated", false) ? "yes" : "no", d.value("link", "").c_str());
          }
        }
        std::exit(connected >= *wait_for ? 0 : kExitError);
      }
    });
  }
  {
    auto c = std::make_shared<Common>();
    CLI::App* cmd = app.add_subcommand("status", "Daemon-side state of each hub: link, ingest, time sync, window");
    add_common(cmd, c.get(), true);
    cmd->callback([c]() {
      ordered_json req = {{"cmd", "status"}};
      const auto a = request(*c, req);
      if (!a) {
        std::exit(fail("status", a.error()));
      }
      if (!answer_ok("status", *a)) {
        std::exit(kExitError);
      }
      if (c->json) {
        std::printf("%s\n", a->dump(2).c_str());
        std::exit(0);
      }
      for (const auto& s : (*a)["status"]) {
        const auto& in = s["ingest"];
        const auto& ts = s["time_sync"];
        const auto& op = s["operation"];
        std::printf("device %s: %s%s\n", s.value("serial", "?").c_str(),
                    s.value("connected", false) ? "connected via " : "not connected",
                    s.value("connected", false) ? s.value("link", "").c_str() : "");
        std::printf(
            "  samples %llu, lost %llu (hub overrun %llu, link %llu, not sent %llu), interpolated %llu, "
            "time jumps %llu, late %llu\n",
            in.value("samples", 0ULL), in.value("lost", 0ULL), in.value("lost_overrun", 0ULL),
            in.value("lost_link", 0ULL), in.value("lost_unsent", 0ULL), in.value("interpolated", 0ULL),
            in.value("time_jumps", 0ULL), in.value("late", 0ULL));
        std::printf("  time sync: %s, offset %.0f us, drift %.1f ppm, best round trip %llu us\n",
                    ts.value("valid", false) ? "valid" : "none", ts.value("offset_us", 0.0), ts.value("drift_ppm", 0.0),
                    ts.value("min_rtt_us", 0ULL));
        std::printf("  operation %llu (%s): %s, %.1f / %.1f s\n", op.value("op", 0ULL), op.value("kind", "").c_str(),
                    op.value("state", "?").c_str(), op.value("elapsed_s", 0.0), op.value("window_s", 0.0));
        if (s.contains("drift") && s["drift"].is_object()) {
          const auto& d = s["drift"];
          std::printf("  drift watch (%s): %s, %.0f s watched", d.value("policy", "?").c_str(),
                      d.value("state", "?").c_str(), d.value("watched_s", 0.0));
          for (const char* imu : {"A", "B", "C"}) {
            if (d["imu"].contains(imu)) {
              std::printf(", %s %.1f mm", imu, d["imu"][imu].value("displacement_mm", 0.0));
            }
          }
          if (d["report"].is_object()) {
            std::printf("; IMU %s moved %.0f mm on its segment", d["report"].value("imu", "?").c_str(),
                        d["report"].value("distance_mm", 0.0));
          }
          std::printf("\n");
        }
        std::printf("  lever arms on the hub:\n");
        print_record(s["current"]);
      }
      std::exit(0);
    });
  }
  {
    auto c = std::make_shared<Common>();
    auto quiet = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand("push", "Push the newest ok result to the hub again and verify it by read-back");
    add_common(cmd, c.get(), true);
    cmd->add_flag("--quiet,-q", *quiet, "no text output");
    cmd->callback([c, quiet]() {
      const auto a = request(*c, {{"cmd", "push"}, {"follow", true}});
      if (!a) {
        std::exit(fail("push", a.error()));
      }
      if (!answer_ok("push", *a)) {
        std::exit(kExitError);
      }
      if (c->json) {
        std::printf("%s\n", a->dump(2).c_str());
      } else if (!*quiet) {
        print_outcome((*a)["outcome"]);
      }
      std::exit(outcome_exit((*a)["outcome"]));
    });
  }
  {
    auto c = std::make_shared<Common>();
    CLI::App* cmd = app.add_subcommand("show", "The lever arms on the hub and the device's calibration history");
    add_common(cmd, c.get(), true);
    cmd->callback([c]() {
      const auto a = request(*c, {{"cmd", "show"}});
      if (!a) {
        std::exit(fail("show", a.error()));
      }
      if (!answer_ok("show", *a)) {
        std::exit(kExitError);
      }
      if (c->json) {
        std::printf("%s\n", a->dump(2).c_str());
        std::exit(0);
      }
      const auto& s = (*a)["show"];
      std::printf("device %s (%s)\ncurrent lever arms:\n", s.value("serial", "?").c_str(),
                  s.value("connected", false) ? "connected" : "not connected");
      print_record(s["current"]);
      std::printf("history (%zu):\n", s["history"].size());
      for (const auto& h : s["history"]) {
        std::printf("  op %-4llu %-11s %-18s %s\n", h.value("op", 0ULL), h.value("kind", "").c_str(),
                    h.value("outcome", "").c_str(), h.value("message", "").c_str());
        if (h.contains("verdict")) {
          const ordered_json& v = h["verdict"];
          std::printf("           hip %s (%s), knee %s (%s)\n", v.value("hip", "?").c_str(),
                      v.value("hip_reason", "?").c_str(), v.value("knee", "?").c_str(),
                      v.value("knee_reason", "?").c_str());
        }
      }
      std::exit(0);
    });
  }
  {
    auto c = std::make_shared<Common>();
    auto out = std::make_shared<std::string>();
    auto duration_s = std::make_shared<double>(10.0);
    CLI::App* cmd = app.add_subcommand("record", "Record a hub's frames into a recording file (.lcr) via legcald");
    add_common(cmd, c.get(), true);
    cmd->add_option("--out,-o", *out, "recording file to create (never overwritten)")->required();
    cmd->add_option("--duration", *duration_s, "seconds to record")
        ->check(CLI::Range(0.1, 3600.0))
        ->capture_default_str();
    cmd->callback([c, out, duration_s]() {
      io::RecWriter writer;
      std::uint64_t start_mono = 0;
      std::string error;
      bool opened = false;
      bool failed = false;
      const auto a = request(*c, {{"cmd", "record"}, {"duration_s", *duration_s}}, [&](const ordered_json& ev) {
        if (failed) {
          return;
        }
        const std::string kind = ev.value("event", "");
        if (kind == "header") {
          std::vector<std::uint8_t> info;
          (void)io::from_hex(ev.value("device_info_hex", ""), &info);  // not hex: no device in the header
          const auto d = proto::decode_payload<proto::DeviceInfo>(ev.value("device_info_version", std::uint8_t{1}),
                                                                  Span<const std::uint8_t>(info));
          proto::RecordingHeader h;
          h.start_unix_us = ev.value("start_unix_us", 0ULL);
          if (d) {
            h.device = *d;
          }
          start_mono = ev.value("start_mono_us", 0ULL);
          opened = writer.open(*out, h, &error);
          failed = !opened;
        } else if (kind == "frame" && opened) {
          std::vector<std::uint8_t> frame;
          if (!io::from_hex(ev.value("frame", ""), &frame)) {
            error = "the daemon sent a frame that is not hex";
            failed = true;
            return;
          }
          const std::uint64_t rx = ev.value("rx_us", 0ULL);
          failed = !writer.append(rx > start_mono ? rx - start_mono : 0, Span<const std::uint8_t>(frame), &error);
        }
      });
      if (!a) {
        std::exit(fail("record", a.error()));
      }
      if (failed) {
        std::exit(fail("record", error));
      }
      if (!answer_ok("record", *a)) {
        std::exit(kExitError);
      }
      if (!writer.close(&error)) {
        std::exit(fail("record", error));
      }
      if (c->json) {
        ordered_json j = *a;
        j["out"] = *out;
        std::printf("%s\n", j.dump(2).c_str());
      } else {
        std::printf("recorded %llu frames into %s (%llu dropped by the daemon)\n", (*a).value("frames", 0ULL),
                    out->c_str(), (*a).value("dropped", 0ULL));
      }
      std::exit(0);
    });
  }
}

}  // namespace legcal::cli
