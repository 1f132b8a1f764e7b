// legcal_solver_bench: the paper's coupled 12-parameter problem ((13a) + (13b) + (15), math.md) solved by legcal's
// streaming Levenberg-Marquardt (solver/lm.hpp) and by Ceres (DENSE_QR, autodiff) on the same data, from the same
// start, with the same residuals. Before any benchmark runs, the two answers must agree within 1e-6 m; the binary
// exits non-zero otherwise. A final line reports "ceres X ms, legcal Y ms, ratio Z".
//
// Data: simulated type-0 motion, 60 s at 100 Hz, consumer MEMS noise, preprocessed with the default
// Savitzky-Golay options in double. Joint axes come from the simulator's truth. Coupling weights and the hinge
// prior follow calibrate.hpp (Method::kCoupled with the hinge convention). The hinge prior pins the knee's
// along-axis direction, which the data leave unobservable, so that comparing raw answers is meaningful.
//
// Usage: legcal_solver_bench [--benchmark_filter=...] [--benchmark_repetitions=N] [other Google Benchmark flags]

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <exception>
#include <stdexcept>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <ceres/ceres.h>

#include "legcal/calib/calibrate.hpp"
#include "legcal/calib/preprocess.hpp"
#include "legcal/calib/problems.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/models/hinge.hpp"
#include "legcal/sim/simulator.hpp"
#include "legcal/solver/lm.hpp"
#include "legcal/version.hpp"

