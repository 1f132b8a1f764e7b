#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "commands.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/io/csv.hpp"
#include "legcal/io/file.hpp"

namespace legcal::cli {

namespace {

struct CalibrateArgs {
  std::string input;
  std::string method = "auto";
  std::string hip_axis_b;
  std::string knee_axis_b;
  std::string knee_axis_c;
  std::string knee_model = "auto";
  std::string heading = "auto";
  std::string differentiator = "savgol";
  double sg_window_s = 0.15;
  bool sg_window_given = false;  ///< a window on the command line is used as given, not chosen from the data
  bool no_time_offsets = false;
  bool exclude_impacts = false;
  std::string window_criterion = "matched";
  double matched_lowpass_s = 0.5;
  double output_rate_hz = 0.0;
  std::string json;
  bool json_given = false;  ///< --json without a file: the result JSON on stdout
  bool quiet = false;
  // Daemon mode (no --input): calibrate a connected hub through legcald.
  std::string socket;
  std::string device;
  double window_s = 0.0;
  bool no_push = false;
  bool attach = false;
};

int run_calibrate(const CalibrateArgs& a) {
  host::PipelineOptions<double> opt;
  const std::pair<const char*, calib::Method> methods[] = {{"seel", calib::Method::kSeel},
                                                           {"seel-corrected", calib::Method::kSeelCorrected},
                                                           {"relative", calib::Method::kRelative},
                                                           {"coupled", calib::Method::kCoupled},
                                                           {"auto", calib::Method::kAuto}};
  for (const auto& [name, m] : methods) {
    if (a.method == name) {
      opt.calib.method = m;
    }
  }
  opt.preprocess.differentiator =
      a.differentiator == "five-point" ? calib::Differentiator::kFivePoint : calib::Differentiator::kSavitzkyGolay;
  opt.preprocess.smooth_signals = opt.preprocess.differentiator == calib::Differentiator::kSavitzkyGolay;
  opt.preprocess.sg_window_s = a.sg_window_s;
  opt.preprocess.output_rate_hz = a.output_rate_hz;
  opt.adapt.choose_window = !a.sg_window_given;
  opt.adapt.estimate_time_offsets = !a.no_time_offsets;
  opt.adapt.exclude_impacts = a.exclude_impacts;
  opt.adapt.criterion =
      a.window_criterion == "raw" ? host::WindowCriterion::kRawAcc : host::WindowCriterion::kMatchedLowPass;
  opt.adapt.matched_lowpass_window_s = a.matched_lowpass_s;
  opt.calib.knee_model = a.knee_model == "hinge"       ? calib::KneeModel::kHinge
                         : a.knee_model == "spherical" ? calib::KneeModel::kSpherical
                                                       : calib::KneeModel::kAuto;
  opt.calib.heading.mode = a.heading == "off"      ? calib::HeadingMode::kOff
                           : a.heading == "always" ? calib::HeadingMode::kAlways
                                                   : calib::HeadingMode::kAuto;
  const struct {
    const std::string& text;
    calib::GivenAxis<double>& target;
    const char* flag;
  } axes[] = {{a.hip_axis_b, opt.calib.hip_axis_b, "--hip-axis-B"},
              {a.knee_axis_b, opt.calib.knee_axis_b, "--knee-axis-B"},
              {a.knee_axis_c, opt.calib.knee_axis_c, "--knee-axis-C"}};
  for (const auto& ax : axes) {
    if (ax.text.empty()) {
      continue;
    }
    if (!host::parse_axis(ax.text, &ax.target.axis)) {
      std::fprintf(stderr, "legcal calibrate: %s expects three numbers x,y,z (not all zero), got '%s'\n", ax.flag,
                   ax.text.c_str());
      return 1;
    }
    ax.target.given = true;
  }
  if (opt.calib.knee_axis_b.given != opt.calib.knee_axis_c.given) {
    std::fprintf(stderr, "legcal calibrate: give both --knee-axis-B and --knee-axis-C, or neither\n");
    return 1;
  }

  const auto rec = io::read_csv_file(a.input);
  if (!rec) {
    if (rec.error().line > 0) {
      std::fprintf(stderr, "legcal calibrate: %s:%zu: %s\n", a.input.c_str(), rec.error().line,
                   rec.error().message.c_str());
    } else {
      std::fprintf(stderr, "legcal calibrate: %s: %s\n", a.input.c_str(), rec.error().message.c_str());
    }
    return 1;
  }
  const auto result = host::run_pipeline<double>(*rec, opt);
  if (!result) {
    std::fprintf(stderr, "legcal calibrate: %s: %s\n", a.input.c_str(), result.error().c_str());
    return 1;
  }
  const calib::CalibResult<double>& r = result->result;
  if (result->window_problem != host::WindowProblem::kNone) {
    std::fprintf(stderr, "legcal calibrate: %s: %s: %s\n", a.input.c_str(), host::to_string(result->window_problem),
                 result->window_problem_message.c_str());
  } else if (r.status == calib::CalibStatus::kNeedsOrientation) {
    std::fprintf(stderr,
                 "legcal calibrate: method '%s' needs orientations (A_quat_w..C_quat_z columns) and %s has none; "
                 "use --method seel or seel-corrected, or add orientations\n",
                 a.method.c_str(), a.input.c_str());
    return 1;
  }
  if (!a.quiet) {
    std::fputs(host::result_summary(*result).c_str(), stdout);
  }
  if (a.json_given && a.json.empty()) {
    std::printf("%s\n", host::result_to_json(*result, opt).dump(2).c_str());
  } else if (!a.json.empty()) {
    std::string error;
    if (!io::write_text_file_atomic(a.json, host::result_to_json(*result, opt).dump(2) + "\n", &error)) {
      std::fprintf(stderr, "legcal calibrate: %s\n", error.c_str());
      return 1;
    }
  }
  // Exit 0 only for a result that may be used; 3 says "solved, but do not trust it" (status in the JSON).
  return r.ok() ? 0 : 3;
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Estimate the lever arms l_mA, l_mB, l_nB, l_nC: from a CSV recording (--input), or, without --input, of a\n"
      "connected hub through legcald, with live progress, the result pushed to the hub and verified by read-back.\n"
      "Exit status: 0 ok; 1 bad input or daemon error (nothing written); 3 solved but not trustworthy (status in\n"
      "the JSON; not pushed); 4 (daemon mode) the push or its read-back failed.");
  cmd->add_option("--input,-i", args->input, "CSV recording (docs/recording-format.md); omit for daemon mode");
  cmd->add_option("--method,-m", args->method, "seel | seel-corrected | relative | coupled | auto")
      ->check(CLI::IsMember({"seel", "seel-corrected", "relative", "coupled", "auto"}))
      ->capture_default_str();
  cmd->add_option("--hip-axis-B", args->hip_axis_b, "hip flexion axis in B as x,y,z (default: estimated)");
  cmd->add_option("--knee-axis-B", args->knee_axis_b, "knee axis in B as x,y,z (default: estimated)");
  cmd->add_option("--knee-axis-C", args->knee_axis_c, "knee axis in C as x,y,z (default: estimated)");
  cmd->add_option("--knee-model", args->knee_model, "auto | hinge | spherical")
      ->check(CLI::IsMember({"auto", "hinge", "spherical"}))
      ->capture_default_str();
  cmd->add_option("--heading", args->heading,
                  "relative heading of each joint's IMU pair: auto (estimated from the joint constraint, corrected "
                  "where the data contradict the orientations) | off (orientations as given) | always (corrected)")
      ->check(CLI::IsMember({"auto", "off", "always"}))
      ->capture_default_str();
  cmd->add_option("--differentiator", args->differentiator,
                  "angular acceleration: savgol (smoothing, default) | five-point (the paper's)")
      ->check(CLI::IsMember({"savgol", "five-point"}))
      ->capture_default_str();
  CLI::Option* sg_window =
      cmd->add_option("--sg-window", args->sg_window_s,
                      "Savitzky-Golay window in seconds, used as given (default: chosen from the recording by the "
                      "held-out residual of the calibration model; 0.15 s when the recording has no orientations)")
          ->check(CLI::Range(0.01, 2.0));
  cmd->add_flag("--no-time-offsets", args->no_time_offsets,
                "do not estimate and correct the sample-time offsets of A and C against B");
  cmd->add_option("--window-criterion", args->window_criterion,
                  "how the window is chosen: matched (held-out residual of model (13) with its rows low-passed) | "
                  "raw (held-out prediction of the raw accelerometers)")
      ->check(CLI::IsMember({"matched", "raw"}))
      ->capture_default_str();
  cmd->add_option("--matched-lowpass", args->matched_lowpass_s,
                  "window criterion matched: length in seconds of the low-pass on the model's rows")
      ->check(CLI::Range(0.05, 2.0))
      ->capture_default_str();
  cmd->add_flag("--exclude-impacts", args->exclude_impacts,
                "leave out of the solve the frames whose filter window covers a detected impact");
  cmd->add_option("--solver-rate", args->output_rate_hz,
                  "decimate to this rate (Hz, must divide the input rate) behind an anti-alias filter; "
                  "0 keeps the input rate")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  CLI::Option* json = cmd->add_option("--json,-o", args->json,
                                      "write the result JSON to this file (atomically); without a file name, print "
                                      "it (daemon mode: the daemon's answer) on stdout")
                          ->expected(0, 1);
  cmd->add_flag("--quiet,-q", args->quiet, "no summary on stdout (daemon mode: no progress display)");
  cmd->add_option("--socket", args->socket, "daemon mode: legcald's control socket");
  cmd->add_option("--device,-d", args->device, "daemon mode: device serial or unique prefix");
  cmd->add_option("--window", args->window_s, "daemon mode: window length in seconds (default: legcald's)")
      ->check(CLI::Range(2.0, 600.0));
  cmd->add_flag("--no-push", args->no_push, "daemon mode: solve only, do not push to the hub");
  cmd->add_flag("--attach", args->attach,
                "daemon mode: follow the running (or last) calibration, e.g. the one a plug-in started, instead "
                "of starting a new window");
  cmd->callback([args, json, sg_window]() {
    args->json_given = json->count() > 0;
    args->sg_window_given = sg_window->count() > 0;
    if (args->input.empty()) {
      if (!args->json.empty()) {
        std::fprintf(stderr, "legcal calibrate: in daemon mode --json takes no file (the history is in legcald)\n");
        std::exit(1);
      }
      std::exit(run_daemon_calibrate(args->socket, args->device, args->window_s, args->no_push, args->attach,
                                     args->json_given, args->quiet));
    }
    std::exit(run_calibrate(*args));
  });
}

}  // namespace legcal::cli
