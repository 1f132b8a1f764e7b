// The one instantiation of calibrate<float> (see legcal/calib/calibrate_float.hpp).
#include "legcal/calib/calibrate_float.hpp"

namespace legcal {
template calib::CalibResult<float> calib::calibrate<float>(FrameView<float>, float, bool,
                                                           const calib::CalibOptions<float>&) noexcept;
}  // namespace legcal
