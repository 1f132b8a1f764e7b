// Instantiates the whole calibration pipeline for double.
#include "pipeline_impl.hpp"

namespace legcal {
template calib::CalibResult<double> calib::calibrate<double>(FrameView<double>, double, bool,
                                                             const calib::CalibOptions<double>&) noexcept;
template Expected<std::size_t, calib::PreprocessError> calib::preprocess<double>(
    Span<const KinFrame<double>>, double, const calib::PreprocessOptions<double>&, Span<KinFrame<double>>) noexcept;
namespace host {
template Expected<FrameWindow<double>, std::string> to_frames<double>(const io::Recording&);
template Expected<PipelineResult<double>, std::string> run_pipeline<double>(const io::Recording&,
                                                                            const PipelineOptions<double>&);
}  // namespace host
}  // namespace legcal
