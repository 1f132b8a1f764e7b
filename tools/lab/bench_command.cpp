#include <algorithm>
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
  int folds = 0;
  int sweeps = 3;
  std::vector<std::string> params;
  std::vector<std::string> tune;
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

nlohmann::ordered_json errors_json(const datasets::OrientationErrors& e) {
  return nlohmann::ordered_json{
      {"total_deg", e.total_deg}, {"heading_deg", e.heading_deg}, {"inclination_deg", e.inclination_deg}};
}

/// Cross-validation: trial i (sorted by name) is in fold i mod K; each fold's figures come from parameters tuned
/// on the other folds' trials only.
int run_folds(const BenchFusionArgs& a, const std::vector<std::string>& files, const std::string& dir) {
  std::vector<datasets::BroadTrial> all;
  for (const std::string& path : files) {
    auto t = datasets::read_broad_trial(path);
    if (!t) {
      std::fprintf(stderr, "legcal bench fusion: %s\n", t.error().c_str());
      return 1;
    }
    all.push_back(std::move(*t));
  }
  const auto k = static_cast<std::size_t>(a.folds);
  if (k < 2 || k > all.size()) {
    std::fprintf(stderr, "legcal bench fusion: --folds must be between 2 and the number of trials (%zu)\n", all.size());
    return 1;
  }
  std::printf(
      "BROAD (Laidig et al., Data 2021, CC BY 4.0), %zu-fold cross-validation: trial i (sorted by name) in fold i mod "
      "%zu; parameters tuned on the other folds (coordinate search over fixed grids, from the grids' middles), "
      "errors [deg] on the fold's own trials\n",
      k, k);
  fusion::Params<float> defaults;
  for (const std::string& p : a.params) {
    if (!datasets::set_param(&defaults, p)) {
      std::fprintf(stderr, "legcal bench fusion: --param expects NAME=VALUE with a Params field, got '%s'\n",
                   p.c_str());
      return 1;
    }
  }
  const auto d9 = datasets::mean_errors(all, defaults, host::FusionMode::k9d);
  std::printf("default parameters on all %zu trials: 9D total %.2f, heading %.2f, inclination %.2f\n", all.size(),
              d9.total_deg, d9.heading_deg, d9.inclination_deg);
  nlohmann::ordered_json folds = nlohmann::ordered_json::array();
  datasets::OrientationErrors held_sum;
  datasets::OrientationErrors held6_sum;
  double per_trial_total = 0.0;
  double per_trial_incl = 0.0;
  for (std::size_t f = 0; f < k; ++f) {
    std::vector<datasets::BroadTrial> train;
    std::vector<datasets::BroadTrial> test;
    std::string test_names;
    for (std::size_t i = 0; i < all.size(); ++i) {
      (i % k == f ? test : train).push_back(all[i]);
      if (i % k == f) {
        test_names += (test_names.empty() ? "" : " ") + all[i].name.substr(0, 2);
      }
    }
    const fusion::Params<float> tuned = datasets::tune_on(train, defaults, a.sweeps, a.tune);
    const auto tr = datasets::mean_errors(train, tuned, host::FusionMode::k9d);
    const auto te = datasets::mean_errors(test, tuned, host::FusionMode::k9d);
    const auto te6 = datasets::mean_errors(test, tuned, host::FusionMode::k6d);
    std::string values;
    nlohmann::ordered_json pj;
    for (const datasets::TunedParam& t : datasets::tuned_params()) {
      if (!a.tune.empty() && std::find(a.tune.begin(), a.tune.end(), t.name) == a.tune.end()) {
        continue;
      }
      char buf[80];
      std::snprintf(buf, sizeof buf, "%s%s=%g", values.empty() ? "" : " ", t.name, static_cast<double>(tuned.*t.field));
      values += buf;
      pj[t.name] = tuned.*t.field;
    }
    std::printf("fold %zu: report trials %s (%zu), tuned on %zu\n  %s\n", f, test_names.c_str(), test.size(),
                train.size(), values.c_str());
    std::printf(
        "  tuning trials 9D total %.2f (heading %.2f, incl %.2f); held-out 9D total %.2f (heading %.2f, incl "
        "%.2f), 6D incl %.2f\n",
        tr.total_deg, tr.heading_deg, tr.inclination_deg, te.total_deg, te.heading_deg, te.inclination_deg,
        te6.inclination_deg);
    held_sum.total_deg += te.total_deg;
    held_sum.heading_deg += te.heading_deg;
    held_sum.inclination_deg += te.inclination_deg;
    held6_sum.inclination_deg += te6.inclination_deg;
    per_trial_total += te.total_deg * static_cast<double>(test.size());
    per_trial_incl += te.inclination_deg * static_cast<double>(test.size());
    folds.push_back({{"report_trials", test_names},
                     {"params", pj},
                     {"tuning_9d", errors_json(tr)},
                     {"held_out_9d", errors_json(te)},
                     {"held_out_6d_inclination_deg", te6.inclination_deg}});
  }
  const double dk = static_cast<double>(k);
  std::printf(
      "held-out, mean of the %zu folds: 9D total %.2f, heading %.2f, inclination %.2f; 6D inclination %.2f "
      "(per trial: 9D total %.2f, inclination %.2f)\n",
      k, held_sum.total_deg / dk, held_sum.heading_deg / dk, held_sum.inclination_deg / dk,
      held6_sum.inclination_deg / dk, per_trial_total / static_cast<double>(all.size()),
      per_trial_incl / static_cast<double>(all.size()));
  if (!a.json.empty()) {
    nlohmann::ordered_json j;
    j["dataset"] = "BROAD (Laidig, Caruso, Cereatti, Seel, Data 6(7) 2021), CC BY 4.0";
    j["folder"] = dir;
    j["folds"] = folds;
    j["held_out_mean_9d"] = {{"total_deg", held_sum.total_deg / dk},
                             {"heading_deg", held_sum.heading_deg / dk},
                             {"inclination_deg", held_sum.inclination_deg / dk}};
    j["held_out_mean_6d_inclination_deg"] = held6_sum.inclination_deg / dk;
    std::string error;
    if (!io::write_text_file_atomic(a.json, j.dump(2) + "\n", &error)) {
      std::fprintf(stderr, "legcal bench fusion: %s\n", error.c_str());
      return 1;
    }
  }
  return 0;
}

