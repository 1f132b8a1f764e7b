#include "legcal/host/adapt.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <Eigen/Eigenvalues>

#include "legcal/calib/preprocess.hpp"
#include "legcal/kinematics/kinematics.hpp"
#include "legcal/models/relative.hpp"

namespace legcal::host {

namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat36 = Eigen::Matrix<double, 3, 6>;
constexpr double kG_mps2 = 9.80665;

enum class Pair : std::uint8_t { kHip, kKnee };

/// Normal equations of one joint's (13) with b'b, so the least-squares cost is b'b - x'M'b at the minimiser.
struct Normal {
  Mat6 mtm = Mat6::Zero();
  Vec6 mtb = Vec6::Zero();
  double btb = 0.0;
  std::size_t rows = 0;
  Normal& operator+=(const Normal& o) {
    mtm += o.mtm;
    mtb += o.mtb;
    btb += o.btb;
    rows += o.rows;
    return *this;
  }
};

// Rows of (13) at x = [l_P; l_D] (hip: P = A, D = B; knee: P = C, D = B): e = M x - b.
void joint_rows(const KinFrame<double>& f, Pair pair, Mat36* m, Eigen::Vector3d* b) {
  const ImuId p_id = pair == Pair::kHip ? ImuId::kA : ImuId::kC;
  const Eigen::Matrix3d r_pd = kinematics::relative_rotation(f[p_id].q_gs, f[ImuId::kB].q_gs);
  const auto r = models::relative_residual(f[p_id], f[ImuId::kB], r_pd, Eigen::Vector3d::Zero().eval(),
                                           Eigen::Vector3d::Zero().eval());
  *m = r.de_dx;
  *b = -r.e;
}

Normal accumulate(const std::vector<KinFrame<double>>& frames, Pair pair, std::size_t from, std::size_t to) {
  Normal n;
  Mat36 m;
  Eigen::Vector3d b;
  for (std::size_t i = from; i < to; ++i) {
    joint_rows(frames[i], pair, &m, &b);
    n.mtm.noalias() += m.transpose() * m;
    n.mtb.noalias() += m.transpose() * b;
    n.btb += b.squaredNorm();
    n.rows += 3;
  }
  return n;
}

Vec6 pseudo_solve(const Mat6& a, const Vec6& b) {
  const Eigen::SelfAdjointEigenSolver<Mat6> es(a);
  const double tol = std::max(es.eigenvalues()(5), 0.0) * 1e-10;
  Vec6 c = es.eigenvectors().transpose() * b;
  for (int i = 0; i < 6; ++i) {
    c(i) = es.eigenvalues()(i) > tol ? c(i) / es.eigenvalues()(i) : 0.0;
  }
  return es.eigenvectors() * c;
}

double ls_cost_per_row(const Normal& n) {
  if (n.rows == 0) {
    return 0.0;
  }
  const Vec6 x = pseudo_solve(n.mtm, n.mtb);
  return std::max(n.btb - n.mtb.dot(x), 0.0) / static_cast<double>(n.rows);
}

double trimmed_mean(std::vector<double>* v, double trim) {
  if (v->empty()) {
    return 0.0;
  }
  const auto keep =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::floor((1.0 - trim) * static_cast<double>(v->size()))));
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(keep - 1), v->end());
  double s = 0.0;
  const double cut = (*v)[keep - 1];
  std::size_t n = 0;
  for (const double x : *v) {
    if (x < cut && n + 1 < keep) {
      s += x;
      ++n;
    }
  }
  s += cut * static_cast<double>(keep - n);
  return s / static_cast<double>(keep);
}

std::vector<KinFrame<double>> run_preprocess(const std::vector<KinFrame<double>>& in, double rate_hz,
                                             const calib::PreprocessOptions<double>& po) {
  std::vector<KinFrame<double>> out(calib::preprocess_max_output(in.size()));
  const auto n = calib::preprocess<double>(Span<const KinFrame<double>>(in.data(), in.size()), rate_hz, po,
                                           Span<KinFrame<double>>(out));
  out.resize(n ? *n : 0);
  return out;
}

bool realisable(double window_s, double rate_hz, int order) {
  const int m = kinematics::SavitzkyGolay<double, calib::kMaxSgHalfWidth>::half_width_for(window_s, 1.0 / rate_hz);
  return m <= calib::kMaxSgHalfWidth && 2 * m + 1 > order + 1;
}

