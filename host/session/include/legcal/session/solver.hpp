// The solver behind a session: host::run_pipeline on a worker thread in the daemon, a canned answer in unit tests.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "legcal/host/calibration.hpp"
#include "legcal/io/recording.hpp"

namespace legcal::session {

struct SolveOutput {
  bool input_ok = false;
  std::string error;  ///< input problem when !input_ok
  host::PipelineResult<double> result;
  nlohmann::ordered_json json;  ///< host::result_to_json of the result
};

class Solver {
 public:
  virtual ~Solver() = default;
  virtual void submit(io::Recording rec) = 0;
  /// The result once the last submit has finished.
  [[nodiscard]] virtual std::optional<SolveOutput> poll() = 0;
};

/// host::run_pipeline on its own thread (one solve at a time per session), at batch priority.
[[nodiscard]] std::unique_ptr<Solver> make_pipeline_solver(const host::PipelineOptions<double>& options);

}  // namespace legcal::session
