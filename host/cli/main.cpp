#include <CLI/CLI.hpp>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"legcal: lever-arm calibration for IMU training pants (A = pelvis, B = thigh, C = shank)"};
  app.require_subcommand(1);
  legcal::cli::add_calibrate_command(app);
  legcal::cli::add_compare_command(app);
  legcal::cli::add_fuse_command(app);
  legcal::cli::add_export_command(app);
  legcal::cli::add_import_command(app);
  legcal::cli::add_replay_commands(app);
  legcal::cli::add_daemon_commands(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
