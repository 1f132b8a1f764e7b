// Relative heading of each joint's IMU pair, from the data, and the check that the orientations agree with the gyros
// (docs/method.md, "Relative heading").
//
// Model (13) compares the joint centre's specific force seen from two IMUs through their relative orientation. When
// the orientations do not share a heading (6D fusion: each IMU's heading starts at its own zero; a disturbed
// magnetometer), that relative orientation is wrong by a rotation about the global vertical, and so is everything
// (13) estimates. A constant heading offset is invisible to the gyros (each IMU's orientation still integrates its
// own rate), but not to the joint constraint: the horizontal part of the joint centre's acceleration seen from the
// two segments only agrees at the right relative heading (Laidig et al. 2017; Weygers et al. 2020). For a joint with
// its own IMU O (A for the hip, C for the knee) and the shared thigh IMU B, with psi a rotation about G's z applied to
// O's orientation,
//
//   J(psi, x) = sum_t |Rz(psi) R_GO (a_O - K_O l_O) - R_GB (a_B - K_B l_B)|^2
//             = xt' (Q0 + cos(psi) Q1 + sin(psi) Q2) xt,   xt = [x; 1],
//
// because Rz(psi) = zz' + cos(psi) (I - zz') + sin(psi) [z]x. One pass over the window gives the three 7x7 matrices;
// after it, the profile J*(psi) = min_x J(psi, x) costs a 6x6 solve per psi, so the heading is found by a grid over
// the full circle and a golden-section refinement: the joint least-squares estimate of heading and lever arms. Its
// uncertainty is the larger of the profile's curvature and a delete-one-block jackknife over the window (the
// residuals are correlated in time, so the curvature alone is optimistic). The heading is corrected only where the
// data contradict the given one (|psi| > z sigma): 9D orientations that agree keep their heading.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Cholesky>

#include "legcal/frame_view.hpp"
#include "legcal/kinematics/kinematics.hpp"

namespace legcal::calib {

/// Blocks of the delete-one-block jackknife (the window is split into this many consecutive parts).
inline constexpr int kHeadingBlocks = 5;

/// The quadratic form of one joint's (13) cost in [x; 1] as a function of the heading correction (header comment).
/// x is in LeverArms order: hip [l_mA; l_mB], knee [l_nB; l_nC].
template <typename S>
struct HeadingForm {
  MatN<S, 7> q0 = MatN<S, 7>::Zero();
  MatN<S, 7> q1 = MatN<S, 7>::Zero();
  MatN<S, 7> q2 = MatN<S, 7>::Zero();
  std::uint32_t rows = 0;

