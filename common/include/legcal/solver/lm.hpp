// Fixed-size Levenberg-Marquardt for small parameter vectors and long, streamed residual sequences.
//
// The problem never materialises its Jacobian: it streams residual blocks (one per sample) into a
// NormalEquations sink, which accumulates J^T J and J^T r. Memory is O(N^2) whatever the window length, nothing is
// allocated, and the result is deterministic (fixed evaluation order, no threads).
//
// Problem concept:
//   template <class Sink> void evaluate(const VecN<S, N>& x, Sink& sink) const;
// which calls, for every residual block r (size M) with Jacobian J (M x N),
//   sink.add(r, J)            robustified by the loss in Options
//   sink.add_exact(r, J)      never robustified (priors, constraints)
// and may skip computing J when !sink.wants_jacobian(), calling sink.add(r) / sink.add_exact(r) instead.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

#include <Eigen/Cholesky>

#include "legcal/types.hpp"

namespace legcal::solver {

enum class Status : std::uint8_t {
  kConvergedGradient,  ///< max |J^T r| below gradient_tolerance
  kConvergedStep,      ///< step below step_tolerance relative to |x|
  kConvergedCost,      ///< relative cost decrease below cost_tolerance
  kMaxIterations,      ///< iteration budget used up before any convergence test passed
  kNonFinite,          ///< residual or Jacobian not finite at the initial point
  kLinearSolveFailed,  ///< damped normal equations could not be solved even with the largest damping
  kNoProgress,         ///< no step reduced the cost although damping reached its maximum
  kNoResiduals,        ///< the problem produced no residuals
};

[[nodiscard]] constexpr bool converged(Status s) noexcept {
  return s == Status::kConvergedGradient || s == Status::kConvergedStep || s == Status::kConvergedCost;
}

[[nodiscard]] constexpr const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::kConvergedGradient: return "converged_gradient";
    case Status::kConvergedStep: return "converged_step";
    case Status::kConvergedCost: return "converged_cost";
    case Status::kMaxIterations: return "max_iterations";
    case Status::kNonFinite: return "non_finite";
    case Status::kLinearSolveFailed: return "linear_solve_failed";
    case Status::kNoProgress: return "no_progress";
    case Status::kNoResiduals: return "no_residuals";
  }
  return "unknown";
}

enum class Loss : std::uint8_t { kTrivial, kHuber, kCauchy };

template <typename S>
struct Options {
  int max_iterations = 100;
  S gradient_tolerance = S(1e-10);                               ///< on max |J^T r|, in cost units per parameter unit
  S step_tolerance = std::numeric_limits<S>::epsilon() * S(16);  ///< relative: |dx| <= tol (|x| + tol)
  S cost_tolerance = std::numeric_limits<S>::epsilon() * S(16);  ///< relative cost decrease
  S initial_damping = S(1e-4);  ///< lambda relative to the diagonal of J^T J (Marquardt scaling)
  S max_damping = S(1e16);
  /// This many rejected steps in a row end the solve as kNoProgress: the local model keeps promising a decrease
  /// the cost does not show (an inconsistent Jacobian, or rounding noise far above the tolerances).
  int max_consecutive_rejections = 12;
  Loss loss = Loss::kTrivial;
  S loss_scale = S(1);  ///< residual-block norm where the robust loss starts to bend
};

template <typename S>
struct Summary {
  Status status = Status::kNoResiduals;
  int iterations = 0;
  S initial_cost = S(0);  ///< 1/2 sum rho(|r_i|^2)
  S final_cost = S(0);
  S gradient_max_norm = S(0);
  std::uint32_t residual_count = 0;  ///< scalar residuals of the last evaluation
  [[nodiscard]] bool ok() const noexcept { return converged(status); }
};

/// Robust loss on a residual block's squared norm s: returns rho(s) and rho'(s) (Triggs' IRLS weight).
template <typename S>
struct LossValue {
  S rho;
  S weight;
};

template <typename S>
[[nodiscard]] inline LossValue<S> evaluate_loss(Loss loss, S scale, S s) noexcept {
  const S c2 = scale * scale;
  switch (loss) {
    case Loss::kHuber:
      if (s <= c2) {
        return {s, S(1)};
      } else {
        const S r = std::sqrt(s);
        return {S(2) * scale * r - c2, scale / r};
      }
    case Loss::kCauchy: return {c2 * std::log1p(s / c2), S(1) / (S(1) + s / c2)};
    case Loss::kTrivial: break;
  }
  return {s, S(1)};
}