/// The rows M, b of (13) of both joints per input sample.
struct JointRows {
  Mat36 m_hip = Mat36::Zero();
  Eigen::Vector3d b_hip = Eigen::Vector3d::Zero();
  Mat36 m_knee = Mat36::Zero();
  Eigen::Vector3d b_knee = Eigen::Vector3d::Zero();
  bool valid = false;
};

/// The matched evaluation model: the rows of (13) from lightly smoothed kinematics (the shortest window), then
/// low-passed row by row. (13) is linear in the lever arms, so a linear filter applied to its rows keeps it exact
/// for rigid motion (no bias from filtering w before squaring it), while the filter removes what does not belong
/// to the segments' motion (wobble, impacts, gyro noise in alpha): lever arms shrunk by errors in the regressors
/// (a short window on real data) and lever arms biased by smoothing the kinematics (a long window) both fit it
/// worse than unbiased ones.
std::vector<JointRows> matched_rows(const std::vector<KinFrame<double>>& raw, double rate_hz,
                                    const calib::PreprocessOptions<double>& short_po, double lowpass_s,
                                    std::size_t* margin_out) {
  std::vector<JointRows> out(raw.size());
  const auto layout = calib::preprocess_layout(rate_hz, short_po);
  const std::vector<KinFrame<double>> f = run_preprocess(raw, rate_hz, short_po);
  using Sg = kinematics::SavitzkyGolay<double, calib::kMaxSgHalfWidth>;
  const auto lp = Sg::make(std::min(Sg::half_width_for(lowpass_s, 1.0 / rate_hz), calib::kMaxSgHalfWidth),
                           short_po.sg_order, 1.0 / rate_hz);
  if (!layout || f.empty() || !lp) {
    *margin_out = raw.size();
    return out;
  }
  const auto ms = static_cast<std::size_t>(layout->margin);
  std::vector<JointRows> rows(f.size());
  for (std::size_t j = 0; j < f.size(); ++j) {
    joint_rows(f[j], Pair::kHip, &rows[j].m_hip, &rows[j].b_hip);
    joint_rows(f[j], Pair::kKnee, &rows[j].m_knee, &rows[j].b_knee);
  }
  const auto ml = static_cast<std::size_t>(lp->half_width());
  for (std::size_t j = ml; j + ml < rows.size(); ++j) {
    JointRows& d = out[j + ms];
    for (int k = -lp->half_width(); k <= lp->half_width(); ++k) {
      const double w = lp->smooth_weight(k);
      const JointRows& r = rows[static_cast<std::size_t>(static_cast<std::ptrdiff_t>(j) + k)];
      d.m_hip += w * r.m_hip;
      d.b_hip += w * r.b_hip;
      d.m_knee += w * r.m_knee;
      d.b_knee += w * r.b_knee;
    }
    d.valid = true;
  }
  *margin_out = ms + ml;
  return out;
}

