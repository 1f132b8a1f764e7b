// Uncertainty that covers the real error: a block-score (cluster-robust) sandwich covariance of the lever arms.
//
// The white-noise Fisher information J^T J / sigma^2 assumes independent residuals with regressors known exactly.
// Neither holds on a body: soft tissue, heel-strike wobble, the differentiated gyro in K (errors in variables) and
// fusion errors make the residuals of neighbouring samples correlated and correlated with the regressors. The
// sandwich estimator needs neither assumption. Split the window into time blocks of about a second, longer than
// the residuals' correlation; per block the score is g_b = sum J_i^T w_i r_i (w: the robust loss's weight) at the
// solution. Then
//
//   Cov = H^-1 (G / (G - 1) sum_b g_b g_b^T) H^-1,    H = the solver's J^T W J (priors and constraints included),
//
// with G the number of blocks: the scatter of the per-block scores replaces sigma^2 H, and whatever makes a block's
// score large (a wobble, an orientation error that lasts a second, a regressor that is wrong) enters the sigma.
// Because H is factored once, each block costs one solve; only the M x M sum of the lever-arm part of H^-1 g_b is
// kept, so a problem with many nuisance parameters (the sensor-error model, N = 51) needs O(N) memory beyond H's
// factor, which the hub's fixed-size recalibration can afford.
//
// What no window shows: the IMU moving on its segment (its mean position over the window is what the data
// determine, a few mm from the nominal lever arm) and a joint that is not the model's ideal one. That model-error
// floor is added in quadrature per component. With few blocks the scatter is itself uncertain: the covariance is
// scaled so that 2 sigma is the Student-t 97.5 % quantile with G - 1 degrees of freedom.
#pragma once

#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>

#include "legcal/solver/lm.hpp"
#include "legcal/types.hpp"

namespace legcal::calib {

template <typename S>
struct UncertaintyOptions {
  S block_s = S(1);            ///< time block of the score scatter (longer than the residual correlation)
  S model_floor_m = S(0.004);  ///< per component, in quadrature: the IMU moving on its segment, the joint model
  bool small_sample_t = true;  ///< scale by (t_{G-1, 0.975} / 1.96)^2
  int min_blocks = 4;          ///< fewer blocks: no scatter estimate, the covariance is infinite
  /// Share of the misfit taken to lie along the regressors (the coherent-misfit term): kappa^2 rows H^-1 sigma^2.
  S coherent_fraction = S(0.33);
  /// Residual rms (m/s^2) the sensors' white noise alone leaves after preprocessing (consumer MEMS): only the misfit
  /// beyond it, rho^2 - this^2, enters the coherent-misfit term.
  S white_misfit_mps2 = S(0.03);
};

/// Accumulates sum_b c_b c_b^T with c_b = (H^-1 g_b).head<M>() over time blocks of `calls_per_block` data residual
/// blocks. Data residuals (add, add_sparse, add_scalar) carry noise; add_exact (priors, constraints) does not and
/// enters only through H. Solver: anything with solve(VecN<S, N>) -> VecN<S, N> (an Eigen factor of H).
template <typename S, int N, int M, class Solver>
class BlockScoreSink {
 public:
  /// first_half_blocks: blocks with a lower index sum into first_half_sum(), the others into second_half_sum().
  BlockScoreSink(const Solver& h_factor, std::uint32_t calls_per_block, solver::Loss loss, S loss_scale,
                 int first_half_blocks) noexcept
      : h_(h_factor),
        calls_per_block_(calls_per_block > 0 ? calls_per_block : 1),
        loss_(loss),
        scale_(loss_scale),
        first_half_blocks_(first_half_blocks) {}

  [[nodiscard]] bool wants_jacobian() const noexcept { return true; }

