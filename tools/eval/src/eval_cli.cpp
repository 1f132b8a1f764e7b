// `legcal-lab eval`: runs the experiments with a progress bar, writes the report, prints the targets.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <unistd.h>

#include "legcal/eval/eval.hpp"
#include "legcal/eval/knee_family.hpp"
#include "legcal/eval/real.hpp"
#include "legcal/eval/realistic.hpp"
#include "legcal/eval/report.hpp"
#include "legcal/sim/presets.hpp"

namespace legcal::eval {
namespace {

struct EvalArgs {
  bool quick = false;
  int configurations = 100;
  bool configurations_given = false;
  std::uint64_t seed = 1;
  unsigned threads = 2;
  bool no_plots = false;
  bool check = false;
  bool knee_family = false;
  std::string conditions = "all";
  std::string split = "report";
  int bodies = 3;
  std::string out;
  std::string real_dir;              ///< --real: the real recordings' folder (empty: the default)
  std::vector<std::string> motions;  ///< --motions: the realistic motions to run (empty: all)
  std::vector<double> windows_s;     ///< --windows: the realistic window lengths (empty: 10, 20 and 30 s)
  std::vector<std::string> sources;  ///< --sources: the orientation sources (empty: 9d, 6d, mag-disturbed)
};

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) {
    s += (s.empty() ? "" : ",") + x;
  }
  return s;
}

// The options that shape the results, as they would be typed (report.md's "Made by" line).
std::string command_line(const EvalArgs& a) {
  std::string c;
  if (a.quick) c += " --quick";
  if (a.conditions != "all") c += " --conditions " + a.conditions;
  if (a.conditions != "paper") c += " --split " + a.split + " --bodies " + std::to_string(a.bodies);
  if (a.conditions != "paper" && !a.motions.empty()) c += " --motions " + joined(a.motions);
  if (a.conditions != "paper" && !a.windows_s.empty()) {
    std::vector<std::string> w;
    for (const double x : a.windows_s) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%g", x);
      w.emplace_back(buf);
    }
    c += " --windows " + joined(w);
  }
  if (a.conditions != "paper" && !a.sources.empty()) c += " --sources " + joined(a.sources);
  if (a.conditions != "realistic" && (!a.quick || a.configurations_given)) {
    c += " --configurations " + std::to_string(a.configurations);
  }
  c += " --seed " + std::to_string(a.seed) + " --threads " + std::to_string(a.threads) + " --out DIR";
  return c;
}

/// One line redrawn in place on a terminal; a line per 10 % otherwise, so CI logs stay short.
class ProgressBar {
 public:
  explicit ProgressBar(std::string label)
      : label_(std::move(label)), tty_(isatty(fileno(stderr)) != 0), start_(std::chrono::steady_clock::now()) {}
  void update(std::size_t done, std::size_t total, const std::string& what) {
    const std::lock_guard<std::mutex> lock(mutex_);
    const double frac = static_cast<double>(done) / static_cast<double>(total);
    const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double eta_s = done > 0 ? elapsed_s * (1.0 - frac) / frac : 0.0;
    if (tty_) {
      constexpr int kWidth = 30;
      const int fill = static_cast<int>(frac * kWidth);
      std::fprintf(stderr, "\r%s [%.*s%*s] %3.0f%% %zu/%zu  %5.1f s, eta %5.1f s  %-32s", label_.c_str(), fill,
                   "##############################", kWidth - fill, "", 100.0 * frac, done, total, elapsed_s, eta_s,
                   what.c_str());
      if (done == total) {
        std::fprintf(stderr, "\n");
      }
    } else {
      const auto decile = static_cast<int>(frac * 10.0);
      if (decile > last_decile_) {
        last_decile_ = decile;
        std::fprintf(stderr, "legcal-lab eval %s: %3.0f%% (%zu/%zu jobs, %.1f s)\n", label_.c_str(), 100.0 * frac, done,
                     total, elapsed_s);
      }
    }
    std::fflush(stderr);
  }

 private:
  std::string label_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
  int last_decile_ = 0;
};

