// `legcal replay FILE [HUB OPTIONS...]`: a recording played back as a device. The device is the firmware itself:
// legcal-hub-linux with the recording as its IMUs (--replay), so the real hub application answers DeviceInfo,
// streams, stores lever arms in its NV and Nacks what it must. This command only turns the recording into the hub
// window the board plays (CSV recording, recording file or hub window), then runs the board with every other option
// passed through (transport, faults, time, NV), and removes the window when the board exits.
//
// `legcal import-xio DIR --out FILE.csv`: x-io's lower-body NGIMU export as a CSV recording (A pelvis, B thigh,
// C shank; inertial, the sensors' own quaternions and magnetometer), which `legcal replay` then plays.
#include <array>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include "commands.hpp"
#include "legcal/io/csv.hpp"
#include "legcal/io/file.hpp"
#include "legcal/io/replay_window.hpp"
#include "legcal/io/xio_import.hpp"

namespace legcal::cli {
namespace {

struct ReplayArgs {
  std::string file;
  std::string hub;
  std::string truth;
  std::string window_out;
  std::vector<std::string> board_args;
};

volatile std::sig_atomic_t g_child = 0;
void forward_signal(int sig) {
  if (g_child > 0) {
    ::kill(static_cast<pid_t>(g_child), sig);
  }
}

/// From construction on, SIGINT and SIGTERM are held (blocked) and, once unblock() is called, forwarded to g_child
/// instead of ending this process: one that arrives while the temporary window is written or around the fork is
/// neither lost nor kills us with the hub left running and the window left on disk. restore_in_child() puts back
/// the caller's dispositions and mask before exec (an ignored SIGINT under nohup stays ignored); the destructor
/// does the same for this process.
class StopSignals {
 public:
  StopSignals() {
    sigset_t stop;
    sigemptyset(&stop);
    sigaddset(&stop, SIGINT);
    sigaddset(&stop, SIGTERM);
    ::sigprocmask(SIG_BLOCK, &stop, &old_mask_);
    struct sigaction sa {};
    sa.sa_handler = forward_signal;
    sigemptyset(&sa.sa_mask);
    ::sigaction(SIGINT, &sa, &old_int_);
    ::sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignals() { restore_in_child(); }
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  void unblock() { ::sigprocmask(SIG_SETMASK, &old_mask_, nullptr); }
  void restore_in_child() {
    ::sigaction(SIGINT, &old_int_, nullptr);
    ::sigaction(SIGTERM, &old_term_, nullptr);
    unblock();
  }

 private:
  sigset_t old_mask_{};
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

/// --hub, then $LEGCAL_HUB_LINUX, then legcal-hub-linux beside this executable, then $PATH.
std::string find_hub(const std::string& given) {
  if (!given.empty()) {
    return given;
  }
  if (const char* env = std::getenv("LEGCAL_HUB_LINUX"); env != nullptr && *env != '\0') {
    return env;
  }
  std::array<char, 4096> self{};
  const ssize_t n = ::readlink("/proc/self/exe", self.data(), self.size() - 1);
  if (n > 0) {
    std::string dir(self.data(), static_cast<std::size_t>(n));
    dir = dir.substr(0, dir.find_last_of('/'));
    for (const char* rel : {"/legcal-hub-linux", "/../../firmware/boards/linux/legcal-hub-linux"}) {
      const std::string p = dir + rel;
      if (::access(p.c_str(), X_OK) == 0) {
        return p;
      }
    }
  }
  return "legcal-hub-linux";
}

bool write_bytes(const std::string& path, const std::vector<std::uint8_t>& b, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) {
    *error = "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  const bool ok = std::fwrite(b.data(), 1, b.size(), f) == b.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    *error = "cannot write " + path;
    return false;
  }
  return true;
}

int run_replay(const ReplayArgs& a) {
  std::array<float, 12> truth{};
  if (!a.truth.empty()) {
    const auto t = io::read_truth_lever_arms(a.truth);
    if (!t) {
      std::fprintf(stderr, "legcal replay: %s\n", t.error().c_str());
      return 1;
    }
    truth = *t;
  }
  io::HubWindowStats st;
  const auto window = io::load_replay_window(a.file, truth, &st);
  if (!window) {
    std::fprintf(stderr, "legcal replay: %s\n", window.error().c_str());
    return 1;
  }
  if (st.samples > 0) {
    std::fprintf(stderr, "legcal replay: %s: %zu samples at %u Hz (%.1f s)%s%s\n", a.file.c_str(), st.samples,
                 st.rate_hz, static_cast<double>(st.samples) / st.rate_hz,
                 st.had_mag ? "" : ", no magnetometer (the hub's fusion runs 6D)",
                 st.clipped_values > 0 ? ", some values saturated at the chip's range" : "");
  }
  std::string path = a.window_out;
  bool temporary = false;
  std::string error;
  StopSignals stop_signals;
  if (path.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    std::string tmpl = std::string(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") + "/legcal-replay-XXXXXX";
    std::vector<char> buf(tmpl.begin(), tmpl.end());
    buf.push_back('\0');
    const int fd = ::mkstemp(buf.data());
    if (fd < 0) {
      std::fprintf(stderr, "legcal replay: cannot create a temporary file in %s: %s\n", tmpl.c_str(),
                   std::strerror(errno));
      return 1;
    }
    ::close(fd);
    path = buf.data();
    temporary = true;
  }
  if (!write_bytes(path, *window, &error)) {
    std::fprintf(stderr, "legcal replay: %s\n", error.c_str());
    if (temporary) {
      ::unlink(path.c_str());
    }
    return 1;
  }

  const std::string hub = find_hub(a.hub);
  std::vector<std::string> argv_s = {hub, "--replay", path};
  argv_s.insert(argv_s.end(), a.board_args.begin(), a.board_args.end());
  std::vector<char*> argv;
  for (auto& s : argv_s) {
    argv.push_back(s.data());
  }
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    stop_signals.restore_in_child();
    ::execvp(argv[0], argv.data());
    std::fprintf(stderr, "legcal replay: cannot run %s: %s (build legcal-hub-linux, or say where with --hub)\n",
                 argv[0], std::strerror(errno));
    std::_Exit(127);
  }
  if (pid < 0) {
    std::fprintf(stderr, "legcal replay: fork: %s\n", std::strerror(errno));
    if (temporary) {
      ::unlink(path.c_str());
    }
    return 1;
  }
  g_child = pid;
  stop_signals.unblock();  // a signal held since the window was written goes to the hub now
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (temporary) {
    ::unlink(path.c_str());
  }
  if (WIFEXITED(status)) {
    return WEXITSTATUS(status);
  }
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

struct XioArgs {
  std::string dir;
  std::string out;
  io::XioImportOptions options;
};

int run_import_xio(const XioArgs& a) {
  io::XioImportStats st;
  const auto rec = io::import_xio(a.dir, a.options, &st);
  if (!rec) {
    std::fprintf(stderr, "legcal import-xio: %s\n", rec.error().c_str());
    return 1;
  }
  std::string error;
  if (!io::write_csv_file(*rec, a.out, &error)) {
    std::fprintf(stderr, "legcal import-xio: %s\n", error.c_str());
    return 1;
  }
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    std::printf("%c: %s, %zu samples at %.1f Hz", io::kImuLetters[s], st.folders[s].c_str(), st.rows[s], st.rate_hz[s]);
    if (rec->has_quat[s]) {
      std::printf(", quaternion (%zu)", st.quat_rows[s]);
    }
    if (rec->has_mag[s]) {
      std::printf(", magnetometer (%zu at %.1f Hz)", st.mag_rows[s], st.mag_rate_hz[s]);
    }
    std::printf("\n");
  }
  std::printf("wrote %zu samples at %.0f Hz (%.2f s common to every imported stream; largest gap %zu samples) to %s\n",
              rec->size(), a.options.rate_hz, st.duration_s, st.largest_gap_samples, a.out.c_str());
  return 0;
}

}  // namespace

void add_replay_commands(CLI::App& app) {
  auto args = std::make_shared<ReplayArgs>();
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Play a recording as a device: the hub firmware (legcal-hub-linux) with the recording as its IMUs. Every "
      "option after FILE that is not listed here goes to legcal-hub-linux: the link (--hid-socket, --can-socket, "
      "--can, --usb-gadget, --uhid, --hidg), --fault, --time, --serial, --nv ... (see legcal-hub-linux --help). "
      "Exit status: the board's; 1 when the recording cannot be read.");
  cmd->add_option("file", args->file, "CSV recording, recording file (.lcr) or hub window (LCH1)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--hub", args->hub,
                  "legcal-hub-linux to run (default: $LEGCAL_HUB_LINUX, beside this legcal, then $PATH)");
  cmd->add_option("--truth", args->truth,
                  "truth JSON (legcal-lab simulate --truth) whose lever arms go into the window's header");
  cmd->add_option("--window-out", args->window_out, "keep the hub window at this path (default: a temporary file)");
  cmd->allow_extras();
  cmd->positionals_at_end(false);
  cmd->callback([args, cmd]() {
    args->board_args = cmd->remaining();
    std::exit(run_replay(*args));
  });