  void add(const HeadingForm& o) noexcept {
    q0 += o.q0;
    q1 += o.q1;
    q2 += o.q2;
    rows += o.rows;
  }
  [[nodiscard]] HeadingForm minus(const HeadingForm& o) const noexcept {
    HeadingForm d;
    d.q0 = q0 - o.q0;
    d.q1 = q1 - o.q1;
    d.q2 = q2 - o.q2;
    d.rows = rows - o.rows;
    return d;
  }
};

namespace detail {

/// Adds one sample of one joint: own IMU o (parameters at offset po of x), shared IMU b (offset pb). Accumulates the
/// unsymmetrised parts; heading_symmetrise() finishes.
template <typename S>
void add_heading_sample(HeadingForm<S>& f, const ImuKin<S>& o, const ImuKin<S>& b, int po, int pb) noexcept {
  const Mat3<S> r_go = o.q_gs.toRotationMatrix();
  const Mat3<S> r_gb = b.q_gs.toRotationMatrix();
  Eigen::Matrix<S, 3, 7> g_o = Eigen::Matrix<S, 3, 7>::Zero();
  Eigen::Matrix<S, 3, 7> g_b = Eigen::Matrix<S, 3, 7>::Zero();
  g_o.template block<3, 3>(0, po) = -r_go * kinematics::k_matrix(o);
  g_o.col(6) = r_go * o.acc_mps2;
  g_b.template block<3, 3>(0, pb) = -r_gb * kinematics::k_matrix(b);
  g_b.col(6) = r_gb * b.acc_mps2;
  // zz' picks the vertical rows; [z]x maps (x, y, z) to (-y, x, 0).
  const Eigen::Matrix<S, 1, 7> zo = g_o.row(2);
  const Eigen::Matrix<S, 1, 7> zb = g_b.row(2);
  Eigen::Matrix<S, 3, 7> z_cross_go = Eigen::Matrix<S, 3, 7>::Zero();
  z_cross_go.row(0) = -g_o.row(1);
  z_cross_go.row(1) = g_o.row(0);
  const MatN<S, 7> w = g_b.transpose() * g_o;
  const MatN<S, 7> w0 = zb.transpose() * zo;
  f.q0.noalias() += g_o.transpose() * g_o + g_b.transpose() * g_b - S(2) * w0;
  f.q1.noalias() -= S(2) * (w - w0);
  f.q2.noalias() -= S(2) * (g_b.transpose() * z_cross_go);
  f.rows += 3;
}

template <typename S>
void heading_symmetrise(HeadingForm<S>& f) noexcept {
  f.q0 = (S(0.5) * (f.q0 + f.q0.transpose())).eval();
  f.q1 = (S(0.5) * (f.q1 + f.q1.transpose())).eval();
  f.q2 = (S(0.5) * (f.q2 + f.q2.transpose())).eval();
}

[[nodiscard]] inline constexpr double heading_pi() noexcept {
  return 3.14159265358979323846;
}

template <typename S>
[[nodiscard]] S wrap_angle(S a) noexcept {
  const S two_pi = S(2 * heading_pi());
  a = std::fmod(a + S(heading_pi()), two_pi);
  if (a < S(0)) {
    a += two_pi;
  }
  return a - S(heading_pi());
}

}  // namespace detail

/// Both joints' forms, whole window and per jackknife block, in one pass. Chunked sums keep float accurate.
template <typename S>
struct HeadingForms {
  std::array<HeadingForm<S>, kHeadingBlocks> hip_blocks;
  std::array<HeadingForm<S>, kHeadingBlocks> knee_blocks;
  HeadingForm<S> hip;
  HeadingForm<S> knee;
};

template <typename S>
[[nodiscard]] HeadingForms<S> accumulate_heading_forms(FrameView<S> frames) noexcept {
  HeadingForms<S> out;
  const std::size_t n = frames.size();
  HeadingForm<S> chunk_hip;
  HeadingForm<S> chunk_knee;
  int in_chunk = 0;
  int block = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int b = static_cast<int>((i * kHeadingBlocks) / (n > 0 ? n : 1));
    if (b != block || in_chunk == 64) {
      out.hip_blocks[static_cast<std::size_t>(block)].add(chunk_hip);
      out.knee_blocks[static_cast<std::size_t>(block)].add(chunk_knee);
      chunk_hip = HeadingForm<S>();
      chunk_knee = HeadingForm<S>();
      in_chunk = 0;
      block = b;
    }
    const KinFrame<S> f = frames[i];
    detail::add_heading_sample(chunk_hip, f[ImuId::kA], f[ImuId::kB], 0, 3);
    detail::add_heading_sample(chunk_knee, f[ImuId::kC], f[ImuId::kB], 3, 0);
    ++in_chunk;
  }
  out.hip_blocks[static_cast<std::size_t>(block)].add(chunk_hip);
  out.knee_blocks[static_cast<std::size_t>(block)].add(chunk_knee);
  for (int k = 0; k < kHeadingBlocks; ++k) {
    detail::heading_symmetrise(out.hip_blocks[static_cast<std::size_t>(k)]);
    detail::heading_symmetrise(out.knee_blocks[static_cast<std::size_t>(k)]);
    out.hip.add(out.hip_blocks[static_cast<std::size_t>(k)]);
    out.knee.add(out.knee_blocks[static_cast<std::size_t>(k)]);
  }
  return out;
}

