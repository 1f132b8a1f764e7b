#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "commands.hpp"
#include "legcal/host/fuse.hpp"
#include "legcal/io/csv.hpp"

namespace legcal::cli {
namespace {

struct FuseArgs {
  std::string input;
  std::string output;
  std::string mode = "auto";
  bool quiet = false;
  bool no_motion_bias = false;
};

int run_fuse(const FuseArgs& a) {
  auto rec = io::read_csv_file(a.input);
  if (!rec) {
    if (rec.error().line > 0) {
      std::fprintf(stderr, "legcal fuse: %s:%zu: %s\n", a.input.c_str(), rec.error().line, rec.error().message.c_str());
    } else {
      std::fprintf(stderr, "legcal fuse: %s: %s\n", a.input.c_str(), rec.error().message.c_str());
    }
    return 1;
  }
  const host::FusionMode mode = a.mode == "6d"   ? host::FusionMode::k6d
                                : a.mode == "9d" ? host::FusionMode::k9d
                                                 : host::default_mode(*rec);
  fusion::Params<float> params;
  params.motion_bias_estimation = !a.no_motion_bias;
  const auto report = host::fuse_recording(&*rec, mode, params);
  if (!report) {
    std::fprintf(stderr, "legcal fuse: %s: %s\n", a.input.c_str(), report.error().c_str());
    return 1;
  }
  const char* mode_name = mode == host::FusionMode::k9d ? "9d" : "6d";
  rec->comments.push_back(
      std::string("legcal fuse --mode ") + mode_name + " (common/fusion defaults, float)" +
      (mode == host::FusionMode::k9d ? ": S_quat_* is sensor -> ENU" : ": S_quat_* heading starts at 0"));
  std::string error;
  if (!io::write_csv_file(*rec, a.output, &error)) {
    std::fprintf(stderr, "legcal fuse: %s\n", error.c_str());
    return 1;
  }
  if (!a.quiet) {
    for (std::size_t s = 0; s < io::kImuCount; ++s) {
      if (!report->fused[s]) {
        continue;
      }
      const Vec3<float> b = report->final_bias_rad_s[s] * (180.0F / 3.14159265F);
      std::printf(
          "%c: %s, valid after %zu rows, rest seen: %s, mag disturbed rows: %zu, gyro bias [%.3f %.3f %.3f] "
          "deg/s\n",
          io::kImuLetters[s], mode_name, report->invalid_rows[s], report->any_rest[s] ? "yes" : "no",
          report->mag_disturbed_rows[s], static_cast<double>(b.x()), static_cast<double>(b.y()),
          static_cast<double>(b.z()));
    }
  }
  return 0;
}

}  // namespace

void add_fuse_command(CLI::App& app) {
  auto args = std::make_shared<FuseArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fuse",
      "Compute orientations (S_quat_w..z, sensor to global) with the hub's filter for every IMU in a CSV recording.\n"
      "9D output is sensor -> ENU (x east, y north, z up); 6D heading starts at 0. Exit status: 0 ok; 1 bad input.");
  cmd->add_option("--input,-i", args->input, "CSV recording (see README, 'Recording format')")->required();
  cmd->add_option("--output,-o", args->output, "CSV to write (atomically): the input plus S_quat_* columns")
      ->required();
  cmd->add_option("--mode,-m", args->mode, "6d | 9d | auto (9d if every IMU has mag columns, else 6d)")
      ->check(CLI::IsMember({"6d", "9d", "auto"}))
      ->capture_default_str();
  cmd->add_flag("--quiet,-q", args->quiet, "no per-IMU summary on stdout");
  cmd->add_flag("--no-motion-bias", args->no_motion_bias,
                "estimate the gyro bias at rest only (strong periodic accelerations, as in gait, can bias the "
                "in-motion estimate)");
  cmd->callback([args]() { std::exit(run_fuse(*args)); });
}

}  // namespace legcal::cli