int run_knee_family_command(const EvalArgs& a) {
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) {
    std::fprintf(stderr, "legcal-lab eval: cannot create '%s': %s\n", a.out.c_str(), ec.message().c_str());
    return 2;
  }
  KneeFamilyOptions ko;
  ko.bodies = a.bodies;
  ko.seed = a.seed;
  ko.threads = a.threads;
  nlohmann::ordered_json res;
  try {
    res = run_knee_family(ko);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "legcal-lab eval: %s\n", e.what());
    return 2;
  }
  res["command"] = "legcal-lab eval --knee-family --bodies " + std::to_string(a.bodies) + " --seed " +
                   std::to_string(a.seed) + " --threads " + std::to_string(a.threads) + " --out DIR";
  const std::string md = knee_family_markdown(res) + "Made by `" + res["command"].get<std::string>() + "`.\n";
  std::ofstream(a.out + "/knee_family.json") << res.dump(2) << "\n";
  std::ofstream(a.out + "/knee_family.md") << md;
  std::fputs(md.c_str(), stdout);
  return 0;
}

int run_eval(const EvalArgs& a) {
  Options o;
  o.configurations = a.configurations;
  if (a.quick) {
    o = quick_options(o);
    if (a.configurations_given) {
      o.configurations = a.configurations;  // --quick sets the subset; an explicit count still wins
    }
  }
  o.seed = a.seed;
  o.threads = a.threads;
  o.plots = !a.no_plots;
  o.out_dir = a.out;
  std::error_code ec;
  std::filesystem::create_directories(a.out, ec);
  if (ec) {
    std::fprintf(stderr, "legcal-lab eval: cannot create '%s': %s\n", a.out.c_str(), ec.message().c_str());
    return 2;
  }
  nlohmann::ordered_json res;
  res["command"] = command_line(a);
  try {
    if (a.conditions != "paper") {
      RealisticOptions ro;
      if (a.quick) {
        ro = quick_realistic(ro);
      }
      ro.split = a.split == "tune" ? Split::kTune : Split::kReport;
      ro.seed = a.seed;
      if (!a.quick) {
        ro.bodies = a.bodies;
      }
      if (!a.motions.empty()) {
        std::vector<RealisticMotion> keep;
        for (const std::string& name : a.motions) {
          bool found = false;
          for (const RealisticMotion& m : realistic_motions()) {
            if (m.name == name) {
              keep.push_back(m);
              found = true;
            }
          }
          if (!found) {
            throw std::invalid_argument("unknown realistic motion '" + name + "'");
          }
        }
        ro.motions = keep;
      }
      if (!a.windows_s.empty()) {
        ro.windows_s = a.windows_s;
      }
      if (!a.sources.empty()) {
        ro.sources.clear();
        for (const std::string& name : a.sources) {
          sim::OrientationSource src{};
          if (!sim::parse_orientation_source(name, &src)) {
            throw std::invalid_argument("unknown orientation source '" + name + "'");
          }
          ro.sources.push_back(src);
        }
      }
      ro.threads = a.threads;
      auto bar = std::make_shared<ProgressBar>("realistic");
      ro.progress = [bar](std::size_t d, std::size_t t, const std::string& w) { bar->update(d, t, w); };
      res["realistic"] = run_realistic(ro, realistic_estimators());
    }
    if (a.conditions != "realistic") {
      auto bar = std::make_shared<ProgressBar>("paper");
      o.progress = [bar](std::size_t d, std::size_t t, const std::string& w) { bar->update(d, t, w); };
      const nlohmann::ordered_json paper = run_all(o);
      for (const auto& [key, value] : paper.items()) {
        res[key] = value;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nlegcal-lab eval: %s\n", e.what());
    return 2;
  }
  const std::string err = write_report(res, o);
  if (!err.empty()) {
    std::fprintf(stderr, "legcal-lab eval: %s\n", err.c_str());
    return 2;
  }
  bool all = true;
  std::printf("targets:\n");
  for (const TargetCheck& t : check_targets(res)) {
    std::printf("  %-4s %s: %s (required %s)\n", t.pass ? "pass" : "FAIL", t.what.c_str(), t.measured.c_str(),
                t.required.c_str());
    all = all && t.pass;
  }
  std::printf("report: %s/report.md\n", a.out.c_str());
  return a.check && !all ? 3 : 0;
}

}  // namespace

void add_eval_command(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Measure lever-arm accuracy: the realistic condition (real-body motions and artefacts, 9D/6D/disturbed "
      "orientations, 10-30 s windows, axes estimated) and the paper's simulation experiments (Table 1, Figs. 4-6) "
      "for the paper's pipeline and legcal's; write report.md, results.json and PNG box plots");
  cmd->add_flag("--quick", args->quick,
                "Small subset for tests: realistic walking, squats and type 1 in 10 s windows, 9D and 6D, one body "
                "each; paper experiments with 4 configurations per type unless --configurations says otherwise, "
                "40 s windows");
  CLI::Option* conf =
      cmd->add_option("--configurations", args->configurations, "IMU-to-body configurations per motion type (Fig. 5)")
          ->check(CLI::Range(1, 10000))
          ->capture_default_str();
  cmd->add_option("--conditions", args->conditions, "What to run: all, realistic or paper")
      ->check(CLI::IsMember({"all", "realistic", "paper"}))
      ->capture_default_str();
  cmd->add_option("--split", args->split,
                  "Seed set of the realistic condition: tune (choose constants on it) or report (measure on it); "
                  "the two sets are disjoint")
      ->check(CLI::IsMember({"tune", "report"}))
      ->capture_default_str();
  cmd->add_option("--bodies", args->bodies,
                  "Realistic condition: simulated bodies (seeds) per motion; windows = 10 motions x 3 lengths x "
                  "3 orientation sources x this")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--motions", args->motions,
                  "Realistic condition: only these motions (comma-separated: walk-0.8, walk-1.2, walk-1.6, run, "
                  "sit-to-stand, squat, leg-swing, mixed, type1, type2; default: all)")
      ->delimiter(',');
  cmd->add_option("--windows", args->windows_s,
                  "Realistic condition: only these window lengths in seconds (comma-separated; default: 10,20,30)")
      ->delimiter(',')
      ->check(CLI::Range(1.0, 600.0));
  cmd->add_option("--sources", args->sources,
                  "Realistic condition: only these orientation sources (comma-separated: 9d, 6d, mag-disturbed; "
                  "default: all three)")
      ->delimiter(',');
  cmd->add_option("--seed", args->seed, "Base seed of every simulated configuration")->capture_default_str();
  cmd->add_option("--threads", args->threads, "Worker threads")->check(CLI::Range(1, 256))->capture_default_str();
  cmd->add_flag("--no-plots", args->no_plots, "Skip the gnuplot figures");
  cmd->add_flag("--check", args->check, "Exit with status 3 when an acceptance target fails");
  cmd->add_flag("--knee-family", args->knee_family,
                "Instead: the knee family, knees 0-20 % off their hinge in steps of 1 % (clean type 1 and "
                "realistic walking, --bodies seeds each), the knee's error against its anatomical centre per "
                "fraction; writes knee_family.md and knee_family.json");
  cmd->add_option("--out", args->out, "Output directory (created if missing)")->required();
  CLI::Option* real =
      cmd->add_option("--real", args->real_dir,
                      "Instead of the simulations: the real recordings in DATA_DIR (qmt-full-body, xio-lower-body) "
                      "as checks without optical truth; writes real_recordings.md and real_results.json (default "
                      "DATA_DIR: $LEGCAL_DATA, else ../shared/data beside the source tree; an absent folder or "
                      "recording is reported and skipped)")
          ->expected(0, 1);
  cmd->callback([args, conf, real]() {
    args->configurations_given = conf->count() > 0;
    if (args->knee_family) {
      std::exit(run_knee_family_command(*args));
    }
    std::exit(real->count() > 0 ? run_real_command(args->real_dir, args->out, args->threads) : run_eval(*args));
  });
}

}  // namespace legcal::eval