  auto xargs = std::make_shared<XioArgs>();
  CLI::App* x = app.add_subcommand(
      "import-xio",
      "Turn x-io's lower-body NGIMU export (one folder per sensor with Inertial.csv, and where present the sensor's "
      "own Quaternion.csv and Magnetometer.csv) into a CSV recording: pelvis as A, the upper leg as B, the lower "
      "leg as C, every stream resampled onto one grid over the span they all cover (inertial linearly, quaternions "
      "by slerp, the slower magnetometer linearly; the sensors' timestamps taken as one time base).");
  x->add_option("dir", xargs->dir, "the export's directory (e.g. tests/data/xio-lower-body)")
      ->required()
      ->check(CLI::ExistingDirectory);
  x->add_option("--out", xargs->out, "CSV recording to write (atomically)")->required();
  x->add_option("--side", xargs->options.side, "which leg: left or right")
      ->check(CLI::IsMember({"left", "right"}))
      ->capture_default_str();
  x->add_option("--rate", xargs->options.rate_hz, "rate of the common grid, Hz")
      ->check(CLI::Range(10.0, 1000.0))
      ->capture_default_str();
  x->add_flag("!--no-quaternion", xargs->options.quaternion, "leave the sensors' own orientation out");
  x->add_flag("!--no-magnetometer", xargs->options.magnetometer, "leave the magnetometer out");
  x->add_option("--mag-norm", xargs->options.mag_norm_ut,
                "a magnetometer in arbitrary units is scaled to this median norm, uT (0 keeps the file's numbers)")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  x->callback([xargs]() { std::exit(run_import_xio(*xargs)); });
}

}  // namespace legcal::cli