namespace {

using legcal::ImuId;
using legcal::Joint;
using legcal::KinFrame;
using legcal::Span;
using legcal::Vec3;
using legcal::VecN;
using Params = VecN<double, 12>;

constexpr int kMotionType = 0;
constexpr std::uint64_t kSeed = 1;
constexpr double kDuration_s = 60.0;
constexpr double kRate_hz = 100.0;
/// Start = truth + this, with alternating sign per component: far enough that LM takes real, nonlinear steps.
constexpr double kStartOffset_m = 0.03;
constexpr double kAgreementTolerance_m = 1e-6;
/// calibrate.hpp's defaults for Method::kCoupled, so the benchmark weighs (15) as the product does.
constexpr double kCouplingSigma_m = 0.01;
constexpr double kHingePriorRelativeWeight = 1e-3;
constexpr int kMaxIterations = 100;
/// Repetitions of the final std::chrono comparison (median reported).
constexpr int kSummaryRepetitions = 9;
/// The targets the summary checks: legcal at least this many times faster than Ceres, and under this per solve.
constexpr double kTargetRatio = 20.0;
constexpr double kTargetLegcal_ms = 2.0;

Vec3<double> to_vec(const std::array<double, 3>& a) {
  return Vec3<double>(a[0], a[1], a[2]);
}

/// Everything both solvers see. Built once, before any timing.
struct BenchData {
  std::vector<KinFrame<double>> frames;
  std::vector<KinFrame<float>> frames_f;  ///< the same frames cast to float, for the S = float solve
  legcal::calib::RelativeProblemConfig<double> config;
  legcal::calib::RelativeProblemConfig<float> config_f;
  Params truth = Params::Zero();  ///< hinge convention (Truth's l_nB, l_nC)
  Params start = Params::Zero();
  double sigma_a_mps2 = 0.0;  ///< residual RMS of the closed form, which sets the coupling weights
};

KinFrame<float> to_float(const KinFrame<double>& f) {
  KinFrame<float> out;
  for (std::size_t s = 0; s < legcal::kImuCount; ++s) {
    out.imu[s].acc_mps2 = f.imu[s].acc_mps2.cast<float>();
    out.imu[s].gyr_rad_s = f.imu[s].gyr_rad_s.cast<float>();
    out.imu[s].alpha_rad_s2 = f.imu[s].alpha_rad_s2.cast<float>();
    out.imu[s].q_gs = f.imu[s].q_gs.cast<float>();
  }
  return out;
}

legcal::calib::RelativeProblemConfig<float> to_float(const legcal::calib::RelativeProblemConfig<double>& c) {
  legcal::calib::RelativeProblemConfig<float> out;
  out.use_coupling = c.use_coupling;
  out.n_p1 = c.n_p1.cast<float>();
  out.weight_15a = static_cast<float>(c.weight_15a);
  out.weight_15b = static_cast<float>(c.weight_15b);
  out.hinge_prior_weight = static_cast<float>(c.hinge_prior_weight);
  out.knee_axis_b = c.knee_axis_b.cast<float>();
  out.knee_axis_c = c.knee_axis_c.cast<float>();
  return out;
}

/// Simulates, preprocesses and derives the problem's constants exactly as calibrate.hpp does for kCoupled.
BenchData make_bench_data() {
  legcal::sim::SimConfig sim;
  sim.motion_type = kMotionType;
  sim.seed = kSeed;
  sim.duration_s = kDuration_s;
  sim.rate_hz = kRate_hz;
  sim.noise = legcal::sim::consumer_mems(kRate_hz);
  const legcal::sim::SimOutput out = legcal::sim::simulate(sim);

  auto window = legcal::host::to_frames<double>(out.rec);
  if (!window) {
    throw std::runtime_error("to_frames: " + window.error());
  }
  BenchData d;
  d.frames.resize(legcal::calib::preprocess_max_output(window->frames.size()));
  const auto count = legcal::calib::preprocess<double>(
      Span<const KinFrame<double>>(window->frames.data(), window->frames.size()), window->rate_hz,
      legcal::calib::PreprocessOptions<double>(), Span<KinFrame<double>>(d.frames));
  if (!count) {
    throw std::runtime_error(std::string("preprocess: ") + legcal::calib::to_string(count.error()));
  }
  d.frames.resize(*count);
  const Span<const KinFrame<double>> frames(d.frames.data(), d.frames.size());

  const legcal::sim::Truth& t = out.truth;
  d.truth << to_vec(t.l_mA), to_vec(t.l_mB), to_vec(t.l_nB), to_vec(t.l_nC);
  for (int i = 0; i < 12; ++i) {
    d.start(i) = d.truth(i) + (i % 2 == 0 ? kStartOffset_m : -kStartOffset_m);
  }
  const Vec3<double> hip_axis_b = to_vec(t.hip_axis_B).normalized();
  const Vec3<double> knee_axis_b = to_vec(t.knee_axis_B).normalized();
  const Vec3<double> knee_axis_c = to_vec(t.knee_axis_C).normalized();

  // The closed form of (13) with the hinge convention, as calibrate.hpp computes it: its residual RMS and its
  // lever arms set the coupling weights; its normal matrices set the hinge prior's weight.
  namespace calib = legcal::calib;
  const calib::LinearNormal<double> hip = calib::accumulate_relative_linear<double>(frames, Joint::kHip);
  const calib::LinearNormal<double> knee = calib::accumulate_relative_linear<double>(frames, Joint::kKnee);
  const Params hinge_dir = legcal::models::hinge_null_direction(knee_axis_b, knee_axis_c);
  Params x_lin;
  x_lin << calib::detail::solve_psd<double, 6>(hip.mtm, hip.mtb),
      calib::detail::solve_constrained(knee, VecN<double, 6>(hinge_dir.tail<6>().normalized()));
  legcal::solver::NormalEquations<double, 12> cost_pass;
  cost_pass.reset(false, legcal::solver::Loss::kTrivial, 1.0);
  calib::RelativeProblem<double>(frames, calib::RelativeProblemConfig<double>()).evaluate(x_lin, cost_pass);
  cost_pass.finish();
  const std::uint32_t rows = hip.rows + knee.rows;
  d.sigma_a_mps2 = std::max(std::sqrt(2.0 * cost_pass.cost() / static_cast<double>(rows - 12)), 1e-6);

  calib::RelativeProblemConfig<double>& c = d.config;
  c.use_coupling = true;
  c.n_p1 = hip_axis_b.cross(knee_axis_b).normalized();
  c.weight_15b = d.sigma_a_mps2 / kCouplingSigma_m;
  const Vec3<double> l_mb = x_lin.segment<3>(3);
  const Vec3<double> l_nb = x_lin.segment<3>(6);
  c.weight_15a = c.weight_15b / ((l_mb - l_nb).norm() * l_mb.cross(l_nb).norm());
  c.hinge_prior_weight = std::sqrt((hip.mtm.trace() + knee.mtm.trace()) / 12.0) * kHingePriorRelativeWeight;
  c.knee_axis_b = knee_axis_b;
  c.knee_axis_c = knee_axis_c;

  d.config_f = to_float(d.config);
  d.frames_f.reserve(d.frames.size());
  for (const KinFrame<double>& f : d.frames) {
    d.frames_f.push_back(to_float(f));
  }
  return d;
}

// ---------------------------------------------------------------------------------------------------------------
// legcal

/// The product's path for the coupled method (calibrate.hpp): one pass over the window into the normal equations
/// of (13), then LM on the compressed problem. The data pass is inside every timed solve.
template <typename S>
legcal::solver::Summary<S> solve_legcal(const std::vector<KinFrame<S>>& frames,
                                        const legcal::calib::RelativeProblemConfig<S>& config, VecN<S, 12>& x) {
  const Span<const KinFrame<S>> window(frames.data(), frames.size());
  const auto normals = legcal::calib::accumulate_relative_linear<S>(window);
  legcal::solver::Options<S> options;
  options.max_iterations = kMaxIterations;
  legcal::solver::LevenbergMarquardt<S, 12> lm(options);
  return lm.solve(legcal::calib::CompressedRelativeProblem<S>(normals.hip, normals.knee, config), x);
}

/// For context: the same problem streamed sample by sample on every LM iteration (what a robust loss needs).
template <typename S>
legcal::solver::Summary<S> solve_streamed(const std::vector<KinFrame<S>>& frames,
                                          const legcal::calib::RelativeProblemConfig<S>& config, VecN<S, 12>& x) {
  legcal::solver::Options<S> options;
  options.max_iterations = kMaxIterations;
  legcal::solver::LevenbergMarquardt<S, 12> lm(options);
  return lm.solve(legcal::calib::RelativeProblem<S>(Span<const KinFrame<S>>(frames.data(), frames.size()), config), x);
}

// ---------------------------------------------------------------------------------------------------------------
// Ceres. The per-sample constants (K matrices, relative rotations) are computed once at construction, outside
// Solve(); legcal recomputes them in its one data pass. That favours Ceres, so the measured ratio is conservative.

/// (13a) and (13b) of one sample: residuals [e_m; e_n], parameters x = [l_mA, l_mB, l_nB, l_nC].
class SampleCost {
 public:
  explicit SampleCost(const KinFrame<double>& f)
      : acc_a_(f[ImuId::kA].acc_mps2),
        acc_b_(f[ImuId::kB].acc_mps2),
        acc_c_(f[ImuId::kC].acc_mps2),
        k_a_(legcal::kinematics::k_matrix(f[ImuId::kA])),
        k_b_(legcal::kinematics::k_matrix(f[ImuId::kB])),
        k_c_(legcal::kinematics::k_matrix(f[ImuId::kC])),
        r_ab_(legcal::kinematics::relative_rotation(f[ImuId::kA].q_gs, f[ImuId::kB].q_gs)),
        r_cb_(legcal::kinematics::relative_rotation(f[ImuId::kC].q_gs, f[ImuId::kB].q_gs)) {}

