// calibrate<float>, the hub's solver, is compiled once in common/instances/calibrate_float.cpp (the legcal_calib_float
// library): every other translation unit that includes this header links to it instead of instantiating the
// Eigen-heavy template again. The firmware, the host's float pipeline and the tests share that one object.
#pragma once

#include "legcal/calib/calibrate.hpp"

namespace legcal {
extern template calib::CalibResult<float> calib::calibrate<float>(FrameView<float>, float, bool,
                                                                  const calib::CalibOptions<float>&) noexcept;
}  // namespace legcal