/// Accumulates 1/2 sum rho, J^T W J and J^T W r. Sums are taken in chunks so that float keeps its precision over
/// windows of many thousand samples (the rounding error grows with the chunk count, not the sample count).
/// kJacobian = false keeps the cost only (no N x N storage): the solver's trial evaluations, whose cost is bitwise
/// the one a full accumulator would give, because the cost path is the same code.
template <typename S, int N, bool kJacobian = true>
class NormalEquations {
 public:
  static constexpr int kStored = kJacobian ? N : 1;
  using Hessian = MatN<S, kStored>;
  using Gradient = VecN<S, kStored>;

  NormalEquations() noexcept { reset(true, Loss::kTrivial, S(1)); }

  void reset(bool wants_jacobian, Loss loss, S loss_scale) noexcept {
    wants_jacobian_ = wants_jacobian;
    loss_ = loss;
    loss_scale_ = loss_scale;
    jtj_.setZero();
    jtr_.setZero();
    chunk_jtj_.setZero();
    chunk_jtr_.setZero();
    cost_ = S(0);
    chunk_cost_ = S(0);
    in_chunk_ = 0;
    count_ = 0;
    finite_ = true;
  }

  [[nodiscard]] bool wants_jacobian() const noexcept { return wants_jacobian_; }

  template <int M>
  void add(const VecN<S, M>& r, const Eigen::Matrix<S, M, N>& j) noexcept {
    accumulate<M>(r, &j, true);
  }
  template <int M>
  void add(const VecN<S, M>& r) noexcept {
    accumulate<M>(r, nullptr, true);
  }
  template <int M>
  void add_exact(const VecN<S, M>& r, const Eigen::Matrix<S, M, N>& j) noexcept {
    accumulate<M>(r, &j, false);
  }
  template <int M>
  void add_exact(const VecN<S, M>& r) noexcept {
    accumulate<M>(r, nullptr, false);
  }
  /// A robustified block whose Jacobian is zero outside the distinct columns `cols`; j holds those columns in that
  /// order. The same sums as add() with the dense Jacobian, at O(M^2) per block instead of O(N^2): problems with
  /// many nuisance parameters touch only a few per sample (calib/sensor_error_model.hpp).
  template <int M, std::size_t C>
  void add_sparse(const VecN<S, M>& r, const Eigen::Matrix<S, M, static_cast<int>(C)>& j,
                  const std::array<int, C>& cols) noexcept {
    constexpr int kCols = static_cast<int>(C);
    const S s = r.squaredNorm();
    if (!std::isfinite(s)) {
      finite_ = false;
      return;
    }
    const LossValue<S> lv = evaluate_loss(loss_, loss_scale_, s);
    chunk_cost_ += S(0.5) * lv.rho;
    count_ += static_cast<std::uint32_t>(M);
    if constexpr (kJacobian) {
      if (wants_jacobian_) {
        if (!j.allFinite()) {
          finite_ = false;
          return;
        }
        const MatN<S, kCols> h = lv.weight * (j.transpose() * j);
        const VecN<S, kCols> g = lv.weight * (j.transpose() * r);
        for (int a = 0; a < kCols; ++a) {
          const int ra = cols[static_cast<std::size_t>(a)];
          chunk_jtr_(ra) += g(a);
          for (int b = 0; b < kCols; ++b) {
            const int cb = cols[static_cast<std::size_t>(b)];
            if (ra <= cb) {  // only the upper triangle is accumulated
              chunk_jtj_(ra, cb) += h(a, b);
            }
          }
        }
      }
    } else {
      (void)j;
      (void)cols;
    }
    if (++in_chunk_ == kChunk) {
      fold_chunk();
    }
  }

  /// Scalar residual convenience (Seel's model has one residual per sample).
  void add_scalar(S r, const Eigen::Matrix<S, 1, N>& j) noexcept { add<1>(VecN<S, 1>(r), j); }
  void add_scalar(S r) noexcept { add<1>(VecN<S, 1>(r)); }

  /// Folds the open chunk into the totals; call before reading.
  void finish() noexcept {
    fold_chunk();
    if constexpr (kJacobian) {
      // Only the upper triangle was accumulated.
      jtj_.template triangularView<Eigen::StrictlyLower>() = jtj_.transpose();
    }
  }