/// Held-out residual of one candidate window's lever arms (two-fold block CV): against the raw accelerometers
/// (predicted by the candidate's own filtered kinematics), or against the matched evaluation model when eval is
/// given.
WindowScore score_window(const std::vector<KinFrame<double>>& raw, double rate_hz,
                         const calib::PreprocessOptions<double>& po, std::size_t common_margin, const AdaptOptions& o,
                         const std::vector<JointRows>* eval) {
  WindowScore s;
  s.window_s = po.sg_window_s;
  const auto layout = calib::preprocess_layout(rate_hz, po);
  const std::vector<KinFrame<double>> f = run_preprocess(raw, rate_hz, po);
  if (!layout || f.empty()) {
    s.score_mps2_sq = std::numeric_limits<double>::infinity();
    return s;
  }
  // Frame j is input sample margin + j; evaluate all candidates over the same input samples.
  const auto margin = static_cast<std::size_t>(layout->margin);
  const std::size_t first = common_margin - margin;
  const std::size_t last = f.size() - (common_margin - margin);  // exclusive
  const auto blocks = static_cast<std::size_t>(std::max(2, o.cv_blocks));
  const std::size_t len = last > first ? (last - first) / blocks : 0;
  if (len < 10) {
    s.score_mps2_sq = std::numeric_limits<double>::infinity();
    return s;
  }
  std::vector<Normal> hip(blocks);
  std::vector<Normal> knee(blocks);
  for (std::size_t b = 0; b < blocks; ++b) {
    hip[b] = accumulate(f, Pair::kHip, first + b * len, first + (b + 1) * len);
    knee[b] = accumulate(f, Pair::kKnee, first + b * len, first + (b + 1) * len);
  }
  std::vector<double> e_hip;
  std::vector<double> e_knee;
  for (std::size_t fold = 0; fold < 2; ++fold) {
    Normal th;
    Normal tk;
    for (std::size_t b = 0; b < blocks; ++b) {
      if (b % 2 == fold) {
        th += hip[b];
        tk += knee[b];
      }
    }
    const Vec6 xh = pseudo_solve(th.mtm, th.mtb);
    const Vec6 xk = pseudo_solve(tk.mtm, tk.mtb);
    for (std::size_t b = 0; b < blocks; ++b) {
      if (b % 2 == fold) {
        continue;
      }
      for (std::size_t j = first + b * len; j < first + (b + 1) * len; ++j) {
        const std::size_t in_index = j + margin;
        if (eval != nullptr) {
          const JointRows& r = (*eval)[in_index];
          if (r.valid) {
            e_hip.push_back((r.m_hip * xh - r.b_hip).squaredNorm());
            e_knee.push_back((r.m_knee * xk - r.b_knee).squaredNorm());
          }
          continue;
        }
        // The filtered kinematics predict; the raw accelerometers are the target, the same for every window.
        KinFrame<double> g = f[j];
        for (std::size_t imu = 0; imu < kImuCount; ++imu) {
          g.imu[imu].acc_mps2 = raw[in_index].imu[imu].acc_mps2;
        }
        Mat36 m;
        Eigen::Vector3d rhs;
        joint_rows(g, Pair::kHip, &m, &rhs);
        e_hip.push_back((m * xh - rhs).squaredNorm());
        joint_rows(g, Pair::kKnee, &m, &rhs);
        e_knee.push_back((m * xk - rhs).squaredNorm());
      }
    }
  }
  s.hip_mps2_sq = trimmed_mean(&e_hip, o.cv_trim_fraction);
  s.knee_mps2_sq = trimmed_mean(&e_knee, o.cv_trim_fraction);
  s.score_mps2_sq = s.hip_mps2_sq + s.knee_mps2_sq;
  return s;
}

double choose_window(const std::vector<KinFrame<double>>& raw, double rate_hz,
                     const calib::PreprocessOptions<double>& base, const AdaptOptions& o, PreprocessReport* report) {
  std::vector<double> cands;
  for (const double w : o.candidate_windows_s) {
    if (realisable(w, rate_hz, base.sg_order)) {
      cands.push_back(w);
    }
  }
  if (cands.empty()) {
    report->window_note = "no candidate window is realisable at this rate";
    return base.sg_window_s;
  }
  std::size_t common = 0;
  for (const double w : cands) {
    calib::PreprocessOptions<double> po = base;
    po.sg_window_s = w;
    po.output_rate_hz = 0.0;  // the criterion runs at the input rate
    const auto l = calib::preprocess_layout(rate_hz, po);
    common = std::max(common, l ? static_cast<std::size_t>(l->margin) : 0);
  }
  std::vector<JointRows> eval;
  const bool matched = o.criterion == WindowCriterion::kMatchedLowPass;
  if (matched) {
    calib::PreprocessOptions<double> po = base;
    po.sg_window_s = cands.front();
    po.output_rate_hz = 0.0;
    std::size_t m = 0;
    eval = matched_rows(raw, rate_hz, po, o.matched_lowpass_window_s, &m);
    common = std::max(common, m);
  }
  report->scores.clear();
  double best_w = base.sg_window_s;
  double best = std::numeric_limits<double>::infinity();
  for (const double w : cands) {
    calib::PreprocessOptions<double> po = base;
    po.sg_window_s = w;
    po.output_rate_hz = 0.0;
    const WindowScore s = score_window(raw, rate_hz, po, common, o, matched ? &eval : nullptr);
    report->scores.push_back(s);
    if (s.score_mps2_sq < best) {
      best = s.score_mps2_sq;
      best_w = w;
    }
  }
  report->window_criterion = matched ? "block_cv_matched_lowpass" : "block_cv_raw_acc";
  // No evidence, no change: when no candidate beats the given window by min_improvement (a window at rest, a
  // flat criterion), the given window stays.
  for (const WindowScore& sc : report->scores) {
    if (std::abs(sc.window_s - base.sg_window_s) < 1e-9 && best > (1.0 - o.min_improvement) * sc.score_mps2_sq) {
      report->window_note = "no candidate better than the given window by the minimum improvement";
      return base.sg_window_s;
    }
  }
  return best_w;
}

