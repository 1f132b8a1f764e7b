// `legcal-lab simulate` subcommand.
#pragma once

namespace CLI {
class App;
}

namespace legcal::sim {

/// Registers `simulate` on app. Its callback writes the recording CSV and the truth JSON and prints the
/// paper's Table 1 statistic; failures surface as CLI::Error, so the caller's `app.exit(e)` reports them.
void add_simulate_command(CLI::App& app);

}  // namespace legcal::sim