/// The profile J*(psi) = min_x J(psi, x), and the minimiser x when wanted. A ridge of a few ulps of the mean
/// curvature keeps the hinge knee's along-axis direction (a null direction of the lever arms) from making the solve
/// singular; being continuous in psi, it leaves the profile smooth.
template <typename S>
[[nodiscard]] S heading_profile(const HeadingForm<S>& f, S psi_rad, VecN<S, 6>* x_out = nullptr) noexcept {
  const MatN<S, 7> q = f.q0 + std::cos(psi_rad) * f.q1 + std::sin(psi_rad) * f.q2;
  MatN<S, 6> h = q.template topLeftCorner<6, 6>();
  const VecN<S, 6> g = q.template block<6, 1>(0, 6);
  const S ridge = h.trace() / S(6) * std::numeric_limits<S>::epsilon() * S(64);
  h.diagonal().array() += ridge > S(0) ? ridge : S(1e-12);
  const Eigen::LLT<MatN<S, 6>> llt(h);
  const VecN<S, 6> x = -llt.solve(g);
  if (x_out != nullptr) {
    *x_out = x;
  }
  const S cost = q(6, 6) + g.dot(x);
  return cost > S(0) ? cost : S(0);
}

/// Golden-section minimum of the profile in [lo, hi].
template <typename S>
[[nodiscard]] S heading_golden(const HeadingForm<S>& f, S lo, S hi, int iterations) noexcept {
  const S r = S(0.6180339887498949);
  S x1 = hi - r * (hi - lo);
  S x2 = lo + r * (hi - lo);
  S f1 = heading_profile(f, x1);
  S f2 = heading_profile(f, x2);
  for (int it = 0; it < iterations; ++it) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - r * (hi - lo);
      f1 = heading_profile(f, x1);
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + r * (hi - lo);
      f2 = heading_profile(f, x2);
    }
  }
  return S(0.5) * (lo + hi);
}

/// Minimiser of the profile: over the full circle (grid), or within +-half_range of centre.
template <typename S>
[[nodiscard]] S heading_minimise(const HeadingForm<S>& f, S centre, S half_range, int grid) noexcept {
  S best_psi = centre;
  S best = heading_profile(f, centre);
  const S step = S(2) * half_range / S(grid);
  for (int k = 0; k <= grid; ++k) {
    const S psi = centre - half_range + step * S(k);
    const S c = heading_profile(f, psi);
    if (c < best) {
      best = c;
      best_psi = psi;
    }
  }
  return detail::wrap_angle(heading_golden(f, best_psi - step, best_psi + step, 40));
}

enum class HeadingMode : std::uint8_t {
  kAuto,    ///< estimate each joint's relative heading; correct it where the data contradict the given one
  kOff,     ///< use the orientations as given
  kAlways,  ///< estimate and always correct (diagnostics)
};

[[nodiscard]] constexpr const char* to_string(HeadingMode m) noexcept {
  switch (m) {
    case HeadingMode::kAuto: return "auto";
    case HeadingMode::kOff: return "off";
    case HeadingMode::kAlways: return "always";
  }
  return "unknown";
}

template <typename S>
struct HeadingOptions {
  HeadingMode mode = HeadingMode::kAuto;
  S significance_sigmas = S(3);  ///< correct where |psi| exceeds this many sigmas
  /// A correction smaller than this is left to the sensor-error model's slowly varying rotation (auto) even when
  /// significant (1 deg of heading turns a 2 m/s^2 horizontal acceleration by 0.035 m/s^2); 0 corrects every
  /// significant offset.
  S min_correction_rad = S(1 * detail::heading_pi() / 180);
  /// Above: the heading is reported weakly determined (the cost is nearly flat in it).
  S determined_sigma_rad = S(5 * detail::heading_pi() / 180);
};

/// One joint's relative heading: the correction about G's z for its own IMU (A for the hip, C for the knee) that
/// makes its heading agree with B's.
template <typename S>
struct JointHeading {
  bool estimated = false;  ///< false: no orientations, or mode off
  S psi_rad = S(0);        ///< estimate (wrapped to [-pi, pi))
  S sigma_rad = S(0);      ///< its 1-sigma: max(curvature, jackknife)
  S sigma_curvature_rad = S(0);
  S sigma_jackknife_rad = S(0);
  S cost_given = S(0);       ///< profile at psi = 0 (the orientations as given)
  S cost_best = S(0);        ///< profile at psi
  std::uint32_t rows = 0;    ///< scalar residuals behind the costs
  bool determined = false;   ///< sigma below HeadingOptions::determined_sigma_rad
  bool significant = false;  ///< |psi| > significance_sigmas * sigma: the data contradict the given heading
  bool applied = false;      ///< the correction was applied to the orientations
};