  template <typename T>
  bool operator()(const T* const x, T* residual) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const V3> l_ma(x);
    const Eigen::Map<const V3> l_mb(x + 3);
    const Eigen::Map<const V3> l_nb(x + 6);
    const Eigen::Map<const V3> l_nc(x + 9);
    Eigen::Map<V3> e_m(residual);
    Eigen::Map<V3> e_n(residual + 3);
    const V3 joint_b_m = acc_b_.template cast<T>() - V3(k_b_.template cast<T>() * l_mb);
    const V3 joint_b_n = acc_b_.template cast<T>() - V3(k_b_.template cast<T>() * l_nb);
    e_m = acc_a_.template cast<T>() - V3(k_a_.template cast<T>() * l_ma) - V3(r_ab_.template cast<T>() * joint_b_m);
    e_n = acc_c_.template cast<T>() - V3(k_c_.template cast<T>() * l_nc) - V3(r_cb_.template cast<T>() * joint_b_n);
    return true;
  }

 private:
  Eigen::Vector3d acc_a_, acc_b_, acc_c_;
  Eigen::Matrix3d k_a_, k_b_, k_c_, r_ab_, r_cb_;
};

/// The four weighted coupling residuals (15), as models/coupling.hpp times RelativeProblem's weights.
class CouplingCost {
 public:
  CouplingCost(const Eigen::Vector3d& n_p1, double weight_15a, double weight_15b)
      : n_p1_(n_p1), weight_15a_(weight_15a), weight_15b_(weight_15b) {}

