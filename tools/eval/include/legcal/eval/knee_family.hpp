// The knee family: the same bodies with the knee moved off its hinge by a fraction from 0 to 20 %, each calibrated
// by the default pipeline. The knee's error against its anatomical centre must be continuous in the fraction: the
// along-axis component goes from the closest-point convention (no information) to the data (enough of it) without a
// jump (docs/method.md, "The knee's along-axis component").
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace legcal::eval {

struct KneeFamilyOptions {
  std::vector<double> fractions;  ///< empty: 0 to 0.20 in steps of 0.01
  int bodies = 3;                 ///< seeds seed .. seed + bodies - 1
  std::uint64_t seed = 1;
  double duration_s = 30.0;
  unsigned threads = 1;
};

/// Two conditions: "clean" (the paper's type 1, no noise, true orientations, no artefacts) and "realistic" (walking
/// with the realistic preset, 9D orientations), each with the knee fraction overridden.
[[nodiscard]] nlohmann::ordered_json run_knee_family(const KneeFamilyOptions& options);

/// The family's table (per condition and fraction: median knee error, along-axis error, data weight) and the
/// largest jump between neighbouring fractions of one body, in Markdown.
[[nodiscard]] std::string knee_family_markdown(const nlohmann::ordered_json& family);

}  // namespace legcal::eval
