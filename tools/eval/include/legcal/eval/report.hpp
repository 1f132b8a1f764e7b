// Statistics and acceptance targets over the results JSON of `legcal-lab eval`.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace legcal::eval {

/// p-th percentile (0-100) with linear interpolation between closest ranks; NaN for an empty sample.
[[nodiscard]] double percentile(std::vector<double> v, double p);

struct TargetCheck {
  std::string what;
  std::string measured;
  std::string required;
  bool pass = false;
  bool informational = false;  ///< shown in report.md for context, not an acceptance target
};

/// The acceptance targets, evaluated on measured results (report.md's table without its context rows).
[[nodiscard]] std::vector<TargetCheck> check_targets(const nlohmann::ordered_json& results);

}  // namespace legcal::eval