  template <typename T>
  bool operator()(const T* const x, T* residual) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const V3> l_mb(x + 3);
    const Eigen::Map<const V3> l_nb(x + 6);
    const V3 n_p1 = n_p1_.cast<T>();
    const V3 n_p2 = l_mb.cross(l_nb);
    const V3 l_p12 = n_p1.cross(n_p2);
    const V3 l_mn = l_mb - l_nb;
    const V3 e_a = l_mn.cross(l_p12);
    for (int i = 0; i < 3; ++i) {
      residual[i] = T(weight_15a_) * e_a(i);
    }
    residual[3] = T(weight_15b_) * n_p1.dot(l_mn);
    return true;
  }

 private:
  Eigen::Vector3d n_p1_;
  double weight_15a_;
  double weight_15b_;
};

/// RelativeProblem's hinge prior: w (r_nB . l_nB + r_nC . l_nC).
class HingePriorCost {
 public:
  HingePriorCost(const Eigen::Vector3d& axis_b, const Eigen::Vector3d& axis_c, double weight)
      : axis_b_(axis_b), axis_c_(axis_c), weight_(weight) {}

  template <typename T>
  bool operator()(const T* const x, T* residual) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const V3> l_nb(x + 6);
    const Eigen::Map<const V3> l_nc(x + 9);
    residual[0] = T(weight_) * (axis_b_.cast<T>().dot(l_nb) + axis_c_.cast<T>().dot(l_nc));
    return true;
  }

 private:
  Eigen::Vector3d axis_b_;
  Eigen::Vector3d axis_c_;
  double weight_;
};

void build_ceres_problem(const BenchData& d, double* x, ceres::Problem& problem) {
  for (const KinFrame<double>& f : d.frames) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SampleCost, 6, 12>(new SampleCost(f)), nullptr, x);
  }
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<CouplingCost, 4, 12>(
                               new CouplingCost(d.config.n_p1, d.config.weight_15a, d.config.weight_15b)),
                           nullptr, x);
  if (d.config.hinge_prior_weight > 0.0) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<HingePriorCost, 1, 12>(new HingePriorCost(
                                 d.config.knee_axis_b, d.config.knee_axis_c, d.config.hinge_prior_weight)),
                             nullptr, x);
  }
}

/// The parameter block lives here, at a fixed address, next to the problem that points at it.
struct CeresSetup {
  explicit CeresSetup(const BenchData& d) : x(d.start) { build_ceres_problem(d, x.data(), problem); }
  CeresSetup(const CeresSetup&) = delete;
  CeresSetup& operator=(const CeresSetup&) = delete;
  Params x;
  ceres::Problem problem;
};

ceres::Solver::Options ceres_options() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.max_num_iterations = kMaxIterations;
  o.function_tolerance = 1e-14;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-12;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  return o;
}

int ceres_iterations(const ceres::Solver::Summary& s) {
  return s.num_successful_steps + s.num_unsuccessful_steps;
}