int run_bench_fusion(const BenchFusionArgs& a) {
  const std::string dir = a.broad.empty() ? default_broad_dir() : a.broad;
  const auto files = datasets::list_broad_trials(dir);
  if (!files) {
    std::fprintf(stderr, "legcal-lab bench fusion: %s\n", files.error().c_str());
    return 1;
  }
  if (a.folds != 0) {
    return run_folds(a, *files, dir);
  }
  fusion::Params<float> params;
  for (const std::string& p : a.params) {
    if (!datasets::set_param(&params, p)) {
      std::fprintf(stderr, "legcal bench fusion: --param expects NAME=VALUE with a Params field, got '%s'\n",
                   p.c_str());
      return 1;
    }
  }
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
  fusion_cmd->add_option("--folds", args->folds,
                         "K-fold cross-validation instead: parameters tuned on K-1 folds, errors on the held-out one "
                         "(trial i in fold i mod K)");
  fusion_cmd->add_option("--param", args->params,
                         "NAME=VALUE: a filter parameter other than its default (repeatable; with --folds, the start "
                         "of the parameters not tuned)");
  fusion_cmd
      ->add_option("--tune", args->tune,
                   "with --folds: tune only these (tau_acc_s, tau_mag_s, bias_sigma_motion_deg_s, "
                   "bias_motion_acc_th_mps2, mag_norm_th, mag_dip_th_deg; default all)")
      ->delimiter(',');
  fusion_cmd->add_option("--sweeps", args->sweeps, "coordinate-search sweeps per fold (with --folds; default 3)");
  fusion_cmd->callback([args]() { std::exit(run_bench_fusion(*args)); });
}

}  // namespace legcal::lab
