// Command-line options of the body model (motion and artefacts), shared by `legcal-lab simulate` and legcal-hub-sim so
// that both accept the same words with the same meaning.
#pragma once

#include <string>
#include <vector>

#include "legcal/sim/body/body_config.hpp"

namespace CLI {
class App;
}

namespace legcal::sim {

struct BodyOptions {
  std::string motion;      ///< empty: the caller's --type
  double speed_mps = 0.0;  ///< 0: the motion's default
  std::string preset = "none";
  double soft_tissue = -1.0;  ///< < 0: 0, or 1 under the preset
  double wobble = -1.0;
  double impact = -1.0;
  double knee_off_axis = -1.0;  ///< < 0: 0, or 0.03 under the preset (hinge knees)
  std::vector<std::string> slips;
};

/// Registers --motion, --gait-speed, --preset, --soft-tissue, --wobble, --impact, --knee-off-axis and --slip on app.
void add_body_options(CLI::App& app, BodyOptions& o);

/// Applies the options to a configuration whose motion_type and seed the caller has set. Throws
/// std::invalid_argument naming the bad option.
void apply_body_options(const BodyOptions& o, BodyConfig* config);

/// Parses a --slip value IMU:T0:DURATION:MM[:DEG] (e.g. "B:12:0.2:20:3"). False with *error on a bad value.
[[nodiscard]] bool parse_slip(const std::string& text, StrapSlip* out, std::string* error);

}  // namespace legcal::sim