  template <int R>
  void add(const VecN<S, R>& r, const Eigen::Matrix<S, R, N>& j) noexcept {
    const S w = weight(r.squaredNorm());
    g_.noalias() += w * (j.transpose() * r);
    count();
  }
  template <int R>
  void add(const VecN<S, R>& /*r*/) noexcept {
    count();
  }
  template <int R, std::size_t C>
  void add_sparse(const VecN<S, R>& r, const Eigen::Matrix<S, R, static_cast<int>(C)>& j,
                  const std::array<int, C>& cols) noexcept {
    const S w = weight(r.squaredNorm());
    const VecN<S, static_cast<int>(C)> gc = w * (j.transpose() * r);
    for (std::size_t a = 0; a < C; ++a) {
      g_(cols[a]) += gc(static_cast<int>(a));
    }
    count();
  }
  void add_scalar(S r, const Eigen::Matrix<S, 1, N>& j) noexcept { add<1>(VecN<S, 1>(r), j); }
  void add_scalar(S r) noexcept { add<1>(VecN<S, 1>(r)); }
  template <int R>
  void add_exact(const VecN<S, R>& /*r*/, const Eigen::Matrix<S, R, N>& /*j*/) noexcept {}
  template <int R>
  void add_exact(const VecN<S, R>& /*r*/) noexcept {}

  /// Closes the last block: a partial block of at least half the length counts, a shorter one joins the sums of
  /// no block (its samples are few and its score would be small).
  void finish() noexcept {
    if (in_block_ * 2 >= calls_per_block_) {
      close_block();
    }
    in_block_ = 0;
    g_.setZero();
  }

  [[nodiscard]] const MatN<S, M>& score_scatter() const noexcept { return scatter_; }
  [[nodiscard]] int blocks() const noexcept { return blocks_; }
  [[nodiscard]] const VecN<S, M>& first_half_sum() const noexcept { return first_; }
  [[nodiscard]] const VecN<S, M>& second_half_sum() const noexcept { return second_; }
  [[nodiscard]] int first_half_count() const noexcept { return first_count_; }
  [[nodiscard]] bool finite() const noexcept { return finite_; }

 private:
  S weight(S s) const noexcept { return solver::evaluate_loss(loss_, scale_, s).weight; }

  void count() noexcept {
    if (++in_block_ >= calls_per_block_) {
      close_block();
    }
  }

  void close_block() noexcept {
    const VecN<S, N> c = h_.solve(g_);
    const VecN<S, M> cm = c.template head<M>();
    if (cm.allFinite()) {
      scatter_.noalias() += cm * cm.transpose();
      if (index_ < first_half_blocks_) {
        first_ += cm;
        ++first_count_;
      } else {
        second_ += cm;
      }
      ++blocks_;
    } else {
      finite_ = false;
    }
    g_.setZero();
    in_block_ = 0;
    ++index_;
  }

