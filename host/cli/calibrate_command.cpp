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
  std::string differentiator = "savgol";
  double sg_window_s = 0.15;
  double output_rate_hz = 0.0;
  std::string json;
  bool quiet = false;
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
  opt.calib.knee_model = a.knee_model == "hinge"       ? calib::KneeModel::kHinge
                         : a.knee_model == "spherical" ? calib::KneeModel::kSpherical
                                                       : calib::KneeModel::kAuto;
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
  if (r.status == calib::CalibStatus::kNeedsOrientation) {
    std::fprintf(stderr,
                 "legcal calibrate: method '%s' needs orientations (A_quat_w..C_quat_z columns) and %s has none; "
                 "use --method seel or seel-corrected, or add orientations\n",
                 a.method.c_str(), a.input.c_str());
    return 1;
  }
  if (!a.quiet) {
    std::fputs(host::result_summary(*result).c_str(), stdout);
  }
  if (!a.json.empty()) {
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
      "Estimate the lever arms l_mA, l_mB, l_nB, l_nC from a CSV recording.\n"
      "Exit status: 0 ok; 1 bad input (nothing written); 3 solved but not trustworthy (status in the JSON).");
  cmd->add_option("--input,-i", args->input, "CSV recording (see README, 'Recording format')")->required();
  cmd->add_option("--method,-m", args->method, "seel | seel-corrected | relative | coupled | auto")
      ->check(CLI::IsMember({"seel", "seel-corrected", "relative", "coupled", "auto"}))
      ->capture_default_str();
  cmd->add_option("--hip-axis-B", args->hip_axis_b, "hip flexion axis in B as x,y,z (default: estimated)");
  cmd->add_option("--knee-axis-B", args->knee_axis_b, "knee axis in B as x,y,z (default: estimated)");
  cmd->add_option("--knee-axis-C", args->knee_axis_c, "knee axis in C as x,y,z (default: estimated)");
  cmd->add_option("--knee-model", args->knee_model, "auto | hinge | spherical")
      ->check(CLI::IsMember({"auto", "hinge", "spherical"}))
      ->capture_default_str();
  cmd->add_option("--differentiator", args->differentiator,
                  "angular acceleration: savgol (smoothing, default) | five-point (the paper's)")
      ->check(CLI::IsMember({"savgol", "five-point"}))
      ->capture_default_str();
  cmd->add_option("--sg-window", args->sg_window_s, "Savitzky-Golay window in seconds")
      ->check(CLI::Range(0.01, 2.0))
      ->capture_default_str();
  cmd->add_option("--solver-rate", args->output_rate_hz,
                  "decimate to this rate (Hz, must divide the input rate) behind an anti-alias filter; "
                  "0 keeps the input rate")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--json,-o", args->json, "write the result JSON here (atomically)");
  cmd->add_flag("--quiet,-q", args->quiet, "no summary on stdout");
  cmd->callback([args]() { std::exit(run_calibrate(*args)); });
}

}  // namespace legcal::cli
