// `legcal export` and `legcal import`: recording files (legcal/proto/record.hpp) to and from CSV recordings.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "commands.hpp"
#include "legcal/io/csv.hpp"
#include "legcal/io/rec_file.hpp"

namespace legcal::cli {
namespace {

struct ExportArgs {
  std::string rec;
  std::string csv;
};
struct ImportArgs {
  std::string csv;
  std::string out;
};

int run_export(const ExportArgs& a) {
  const auto rec = io::read_rec_file(a.rec);
  if (!rec) {
    std::fprintf(stderr, "legcal export: %s\n", rec.error().c_str());
    return 1;
  }
  io::ExportStats st;
  const auto csv = io::rec_to_csv(*rec, &st);
  if (!csv) {
    std::fprintf(stderr, "legcal export: '%s': %s\n", a.rec.c_str(), csv.error().c_str());
    return 1;
  }
  std::string error;
  if (!io::write_csv_file(*csv, a.csv, &error)) {
    std::fprintf(stderr, "legcal export: %s\n", error.c_str());
    return 1;
  }
  std::printf("exported %zu samples to %s (lost %zu, dropped %zu, logs %zu, other messages %zu, bad frames %zu)\n",
              st.samples, a.csv.c_str(), st.lost_samples, st.dropped_samples, st.log_messages, st.other_messages,
              st.bad_frames);
  if (rec->scan.truncated_tail_bytes > 0) {
    std::fprintf(stderr, "legcal export: warning: '%s' ends in a truncated record (%zu bytes ignored)\n", a.rec.c_str(),
                 rec->scan.truncated_tail_bytes);
  }
  if (rec->scan.corrupt_regions > 0) {
    std::fprintf(stderr, "legcal export: warning: '%s' has %zu corrupt stretches (%zu bytes skipped)\n", a.rec.c_str(),
                 rec->scan.corrupt_regions, rec->scan.bytes_skipped);
  }
  return 0;
}

int run_import(const ImportArgs& a) {
  const auto csv = io::read_csv_file(a.csv);
  if (!csv) {
    std::fprintf(stderr, "legcal import: %s:%zu: %s\n", a.csv.c_str(), csv.error().line, csv.error().message.c_str());
    return 1;
  }
  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const auto start_us = static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(now).count());
  io::ImportStats st;
  std::string error;
  if (!io::csv_to_rec_file(*csv, a.out, start_us, &st, &error)) {
    std::fprintf(stderr, "legcal import: %s\n", error.c_str());
    return 1;
  }
  std::printf("imported %zu samples into %s\n", st.samples, a.out.c_str());
  if (st.clipped_samples > 0) {
    std::fprintf(stderr, "legcal import: warning: %zu IMU samples exceed the wire's range and were saturated\n",
                 st.clipped_samples);
  }
  if (st.time_shift_s > 0.0) {
    std::fprintf(stderr, "legcal import: note: times shifted by %+.6f s (hub time starts at 0)\n", st.time_shift_s);
  }
  return 0;
}

}  // namespace

void add_export_command(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand("export", "Write the samples of a recording file as a CSV recording.");
  cmd->add_option("rec", args->rec, "recording file (made by a hub link or `legcal import`)")->required();
  cmd->add_option("--csv", args->csv, "CSV recording to write (atomically)")->required();
  cmd->callback([args]() { std::exit(run_export(*args)); });
}

void add_import_command(CLI::App& app) {
  auto args = std::make_shared<ImportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "import", "Turn a CSV recording into a recording file, as a hub would have sent it (for the replay fake).");
  cmd->add_option("csv", args->csv, "CSV recording (see README, 'Recording format')")->required();
  cmd->add_option("--out", args->out, "recording file to create (must not exist)")->required();
  cmd->callback([args]() { std::exit(run_import(*args)); });
}

}  // namespace legcal::cli
