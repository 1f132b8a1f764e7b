#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lab_commands.hpp"
#include "legcal/datasets/broad.hpp"
#include "legcal/io/file.hpp"

#ifndef LEGCAL_SOURCE_DIR
#define LEGCAL_SOURCE_DIR "."
#endif

namespace legcal::lab {
namespace {

struct BenchFusionArgs {
  std::string broad;
  std::string json;
};

std::string default_broad_dir() {
  if (const char* data = std::getenv("LEGCAL_DATA"); data != nullptr && *data != '\0') {
    return std::string(data) + "/broad";
  }
  return std::string(LEGCAL_SOURCE_DIR) + "/../shared/data/broad";
}

/// Wall time per update of the float filter alone (inputs converted beforehand, output quaternion taken).
double ns_per_update(const datasets::BroadTrial& t, host::FusionMode mode) {
  std::vector<Vec3<float>> gyr(t.size());
  std::vector<Vec3<float>> acc(t.size());
  std::vector<Vec3<float>> mag(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    gyr[i] = Vec3<double>(t.gyr_rad_s[i][0], t.gyr_rad_s[i][1], t.gyr_rad_s[i][2]).cast<float>();
    acc[i] = Vec3<double>(t.acc_mps2[i][0], t.acc_mps2[i][1], t.acc_mps2[i][2]).cast<float>();
    mag[i] = Vec3<double>(t.mag_ut[i][0], t.mag_ut[i][1], t.mag_ut[i][2]).cast<float>();
  }
  auto f = *fusion::OrientationFilter<float>::make(fusion::Params<float>{}, static_cast<float>(1.0 / t.rate_hz));
  std::vector<Quat<float>> out(t.size());
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (mode == host::FusionMode::k9d) {
      static_cast<void>(f.update(gyr[i], acc[i], mag[i]));
      out[i] = f.quat_9d();
    } else {
      static_cast<void>(f.update(gyr[i], acc[i]));
      out[i] = f.quat_6d();
    }
  }
  const auto stop = std::chrono::steady_clock::now();
  float sink = 0.0F;
  for (const auto& q : out) {
    sink += q.w();
  }
  if (!(sink == sink)) {  // keeps the loop's results observable
    std::fputs("", stderr);
  }
  return std::chrono::duration<double, std::nano>(stop - start).count() / static_cast<double>(t.size());
}

int run_bench_fusion(const BenchFusionArgs& a) {
  const std::string dir = a.broad.empty() ? default_broad_dir() : a.broad;
  const auto files = datasets::list_broad_trials(dir);
  if (!files) {
    std::fprintf(stderr, "legcal-lab bench fusion: %s\n", files.error().c_str());
    return 1;
  }
  const fusion::Params<float> params;
  nlohmann::ordered_json trials = nlohmann::ordered_json::array();
  datasets::OrientationErrors sum9;
  datasets::OrientationErrors sum6;
  double ns9 = 0.0;
  double ns6 = 0.0;
  std::size_t samples = 0;
  std::printf(
      "BROAD (Laidig et al., Data 2021, CC BY 4.0): RMSE in degrees over the movement phases, one default "
      "parameter set\n");
  std::printf("%-46s | %7s %7s %7s | %7s %7s %7s\n", "trial", "9D tot", "head", "incl", "6D tot", "head", "incl");
  for (const std::string& path : *files) {
    const auto trial = datasets::read_broad_trial(path);
    if (!trial) {
      std::fprintf(stderr, "legcal-lab bench fusion: %s\n", trial.error().c_str());
      return 1;
    }
    const auto e9 = datasets::broad_errors(datasets::run_filter(*trial, params, host::FusionMode::k9d),
                                           trial->opt_quat_wxyz, trial->movement);
    const auto e6 = datasets::broad_errors(datasets::run_filter(*trial, params, host::FusionMode::k6d),
                                           trial->opt_quat_wxyz, trial->movement);
    std::printf("%-46s | %7.2f %7.2f %7.2f | %7.2f %7.2f %7.2f\n", trial->name.c_str(), e9.total_deg, e9.heading_deg,
                e9.inclination_deg, e6.total_deg, e6.heading_deg, e6.inclination_deg);
    for (auto* acc : {&sum9, &sum6}) {
      const auto& e = acc == &sum9 ? e9 : e6;
      acc->total_deg += e.total_deg;
      acc->heading_deg += e.heading_deg;
      acc->inclination_deg += e.inclination_deg;
      acc->samples += e.samples;
    }
    const auto n = static_cast<double>(trial->size());
    ns9 += ns_per_update(*trial, host::FusionMode::k9d) * n;
    ns6 += ns_per_update(*trial, host::FusionMode::k6d) * n;
    samples += trial->size();
    auto errors = [](const datasets::OrientationErrors& e) {
      return nlohmann::ordered_json{{"total_deg", e.total_deg},
                                    {"heading_deg", e.heading_deg},
                                    {"inclination_deg", e.inclination_deg},
                                    {"samples", e.samples}};
    };
    trials.push_back({{"name", trial->name}, {"rate_hz", trial->rate_hz}, {"9d", errors(e9)}, {"6d", errors(e6)}});
  }
  const double n = static_cast<double>(files->size());
  std::printf("%-46s | %7.2f %7.2f %7.2f | %7.2f %7.2f %7.2f\n",
              ("average of " + std::to_string(files->size()) + " trials").c_str(), sum9.total_deg / n,
              sum9.heading_deg / n, sum9.inclination_deg / n, sum6.total_deg / n, sum6.heading_deg / n,
              sum6.inclination_deg / n);
  const double per9 = ns9 / static_cast<double>(samples);
  const double per6 = ns6 / static_cast<double>(samples);
  std::printf(
      "6D has no heading reference (its heading starts at 0, BROAD's is ENU): only its inclination is "
      "comparable.\n");
  std::printf("cost per update (host, float): 9D %.0f ns, 6D %.0f ns; state %zu B, filter object %zu B per IMU\n", per9,
              per6, sizeof(fusion::State<float>), sizeof(fusion::OrientationFilter<float>));
  if (!a.json.empty()) {
    nlohmann::ordered_json j;
    j["dataset"] = "BROAD (Laidig, Caruso, Cereatti, Seel, Data 6(7) 2021), CC BY 4.0";
    j["folder"] = dir;
    j["trials"] = trials;
    j["average"] = {{"9d",
                     {{"total_deg", sum9.total_deg / n},
                      {"heading_deg", sum9.heading_deg / n},
                      {"inclination_deg", sum9.inclination_deg / n}}},
                    {"6d",
                     {{"total_deg", sum6.total_deg / n},
                      {"heading_deg", sum6.heading_deg / n},
                      {"inclination_deg", sum6.inclination_deg / n}}}};
    j["ns_per_update"] = {{"9d", per9}, {"6d", per6}};
    j["state_bytes"] = sizeof(fusion::State<float>);
    j["filter_bytes"] = sizeof(fusion::OrientationFilter<float>);
    std::string error;
    if (!io::write_text_file_atomic(a.json, j.dump(2) + "\n", &error)) {
      std::fprintf(stderr, "legcal-lab bench fusion: %s\n", error.c_str());
      return 1;
    }
  }
  return 0;
}

}  // namespace

void add_bench_command(CLI::App& app) {
  CLI::App* bench = app.add_subcommand("bench", "Benchmarks on public data");
  bench->require_subcommand(1);
  auto args = std::make_shared<BenchFusionArgs>();
  CLI::App* fusion_cmd = bench->add_subcommand(
      "fusion",
      "Orientation filter on BROAD: per trial and averaged total, heading and inclination RMSE (degrees, movement\n"
      "phases, 9D and 6D) and the cost per update. Exit status: 0 ok; 1 data missing or unreadable.");
  fusion_cmd->add_option("--broad", args->broad,
                         "folder with BROAD's .mat trials (default: $LEGCAL_DATA/broad, else "
                         "<repo>/../shared/data/broad)");
  fusion_cmd->add_option("--json", args->json, "also write the figures as JSON here (atomically)");
  fusion_cmd->callback([args]() { std::exit(run_bench_fusion(*args)); });
}

}  // namespace legcal::lab
