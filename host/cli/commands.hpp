// Each `legcal` subcommand registers itself on the application.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

namespace legcal::cli {

void add_calibrate_command(CLI::App& app);
void add_compare_command(CLI::App& app);
void add_fuse_command(CLI::App& app);

/// Recording files to and from CSV recordings (rec_commands.cpp).
void add_export_command(CLI::App& app);
void add_import_command(CLI::App& app);
/// replay, import-xio (replay_command.cpp).
void add_replay_commands(CLI::App& app);

/// Clients of legcald: devices, status, push, show, record (daemon_commands.cpp).
void add_daemon_commands(CLI::App& app);
/// `legcal calibrate` without --input: a calibration through legcald, followed to its outcome; the exit status.
int run_daemon_calibrate(const std::string& socket, const std::string& device, double window_s, bool no_push,
                         bool attach, bool json, bool quiet);

}  // namespace legcal::cli
