// The lever-arm record a calibration gives: the one conversion for the hub's on-hub recalibration and the host's
// push. No heap.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "legcal/calib/calibrate.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::calib {

/// Source, generation, creation time, method, status, the lever arms, their 1-sigma and the axes, as float. The
/// record says "unobservable" with NaN; the solver says it with +inf (or the convention's excluded direction).
template <typename S>
[[nodiscard]] proto::LeverArms lever_record(const CalibResult<S>& r, proto::LeverSource source,
                                            std::uint32_t generation, std::uint32_t created_unix_s) noexcept {
  proto::LeverArms rec;
  rec.generation = generation;
  rec.created_unix_s = created_unix_s;
  rec.source = source;
  rec.method = static_cast<std::uint8_t>(r.method);
  rec.status = static_cast<std::uint8_t>(r.status);
  const VecN<S, 12> l = r.lever.stacked();
  const VecN<S, 12> s = r.std_m.stacked();
  for (Eigen::Index i = 0; i < 12; ++i) {
    const auto k = static_cast<std::size_t>(i);
    rec.lever_m[k] = static_cast<float>(l(i));
    rec.std_m[k] = std::isfinite(s(i)) ? static_cast<float>(s(i)) : std::numeric_limits<float>::quiet_NaN();
  }
  for (Eigen::Index i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    rec.hip_axis_B[k] = static_cast<float>(r.hip_axis_b(i));
    rec.knee_axis_B[k] = static_cast<float>(r.knee_axis_b(i));
    rec.knee_axis_C[k] = static_cast<float>(r.knee_axis_c(i));
  }
  return rec;
}

}  // namespace legcal::calib
