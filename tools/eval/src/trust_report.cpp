// Coverage and gate tables of the realistic condition, and the coverage plot.
#include "trust_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>

#include "legcal/eval/report.hpp"

namespace legcal::eval {
namespace {

using Json = nlohmann::ordered_json;

// |error| / sigma of every component with a finite, positive reported sigma.
std::vector<double> abs_z(const Json& realistic, const std::string& est, double window_s) {
  std::vector<double> z;
  for (const Json& w : realistic["windows"]) {
    if (window_s > 0.0 && w["window_s"].get<double>() != window_s) {
      continue;
    }
    const Json& e = w["estimates"][est];
    const Json& truth = w["truth"]["lever_m"];
    for (std::size_t i = 0; i < 12; ++i) {
      if (!e["lever_m"][i].is_number() || !e["sigma_m"][i].is_number()) {
        continue;
      }
      const double s = e["sigma_m"][i].get<double>();
      if (!(s > 0.0) || !std::isfinite(s)) {
        continue;
      }
      z.push_back(std::fabs(e["lever_m"][i].get<double>() - truth[i].get<double>()) / s);
    }
  }
  return z;
}

bool gate_ok(const Json& e) {
  return e.contains("details") && e["details"].contains("gate") && e["details"]["gate"]["ok"].get<bool>();
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

Json trust_summary(const Json& realistic) {
  Json coverage = Json::array();
  Json gate = Json::array();
  std::vector<double> windows;
  for (const Json& w : realistic["meta"]["windows_s"]) {
    windows.push_back(w.get<double>());
  }
  windows.push_back(0.0);  // all lengths
  const double bins_m[] = {0.005, 0.01, 0.02, 0.05, INFINITY};
  for (const Json& en : realistic["meta"]["estimators"]) {
    const std::string est = en.get<std::string>();
    for (const double ws : windows) {
      const std::vector<double> z = abs_z(realistic, est, ws);
      const auto within = static_cast<double>(std::count_if(z.begin(), z.end(), [](double v) { return v <= 2.0; }));
      coverage.push_back({{"estimator", est},
                          {"window_s", ws},
                          {"components", z.size()},
                          {"within_2sigma", z.empty() ? 0.0 : within / static_cast<double>(z.size())},
                          {"median_abs_z", z.empty() ? 0.0 : percentile(z, 50)}});
      std::size_t ok = 0, ok_1cm = 0, ok_2cm = 0, small = 0, small_ok = 0;
      std::vector<std::size_t> bin_all(5, 0), bin_ok(5, 0);
      for (const Json& w : realistic["windows"]) {
        if (ws > 0.0 && w["window_s"].get<double>() != ws) {
          continue;
        }
        const Json& e = w["estimates"][est];
        const double rmse = e["rmse_m"].is_number() ? e["rmse_m"].get<double>() : INFINITY;
        const bool g = gate_ok(e);
        std::size_t b = 0;
        while (b + 1 < 5 && rmse > bins_m[b]) {
          ++b;
        }
        ++bin_all[b];
        bin_ok[b] += g ? 1U : 0U;
        ok += g ? 1U : 0U;
        ok_1cm += g && rmse <= 0.01 ? 1U : 0U;
        ok_2cm += g && rmse > 0.02 ? 1U : 0U;
        small += rmse <= 0.005 ? 1U : 0U;
        small_ok += rmse <= 0.005 && g ? 1U : 0U;
      }
      Json bins = Json::array();
      for (std::size_t b = 0; b < 5; ++b) {
        bins.push_back({{"rmse_le_m", std::isfinite(bins_m[b]) ? Json(bins_m[b]) : Json(nullptr)},
                        {"windows", bin_all[b]},
                        {"ok", bin_ok[b]}});
      }
      gate.push_back({{"estimator", est},
                      {"window_s", ws},
                      {"ok", ok},
                      {"ok_rmse_le_1cm", ok_1cm},
                      {"ok_rmse_gt_2cm", ok_2cm},
                      {"rmse_le_5mm", small},
                      {"rmse_le_5mm_ok", small_ok},
                      {"bins", bins}});
    }
  }
  return {{"coverage", coverage}, {"gate", gate}};
}

std::string trust_report_md(const Json& t, bool plotted) {
  std::ostringstream o;
  auto wname = [](double w) { return w > 0.0 ? fmt("%.0f s", w) : std::string("all"); };
  o << "### Uncertainty: coverage of the reported 2 sigma\n\n"
       "Each lever-arm component's |error| / reported sigma (block-score sandwich with model floor and coherent-misfit "
       "term). Honest: 85-99 % within 2 sigma, median |e|/sigma 0.4-1.2 (a normal error gives 95 % and 0.67).\n\n"
       "| estimator | window | components | within 2 sigma | median abs(e)/sigma |\n|---|---|---|---|---|\n";
  for (const Json& c : t["coverage"]) {
    o << "| " << c["estimator"].get<std::string>() << " | " << wname(c["window_s"].get<double>()) << " | "
      << c["components"].get<std::size_t>() << " | " << fmt("%.1f %%", 100.0 * c["within_2sigma"].get<double>())
      << " | " << fmt("%.2f", c["median_abs_z"].get<double>()) << " |\n";
  }
  if (plotted) {
    o << "\n![coverage](coverage.png)\n";
  }
  o << "\n### Gate: windows ok (both joints) against their RMSE\n\n"
       "Targets: of the ok windows >= 95 % with RMSE <= 1 cm and none > 2 cm; of the windows with RMSE <= 5 mm >= "
       "80 % ok. Cells: ok / windows.\n\n"
       "| estimator | window | <= 5 mm | 5-10 mm | 10-20 mm | 20-50 mm | > 50 mm or refused | ok | ok with RMSE <= 1 "
       "cm "
       "| ok with RMSE > 2 cm |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Json& g : t["gate"]) {
    o << "| " << g["estimator"].get<std::string>() << " | " << wname(g["window_s"].get<double>()) << " |";
    for (const Json& b : g["bins"]) {
      o << " " << b["ok"].get<std::size_t>() << " / " << b["windows"].get<std::size_t>() << " |";
    }
    const auto ok = g["ok"].get<std::size_t>();
    o << " " << ok << " | "
      << (ok > 0 ? fmt("%.0f %%",
                       100.0 * static_cast<double>(g["ok_rmse_le_1cm"].get<std::size_t>()) / static_cast<double>(ok))
                 : std::string("-"))
      << " | " << g["ok_rmse_gt_2cm"].get<std::size_t>() << " |\n";
  }
  return o.str();
}

std::string write_coverage_plot(const Json& realistic, const std::string& dir) {
  const double bin = 0.25;
  const int nbins = 24;  // 0..6 sigma; the last bin holds everything beyond
  std::ofstream data(dir + "/coverage.dat");
  if (!data) {
    return "cannot write " + dir + "/coverage.dat";
  }
  std::vector<std::string> names;
  for (const Json& en : realistic["meta"]["estimators"]) {
    names.push_back(en.get<std::string>());
  }
  for (const std::string& est : names) {
    const std::vector<double> z = abs_z(realistic, est, 0.0);
    std::vector<double> h(nbins, 0.0);
    for (const double v : z) {
      h[static_cast<std::size_t>(std::min(nbins - 1, static_cast<int>(v / bin)))] += 1.0;
    }
    data << "# " << est << "\n";
    for (int b = 0; b < nbins; ++b) {
      const double density = z.empty() ? 0.0 : h[static_cast<std::size_t>(b)] / (static_cast<double>(z.size()) * bin);
      data << (b + 0.5) * bin << " " << density << "\n";
    }
    data << "\n\n";
  }
  data.close();
  std::ostringstream s;
  s << "set terminal pngcairo size 1280,640 font ',10'\nset output 'coverage.png'\n"
       "set title 'abs(error) / reported sigma per lever-arm component (realistic condition; last bin: >= 5.75)'\n"
       "set xlabel 'abs(error) / sigma'\nset ylabel 'density'\nset grid\nset xrange [0:6]\nset key top right\n"
       "halfnormal(x) = 2 * exp(-x*x/2) / sqrt(2*pi)\nplot ";
  for (std::size_t k = 0; k < names.size(); ++k) {
    s << "'coverage.dat' index " << k << " using 1:2 with linespoints title '" << names[k] << "', ";
  }
  s << "halfnormal(x) with lines lw 2 lc rgb 'black' title 'half-normal (honest sigma)', "
       "'+' using (2):(0):(0):(0.8) with vectors nohead dt 2 lc rgb 'gray' title '2 sigma'\n";
  std::ofstream script(dir + "/coverage.gp");
  if (!script) {
    return "cannot write the gnuplot script";
  }
  script << s.str();
  script.close();
  const std::string cmd = "cd '" + dir + "' && gnuplot coverage.gp 2>>gnuplot.log";
  if (std::system(cmd.c_str()) != 0) {
    return "gnuplot failed on coverage.gp (see " + dir + "/gnuplot.log)";
  }
  return "";
}

}  // namespace legcal::eval
