// Helpers shared by the unit tests: numeric differentiation and a sink that records what a problem streams.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

namespace legcal::test {

/// Records every residual block (stacked) and its Jacobian rows, so a streamed problem can be checked whole.
template <int N>
struct CaptureSink {
  std::vector<double> r;
  std::vector<Eigen::Matrix<double, 1, N>> j;
  bool want = true;
  [[nodiscard]] bool wants_jacobian() const { return want; }
  template <int M>
  void add(const Eigen::Matrix<double, M, 1>& res, const Eigen::Matrix<double, M, N>& jac) {
    for (int i = 0; i < M; ++i) {
      r.push_back(res(i));
      j.push_back(jac.row(i));
    }
  }
  template <int M>
  void add(const Eigen::Matrix<double, M, 1>& res) {
    for (int i = 0; i < M; ++i) {
      r.push_back(res(i));
    }
  }
  template <int M>
  void add_exact(const Eigen::Matrix<double, M, 1>& res, const Eigen::Matrix<double, M, N>& jac) {
    add<M>(res, jac);
  }
  template <int M>
  void add_exact(const Eigen::Matrix<double, M, 1>& res) {
    add<M>(res);
  }
  template <int M, std::size_t C>
  void add_sparse(const Eigen::Matrix<double, M, 1>& res, const Eigen::Matrix<double, M, static_cast<int>(C)>& jac,
                  const std::array<int, C>& cols) {
    Eigen::Matrix<double, M, N> dense = Eigen::Matrix<double, M, N>::Zero();
    for (std::size_t c = 0; c < C; ++c) {
      dense.col(cols[c]) = jac.col(static_cast<Eigen::Index>(c));
    }
    add<M>(res, dense);
  }
  void add_scalar(double res, const Eigen::Matrix<double, 1, N>& jac) {
    r.push_back(res);
    j.push_back(jac);
  }
  void add_scalar(double res) { r.push_back(res); }
};

/// Largest |analytic - numeric| over all residuals and parameters, relative to max(1, |analytic|).
template <int N, typename Problem>
double max_jacobian_error(const Problem& problem, const Eigen::Matrix<double, N, 1>& x, double step = 1e-6) {
  CaptureSink<N> at;
  problem.evaluate(x, at);
  double worst = 0.0;
  for (int p = 0; p < N; ++p) {
    Eigen::Matrix<double, N, 1> xp = x;
    Eigen::Matrix<double, N, 1> xm = x;
    xp(p) += step;
    xm(p) -= step;
    CaptureSink<N> sp;
    CaptureSink<N> sm;
    sp.want = false;
    sm.want = false;
    problem.evaluate(xp, sp);
    problem.evaluate(xm, sm);
    for (std::size_t i = 0; i < at.r.size(); ++i) {
      const double numeric = (sp.r[i] - sm.r[i]) / (2.0 * step);
      const double analytic = at.j[i](p);
      const double err = std::abs(numeric - analytic) / std::max(1.0, std::abs(analytic));
      worst = std::max(worst, err);
    }
  }
  return worst;
}

}  // namespace legcal::test