  [[nodiscard]] const Hessian& jtj() const noexcept { return jtj_; }
  /// J^T W J as workspace: a caller done with the normal equations may factor it in place (at N = 51 a copy is
  /// 10 KB of a hub's stack). The next reset() or solve() overwrites it.
  [[nodiscard]] Hessian& mutable_jtj() noexcept { return jtj_; }
  [[nodiscard]] const Gradient& jtr() const noexcept { return jtr_; }
  [[nodiscard]] S cost() const noexcept { return cost_; }
  [[nodiscard]] std::uint32_t residual_count() const noexcept { return count_; }
  [[nodiscard]] bool finite() const noexcept {
    if constexpr (kJacobian) {
      return finite_ && std::isfinite(cost_) && jtr_.allFinite() && jtj_.allFinite();
    }
    return finite_ && std::isfinite(cost_);
  }

 private:
  static constexpr int kChunk = 64;

  template <int M>
  void accumulate(const VecN<S, M>& r, const Eigen::Matrix<S, M, N>* j, bool robust) noexcept {
    const S s = r.squaredNorm();
    if (!std::isfinite(s)) {
      finite_ = false;
      return;
    }
    const LossValue<S> lv = robust ? evaluate_loss(loss_, loss_scale_, s) : LossValue<S>{s, S(1)};
    chunk_cost_ += S(0.5) * lv.rho;
    count_ += static_cast<std::uint32_t>(M);
    if constexpr (kJacobian) {
      if (wants_jacobian_ && j != nullptr) {
        if (!j->allFinite()) {
          finite_ = false;
          return;
        }
        const S w = lv.weight;
        chunk_jtj_.template selfadjointView<Eigen::Upper>().rankUpdate(j->transpose(), w);
        const VecN<S, N> jtr = j->transpose() * r;
        chunk_jtr_ += w * jtr;
      }
    } else {
      (void)j;
    }
    if (++in_chunk_ == kChunk) {
      fold_chunk();
    }
  }

  void fold_chunk() noexcept {
    jtj_ += chunk_jtj_;
    jtr_ += chunk_jtr_;
    cost_ += chunk_cost_;
    chunk_jtj_.setZero();
    chunk_jtr_.setZero();
    chunk_cost_ = S(0);
    in_chunk_ = 0;
  }

  Hessian jtj_;
  Gradient jtr_;
  Hessian chunk_jtj_;
  Gradient chunk_jtr_;
  S cost_ = S(0);
  S chunk_cost_ = S(0);
  int in_chunk_ = 0;
  std::uint32_t count_ = 0;
  bool wants_jacobian_ = true;
  bool finite_ = true;
  Loss loss_ = Loss::kTrivial;
  S loss_scale_ = S(1);
};

/// The solver. Holds its workspace as members: construct once, solve many times. One full accumulator (J^T J,
/// J^T r, cost) at the current point and a cost-only one for trial points: a trial that is accepted is evaluated
/// again with its Jacobian. That costs one extra evaluation per accepted step and saves two N x N matrices,
/// which on the hub (N = 51 in float) is 21 KB of its 128 KB of RAM. The iterates are those a full trial
/// accumulator would give, bit for bit (the cost of a point does not depend on which accumulator summed it), except
/// that a point with a finite cost and a non-finite Jacobian now ends the solve with kNonFinite at the last good x.
template <typename S, int N>
class LevenbergMarquardt {
 public:
  using Params = VecN<S, N>;
  using Accumulator = NormalEquations<S, N>;
  using CostAccumulator = NormalEquations<S, N, false>;

  explicit LevenbergMarquardt(const Options<S>& options = Options<S>()) noexcept : options_(options) {}

  [[nodiscard]] const Options<S>& options() const noexcept { return options_; }
  void set_options(const Options<S>& options) noexcept { options_ = options; }

