// Instantiates the host's float pipeline; calibrate<float> itself comes from legcal_calib_float.
#include "legcal/calib/calibrate_float.hpp"
#include "pipeline_impl.hpp"

namespace legcal {
template Expected<std::size_t, calib::PreprocessError> calib::preprocess<float>(Span<const KinFrame<float>>, float,
                                                                                const calib::PreprocessOptions<float>&,
                                                                                Span<KinFrame<float>>) noexcept;
namespace host {
template Expected<FrameWindow<float>, std::string> to_frames<float>(const io::Recording&);
template Expected<PipelineResult<float>, std::string> run_pipeline<float>(const io::Recording&,
                                                                          const PipelineOptions<float>&);
}  // namespace host
}  // namespace legcal
