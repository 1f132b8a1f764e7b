// Diagnosis of a recording's relative orientations through model (13): for a fixed relative heading psi between
// the two IMUs of a joint the residual is linear in the lever arms, so its least-squares minimum over the lever arms
// is a closed form, and the normal equations are a quadratic form in (1, cos psi, sin psi) that one pass over the
// window accumulates. The cost over a heading grid is then cheap. Also: shifting one IMU's signals in time, to see
// whether the sensors' time bases agree. Analysis for `legcal-lab eval --real`, not part of the calibration pipeline.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "legcal/types.hpp"

namespace legcal::eval::real {

enum class JointPair : std::uint8_t {
  kHip,   ///< (13a): P = A, D = B; psi turns B's orientation about the global vertical
  kKnee,  ///< (13b): P = C, D = B; psi turns C's orientation about the global vertical
};

/// Normal equations of (13) for one joint as a quadratic form in w = (1, cos psi, sin psi):
/// M^T M = sum_ij w_i w_j g[3i+j], M^T b likewise with h, b^T b with s.
struct HeadingForm {
  std::array<Eigen::Matrix<double, 6, 6>, 9> g;
  std::array<Eigen::Matrix<double, 6, 1>, 9> h;
  std::array<double, 9> s{};
  std::size_t rows = 0;  ///< scalar residuals (3 per frame)
};

/// Accumulates the form over frames [from, to) (preprocessed: alpha present).
[[nodiscard]] HeadingForm accumulate_heading_form(const std::vector<KinFrame<double>>& frames, JointPair joint,
                                                  std::size_t from, std::size_t to);

/// min over the six lever-arm parameters of the summed squared residual at heading psi (pseudo-inverse: the
/// knee's along-axis direction is unobservable and costs nothing).
[[nodiscard]] double heading_cost(const HeadingForm& form, double psi_rad);
/// The lever arms (P then D, six values) of that minimum.
[[nodiscard]] Eigen::Matrix<double, 6, 1> heading_solution(const HeadingForm& form, double psi_rad);

struct HeadingSearch {
  double psi_deg = 0.0;       ///< the best relative heading, -180..180
  double rms0 = 0.0;          ///< residual RMS per scalar at psi = 0 (the recording as it is), m/s^2
  double rms_best = 0.0;      ///< at psi_deg
  double second_ratio = 0.0;  ///< best cost of a local minimum at least 30 deg away, over the best cost
};

/// Grid of 0.5 deg over the circle, refined by golden section around the best grid point.
[[nodiscard]] HeadingSearch search_heading(const HeadingForm& form);

/// The frames with IMU `imu`'s signals (acc, gyro, alpha, orientation) taken tau_s later (interpolated: linear,
/// slerp), over frames [margin, size - margin) so every shift within margin samples uses the same span.
[[nodiscard]] std::vector<KinFrame<double>> shift_imu(const std::vector<KinFrame<double>>& frames, std::size_t imu,
                                                      double tau_s, double rate_hz, std::size_t margin);

}  // namespace legcal::eval::real
