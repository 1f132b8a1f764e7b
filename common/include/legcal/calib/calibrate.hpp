// The calibration pipeline shared by the host and the hub: joint axes, the chosen method, the hinge convention,
// uncertainty, excitation and a status that never calls an unobservable or unconverged result ok.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/QR>

#include "legcal/axes/axes.hpp"
#include "legcal/calib/heading.hpp"
#include "legcal/calib/problems.hpp"
#include "legcal/calib/sensor_error_model.hpp"
#include "legcal/calib/uncertainty.hpp"
#include "legcal/models/hinge.hpp"
#include "legcal/observability/observability.hpp"
#include "legcal/solver/lm.hpp"

namespace legcal::calib {

enum class Method : std::uint8_t {
  kSeel,           ///< Seel et al.'s norm model (4), hip and knee solved separately; needs no orientation
  kSeelCorrected,  ///< the same plus Seel's hinge correction (11)-(12), always applied
  kRelative,       ///< closed-form least squares of the relative-orientation model (13)
  kCoupled,        ///< the paper's method: (13) + coupling (15), Levenberg-Marquardt from the closed form
  kAuto,           ///< legcal's pipeline: closed form of (13), then robust (Huber) LM refinement of (13)
};

[[nodiscard]] constexpr const char* to_string(Method m) noexcept {
  switch (m) {
    case Method::kSeel: return "seel";
    case Method::kSeelCorrected: return "seel-corrected";
    case Method::kRelative: return "relative";
    case Method::kCoupled: return "coupled";
    case Method::kAuto: return "auto";
  }
  return "unknown";
}

[[nodiscard]] constexpr bool needs_orientation(Method m) noexcept {
  return m != Method::kSeel && m != Method::kSeelCorrected;
}

enum class CalibStatus : std::uint8_t {
  kOk,
  kInsufficientExcitation,  ///< solved, but some joint's worst 1-sigma exceeds the limit (see min_excitation)
  kNoConvergence,           ///< the solver stopped without meeting a convergence test (see solver_status)
  kNonFiniteInput,          ///< a NaN or Inf in the window
  kNeedsOrientation,        ///< the method needs S_quat_* and the recording has none
  kTooFewSamples,
  kAxisEstimationFailed,  ///< joint axes could not be estimated (no rotation?) and were not given
  /// The orientations do not integrate the gyros (another frame convention, another sensor, garbage): they cannot
  /// be repaired, so an orientation-based method fell back to seel-corrected; its answer is not trusted either.
  kOrientationContradictsGyro,
};

[[nodiscard]] constexpr const char* to_string(CalibStatus s) noexcept {
  switch (s) {
    case CalibStatus::kOk: return "ok";
    case CalibStatus::kInsufficientExcitation: return "insufficient_excitation";
    case CalibStatus::kNoConvergence: return "no_convergence";
    case CalibStatus::kNonFiniteInput: return "non_finite_input";
    case CalibStatus::kNeedsOrientation: return "needs_orientation";
    case CalibStatus::kTooFewSamples: return "too_few_samples";
    case CalibStatus::kAxisEstimationFailed: return "axis_estimation_failed";
    case CalibStatus::kOrientationContradictsGyro: return "orientation_contradicts_gyro";
  }
  return "unknown";
}

enum class KneeModel : std::uint8_t {
  /// The along-axis component by its information: a prior toward the closest point (sigma along_axis_prior_m),
  /// so it is estimated where the data determine it and set by the convention where they don't, continuously.
  kAuto,
  kHinge,      ///< 1 DOF: the along-axis component is unobservable and set by the convention
  kSpherical,  ///< 3 DOF: the along-axis component is estimated
};

/// Where the knee's along-axis component came from (KneeModel::kAuto: by the data weight w = I / (I + 1/prior^2)).
enum class AlongAxisSource : std::uint8_t {
  kClosestPoint,  ///< the convention (hinge model, seel-corrected, or w < 0.1)
  kWeighted,      ///< between: w in [0.1, 0.9]
  kEstimated,     ///< the data (spherical model, or w > 0.9)
  kSolver,        ///< left where the solver put it (convention switched off)
};

[[nodiscard]] constexpr const char* to_string(AlongAxisSource s) noexcept {
  switch (s) {
    case AlongAxisSource::kClosestPoint: return "closest_point";
    case AlongAxisSource::kWeighted: return "weighted";
    case AlongAxisSource::kEstimated: return "estimated";
    case AlongAxisSource::kSolver: return "solver";
  }
  return "unknown";
}

template <typename S>
struct GivenAxis {
  bool given = false;
  Vec3<S> axis = Vec3<S>::Zero();
};

template <typename S>
struct CalibOptions {
  Method method = Method::kAuto;
  GivenAxis<S> hip_axis_b;   ///< hip flexion axis in B
  GivenAxis<S> knee_axis_b;  ///< knee axis in B (give both or neither of the knee axes)
  GivenAxis<S> knee_axis_c;
  KneeModel knee_model = KneeModel::kAuto;
  S hinge_fraction_threshold = S(0.9);  ///< the knee's description (knee_is_hinge) and the axis-isolation search
  /// KneeModel::kAuto: 1-sigma of the prior that pulls the knee's along-axis component to the closest point. The
  /// data's own sigma of that component (from the normal equations) must be well below it to move the knee centre:
  /// at the prior's sigma the data get half the weight.
  S along_axis_prior_m = S(0.01);
  /// Model-error floor of the residual sigma behind that data sigma: exact synthetic data do not make a barely
  /// excited direction look determined.
  S along_axis_model_floor_mps2 = S(0.3);
  /// Relative heading per joint (calib/heading.hpp), for the orientation-based methods.
  HeadingOptions<S> heading;
  /// Orientations whose rate disagrees with the gyro by more than this (rms ratio) are not used at all.
  S max_orientation_gyro_mismatch = S(0.5);
  /// The hinge convention (models/hinge.hpp) on every method's knee vectors. Off only to reproduce the paper's
  /// uncorrected Seel column.
  bool apply_hinge_convention = true;
  S coupling_sigma_m = S(0.01);  ///< how far (15) lets the hip-knee vector leave the axes' plane
  S excitation_reference_m = S(0.005);
  S min_excitation = S(0.25);  ///< below: insufficient_excitation (worst 1-sigma > 2 cm by default)
  LeverArms<S> initial;        ///< start of the Seel solves, and of the coupled solve if coupled_from_initial
  bool coupled_from_initial = false;
  int max_iterations = 100;
  S robust_scale_sigmas = S(2);  ///< Huber knee at this many residual sigmas (auto)
  /// auto: estimate accelerometer biases and each joint's slowly varying relative-orientation error together
  /// with the lever arms (calib/sensor_error_model.hpp). Off: auto is (13) with the Huber loss only.
  bool sensor_error_model = true;
  /// The reported covariance: block-score sandwich, model floor, small-sample scaling (calib/uncertainty.hpp).
  UncertaintyOptions<S> uncertainty;
};

template <typename S>
struct CalibResult {
  CalibStatus status = CalibStatus::kTooFewSamples;
  Method method = Method::kAuto;  ///< the method that ran
  solver::Status solver_status = solver::Status::kNoResiduals;
  LeverArms<S> lever;
  LeverArms<S> std_m;  ///< 1-sigma; the knee's along-axis part is excluded when the convention applies
  /// The reported covariance of the 12 lever-arm components (m^2): the block-score sandwich with the model floor
  /// (calib/uncertainty.hpp); std_m is the root of its diagonal. +inf in std_m where it could not be estimated.
  MatN<S, 12> covariance_m2 = MatN<S, 12>::Zero();
  LeverArms<S> std_fisher_m;    ///< the white-noise Fisher 1-sigma (a lower bound), for comparison
  int uncertainty_blocks = 0;   ///< time blocks of the score scatter
  bool uncertainty_ok = false;  ///< false: too few blocks or a failed factor; std_m is then infinite
  /// The parts of std_m (stacked): the t-scaled score scatter alone, and the coherent-misfit term at fraction 1.
  VecN<S, 12> std_sandwich_m_stacked = VecN<S, 12>::Zero();
  VecN<S, 12> std_coherent_m_stacked = VecN<S, 12>::Zero();
  /// First-half minus second-half solution (one-step estimate from the halves' scores) and its covariance under a
  /// stationary window: what the gate's consistency test reads (calib/gate.hpp).
  VecN<S, 12> halves_difference_m = VecN<S, 12>::Zero();
  MatN<S, 12> halves_covariance_m2 = MatN<S, 12>::Zero();
  Vec3<S> hip_axis_b = Vec3<S>::Zero();
  Vec3<S> knee_axis_b = Vec3<S>::Zero();
  Vec3<S> knee_axis_c = Vec3<S>::Zero();
  bool hip_axis_estimated = false;
  bool hip_axis_from_isolation = false;
  bool knee_axis_estimated = false;
  bool knee_axis_from_isolation = false;  ///< 3-DOF knee: flexion axis from an axis-isolation phase
  S knee_hinge_fraction = S(0);
  bool knee_is_hinge = true;
  bool hinge_convention_applied = false;
  S knee_along_axis_shift_m = S(0);  ///< the result's distance along the axis from the closest point
  AlongAxisSource knee_along_axis = AlongAxisSource::kClosestPoint;
  /// The data's own 1-sigma of the along-axis component (inf: not determined) and their weight against the prior.
  S knee_along_axis_sigma_m = std::numeric_limits<S>::infinity();
  S knee_along_axis_weight = S(0);
  RelativeHeadings<S> heading;  ///< per joint: estimated, applied, value and sigma
  OrientationGyroCheck<S> orientation_check;
  /// The requested method needed orientations that contradict the gyros: seel-corrected ran instead.
  bool orientation_fallback = false;
  S excitation_hip = S(0);
  S excitation_knee = S(0);
  int iterations = 0;
  S initial_cost = S(0);
  S final_cost = S(0);
  S residual_rms = S(0);  ///< per scalar residual (m/s^2)
  std::uint32_t frames = 0;
  /// Sensor errors estimated with the lever arms (auto with sensor_error_model; zero otherwise).
  std::array<Vec3<S>, 3> acc_bias_mps2{Vec3<S>::Zero(), Vec3<S>::Zero(), Vec3<S>::Zero()};
  S hip_rotation_error_max_rad = S(0);   ///< largest relative-orientation error over the knots, hip pair A-B
  S knee_rotation_error_max_rad = S(0);  ///< same, knee pair C-B
  observability::Observability<S, 12> observability;
  [[nodiscard]] bool ok() const noexcept { return status == CalibStatus::kOk; }
};

namespace detail {

template <typename S, int N>
[[nodiscard]] VecN<S, N> solve_psd(const MatN<S, N>& a, const VecN<S, N>& b) noexcept {
  // Eigen-based pseudo-inverse: a rank-deficient joint yields the minimum-norm solution, never NaN.
  const Eigen::SelfAdjointEigenSolver<MatN<S, N>> es(a);
  const S tol = es.eigenvalues()(N - 1) * observability::default_rank_tolerance<S>();
  VecN<S, N> coeff = es.eigenvectors().transpose() * b;
  for (int i = 0; i < N; ++i) {
    coeff(i) = es.eigenvalues()(i) > tol ? coeff(i) / es.eigenvalues()(i) : S(0);
  }
  return es.eigenvectors() * coeff;
}

/// Minimises |M x - b|^2 subject to c.x = 0 (c unit): x = argmin over the complement of c.
template <typename S>
[[nodiscard]] VecN<S, 6> solve_constrained(const LinearNormal<S>& ln, const VecN<S, 6>& c) noexcept {
  const MatN<S, 6> p = MatN<S, 6>::Identity() - c * c.transpose();
  const S scale = ln.mtm.trace() / S(6);
  const MatN<S, 6> a = p * ln.mtm * p + scale * c * c.transpose();
  return solve_psd<S, 6>(a, p * ln.mtb);
}

/// Information (1 / variance, in the units of h) of the linear functional c'x when every other direction is
/// estimated too: min x'hx over c'x = 1, the Schur complement of the complement of c. Zero when c'x is not
/// determined (h singular in a direction with a component along c).
template <typename S, int N>
[[nodiscard]] S functional_information(const MatN<S, N>& h, const VecN<S, N>& c) noexcept {
  const S cn2 = c.squaredNorm();
  if (!(cn2 > S(0))) {
    return S(0);
  }
  const VecN<S, N> x0 = c / cn2;
  // An orthonormal basis of c's complement: the last N - 1 columns of the Householder reflection of c.
  const Eigen::HouseholderQR<Eigen::Matrix<S, N, 1>> qr(c);
  const MatN<S, N> q = qr.householderQ();
  const Eigen::Matrix<S, N, N - 1> basis = q.template rightCols<N - 1>();
  const MatN<S, N - 1> hr = basis.transpose() * h * basis;
  const VecN<S, N - 1> b = basis.transpose() * (h * x0);
  const VecN<S, N - 1> y = solve_psd<S, N - 1>(hr, b);
  const S info = x0.dot(h * x0) - b.dot(y);
  return info > S(0) ? info : S(0);
}

/// Pins a hinge knee's along-axis direction (the convention fixes it) in the first 12 rows of h, so its factor is
/// well posed; the covariance is projected off that direction afterwards.
template <typename S, int N>
void pin_direction(MatN<S, N>& h, const VecN<S, 12>& dir) noexcept {
  const S w = h.template topLeftCorner<12, 12>().trace() / S(12);
  h.template topLeftCorner<12, 12>() += w * dir * dir.transpose();
}

/// The sensor-error model's solve and sandwich in a stack frame of their own (never inlined): the sandwich factors
/// the solver's own J^T W J in place, so no copy of the N x N matrix is made (at N = 51, 10 KB of the hub's stack).
/// pin: a direction of the 12 lever-arm components to pin in the sandwich's H (pin_direction), or null.
/// marginal_out: the lever arms' marginal information at the solution (marginal_information).
template <typename S, class Problem, int N>
[[gnu::noinline]] solver::Summary<S> solve_sensor_error(const Problem& problem, const solver::Options<S>& options,
                                                        VecN<S, N>& x, const VecN<S, 12>* pin,
                                                        std::uint32_t frames_per_block, int min_blocks,
                                                        std::uint32_t half_frames, MatN<S, 12>& marginal_out,
                                                        SandwichResult<S, 12>& sandwich_out) noexcept {
  solver::LevenbergMarquardt<S, N> lm(options);
  const solver::Summary<S> summary = lm.solve(problem, x);
  MatN<S, N>& h = lm.mutable_normal_equations().mutable_jtj();
  marginal_out = marginal_information<S, 12, N>(h);
  if (pin != nullptr) {
    pin_direction<S, N>(h, *pin);
  }
  sandwich_out = sandwich_covariance_in_place<S, N, 12>(problem, x, h, frames_per_block, 2, options.loss,
                                                        options.loss_scale, min_blocks, half_frames);
  return summary;
}

[[nodiscard]] inline int status_rank(solver::Status s) noexcept {
  return solver::converged(s) ? 0 : 1;
}

}  // namespace detail

/// Runs one calibration over a preprocessed window (calib/preprocess.hpp).
template <typename S>
[[nodiscard]] CalibResult<S> calibrate(FrameView<S> input, S rate_hz, bool has_orientation_given,
                                       const CalibOptions<S>& options) noexcept {
  CalibResult<S> r;
  r.method = options.method;
  r.frames = static_cast<std::uint32_t>(input.size());
  if (input.size() < 100) {
    r.status = CalibStatus::kTooFewSamples;
    return r;
  }
  for (const KinFrame<S>& f : input) {
    for (const ImuKin<S>& s : f.imu) {
      if (!s.acc_mps2.allFinite() || !s.gyr_rad_s.allFinite() || !s.alpha_rad_s2.allFinite() ||
          !s.q_gs.coeffs().allFinite()) {
        r.status = CalibStatus::kNonFiniteInput;
        return r;
      }
    }
  }
  if (needs_orientation(options.method) && !has_orientation_given) {
    r.status = CalibStatus::kNeedsOrientation;
    return r;
  }

  // Orientations that do not integrate the gyros are not used at all (an orientation-based method falls back to
  // seel-corrected, and the status says why); those that do get each joint's relative heading checked against the
  // joint constraint, and corrected where the data contradict it (calib/heading.hpp).
  CalibOptions<S> opt = options;
  bool has_orientation = has_orientation_given;
  bool contradicts_gyro = false;
  if (has_orientation) {
    r.orientation_check = check_orientation_against_gyro(input, rate_hz);
    for (const S m : r.orientation_check.mismatch) {
      contradicts_gyro = contradicts_gyro || !(m <= opt.max_orientation_gyro_mismatch);
    }
    if (contradicts_gyro) {
      has_orientation = false;
      if (needs_orientation(opt.method)) {
        opt.method = Method::kSeelCorrected;
        r.method = opt.method;
        r.orientation_fallback = true;
      }
    }
  }
  if (has_orientation) {
    r.heading = estimate_relative_headings(input, opt.heading);
  }
  const bool heading_applied = r.heading.hip.applied || r.heading.knee.applied;
  const HeadingCorrectedFrames<S> corrected(input, r.heading.hip.applied ? r.heading.hip.psi_rad : S(0),
                                            r.heading.knee.applied ? r.heading.knee.psi_rad : S(0));
  const FrameView<S> frames = heading_applied ? corrected.view() : input;

  // Joint axes.
  if (opt.knee_axis_b.given && opt.knee_axis_c.given) {
    r.knee_axis_b = opt.knee_axis_b.axis.normalized();
    r.knee_axis_c = opt.knee_axis_c.axis.normalized();
    if (has_orientation) {
      // The fraction still tells hinge from 3-DOF knee.
      S along = S(0);
      S total = S(0);
      for (const KinFrame<S>& f : frames) {
        const Mat3<S> r_cb = kinematics::relative_rotation(f[ImuId::kC].q_gs, f[ImuId::kB].q_gs);
        const Vec3<S> w_rel = f[ImuId::kC].gyr_rad_s - r_cb * f[ImuId::kB].gyr_rad_s;
        along += w_rel.dot(r.knee_axis_c) * w_rel.dot(r.knee_axis_c);
        total += w_rel.squaredNorm();
      }
      r.knee_hinge_fraction = total > S(0) ? along / total : S(0);
    }
  } else {
    axes::KneeAxis<S> knee = axes::estimate_knee_axis(frames, has_orientation);
    if (knee.status != axes::AxisStatus::kOk) {
      r.status = CalibStatus::kAxisEstimationFailed;
      return r;
    }
    if (has_orientation && knee.hinge_fraction < opt.hinge_fraction_threshold) {
      r.knee_axis_from_isolation = axes::refine_knee_axis_from_isolation(frames, rate_hz, &knee);
    }
    r.knee_axis_b = knee.axis_b;
    r.knee_axis_c = knee.axis_c;
    r.knee_hinge_fraction = knee.hinge_fraction;
    r.knee_axis_estimated = true;
  }
  switch (opt.knee_model) {
    case KneeModel::kHinge: r.knee_is_hinge = true; break;
    case KneeModel::kSpherical: r.knee_is_hinge = false; break;
    case KneeModel::kAuto:
      // Without orientations the fraction is unknown; a knee is a hinge to first order.
      r.knee_is_hinge = !has_orientation || r.knee_hinge_fraction >= opt.hinge_fraction_threshold;
      break;
  }
  if (opt.hip_axis_b.given) {
    r.hip_axis_b = opt.hip_axis_b.axis.normalized();
  } else {
    const axes::HipAxis<S> hip = axes::estimate_hip_flexion_axis(frames, rate_hz, r.knee_axis_b, has_orientation);
    if (hip.status == axes::AxisStatus::kOk) {
      r.hip_axis_b = hip.axis_b;
      r.hip_axis_estimated = true;
      r.hip_axis_from_isolation = hip.from_isolation_phase;
    } else if (opt.method == Method::kCoupled) {
      r.status = CalibStatus::kAxisEstimationFailed;
      return r;
    }
  }
  const VecN<S, 12> hinge_dir = models::hinge_null_direction(r.knee_axis_b, r.knee_axis_c);
  // Hard convention: seel-corrected (the paper's), or the hinge model asked for. Information-weighted: the auto
  // knee model, a prior of along_axis_prior_m on the along-axis shift s = c'x from the closest point.
  const bool convention =
      opt.method == Method::kSeelCorrected || (opt.apply_hinge_convention && opt.knee_model == KneeModel::kHinge);
  const bool weighted = !convention && opt.apply_hinge_convention && opt.knee_model == KneeModel::kAuto;
  VecN<S, 12> c_shift = VecN<S, 12>::Zero();  // s = c'x = (r_nB . l_nB + r_nC . l_nC) / 2 (models/hinge.hpp)
  c_shift.template segment<3>(6) = S(0.5) * r.knee_axis_b;
  c_shift.template segment<3>(9) = S(0.5) * r.knee_axis_c;
  const VecN<S, 6> c_knee = c_shift.template tail<6>();
  const S prior_info = S(1) / (opt.along_axis_prior_m * opt.along_axis_prior_m);
  // The data's information on s (units of 1/m^2) and their weight against the prior.
  // The prior's row is along_prior_weight * s, in the data residuals' units (weight sigma_eff / prior).
  S along_prior_weight = S(0);
  S along_sigma_eff = S(0);
  auto weigh_along_axis = [&](const MatN<S, 6>& h_knee, S sigma_mps2) {
    along_sigma_eff = std::max(sigma_mps2, opt.along_axis_model_floor_mps2);
    const S info = detail::functional_information<S, 6>(h_knee, c_knee) / (along_sigma_eff * along_sigma_eff);
    r.knee_along_axis_sigma_m = info > S(0) ? S(1) / std::sqrt(info) : std::numeric_limits<S>::infinity();
    r.knee_along_axis_weight = info / (info + prior_info);
    along_prior_weight = along_sigma_eff * std::sqrt(prior_info);
    return along_sigma_eff;
  };

  // Solve.
  VecN<S, 12> x = opt.initial.stacked();
  MatN<S, 12> h = MatN<S, 12>::Zero();  // J^T J of the data (and constraint) residuals at the solution
  solver::Options<S> so;
  so.max_iterations = opt.max_iterations;
  SandwichResult<S, 12> sandwich;
  const auto frames_per_block =
      static_cast<std::uint32_t>(std::max(S(1), std::round(opt.uncertainty.block_s * rate_hz)));
  const int min_blocks = opt.uncertainty.min_blocks;
  const auto half_frames = static_cast<std::uint32_t>(frames.size() / 2);
  if (opt.method == Method::kSeel || opt.method == Method::kSeelCorrected) {
    solver::LevenbergMarquardt<S, 6> lm(so);
    VecN<S, 6> xh = x.template head<6>();
    const auto sh = lm.solve(SeelJointProblem<S>(frames, Joint::kHip), xh);
    h.template block<6, 6>(0, 0) = lm.normal_equations().jtj();
    VecN<S, 6> xk = x.template tail<6>();
    const auto sk = lm.solve(SeelJointProblem<S>(frames, Joint::kKnee), xk);
    h.template block<6, 6>(6, 6) = lm.normal_equations().jtj();
    x << xh, xk;
    {
      const auto hip_sw = sandwich_covariance<S, 6, 6>(SeelJointProblem<S>(frames, Joint::kHip), xh,
                                                       MatN<S, 6>(h.template block<6, 6>(0, 0)), frames_per_block, 1,
                                                       solver::Loss::kTrivial, S(1), min_blocks, half_frames);
      MatN<S, 6> hk = h.template block<6, 6>(6, 6);
      if (convention) {
        const VecN<S, 6> d = hinge_dir.template tail<6>().normalized();
        hk += hk.trace() / S(6) * d * d.transpose();
      }
      const auto knee_sw =
          sandwich_covariance<S, 6, 6>(SeelJointProblem<S>(frames, Joint::kKnee), xk, hk, frames_per_block, 1,
                                       solver::Loss::kTrivial, S(1), min_blocks, half_frames);
      sandwich.ok = hip_sw.ok && knee_sw.ok;
      sandwich.blocks = std::min(hip_sw.blocks, knee_sw.blocks);
      sandwich.covariance.template block<6, 6>(0, 0) = hip_sw.covariance;
      sandwich.covariance.template block<6, 6>(6, 6) = knee_sw.covariance;
    }
    r.solver_status = detail::status_rank(sh.status) >= detail::status_rank(sk.status) ? sh.status : sk.status;
    r.iterations = sh.iterations + sk.iterations;
    r.initial_cost = sh.initial_cost + sk.initial_cost;
    r.final_cost = sh.final_cost + sk.final_cost;
    r.residual_rms = std::sqrt(S(2) * r.final_cost / S(sh.residual_count + sk.residual_count));
    if (weighted) {
      // Seel's knee is its own problem: the prior's posterior in information form, (H + lambda cc') x = H x_hat, at
      // the solver's linearisation (exact where the model is linear; H regular once the prior is in).
      const MatN<S, 6> hk = h.template block<6, 6>(6, 6);
      const S sigma_eff = weigh_along_axis(hk, r.residual_rms);
      const S lambda = sigma_eff * sigma_eff * prior_info;
      const MatN<S, 6> hp = hk + lambda * c_knee * c_knee.transpose();
      x.template tail<6>() = detail::solve_psd<S, 6>(hp, VecN<S, 6>(hk * xk));
      h.template block<6, 6>(6, 6) = hp;
    }
  } else {
    const RelativeLinearNormals<S> normals = accumulate_relative_linear(frames);
    const LinearNormal<S>& hip = normals.hip;
    const LinearNormal<S>& knee = normals.knee;
    const VecN<S, 6> xh = detail::solve_psd<S, 6>(hip.mtm, hip.mtb);
    const VecN<S, 6> knee_c = hinge_dir.template tail<6>().normalized();
    VecN<S, 6> xk = convention ? detail::solve_constrained(knee, knee_c) : detail::solve_psd<S, 6>(knee.mtm, knee.mtb);
    VecN<S, 12> x_lin;
    x_lin << xh, xk;
    // The cost from the normal equations (x'Hx - 2x'g + b'b) cancels catastrophically near a good fit, in float
    // even to a negative number: take it from the residuals themselves.
    auto cost_at = [&](const VecN<S, 12>& xc) {
      solver::NormalEquations<S, 12> cost_pass;
      cost_pass.reset(false, solver::Loss::kTrivial, S(1));
      RelativeProblem<S>(frames, RelativeProblemConfig<S>()).evaluate(xc, cost_pass);
      cost_pass.finish();
      return cost_pass.cost();
    };
    S lin_cost = cost_at(x_lin);
    const std::uint32_t rows = hip.rows + knee.rows;
    // The floor (1 um/s^2, far below any accelerometer's noise) keeps weights finite on exact synthetic data.
    const S sigma_a = std::max(std::sqrt(S(2) * lin_cost / S(rows > 12 ? rows - 12 : 1)), S(1e-6));
    MatN<S, 6> knee_info = knee.mtm;
    if (weighted) {
      static_cast<void>(weigh_along_axis(knee.mtm, sigma_a));
      knee_info += along_prior_weight * along_prior_weight * c_knee * c_knee.transpose();
      xk = detail::solve_psd<S, 6>(knee_info, knee.mtb);
      x_lin << xh, xk;
      lin_cost = cost_at(x_lin);
    }
    r.initial_cost = lin_cost;
    r.final_cost = lin_cost;
    r.residual_rms = sigma_a;
    h.template block<6, 6>(0, 0) = hip.mtm;
    h.template block<6, 6>(6, 6) = knee_info;
    x = x_lin;
    r.solver_status = solver::Status::kConvergedGradient;  // closed form: exact minimiser
    if (opt.method == Method::kRelative) {
      MatN<S, 12> hp = h;
      if (convention) {
        detail::pin_direction<S, 12>(hp, hinge_dir);
      }
      sandwich =
          sandwich_covariance<S, 12, 12>(RelativeProblem<S>(frames, RelativeProblemConfig<S>()), x, hp,
                                         frames_per_block, 2, solver::Loss::kTrivial, S(1), min_blocks, half_frames);
    }
    if (opt.method == Method::kCoupled || opt.method == Method::kAuto) {
      RelativeProblemConfig<S> pc;
      if (opt.method == Method::kCoupled) {
        pc.use_coupling = true;
        const Vec3<S> n_p1 = r.hip_axis_b.cross(r.knee_axis_b);
        pc.n_p1 = n_p1.norm() > S(1e-6) ? Vec3<S>(n_p1.normalized()) : Vec3<S>::Zero();
        // Express (15) in the units of the data residuals: (15b) is a distance, sigma_c; (15a) is that distance
        // times |l_mn| |n_P2| at the start point.
        const Vec3<S> l_mb = x.template segment<3>(3);
        const Vec3<S> l_nb = x.template segment<3>(6);
        pc.weight_15b = sigma_a / opt.coupling_sigma_m;
        const S scale15a = (l_mb - l_nb).norm() * l_mb.cross(l_nb).norm();
        pc.weight_15a = scale15a > S(1e-6) ? pc.weight_15b / scale15a : S(0);
        if (opt.coupled_from_initial) {
          x = opt.initial.stacked();
        }
      } else {
        so.loss = solver::Loss::kHuber;
        so.loss_scale = opt.robust_scale_sigmas * sigma_a * std::sqrt(S(3));
      }
      if (convention) {
        // Keeps the along-axis direction well posed; the convention below sets it exactly.
        pc.hinge_prior_weight = std::sqrt(h.trace() / S(12)) * S(1e-3);
        pc.knee_axis_b = r.knee_axis_b;
        pc.knee_axis_c = r.knee_axis_c;
      } else if (weighted) {
        // The prior itself (its row is hinge_prior_weight [r_nB; r_nC]' x = 2 hinge_prior_weight s).
        pc.hinge_prior_weight = S(0.5) * along_prior_weight;
        pc.knee_axis_b = r.knee_axis_b;
        pc.knee_axis_c = r.knee_axis_c;
      }
      solver::LevenbergMarquardt<S, 12> lm(so);
      if (opt.method == Method::kCoupled) {
        // Least squares: the data enter through their normal equations, read once above.
        const CompressedRelativeProblem<S> problem(hip, knee, pc);
        const S offset = lin_cost - problem.compressed_data_cost(x_lin);
        const auto summary = lm.solve(problem, x);
        r.solver_status = summary.status;
        r.iterations = summary.iterations;
        r.initial_cost = summary.initial_cost + offset;
        r.final_cost = summary.final_cost + offset;
        const S data_cost = std::max(problem.compressed_data_cost(x) + offset, S(0));
        r.residual_rms = std::sqrt(S(2) * data_cost / S(rows));
        h = lm.normal_equations().jtj();
        MatN<S, 12> hp = h;
        if (convention) {
          detail::pin_direction<S, 12>(hp, hinge_dir);
        }
        sandwich = sandwich_covariance<S, 12, 12>(RelativeProblem<S>(frames, pc), x, hp, frames_per_block, 2,
                                                  solver::Loss::kTrivial, S(1), min_blocks, half_frames);
      } else if (opt.sensor_error_model) {
        using Ext = SensorErrorProblem<S>;
        using Layout = typename Ext::Layout;
        SensorErrorConfig<S> ec;
        ec.data_sigma_mps2 = sigma_a;
        ec.hinge_prior_weight = pc.hinge_prior_weight;
        ec.knee_axis_b = r.knee_axis_b;
        ec.knee_axis_c = r.knee_axis_c;
        VecN<S, Ext::N> xe = VecN<S, Ext::N>::Zero();
        xe.template head<12>() = x;
        const Ext problem(frames, ec);
        const auto summary = detail::solve_sensor_error<S>(problem, so, xe, convention ? &hinge_dir : nullptr,
                                                           frames_per_block, min_blocks, half_frames, h, sandwich);
        x = xe.template head<12>();
        for (int q = 0; q < 3; ++q) {
          r.acc_bias_mps2[static_cast<std::size_t>(q)] = xe.template segment<3>(Layout::kBias + 3 * q);
        }
        for (int k = 0; k < kDefaultRotationKnots; ++k) {
          r.hip_rotation_error_max_rad =
              std::max(r.hip_rotation_error_max_rad, xe.template segment<3>(Layout::kRotHip + 3 * k).norm());
          r.knee_rotation_error_max_rad =
              std::max(r.knee_rotation_error_max_rad, xe.template segment<3>(Layout::kRotKnee + 3 * k).norm());
        }
        r.solver_status = summary.status;
        r.iterations = summary.iterations;
        r.initial_cost = summary.initial_cost;
        r.final_cost = summary.final_cost;
        r.residual_rms = std::sqrt(S(2) * summary.final_cost / S(summary.residual_count));
      } else {
        const auto summary = lm.solve(RelativeProblem<S>(frames, pc), x);
        r.solver_status = summary.status;
        r.iterations = summary.iterations;
        r.initial_cost = summary.initial_cost;
        r.final_cost = summary.final_cost;
        r.residual_rms = std::sqrt(S(2) * summary.final_cost / S(summary.residual_count));
        h = lm.normal_equations().jtj();
        MatN<S, 12> hp = h;
        if (convention) {
          detail::pin_direction<S, 12>(hp, hinge_dir);
        }
        sandwich = sandwich_covariance<S, 12, 12>(RelativeProblem<S>(frames, pc), x, hp, frames_per_block, 2, so.loss,
                                                  so.loss_scale, min_blocks, half_frames);
      }
    }
  }

  if (weighted) {
    // The data's information on s as the solver saw it (nuisance parameters marginalised, robust weights), the
    // prior's rows taken out: what the reported sigma and weight describe.
    const MatN<S, 12> h_data = h - along_prior_weight * along_prior_weight * c_shift * c_shift.transpose();
    const S info = detail::functional_information<S, 12>(h_data, c_shift) / (along_sigma_eff * along_sigma_eff);
    r.knee_along_axis_sigma_m = info > S(0) ? S(1) / std::sqrt(info) : std::numeric_limits<S>::infinity();
    r.knee_along_axis_weight = info / (info + prior_info);
  }
  LeverArms<S> lever = LeverArms<S>::from_stacked(x);
  if (convention) {
    const auto hc = models::hinge_closest_point(lever.l_nb_m, lever.l_nc_m, r.knee_axis_b, r.knee_axis_c);
    lever.l_nb_m = hc.l_nb_m;
    lever.l_nc_m = hc.l_nc_m;
    r.knee_along_axis_shift_m = hc.shift_m;
    r.hinge_convention_applied = true;
    r.knee_along_axis = AlongAxisSource::kClosestPoint;
    r.knee_along_axis_weight = S(0);
  } else {
    r.knee_along_axis_shift_m = c_shift.dot(lever.stacked());
    if (weighted) {
      r.knee_along_axis = r.knee_along_axis_weight < S(0.1)   ? AlongAxisSource::kClosestPoint
                          : r.knee_along_axis_weight > S(0.9) ? AlongAxisSource::kEstimated
                                                              : AlongAxisSource::kWeighted;
      r.hinge_convention_applied = r.knee_along_axis_weight < S(0.5);
    } else {
      r.knee_along_axis =
          opt.knee_model == KneeModel::kSpherical ? AlongAxisSource::kEstimated : AlongAxisSource::kSolver;
      r.knee_along_axis_weight = opt.knee_model == KneeModel::kSpherical ? S(1) : S(0);
    }
  }
  r.lever = lever;

  // Uncertainty. sigma^2 from the residuals. Where the along-axis direction is set by the convention (or the prior
  // outweighs the data), it is fixed by definition, so the covariance is that of the constrained estimate; the
  // excitation never counts it (its own sigma is knee_along_axis_sigma_m).
  const S sigma2 = r.residual_rms * r.residual_rms;
  const MatN<S, 12> fim_full = sigma2 > S(0) ? MatN<S, 12>(h / sigma2) : h;
  auto observability_of = [&](bool pin_along_axis) {
    MatN<S, 12> fim = fim_full;
    S pin = S(0);
    if (pin_along_axis) {
      const MatN<S, 12> p = MatN<S, 12>::Identity() - hinge_dir * hinge_dir.transpose();
      pin = fim.trace();
      fim = p * fim * p + pin * hinge_dir * hinge_dir.transpose();
    }
    auto o = observability::analyze_fim<S, 12>(fim, observability::default_rank_tolerance<S>());
    if (pin_along_axis && pin > S(0)) {
      o.covariance -= hinge_dir * hinge_dir.transpose() / pin;
      for (int i = 0; i < 12; ++i) {
        if (std::isfinite(o.std(i))) {
          o.std(i) = std::sqrt(std::max(o.covariance(i, i), S(0)));
        }
      }
    }
    return o;
  };
  const bool pinned = convention || (weighted && r.knee_along_axis_weight < S(0.5));
  r.observability = observability_of(pinned);
  r.std_fisher_m = LeverArms<S>::from_stacked(r.observability.std);
  // The reported covariance: the sandwich (what the data scatter says) with the model floor; where the Fisher
  // information already says unobservable, it stays so.
  observability::Observability<S, 12> honest = r.observability;
  r.uncertainty_blocks = sandwich.blocks;
  r.uncertainty_ok = sandwich.ok;
  if (sandwich.ok) {
    MatN<S, 12> scatter = sandwich_scale(sandwich.blocks, opt.uncertainty) * sandwich.covariance;
    if (pinned) {
      const MatN<S, 12> p = MatN<S, 12>::Identity() - hinge_dir * hinge_dir.transpose();
      scatter = p * scatter * p;
    }
    // The coherent-misfit term: rows x the Fisher covariance is the lever-arm error a misfit of the observed rms
    // would cause if all of it lay along the regressors (calib/uncertainty.hpp).
    const S rows_per_joint = static_cast<S>(frames.size()) * (needs_orientation(opt.method) ? S(3) : S(1));
    const MatN<S, 12> coherent = rows_per_joint * r.observability.covariance;
    // Only the misfit beyond the sensors' white noise can be coherent with the regressors.
    const S rho2 = r.residual_rms * r.residual_rms;
    const S white2 = opt.uncertainty.white_misfit_mps2 * opt.uncertainty.white_misfit_mps2;
    const S excess = rho2 > white2 ? (rho2 - white2) / rho2 : S(0);
    const S kappa = opt.uncertainty.coherent_fraction;
    MatN<S, 12> cov = scatter + kappa * kappa * excess * coherent;
    cov.diagonal().array() += opt.uncertainty.model_floor_m * opt.uncertainty.model_floor_m;
    if (pinned) {
      // The floor is isotropic in the observable directions only: the convention fixes the along-axis one.
      const S f2 = opt.uncertainty.model_floor_m * opt.uncertainty.model_floor_m;
      cov -= f2 * hinge_dir * hinge_dir.transpose();
    }
    for (int i = 0; i < 12; ++i) {
      r.std_sandwich_m_stacked(i) = std::sqrt(std::max(scatter(i, i), S(0)));
      r.std_coherent_m_stacked(i) = std::sqrt(std::max(coherent(i, i), S(0)));
    }
    honest.covariance = cov;
    r.halves_difference_m = sandwich.halves_difference;
    r.halves_covariance_m2 = sandwich.halves_variance_factor * sandwich.covariance;
    if (pinned) {
      const MatN<S, 12> p = MatN<S, 12>::Identity() - hinge_dir * hinge_dir.transpose();
      r.halves_difference_m = p * r.halves_difference_m;
      r.halves_covariance_m2 = p * r.halves_covariance_m2 * p;
    }
    for (int i = 0; i < 12; ++i) {
      honest.std(i) = std::isfinite(r.observability.std(i)) ? std::sqrt(std::max(cov(i, i), S(0)))
                                                            : std::numeric_limits<S>::infinity();
    }
  } else {
    honest.std.setConstant(std::numeric_limits<S>::infinity());
  }
  r.covariance_m2 = honest.covariance;
  r.std_m = LeverArms<S>::from_stacked(honest.std);
  // Excitation (and insufficient_excitation) stays the white-noise information's: how well the motion excites each
  // direction. Whether the result is accurate enough is the gate's question (calib/gate.hpp), on the covariance.
  r.excitation_hip = observability::excitation_score(r.observability, 0, opt.excitation_reference_m);
  if (weighted && !pinned) {
    // The excitation never counts the along-axis direction (its own sigma is knee_along_axis_sigma_m).
    observability::Observability<S, 12> without_axis = r.observability;
    const MatN<S, 12> p = MatN<S, 12>::Identity() - hinge_dir * hinge_dir.transpose();
    without_axis.covariance = p * r.observability.covariance * p;
    r.excitation_knee = observability::excitation_score(without_axis, 6, opt.excitation_reference_m);
  } else {
    r.excitation_knee = observability::excitation_score(r.observability, 6, opt.excitation_reference_m);
  }

  if (contradicts_gyro) {
    r.status = CalibStatus::kOrientationContradictsGyro;
  } else if (!x.allFinite() || !solver::converged(r.solver_status)) {
    r.status = CalibStatus::kNoConvergence;
  } else if (r.excitation_hip < opt.min_excitation || r.excitation_knee < opt.min_excitation) {
    r.status = CalibStatus::kInsufficientExcitation;
  } else {
    r.status = CalibStatus::kOk;
  }
  return r;
}

}  // namespace legcal::calib
