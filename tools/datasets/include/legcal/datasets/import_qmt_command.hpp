// `legcal-lab import-qmt`: one leg of the qmt full-body example recording as a CSV recording (a lab command).
#pragma once

namespace CLI {
class App;
}

namespace legcal::datasets {

void add_import_qmt_command(CLI::App& app);

}  // namespace legcal::datasets
