#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "legcal/datasets/import_qmt_command.hpp"
#include "legcal/eval/eval.hpp"
#include "legcal/sim/sim_cli.hpp"
#include "legcal/version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"legcal: lever-arm calibration for IMU training pants (A = pelvis, B = thigh, C = shank)"};
  app.set_version_flag("--version", std::string("legcal ") + legcal::version::kString);
  app.require_subcommand(1);
  legcal::cli::add_calibrate_command(app);
  legcal::cli::add_compare_command(app);
  legcal::cli::add_fuse_command(app);
  legcal::cli::add_bench_command(app);
  legcal::sim::add_simulate_command(app);
  legcal::eval::add_eval_command(app);
  legcal::cli::add_export_command(app);
  legcal::cli::add_import_command(app);
  legcal::cli::add_replay_commands(app);
  legcal::datasets::add_import_qmt_command(app);  // a lab command (libmatio)
  legcal::cli::add_daemon_commands(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