// ---------------------------------------------------------------------------------------------------------------
// Agreement check and benchmarks

/// Solves once with each solver and prints the comparison; false when the answers disagree.
bool check_agreement(const BenchData& d) {
  Params x_legcal = d.start;
  const auto s_legcal = solve_legcal(d.frames, d.config, x_legcal);

  CeresSetup ceres_setup(d);
  ceres::Solver::Summary s_ceres;
  ceres::Solve(ceres_options(), &ceres_setup.problem, &s_ceres);
  const Params& x_ceres = ceres_setup.x;

  VecN<float, 12> x_float = d.start.cast<float>();
  const auto s_float = solve_legcal(d.frames_f, d.config_f, x_float);

  Params x_streamed = d.start;
  const auto s_streamed = solve_streamed(d.frames, d.config, x_streamed);

  // Hinge-projected error against the truth: a sanity check that the problem is the realistic one intended.
  auto projected = [&](const Params& x) {
    Params p = x;
    const auto hc = legcal::models::hinge_closest_point<double>(x.segment<3>(6), x.segment<3>(9), d.config.knee_axis_b,
                                                                d.config.knee_axis_c);
    p.segment<3>(6) = hc.l_nb_m;
    p.segment<3>(9) = hc.l_nc_m;
    return p;
  };
  const double diff_m = (x_legcal - x_ceres).cwiseAbs().maxCoeff();
  const double diff_projected_m = (projected(x_legcal) - projected(x_ceres)).cwiseAbs().maxCoeff();
  const double diff_float_m = (x_float.cast<double>() - x_legcal).cwiseAbs().maxCoeff();

  std::printf(
      "problem: %zu frames (type %d, %.0f s at %.0f Hz, consumer MEMS noise, Savitzky-Golay), "
      "%u scalar residuals, 12 parameters\n",
      d.frames.size(), kMotionType, kDuration_s, kRate_hz, s_legcal.residual_count);
  std::printf("weights: sigma_a %.4g m/s^2, w15a %.4g, w15b %.4g, hinge prior %.4g; start = truth +-%.0f cm\n",
              d.sigma_a_mps2, d.config.weight_15a, d.config.weight_15b, d.config.hinge_prior_weight,
              kStartOffset_m * 100.0);
  std::printf("legcal double: %-18s iterations %3d  initial cost %.12g  final cost %.12g (without the data constant)\n",
              legcal::solver::to_string(s_legcal.status), s_legcal.iterations, s_legcal.initial_cost,
              s_legcal.final_cost);
  std::printf("legcal float:  %-18s iterations %3d  initial cost %.12g  final cost %.12g\n",
              legcal::solver::to_string(s_float.status), s_float.iterations, static_cast<double>(s_float.initial_cost),
              static_cast<double>(s_float.final_cost));
  std::printf("legcal streamed: %-16s iterations %3d  initial cost %.12g  final cost %.12g\n",
              legcal::solver::to_string(s_streamed.status), s_streamed.iterations, s_streamed.initial_cost,
              s_streamed.final_cost);
  std::printf("ceres:         %-18s iterations %3d  initial cost %.12g  final cost %.12g\n",
              ceres::TerminationTypeToString(s_ceres.termination_type), ceres_iterations(s_ceres), s_ceres.initial_cost,
              s_ceres.final_cost);
  std::printf(
      "ceres time split: preprocessor %.2f ms, residual+jacobian evaluation %.2f ms, linear solver %.2f ms, "
      "total %.2f ms\n",
      s_ceres.preprocessor_time_in_seconds * 1e3,
      (s_ceres.residual_evaluation_time_in_seconds + s_ceres.jacobian_evaluation_time_in_seconds) * 1e3,
      s_ceres.linear_solver_time_in_seconds * 1e3, s_ceres.total_time_in_seconds * 1e3);
  std::printf("max |x_legcal - x_ceres| = %.3g m (hinge-projected %.3g m), tolerance %.0e m\n", diff_m,
              diff_projected_m, kAgreementTolerance_m);
  std::printf("max |x_float - x_double| = %.3g m (informational)\n", diff_float_m);
  const double diff_streamed_m = (x_streamed - x_ceres).cwiseAbs().maxCoeff();
  std::printf("max |x_streamed - x_ceres| = %.3g m\n", diff_streamed_m);
  std::printf("max |x - truth| after hinge projection: legcal %.3g m, ceres %.3g m\n",
              (projected(x_legcal) - d.truth).cwiseAbs().maxCoeff(),
              (projected(x_ceres) - d.truth).cwiseAbs().maxCoeff());
  const bool ok = s_legcal.ok() && s_ceres.IsSolutionUsable() && diff_m <= kAgreementTolerance_m && s_streamed.ok() &&
                  diff_streamed_m <= kAgreementTolerance_m;
  if (!ok) {
    std::fprintf(stderr, "legcal_solver_bench: the solvers disagree or did not converge\n%s\n",
                 s_ceres.FullReport().c_str());
  }
  std::fflush(stdout);
  return ok;
}

