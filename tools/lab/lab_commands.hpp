// The lab tool's own subcommands (the others come from tools/sim, tools/eval and tools/datasets).
#pragma once

#include <CLI/CLI.hpp>

namespace legcal::lab {

/// `legcal-lab bench fusion`: the orientation filter on the BROAD benchmark (bench_command.cpp).
void add_bench_command(CLI::App& app);

}  // namespace legcal::lab
