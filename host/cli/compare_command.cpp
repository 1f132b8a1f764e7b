#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "legcal/types.hpp"

namespace legcal::cli {
namespace {

struct CompareArgs {
  std::string result;
  std::string truth;
};

bool load(const std::string& path, nlohmann::json* out) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "legcal compare: cannot open '%s'\n", path.c_str());
    return false;
  }
  *out = nlohmann::json::parse(in, nullptr, false);
  if (out->is_discarded()) {
    std::fprintf(stderr, "legcal compare: '%s' is not valid JSON\n", path.c_str());
    return false;
  }
  return true;
}

bool get_vec(const nlohmann::json& j, const char* key, Vec3<double>* v, const std::string& file) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    std::fprintf(stderr, "legcal compare: '%s' has no 3-vector '%s'\n", file.c_str(), key);
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    if (!j[key][static_cast<std::size_t>(i)].is_number()) {
      std::fprintf(stderr, "legcal compare: '%s': '%s' is not numeric\n", file.c_str(), key);
      return false;
    }
    (*v)(i) = j[key][static_cast<std::size_t>(i)].get<double>();
  }
  return true;
}

int run_compare(const CompareArgs& a) {
  nlohmann::json res;
  nlohmann::json truth;
  if (!load(a.result, &res) || !load(a.truth, &truth)) {
    return 1;
  }
  const char* keys[] = {"l_mA", "l_mB", "l_nB", "l_nC"};
  Vec3<double> est[4];
  Vec3<double> tru[4];
  for (int k = 0; k < 4; ++k) {
    if (!get_vec(res, keys[k], &est[k], a.result) || !get_vec(truth, keys[k], &tru[k], a.truth)) {
      return 1;
    }
  }
  Vec3<double> axis_b;
  Vec3<double> axis_c;
  const bool have_axis =
      get_vec(truth, "knee_axis_B", &axis_b, a.truth) && get_vec(truth, "knee_axis_C", &axis_c, a.truth);
  std::printf("%-5s %28s %28s %10s %12s\n", "", "estimate [m]", "truth [m]", "error mm", "perp. mm");
  double sum3 = 0.0;
  for (int k = 0; k < 4; ++k) {
    const Vec3<double> e = est[k] - tru[k];
    double perp = e.norm();
    if (have_axis && k >= 2) {
      const Vec3<double>& ax = k == 2 ? axis_b : axis_c;
      perp = (e - e.dot(ax.normalized()) * ax.normalized()).norm();
    }
    sum3 += e.squaredNorm();
    std::printf("%-5s [%+7.4f %+7.4f %+7.4f] [%+7.4f %+7.4f %+7.4f] %10.4f %12.4f\n", keys[k], est[k].x(), est[k].y(),
                est[k].z(), tru[k].x(), tru[k].y(), tru[k].z(), 1e3 * e.norm(), 1e3 * perp);
  }
  std::printf("RMSE over the 4 vectors: %.4f mm (status %s)\n", 1e3 * std::sqrt(sum3 / 4.0),
              res.value("status", std::string("?")).c_str());
  return 0;
}

}  // namespace

void add_compare_command(CLI::App& app) {
  auto args = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand("compare", "Print a calibration result against a simulator truth file");
  cmd->add_option("result", args->result, "result JSON from 'legcal calibrate --json'")->required();
  cmd->add_option("truth", args->truth, "truth JSON from 'legcal-lab simulate --truth'")->required();
  cmd->callback([args]() { std::exit(run_compare(*args)); });
}

}  // namespace legcal::cli