/// 1-D search of one IMU's shift against B on its joint's closed-form cost (13), at the window of po.
OffsetSearch search_offset(const std::vector<KinFrame<double>>& raw, double rate_hz, std::size_t imu,
                           const calib::PreprocessOptions<double>& po, const AdaptOptions& o) {
  OffsetSearch out;
  const Pair pair = imu == index(ImuId::kA) ? Pair::kHip : Pair::kKnee;
  const double step = std::min(0.005, 0.5 / rate_hz);
  const int k_max = static_cast<int>(std::floor(o.max_time_offset_s / step + 1e-9));
  if (k_max < 1) {
    return out;
  }
  const auto guard = static_cast<std::size_t>(std::ceil(o.max_time_offset_s * rate_hz)) + 1;
  auto cost = [&](double shift_s) {
    std::vector<KinFrame<double>> shifted = raw;
    shift_imu_samples(&shifted, imu, shift_s, rate_hz);
    const std::vector<KinFrame<double>> f = run_preprocess(shifted, rate_hz, po);
    if (f.size() <= 2 * guard + 10) {
      return std::numeric_limits<double>::infinity();
    }
    return ls_cost_per_row(accumulate(f, pair, guard, f.size() - guard));
  };
  std::vector<double> c(static_cast<std::size_t>(2 * k_max + 1));
  std::size_t best = 0;
  for (int k = -k_max; k <= k_max; ++k) {
    const auto i = static_cast<std::size_t>(k + k_max);
    c[i] = cost(step * k);
    if (c[i] < c[best]) {
      best = i;
    }
  }
  out.estimated = std::isfinite(c[best]);
  out.cost_zero = c[static_cast<std::size_t>(k_max)];
  if (!out.estimated) {
    return out;
  }
  if (best == 0 || best + 1 == c.size()) {
    out.at_bound = true;
    out.cost_best = out.cost_zero;
    return out;
  }
  // Parabola through the best grid point and its neighbours.
  const double cm = c[best - 1];
  const double c0 = c[best];
  const double cp = c[best + 1];
  const double den = cm - 2.0 * c0 + cp;
  const double frac = den > 0.0 ? std::clamp(0.5 * (cm - cp) / den, -0.5, 0.5) : 0.0;
  out.offset_s = step * (static_cast<double>(best) - k_max + frac);
  out.cost_best = std::min(cost(out.offset_s), c0);
  return out;
}

}  // namespace

WindowProblem check_window_for_preprocessing(std::size_t samples, double rate_hz, double window_s,
                                             const AdaptOptions& o, std::string* message) {
  char buf[256];
  if (rate_hz < o.min_rate_hz) {
    std::snprintf(buf, sizeof buf,
                  "sampled at %.4g Hz, below the %.4g Hz the preprocessing needs (walking has harmonics to about "
                  "10 Hz)",
                  rate_hz, o.min_rate_hz);
    *message = buf;
    return WindowProblem::kRateTooLow;
  }
  const double usable_s = static_cast<double>(samples) / rate_hz - window_s;
  if (usable_s < o.min_duration_s) {
    std::snprintf(buf, sizeof buf,
                  "%.3g s of samples leave %.3g s after the %.3g s filter edges; the preprocessing needs at least "
                  "%.3g s",
                  static_cast<double>(samples) / rate_hz, usable_s, window_s, o.min_duration_s);
    *message = buf;
    return WindowProblem::kTooShort;
  }
  return WindowProblem::kNone;
}

void shift_imu_samples(std::vector<KinFrame<double>>* frames, std::size_t imu, double offset_s, double rate_hz) {
  if (offset_s == 0.0 || frames->empty()) {
    return;
  }
  const std::vector<KinFrame<double>> src = *frames;
  const double shift = offset_s * rate_hz;
  const auto n = static_cast<std::ptrdiff_t>(src.size());
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    const double at = std::clamp(static_cast<double>(i) + shift, 0.0, static_cast<double>(n - 1));
    const auto k = std::min(static_cast<std::ptrdiff_t>(std::floor(at)), n - 2 < 0 ? 0 : n - 2);
    const double a = n > 1 ? at - static_cast<double>(k) : 0.0;
    const ImuKin<double>& s0 = src[static_cast<std::size_t>(k)].imu[imu];
    const ImuKin<double>& s1 = src[static_cast<std::size_t>(n > 1 ? k + 1 : k)].imu[imu];
    ImuKin<double>& d = (*frames)[static_cast<std::size_t>(i)].imu[imu];
    d.acc_mps2 = (1.0 - a) * s0.acc_mps2 + a * s1.acc_mps2;
    d.gyr_rad_s = (1.0 - a) * s0.gyr_rad_s + a * s1.gyr_rad_s;
    d.q_gs = s0.q_gs.slerp(a, s1.q_gs);
  }
}