void register_benchmarks(const BenchData& d) {
  benchmark::RegisterBenchmark("legcal_lm_double", [&d](benchmark::State& state) {
    int iterations = 0;
    for (auto _ : state) {
      Params x = d.start;  // fresh solver and start each time: nothing carries over between solves
      iterations = solve_legcal(d.frames, d.config, x).iterations;
      benchmark::DoNotOptimize(x.data());
      benchmark::ClobberMemory();
    }
    state.counters["lm_iterations"] = iterations;
  })->Unit(benchmark::kMillisecond);

  benchmark::RegisterBenchmark("legcal_lm_float", [&d](benchmark::State& state) {
    int iterations = 0;
    for (auto _ : state) {
      VecN<float, 12> x = d.start.cast<float>();
      iterations = solve_legcal(d.frames_f, d.config_f, x).iterations;
      benchmark::DoNotOptimize(x.data());
      benchmark::ClobberMemory();
    }
    state.counters["lm_iterations"] = iterations;
  })->Unit(benchmark::kMillisecond);

  // Context: every LM iteration streams the whole window (the path a robust loss takes).
  benchmark::RegisterBenchmark("legcal_lm_streamed_double", [&d](benchmark::State& state) {
    int iterations = 0;
    for (auto _ : state) {
      Params x = d.start;
      iterations = solve_streamed(d.frames, d.config, x).iterations;
      benchmark::DoNotOptimize(x.data());
      benchmark::ClobberMemory();
    }
    state.counters["lm_iterations"] = iterations;
  })->Unit(benchmark::kMillisecond);

  // Context: the closed form of (13) alone (both joints' normal equations plus the 6x6 solves the pipeline uses).
  benchmark::RegisterBenchmark("legcal_linear_13_double", [&d](benchmark::State& state) {
    const Span<const KinFrame<double>> frames(d.frames.data(), d.frames.size());
    const VecN<double, 6> knee_c =
        legcal::models::hinge_null_direction(d.config.knee_axis_b, d.config.knee_axis_c).tail<6>().normalized();
    for (auto _ : state) {
      const auto normals = legcal::calib::accumulate_relative_linear<double>(frames);
      VecN<double, 6> xh = legcal::calib::detail::solve_psd<double, 6>(normals.hip.mtm, normals.hip.mtb);
      VecN<double, 6> xk = legcal::calib::detail::solve_constrained(normals.knee, knee_c);
      benchmark::DoNotOptimize(xh.data());
      benchmark::DoNotOptimize(xk.data());
      benchmark::ClobberMemory();
    }
  })->Unit(benchmark::kMillisecond);

  // The main Ceres figure: the problem is built once, outside the timed loop; each iteration resets x and solves.
  benchmark::RegisterBenchmark("ceres_dense_qr_solve", [&d](benchmark::State& state) {
    CeresSetup setup(d);
    const ceres::Solver::Options options = ceres_options();
    ceres::Solver::Summary summary;
    for (auto _ : state) {
      setup.x = d.start;
      ceres::Solve(options, &setup.problem, &summary);
      benchmark::DoNotOptimize(setup.x.data());
      benchmark::ClobberMemory();
    }
    state.counters["lm_iterations"] = ceres_iterations(summary);
  })->Unit(benchmark::kMillisecond);

  // Ceres including the construction of its problem (cost functions, residual blocks) every time.
  benchmark::RegisterBenchmark("ceres_dense_qr_build_and_solve", [&d](benchmark::State& state) {
    const ceres::Solver::Options options = ceres_options();
    ceres::Solver::Summary summary;
    for (auto _ : state) {
      CeresSetup setup(d);
      ceres::Solve(options, &setup.problem, &summary);
      benchmark::DoNotOptimize(setup.x.data());
      benchmark::ClobberMemory();
    }
    state.counters["lm_iterations"] = ceres_iterations(summary);
  })->Unit(benchmark::kMillisecond);
}