template <typename S>
[[nodiscard]] JointHeading<S> estimate_joint_heading(const HeadingForm<S>& total,
                                                     const std::array<HeadingForm<S>, kHeadingBlocks>& blocks,
                                                     const HeadingOptions<S>& opt) noexcept {
  JointHeading<S> out;
  if (total.rows <= 7) {
    return out;
  }
  out.estimated = true;
  out.rows = total.rows;
  const S pi = S(detail::heading_pi());
  out.psi_rad = heading_minimise(total, S(0), pi, 180);
  out.cost_best = heading_profile(total, out.psi_rad);
  out.cost_given = heading_profile(total, S(0));
  // Curvature of the profile; sigma^2 = 2 s^2 / J'' with s^2 the per-row residual variance (J = sum e^2).
  const S h = S(1.0 * detail::heading_pi() / 180);
  const S jpp =
      (heading_profile(total, out.psi_rad + h) - S(2) * out.cost_best + heading_profile(total, out.psi_rad - h)) /
      (h * h);
  const S s2 = out.cost_best / S(total.rows - 7);
  out.sigma_curvature_rad = jpp > S(0) ? std::sqrt(S(2) * s2 / jpp) : pi;
  // Delete-one-block jackknife: var = (B - 1) / B sum (psi_(-b) - mean)^2.
  std::array<S, kHeadingBlocks> loo{};
  S mean = S(0);
  for (int b = 0; b < kHeadingBlocks; ++b) {
    const HeadingForm<S> rest = total.minus(blocks[static_cast<std::size_t>(b)]);
    const S d =
        rest.rows > 7 ? detail::wrap_angle(heading_minimise(rest, out.psi_rad, S(pi / 3), 60) - out.psi_rad) : S(0);
    loo[static_cast<std::size_t>(b)] = d;
    mean += d / S(kHeadingBlocks);
  }
  S var = S(0);
  for (const S d : loo) {
    var += (d - mean) * (d - mean);
  }
  out.sigma_jackknife_rad = std::sqrt(var * S(kHeadingBlocks - 1) / S(kHeadingBlocks));
  out.sigma_rad = std::max(out.sigma_curvature_rad, out.sigma_jackknife_rad);
  out.determined = out.sigma_rad < opt.determined_sigma_rad;
  out.significant = std::abs(out.psi_rad) > opt.significance_sigmas * out.sigma_rad;
  out.applied =
      opt.mode == HeadingMode::kAlways || (opt.mode == HeadingMode::kAuto && out.determined && out.significant &&
                                           std::abs(out.psi_rad) >= opt.min_correction_rad);
  return out;
}

template <typename S>
struct RelativeHeadings {
  JointHeading<S> hip;
  JointHeading<S> knee;
};

template <typename S>
[[nodiscard]] RelativeHeadings<S> estimate_relative_headings(FrameView<S> frames,
                                                             const HeadingOptions<S>& opt) noexcept {
  RelativeHeadings<S> out;
  if (opt.mode == HeadingMode::kOff) {
    return out;
  }
  const HeadingForms<S> forms = accumulate_heading_forms(frames);
  out.hip = estimate_joint_heading(forms.hip, forms.hip_blocks, opt);
  out.knee = estimate_joint_heading(forms.knee, forms.knee_blocks, opt);
  return out;
}

/// A view of frames with A's and C's orientations turned about G's z by the applied corrections; B unchanged. Lives
/// on the caller's stack and must outlive the view it returns.
template <typename S>
class HeadingCorrectedFrames {
 public:
  HeadingCorrectedFrames(FrameView<S> base, S psi_a_rad, S psi_c_rad) noexcept
      : base_(base),
        q_a_(Eigen::AngleAxis<S>(psi_a_rad, Vec3<S>::UnitZ())),
        q_c_(Eigen::AngleAxis<S>(psi_c_rad, Vec3<S>::UnitZ())) {}
  [[nodiscard]] FrameView<S> view() const noexcept { return FrameView<S>(this, base_.size(), &get); }