  const Solver& h_;
  std::uint32_t calls_per_block_;
  solver::Loss loss_;
  S scale_;
  VecN<S, N> g_ = VecN<S, N>::Zero();
  MatN<S, M> scatter_ = MatN<S, M>::Zero();
  VecN<S, M> first_ = VecN<S, M>::Zero();
  VecN<S, M> second_ = VecN<S, M>::Zero();
  int first_half_blocks_;
  std::uint32_t in_block_ = 0;
  int index_ = 0;
  int first_count_ = 0;
  int blocks_ = 0;
  bool finite_ = true;
};

/// Two-sided 97.5 % quantile of Student's t with nu degrees of freedom (Cornish-Fisher, within 0.5 % for nu >= 3).
template <typename S>
[[nodiscard]] S student_t975(S nu) noexcept {
  const S z = S(1.959964);
  const S z3 = z * z * z;
  const S z5 = z3 * z * z;
  const S z7 = z5 * z * z;
  return z + (z3 + z) / (S(4) * nu) + (S(5) * z5 + S(16) * z3 + S(3) * z) / (S(96) * nu * nu) +
         (S(3) * z7 + S(19) * z5 + S(17) * z3 - S(15) * z) / (S(384) * nu * nu * nu);
}

template <typename S, int M>
struct SandwichResult {
  MatN<S, M> covariance = MatN<S, M>::Zero();  ///< of the first M parameters, m^2
  /// One-step estimate of (first-half solution - second-half solution) from the halves' scores: with c_h the sum of
  /// H^-1 g_b over half h and f_h its share of the blocks, x_h - x = -c_h / f_h to first order. Its covariance under
  /// a stationary window is covariance (1/f_1 + 1/f_2).
  VecN<S, M> halves_difference = VecN<S, M>::Zero();
  S halves_variance_factor = S(0);  ///< 1/f_1 + 1/f_2
  int blocks = 0;
  bool ok = false;  ///< false: too few blocks or a non-finite factor; covariance is then meaningless
};

/// The sandwich covariance of the first M of N parameters of `problem` at its solution x. h: the solver's J^T W J
/// at x, factored in place (its contents are destroyed: on the hub an N = 51 matrix is 10 KB of stack, so no copy is
/// made). frames_per_block and calls_per_frame (data residual blocks per frame) fix the block length; half_frames
/// splits the window for the halves' difference. The model floor and the t scaling are not applied here
/// (sandwich_scale).
template <typename S, int N, int M, typename Problem>
[[nodiscard]] SandwichResult<S, M> sandwich_covariance_in_place(const Problem& problem, const VecN<S, N>& x,
                                                                MatN<S, N>& h, std::uint32_t frames_per_block,
                                                                std::uint32_t calls_per_frame, solver::Loss loss,
                                                                S loss_scale, int min_blocks,
                                                                std::uint32_t half_frames) noexcept {
  SandwichResult<S, M> out;
  // A tiny ridge keeps a direction without information from making the factor fail; such a direction has
  // infinite Fisher sigma anyway, which the caller keeps.
  const S ridge = h.diagonal().cwiseAbs().maxCoeff() * S(1e-12);
  h.diagonal().array() += ridge;
  using Factor = Eigen::LDLT<Eigen::Ref<MatN<S, N>>>;
  const Factor factor(h);
  if (factor.info() != Eigen::Success) {
    return out;
  }
  const std::uint32_t calls_per_block = frames_per_block * calls_per_frame;
  BlockScoreSink<S, N, M, Factor> sink(factor, calls_per_block, loss, loss_scale,
                                       static_cast<int>(half_frames / (frames_per_block > 0 ? frames_per_block : 1)));
  problem.evaluate(x, sink);
  sink.finish();
  out.blocks = sink.blocks();
  if (!sink.finite() || out.blocks < min_blocks) {
    return out;
  }
  const S g = static_cast<S>(out.blocks);
  out.covariance = sink.score_scatter() * (g / (g - S(1)));
  const int n1 = sink.first_half_count();
  const int n2 = out.blocks - n1;
  if (n1 > 0 && n2 > 0) {
    const S f1 = static_cast<S>(n1) / g;
    const S f2 = static_cast<S>(n2) / g;
    out.halves_difference = sink.second_half_sum() / f2 - sink.first_half_sum() / f1;
    out.halves_variance_factor = S(1) / f1 + S(1) / f2;
  }
  out.ok = out.covariance.allFinite();
  return out;
}

/// sandwich_covariance_in_place on a copy of h (for small N, where the copy is cheap).
template <typename S, int N, int M, typename Problem>
[[nodiscard]] SandwichResult<S, M> sandwich_covariance(const Problem& problem, const VecN<S, N>& x, MatN<S, N> h,
                                                       std::uint32_t frames_per_block, std::uint32_t calls_per_frame,
                                                       solver::Loss loss, S loss_scale, int min_blocks,
                                                       std::uint32_t half_frames) noexcept {
  return sandwich_covariance_in_place<S, N, M>(problem, x, h, frames_per_block, calls_per_frame, loss, loss_scale,
                                               min_blocks, half_frames);
}

/// The small-sample scaling of the scatter: (t_{G-1, 0.975} / 1.96)^2, or 1.
template <typename S>
[[nodiscard]] S sandwich_scale(int blocks, const UncertaintyOptions<S>& o) noexcept {
  if (!o.small_sample_t || blocks < 2) {
    return S(1);
  }
  const S t = student_t975(static_cast<S>(blocks - 1)) / S(1.959964);
  return t * t;
}

}  // namespace legcal::calib
