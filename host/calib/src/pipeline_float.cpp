// Instantiates the whole calibration pipeline for float.
#include "pipeline_impl.hpp"

namespace legcal {
template calib::CalibResult<float> calib::calibrate<float>(Span<const KinFrame<float>>, float, bool,
                                                           const calib::CalibOptions<float>&) noexcept;
template Expected<std::size_t, calib::PreprocessError> calib::preprocess<float>(Span<const KinFrame<float>>, float,
                                                                                const calib::PreprocessOptions<float>&,
                                                                                Span<KinFrame<float>>) noexcept;
namespace host {
template Expected<FrameWindow<float>, std::string> to_frames<float>(const io::Recording&);
template Expected<PipelineResult<float>, std::string> run_pipeline<float>(const io::Recording&,
                                                                          const PipelineOptions<float>&);
}  // namespace host
}  // namespace legcal
