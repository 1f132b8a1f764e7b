// Whether the reported uncertainty and the gate can be trusted, from the realistic condition's windows: coverage
// of the lever-arm components by their reported 2 sigma, the median |error| / sigma, and the gate's verdicts
// against the RMSE; the coverage plot (histogram of |error| / sigma against the half-normal density).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace legcal::eval {

/// {"coverage": [{estimator, window_s, components, within_2sigma, median_abs_z}], "gate": [{estimator, window_s,
/// ok, ok_rmse_le_1cm, ok_rmse_gt_2cm, rmse_le_5mm, rmse_le_5mm_ok, bins: [...]}]} over the windows of
/// run_realistic's JSON.
[[nodiscard]] nlohmann::ordered_json trust_summary(const nlohmann::ordered_json& realistic);

/// The report section (markdown) from trust_summary's JSON; names the coverage plot when plotted.
[[nodiscard]] std::string trust_report_md(const nlohmann::ordered_json& trust, bool plotted);

/// coverage.png in dir (gnuplot): per estimator, |error| / sigma histogram against 2 phi(z). Empty on success.
[[nodiscard]] std::string write_coverage_plot(const nlohmann::ordered_json& realistic, const std::string& dir);

}  // namespace legcal::eval
