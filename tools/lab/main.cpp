// legcal-lab: the lab's commands, kept out of the product CLI (legcal) so that nothing that ships carries the
// simulator, the evaluation or the dataset readers (libmatio, HDF5): simulate, eval, bench fusion, import-qmt.
#include <CLI/CLI.hpp>

#include "lab_commands.hpp"
#include "legcal/datasets/import_qmt_command.hpp"
#include "legcal/eval/eval.hpp"
#include "legcal/sim/sim_cli.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "legcal-lab: the simulator, the evaluation and the benchmarks of legcal (the product commands are in "
      "legcal)"};
  app.require_subcommand(1);
  legcal::sim::add_simulate_command(app);
  legcal::eval::add_eval_command(app);
  legcal::lab::add_bench_command(app);
  legcal::datasets::add_import_qmt_command(app);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