 private:
  static KinFrame<S> get(const void* context, std::size_t i) noexcept {
    const auto* self = static_cast<const HeadingCorrectedFrames*>(context);
    KinFrame<S> f = self->base_[i];
    f[ImuId::kA].q_gs = self->q_a_ * f[ImuId::kA].q_gs;
    f[ImuId::kC].q_gs = self->q_c_ * f[ImuId::kC].q_gs;
    return f;
  }

  FrameView<S> base_;
  Quat<S> q_a_;
  Quat<S> q_c_;
};

/// How far each IMU's orientation disagrees with its gyro: over consecutive blocks of about 1 s, the angle between
/// the orientation's own rotation from the block's start to each sample of the block's second half
/// (q_k^-1 q_k+j, L/2 <= j <= L) and the gyro's, integrated over the same samples, rms over the window, divided by
/// the rms rotation angle of the gyro over the same spans. Near zero for orientations that integrate the gyro (any
/// fusion filter; half a second and more is long against the smoothing and the sample-time shifts the preprocessing
/// applies to the gyros but not to the orientations, and against filter output jitter); about 1 or more for
/// orientations of another frame or convention, another sensor, or garbage. The spans end anywhere in the second
/// half, not only at the block's end: a periodic motion whose period is the block length (a leg swing at 1 Hz)
/// returns to its start orientation at the end of every block, and a ratio of two near-zero end-to-end turns called
/// good orientations inconsistent. A constant heading offset does not show here (it is the joint constraint's
/// business); a heading that wanders does, in proportion.
template <typename S>
struct OrientationGyroCheck {
  std::array<S, 3> mismatch{S(0), S(0), S(0)};
  bool checked = false;
};

template <typename S>
[[nodiscard]] OrientationGyroCheck<S> check_orientation_against_gyro(FrameView<S> frames, S rate_hz) noexcept {
  OrientationGyroCheck<S> out;
  const auto lag = static_cast<std::size_t>(std::max(S(1), std::round(S(1) * rate_hz)));
  if (frames.size() < 2 * lag + 1 || !(rate_hz > S(0))) {
    return out;
  }
  const S dt = S(1) / rate_hz;
  std::array<S, 3> err{S(0), S(0), S(0)};
  std::array<S, 3> ref{S(0), S(0), S(0)};
  auto angle_of = [](Quat<S> q) {
    if (q.w() < S(0)) {
      q.coeffs() = -q.coeffs();
    }
    return S(2) * std::atan2(q.vec().norm(), q.w());
  };
  for (std::size_t k = 0; k + lag < frames.size(); k += lag) {
    const KinFrame<S> first = frames[k];
    std::array<Quat<S>, 3> integrated{Quat<S>::Identity(), Quat<S>::Identity(), Quat<S>::Identity()};
    KinFrame<S> prev = first;
    for (std::size_t i = k + 1; i <= k + lag; ++i) {
      const KinFrame<S> cur = frames[i];
      for (std::size_t s = 0; s < 3; ++s) {
        const Vec3<S> w = S(0.5) * (prev.imu[s].gyr_rad_s + cur.imu[s].gyr_rad_s) * dt;
        const S a = w.norm();
        const Quat<S> step = a > S(0) ? Quat<S>(Eigen::AngleAxis<S>(a, w / a)) : Quat<S>::Identity();
        integrated[s] = (integrated[s] * step).normalized();
        if (2 * (i - k) >= lag) {
          const Quat<S> dq = first.imu[s].q_gs.conjugate() * cur.imu[s].q_gs;
          const S e = angle_of(integrated[s].conjugate() * dq);
          const S g = angle_of(integrated[s]);
          err[s] += e * e;
          ref[s] += g * g;
        }
      }
      prev = cur;
    }
  }
  for (std::size_t s = 0; s < 3; ++s) {
    out.mismatch[s] = ref[s] > S(0) ? std::sqrt(err[s] / ref[s]) : (err[s] > S(0) ? S(1e3) : S(0));
  }
  out.checked = true;
  return out;
}

}  // namespace legcal::calib
