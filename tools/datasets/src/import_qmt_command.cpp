#include "legcal/datasets/import_qmt_command.hpp"

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "legcal/datasets/qmt.hpp"
#include "legcal/io/csv.hpp"

namespace legcal::datasets {
namespace {

struct QmtArgs {
  std::string file;
  std::string leg;
  std::string orientation = "sensor";
  double from_s = -std::numeric_limits<double>::infinity();
  double to_s = std::numeric_limits<double>::infinity();
  std::string out;
};

int run_import_qmt(const QmtArgs& a) {
  const auto data = read_qmt_full_body(a.file);
  if (!data) {
    std::fprintf(stderr, "legcal-lab import-qmt: %s\n", data.error().c_str());
    return 1;
  }
  QmtLegOptions o;
  o.leg = a.leg == "left" ? Leg::kLeft : Leg::kRight;
  o.orientation = a.orientation == "file"   ? QmtOrientation::kFile
                  : a.orientation == "none" ? QmtOrientation::kNone
                                            : QmtOrientation::kSensor;
  o.from_s = a.from_s;
  o.to_s = a.to_s;
  const auto rec = qmt_leg_recording(*data, o);
  if (!rec) {
    std::fprintf(stderr, "legcal-lab import-qmt: %s: %s\n", a.file.c_str(), rec.error().c_str());
    return 1;
  }
  std::string error;
  if (!io::write_csv_file(*rec, a.out, &error)) {
    std::fprintf(stderr, "legcal-lab import-qmt: %s\n", error.c_str());
    return 1;
  }
  const auto checks = check_qmt_orientations(*data);
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    const QmtOrientationCheck& c = checks[qmt_segment_of(o.leg, s)];
    std::printf(
        "%c: %-16s gyro vs orientation over 1 s: file's quat %.1f deg, sensor orientation %.1f deg "
        "(frame rotation %.1f deg); gravity at rest %.1f deg from up\n",
        io::kImuLetters[s], c.segment.c_str(), c.file.angle_error_rms_deg_1s, c.sensor.angle_error_rms_deg_1s,
        c.frame_rotation_deg,
        o.orientation == QmtOrientation::kFile ? c.gravity_file.tilt_from_up_deg : c.gravity_sensor.tilt_from_up_deg);
  }
  std::printf("wrote %zu samples at %.0f Hz (t = %.2f-%.2f s), orientation %s, to %s\n", rec->size(), data->rate_hz,
              rec->t_s.front(), rec->t_s.back(), to_string(o.orientation), a.out.c_str());
  return 0;
}

}  // namespace

void add_import_qmt_command(CLI::App& app) {
  auto args = std::make_shared<QmtArgs>();
  CLI::App* cmd = app.add_subcommand(
      "import-qmt",
      "Turn one leg of the qmt toolbox's full-body example recording (full_body_example_data.mat) into a CSV "
      "recording: hip as A, the upper leg as B, the lower leg as C, at the file's 100 Hz and on its time axis. The "
      "file's quaternions are a segment frame's orientation; by default they are turned into the sensors' own by a "
      "constant rotation per IMU estimated from its gyro.");
  cmd->add_option("file", args->file, "the MAT file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--leg", args->leg, "which leg: left or right")->required()->check(CLI::IsMember({"left", "right"}));
  cmd->add_option("--from", args->from_s, "first time to keep, s on the file's axis (default: its start)");
  cmd->add_option("--to", args->to_s, "last time to keep, s (default: its end)");
  cmd->add_option("--orientation", args->orientation,
                  "sensor: the sensors' orientation (the file's quat times the estimated rotation); file: the file's "
                  "quat as it is; none: no quaternion columns")
      ->check(CLI::IsMember({"sensor", "file", "none"}))
      ->capture_default_str();
  cmd->add_option("--out", args->out, "CSV recording to write (atomically)")->required();
  cmd->callback([args]() { std::exit(run_import_qmt(*args)); });
}

}  // namespace legcal::datasets