std::vector<bool> detect_impacts(const std::vector<KinFrame<double>>& frames, double rate_hz, const AdaptOptions& o,
                                 double* jerk_threshold_mps3) {
  const std::size_t n = frames.size();
  std::vector<bool> flag(n, false);
  if (n < 3) {
    return flag;
  }
  // Jerk of |acc|; its scale robustly (median absolute value / 0.6745).
  std::vector<double> jerk(n, 0.0);
  double thr_max = 0.0;
  for (std::size_t imu = 0; imu < kImuCount; ++imu) {
    for (std::size_t i = 1; i + 1 < n; ++i) {
      // The larger one-sided difference: a one-sample spike has no central difference at its own sample.
      const double a0 = frames[i - 1].imu[imu].acc_mps2.norm();
      const double a1 = frames[i].imu[imu].acc_mps2.norm();
      const double a2 = frames[i + 1].imu[imu].acc_mps2.norm();
      jerk[i] = rate_hz * std::max(std::abs(a1 - a0), std::abs(a2 - a1));
    }
    std::vector<double> tmp(jerk.begin() + 1, jerk.end() - 1);
    std::nth_element(tmp.begin(), tmp.begin() + static_cast<std::ptrdiff_t>(tmp.size() / 2), tmp.end());
    const double thr = o.impact_jerk_sigmas * tmp[tmp.size() / 2] / 0.6745;
    thr_max = std::max(thr_max, thr);
    for (std::size_t i = 1; i + 1 < n; ++i) {
      const double dev_g = std::abs(frames[i].imu[imu].acc_mps2.norm() - kG_mps2) / kG_mps2;
      if (jerk[i] > thr && dev_g > o.impact_min_g) {
        flag[i] = true;
      }
    }
  }
  *jerk_threshold_mps3 = thr_max;
  return flag;
}

calib::PreprocessOptions<double> adapt_preprocessing(std::vector<KinFrame<double>>* frames, double rate_hz,
                                                     bool has_orientation, const calib::PreprocessOptions<double>& base,
                                                     const AdaptOptions& o, PreprocessReport* report) {
  calib::PreprocessOptions<double> po = base;
  const bool sg = base.differentiator == calib::Differentiator::kSavitzkyGolay;
  if (!has_orientation) {
    report->window_note = "criterion needs orientations (model (13)); the default window is used";
    report->offset_note = "not estimated: needs orientations";
  } else if (!sg) {
    report->window_note = "five-point differentiator: no window to choose";
  }
  const bool choose = o.choose_window && has_orientation && sg;
  if (choose) {
    po.sg_window_s = choose_window(*frames, rate_hz, base, o, report);
  }
  if (o.estimate_time_offsets && has_orientation) {
    calib::PreprocessOptions<double> search = po;
    search.output_rate_hz = 0.0;
    report->offset_a = search_offset(*frames, rate_hz, index(ImuId::kA), search, o);
    report->offset_c = search_offset(*frames, rate_hz, index(ImuId::kC), search, o);
    bool shifted = false;
    for (auto* s : {&report->offset_a, &report->offset_c}) {
      if (s->estimated && !s->at_bound && s->offset_s != 0.0) {
        shifted = true;
      }
    }
    if (report->offset_a.estimated && !report->offset_a.at_bound) {
      shift_imu_samples(frames, index(ImuId::kA), report->offset_a.offset_s, rate_hz);
    } else {
      report->offset_a.offset_s = 0.0;
    }
    if (report->offset_c.estimated && !report->offset_c.at_bound) {
      shift_imu_samples(frames, index(ImuId::kC), report->offset_c.offset_s, rate_hz);
    } else {
      report->offset_c.offset_s = 0.0;
    }
    if (shifted && choose) {
      po.sg_window_s = choose_window(*frames, rate_hz, base, o, report);  // again, on the aligned samples
    }
  } else if (o.estimate_time_offsets && report->offset_note.empty()) {
    report->offset_note = "not estimated";
  } else if (!o.estimate_time_offsets) {
    report->offset_note = "off";
  }
  report->window_s = po.sg_window_s;
  return po;
}

}  // namespace legcal::host