struct Timing {
  double wall_ms;
  double cpu_ms;  ///< this thread's CPU time: what the solve costs on a machine shared with other jobs
};

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

/// Median over kSummaryRepetitions calls of f, wall and CPU time separately.
template <typename F>
Timing median_timing(F&& f) {
  std::vector<double> wall;
  std::vector<double> cpu;
  for (int i = 0; i < kSummaryRepetitions; ++i) {
    const double c0 = thread_cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const auto t1 = std::chrono::steady_clock::now();
    cpu.push_back(thread_cpu_ms() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

/// The headline comparison, timed independently of Google Benchmark's filters: median of a few solves each.
void print_summary(const BenchData& d) {
  CeresSetup setup(d);
  const ceres::Solver::Options options = ceres_options();
  const Timing ceres_t = median_timing([&] {
    setup.x = d.start;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &setup.problem, &summary);
  });
  const Timing legcal_t = median_timing([&] {
    Params x = d.start;
    const auto summary = solve_legcal(d.frames, d.config, x);
    benchmark::DoNotOptimize(summary.iterations);
    benchmark::DoNotOptimize(x.data());
  });
  const Timing streamed_t = median_timing([&] {
    Params x = d.start;
    const auto summary = solve_streamed(d.frames, d.config, x);
    benchmark::DoNotOptimize(summary.iterations);
    benchmark::DoNotOptimize(x.data());
  });
  const double ratio = ceres_t.cpu_ms / legcal_t.cpu_ms;
  std::printf("\n(median of %d solves each, thread CPU time; ceres: Solve() only, problem built before)\n",
              kSummaryRepetitions);
  std::printf("wall clock: ceres %.3f ms, legcal %.3f ms, legcal streamed %.3f ms\n", ceres_t.wall_ms, legcal_t.wall_ms,
              streamed_t.wall_ms);
  std::printf("legcal streamed (window read on every iteration): %.3f ms, ratio %.1f\n", streamed_t.cpu_ms,
              ceres_t.cpu_ms / streamed_t.cpu_ms);
  std::printf("targets: ratio >= %.0f %s, legcal < %.0f ms %s\n", kTargetRatio,
              ratio >= kTargetRatio ? "met" : "NOT met", kTargetLegcal_ms,
              legcal_t.cpu_ms < kTargetLegcal_ms ? "met" : "NOT met");
  std::printf("ceres %.3f ms, legcal %.3f ms, ratio %.1f\n", ceres_t.cpu_ms, legcal_t.cpu_ms, ratio);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "--version") == 0) {  // besides Google Benchmark's own flags
    std::printf("legcal_solver_bench %s\n", legcal::version::kString);
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
    return 2;
  }
  try {
    const BenchData data = make_bench_data();
    if (!check_agreement(data)) {
      return 1;
    }
    register_benchmarks(data);
    benchmark::RunSpecifiedBenchmarks();
    print_summary(data);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "legcal_solver_bench: %s\n", e.what());
    return 1;
  }
  benchmark::Shutdown();
  return 0;
}
