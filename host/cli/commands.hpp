// Each `legcal` subcommand registers itself on the application.
#pragma once

#include <CLI/CLI.hpp>

namespace legcal::cli {

void add_calibrate_command(CLI::App& app);
void add_compare_command(CLI::App& app);
void add_fuse_command(CLI::App& app);
void add_bench_command(CLI::App& app);

/// Recording files to and from CSV recordings (rec_commands.cpp).
void add_export_command(CLI::App& app);
void add_import_command(CLI::App& app);

}  // namespace legcal::cli
