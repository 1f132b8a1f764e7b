// Live excitation meter: is there enough motion in the window to calibrate each joint, and if not, what to do.
//
// It accumulates, one sample at a time, the normal equations M^T M, M^T b and b^T b of the relative-orientation
// model (13) per joint, as calib::accumulate_relative_linear does for the solver, with the angular acceleration
// from a central difference of the gyro (one sample of delay). A joint's score is the README's excitation score
// on those equations: 5 mm / (worst 1-sigma of any direction of its six lever-arm parameters), capped at 1, with
// sigma^2 the residual variance of the closed-form solution so far. A hinge knee's along-axis direction is
// unobservable in every model; when the knee moves as a hinge that direction is left out, as the solver's
// convention does. The score is cheaper and noisier than the solver's (raw-gyro difference, no smoothing), so it
// tends to read low: it says "enough", it does not promise an accuracy.
//
// Which movement is missing comes from the joint's relative rotation rate and from the weakest direction: no
// motion at the joint, motion about one axis only, or a weak pelvis (the hip's A-side parameters).
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "legcal/io/recording.hpp"
#include "legcal/types.hpp"

namespace legcal::session {

struct JointExcitation {
  double score = 0.0;  ///< 0..1: the gate's accuracy (calib/gate.hpp, 2 sigma) / the joint's worst 2 sigma, capped
  double worst_2sigma_m = 0.0;  ///< the joint's worst-direction 2 sigma, the gate's kind (block-score sandwich)
  bool sufficient = false;
  double rms_rate_rad_s = 0.0;  ///< RMS of the joint's relative angular rate
  double axis_spread = 0.0;     ///< second / first eigenvalue of the relative rate's scatter (0: one axis only)
  std::string weakest;          ///< the weakest direction in parameter names ("l_mA.x +0.71 l_mB.z -0.69")
  std::string hint;             ///< the movement to make; empty when sufficient
};

struct ExcitationReport {
  bool available = false;  ///< false without orientations (the meter needs quaternions)
  std::size_t samples = 0;
  JointExcitation hip;
  JointExcitation knee;
  bool knee_hinge = false;
  double knee_hinge_fraction = 0.0;
  [[nodiscard]] bool sufficient() const noexcept { return available && hip.sufficient && knee.sufficient; }
};

class ExcitationMeter {
 public:
  /// target: the score each joint must reach; accuracy_2sigma_m: the gate's max_2sigma_m, so that a score of 1
  /// means the gate's accuracy is met.
  explicit ExcitationMeter(double target = 0.5, double accuracy_2sigma_m = 0.01)
      : target_(target), reference_std_m_(accuracy_2sigma_m) {}

  void reset() noexcept;
  /// One sample; all three IMUs with orientation (rows of a Recording).
  void add(double t_s, const std::array<io::ImuRow, io::kImuCount>& row) noexcept;
  /// A few 6x6 eigen-solves: call it at a display rate, not per sample.
  [[nodiscard]] ExcitationReport evaluate() const;
  [[nodiscard]] std::size_t samples() const noexcept { return samples_; }

 private:
  /// Normal-equation sums of one time block: the block scores of the gate's sandwich covariance.
  struct Block {
    MatN<double, 6> mtm = MatN<double, 6>::Zero();
    VecN<double, 6> mtb = VecN<double, 6>::Zero();
  };
  struct JointSums {
    std::vector<Block> blocks;
    MatN<double, 6> mtm = MatN<double, 6>::Zero();
    VecN<double, 6> mtb = VecN<double, 6>::Zero();
    double btb = 0.0;
    std::size_t rows = 0;
    Mat3<double> rate_scatter = Mat3<double>::Zero();  ///< sum of w_rel w_rel^T in the distal (hip) or B frame
  };
  void accumulate(const KinFrame<double>& f, double t_s);
  [[nodiscard]] JointExcitation evaluate_joint(const JointSums& j, bool is_knee, bool hinge, const Vec3<double>& axis_b,
                                               const Vec3<double>& axis_c) const;

  double target_;
  double reference_std_m_;
  std::size_t samples_ = 0;
  int have_ = 0;  ///< samples held for the central difference (0..2)
  std::array<double, 2> t_{};
  std::array<KinFrame<double>, 2> prev_{};
  JointSums hip_;
  JointSums knee_;
  Mat3<double> knee_scatter_c_ = Mat3<double>::Zero();  ///< knee relative rate in C, for the axis in C
  double pelvis_rate_sq_ = 0.0;
};

}  // namespace legcal::session