  /// Minimises the problem's cost from x (updated in place: on failure x is the best point found, never NaN).
  template <typename Problem>
  Summary<S> solve(const Problem& problem, Params& x) noexcept {
    Summary<S> summary;
    Accumulator& current = a_;
    evaluate(problem, x, current);
    summary.residual_count = current.residual_count();
    if (current.residual_count() == 0) {
      summary.status = Status::kNoResiduals;
      return summary;
    }
    if (!current.finite()) {
      summary.status = Status::kNonFinite;
      return summary;
    }
    summary.initial_cost = current.cost();
    summary.final_cost = current.cost();

    S lambda = options_.initial_damping;
    S nu = S(2);
    int rejections = 0;
    summary.status = Status::kMaxIterations;
    for (int iter = 0; iter < options_.max_iterations; ++iter) {
      summary.iterations = iter + 1;
      const VecN<S, N>& g = current.jtr();
      summary.gradient_max_norm = g.cwiseAbs().maxCoeff();
      if (summary.gradient_max_norm <= options_.gradient_tolerance) {
        summary.status = Status::kConvergedGradient;
        summary.iterations = iter;
        break;
      }
      // Marquardt scaling: damping proportional to each parameter's own curvature, with a floor so that a
      // parameter without information still gets a well-posed (small) step.
      VecN<S, N> diag = current.jtj().diagonal().cwiseMax(kMinDiagonal * current.jtj().diagonal().maxCoeff());
      diag = diag.cwiseMax(std::numeric_limits<S>::min());
      Params dx = Params::Zero();
      bool solved = false;
      {
        MatN<S, N> a = current.jtj();
        a.diagonal() += lambda * diag;
        if constexpr (N == 1) {
          // LDLT's pivot swap is dead code for a 1x1 system, yet GCC 12 -O3 flags it with -Warray-bounds.
          solved = a(0, 0) > S(0);
          if (solved) {
            dx(0) = -g(0) / a(0, 0);
          }
        } else {
          // In place: the factor overwrites the damped copy, which saves another N x N matrix of stack.
          const Eigen::LDLT<Eigen::Ref<MatN<S, N>>> ldlt(a);
          solved = ldlt.info() == Eigen::Success;
          if (solved) {
            dx = ldlt.solve(-g);
          }
        }
      }
      solved = solved && dx.allFinite();
      if (!solved) {
        lambda *= nu;
        nu *= S(2);
        if (lambda > options_.max_damping) {
          summary.status = Status::kLinearSolveFailed;
          break;
        }
        continue;
      }
      if (dx.norm() <= options_.step_tolerance * (x.norm() + options_.step_tolerance)) {
        summary.status = Status::kConvergedStep;
        break;
      }
      const Params x_new = x + dx;
      trial_.reset(false, options_.loss, options_.loss_scale);
      problem.evaluate(x_new, trial_);
      trial_.finish();
      // Predicted decrease of the local quadratic model: -(g.dx + 1/2 dx' H dx) = 1/2 dx'(lambda D dx - g).
      const S predicted = S(0.5) * dx.dot(lambda * diag.cwiseProduct(dx) - g);
      const S actual = current.cost() - trial_.cost();
      if (trial_.finite() && predicted > S(0) && actual > S(0)) {
        const S rho = actual / predicted;
        const S relative_decrease = actual / current.cost();
        const Params x_old = x;
        x = x_new;
        evaluate(problem, x, current);
        if (!current.finite()) {
          // The cost was finite but a Jacobian is not: x_new is unusable after all. Back to the old point.
          x = x_old;
          evaluate(problem, x, current);
          summary.status = Status::kNonFinite;
          break;
        }
        rejections = 0;
        summary.final_cost = current.cost();
        const S f = S(2) * rho - S(1);
        lambda *= std::max(S(1) / S(3), S(1) - f * f * f);
        nu = S(2);
        if (relative_decrease <= options_.cost_tolerance) {
          summary.status = Status::kConvergedCost;
          break;
        }
      } else {
        // First rejection at this point, with the damping the last accepted step left: if even the local model
        // promises no relative decrease worth having, x is a minimum up to rounding (float meets this well
        // before any gradient tolerance can be met).
        if (rejections == 0 && predicted <= options_.cost_tolerance * current.cost()) {
          summary.status = Status::kConvergedCost;
          break;
        }
        lambda *= nu;
        nu *= S(2);
        if (lambda > options_.max_damping || ++rejections >= options_.max_consecutive_rejections) {
          summary.status = Status::kNoProgress;
          break;
        }
      }
    }
    summary.gradient_max_norm = current.jtr().cwiseAbs().maxCoeff();
    summary.residual_count = current.residual_count();
    return summary;
  }

  /// Normal equations at the returned x (J^T W J, J^T W r, cost), for covariance and observability.
  [[nodiscard]] const Accumulator& normal_equations() const noexcept { return a_; }
  /// The same, writable (NormalEquations::mutable_jtj); the next solve() overwrites it.
  [[nodiscard]] Accumulator& mutable_normal_equations() noexcept { return a_; }

 private:
  static constexpr S kMinDiagonal = S(1e-9);

  template <typename Problem>
  void evaluate(const Problem& problem, const Params& x, Accumulator& acc) const noexcept {
    acc.reset(true, options_.loss, options_.loss_scale);
    problem.evaluate(x, acc);
    acc.finish();
  }

  Options<S> options_;
  Accumulator a_;
  CostAccumulator trial_;
};

}  // namespace legcal::solver
