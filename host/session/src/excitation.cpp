#include "legcal/session/excitation.hpp"

#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>

#include "legcal/calib/problems.hpp"
#include "legcal/calib/uncertainty.hpp"
#include "legcal/kinematics/kinematics.hpp"
#include "legcal/models/relative.hpp"

namespace legcal::session {
namespace {

constexpr double kMinRate_rad_s = 0.3;  // below this RMS a joint is taken as not moving
constexpr double kMinSpread = 0.05;     // second/first scatter eigenvalue: below it, one axis only
constexpr double kHingeFraction = 0.9;  // the solver's hinge test (README: 90 % of the relative rate)

std::string direction_text(const VecN<double, 6>& v, int first_param) {
  std::string s;
  for (int i = 0; i < 6; ++i) {
    if (std::fabs(v(i)) >= 0.3) {
      char buf[32];
      std::snprintf(buf, sizeof(buf), "%s%s %+.2f", s.empty() ? "" : " ",
                    kLeverArmParamNames[static_cast<std::size_t>(first_param + i)], v(i));
      s += buf;
    }
  }
  return s;
}

}  // namespace

void ExcitationMeter::reset() noexcept {
  *this = ExcitationMeter(target_, reference_std_m_);
}

void ExcitationMeter::add(double t_s, const std::array<io::ImuRow, io::kImuCount>& row) noexcept {
  KinFrame<double> f;
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    const io::ImuRow& r = row[s];
    f.imu[s].acc_mps2 = Vec3<double>(r.acc_mps2[0], r.acc_mps2[1], r.acc_mps2[2]);
    f.imu[s].gyr_rad_s = Vec3<double>(r.gyr_rad_s[0], r.gyr_rad_s[1], r.gyr_rad_s[2]);
    f.imu[s].q_gs = Quat<double>(r.quat_wxyz[0], r.quat_wxyz[1], r.quat_wxyz[2], r.quat_wxyz[3]).normalized();
  }
  ++samples_;
  if (have_ == 2) {
    // Central difference at the middle sample; then that sample enters the normal equations.
    KinFrame<double>& mid = prev_[1];
    const double dt = t_s - t_[0];
    if (dt > 0.0) {
      for (std::size_t s = 0; s < io::kImuCount; ++s) {
        mid.imu[s].alpha_rad_s2 = (f.imu[s].gyr_rad_s - prev_[0].imu[s].gyr_rad_s) / dt;
      }
      accumulate(mid, t_[1]);
    }
    prev_[0] = prev_[1];
    t_[0] = t_[1];
    prev_[1] = f;
    t_[1] = t_s;
    return;
  }
  prev_[static_cast<std::size_t>(have_)] = f;
  t_[static_cast<std::size_t>(have_)] = t_s;
  ++have_;
}

void ExcitationMeter::accumulate(const KinFrame<double>& f, double t_s) {
  const calib::RelativeLinearNormals<double> n =
      calib::accumulate_relative_linear<double>(Span<const KinFrame<double>>(&f, 1));
  const double block_s = calib::UncertaintyOptions<double>().block_s;
  const auto block = static_cast<std::size_t>(std::max(0.0, t_s) / block_s);
  for (JointSums* j : {&hip_, &knee_}) {
    if (j->blocks.size() <= block) {
      j->blocks.resize(block + 1);
    }
  }
  hip_.blocks[block].mtm += n.hip.mtm;
  hip_.blocks[block].mtb += n.hip.mtb;
  knee_.blocks[block].mtm += n.knee.mtm;
  knee_.blocks[block].mtb += n.knee.mtb;
  hip_.mtm += n.hip.mtm;
  hip_.mtb += n.hip.mtb;
  hip_.rows += n.hip.rows;
  knee_.mtm += n.knee.mtm;
  knee_.mtb += n.knee.mtb;
  knee_.rows += n.knee.rows;
  const Mat3<double> r_ab = kinematics::relative_rotation(f[ImuId::kA].q_gs, f[ImuId::kB].q_gs);
  const Mat3<double> r_cb = kinematics::relative_rotation(f[ImuId::kC].q_gs, f[ImuId::kB].q_gs);
  hip_.btb += models::relative_rhs(f[ImuId::kA], f[ImuId::kB], r_ab).squaredNorm();
  knee_.btb += models::relative_rhs(f[ImuId::kC], f[ImuId::kB], r_cb).squaredNorm();
  // Relative rates: hip in B (B's rate minus A's, both in B), knee in B and in C.
  const Vec3<double> w_a = f[ImuId::kA].gyr_rad_s;
  const Vec3<double> w_b = f[ImuId::kB].gyr_rad_s;
  const Vec3<double> w_c = f[ImuId::kC].gyr_rad_s;
  const Vec3<double> hip_rel_b = w_b - r_ab.transpose() * w_a;
  const Vec3<double> knee_rel_b = r_cb.transpose() * w_c - w_b;
  const Vec3<double> knee_rel_c = w_c - r_cb * w_b;
  hip_.rate_scatter += hip_rel_b * hip_rel_b.transpose();
  knee_.rate_scatter += knee_rel_b * knee_rel_b.transpose();
  knee_scatter_c_ += knee_rel_c * knee_rel_c.transpose();
  pelvis_rate_sq_ += w_a.squaredNorm();
}

JointExcitation ExcitationMeter::evaluate_joint(const JointSums& j, bool is_knee, bool hinge,
                                                const Vec3<double>& axis_b, const Vec3<double>& axis_c) const {
  JointExcitation out;
  const double frames = static_cast<double>(j.rows / 3);
  if (frames < 10.0) {
    out.hint = is_knee ? "bend and straighten the knee" : "swing the leg at the hip";
    return out;
  }
  out.rms_rate_rad_s = std::sqrt(j.rate_scatter.trace() / frames);
  const Eigen::SelfAdjointEigenSolver<Mat3<double>> rs(j.rate_scatter, Eigen::EigenvaluesOnly);
  out.axis_spread = rs.eigenvalues()(2) > 0.0 ? rs.eigenvalues()(1) / rs.eigenvalues()(2) : 0.0;

  const Eigen::SelfAdjointEigenSolver<MatN<double, 6>> es(j.mtm);
  const VecN<double, 6> ev = es.eigenvalues();
  // Closed-form solution: the blocks' scores are taken at it.
  VecN<double, 6> x = VecN<double, 6>::Zero();
  const double tol = ev(5) * 1e-12;
  const VecN<double, 6> c = es.eigenvectors().transpose() * j.mtb;
  for (int i = 0; i < 6; ++i) {
    if (ev(i) > tol) {
      x += es.eigenvectors().col(i) * (c(i) / ev(i));
    }
  }
  int weakest = 0;
  if (is_knee && hinge) {
    const VecN<double, 6> v = es.eigenvectors().col(0);
    const double overlap = std::pow(v.head<3>().dot(axis_b), 2) + std::pow(v.tail<3>().dot(axis_c), 2);
    if (overlap > 0.8) {
      weakest = 1;  // the hinge's along-axis direction: unobservable by nature, fixed by the convention
    }
  }
  // The gate's sigma (calib/uncertainty.hpp): block-score scatter and model floor; the hinge's
  // along-axis direction left out as the convention does.
  const calib::UncertaintyOptions<double> uo;
  MatN<double, 6> pinv = MatN<double, 6>::Zero();
  for (int i = 0; i < 6; ++i) {
    if (ev(i) > tol && !(i == 0 && weakest == 1)) {
      pinv += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose() / ev(i);
    }
  }
  MatN<double, 6> scatter = MatN<double, 6>::Zero();
  int g = 0;
  for (const Block& b : j.blocks) {
    if (b.mtm.trace() <= 0.0) {
      continue;
    }
    const VecN<double, 6> cb = pinv * (b.mtm * x - b.mtb);
    scatter += cb * cb.transpose();
    ++g;
  }
  double worst_var = std::numeric_limits<double>::infinity();
  if (g >= uo.min_blocks) {
    // The coherent-misfit term is left out: the closed form's misfit includes the accelerometer biases and
    // orientation errors the solver's sensor-error model absorbs, and would make the meter far more pessimistic
    // than the gate.
    MatN<double, 6> cov =
        calib::sandwich_scale(g, uo) * scatter * (static_cast<double>(g) / (static_cast<double>(g) - 1.0));
    cov.diagonal().array() += uo.model_floor_m * uo.model_floor_m;
    if (weakest == 1) {
      const VecN<double, 6> along = es.eigenvectors().col(0);
      cov -= uo.model_floor_m * uo.model_floor_m * along * along.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<MatN<double, 6>> cs(cov, Eigen::EigenvaluesOnly);
    worst_var = cs.eigenvalues()(5);
  }
  out.worst_2sigma_m = 2.0 * std::sqrt(worst_var);
  out.score = std::isfinite(worst_var) ? std::min(1.0, reference_std_m_ / out.worst_2sigma_m) : 0.0;
  out.sufficient = out.score >= target_;
  const int first = is_knee ? 6 : 0;
  out.weakest = direction_text(es.eigenvectors().col(weakest), first);
  if (out.sufficient) {
    return out;
  }
  const VecN<double, 6> w = es.eigenvectors().col(weakest);
  if (!is_knee) {
    const double pelvis_rms = std::sqrt(pelvis_rate_sq_ / frames);
    if (out.rms_rate_rad_s < kMinRate_rad_s) {
      out.hint = "swing the leg at the hip: forward and back, then sideways";
    } else if (out.axis_spread < kMinSpread) {
      out.hint = "the hip moved about one axis only: add sideways leg swings and leg circles";
    } else if (w.head<3>().squaredNorm() > 0.5 && pelvis_rms < 2.0 * kMinRate_rad_s) {
      out.hint = "move the pelvis too: walk, turn on the spot, tilt the hips";
    } else {
      out.hint = "keep moving the hip: faster swings and leg circles";
    }
  } else {
    if (out.rms_rate_rad_s < kMinRate_rad_s) {
      out.hint = "bend and straighten the knee: squats, knee lifts, kicks";
    } else if (w.head<3>().squaredNorm() > 0.5) {
      out.hint = "move the thigh while bending the knee: walking, high knees";
    } else {
      out.hint = "bend the knee faster and further: kicks, jogging on the spot";
    }
  }
  return out;
}

ExcitationReport ExcitationMeter::evaluate() const {
  ExcitationReport r;
  r.available = true;
  r.samples = samples_;
  const Eigen::SelfAdjointEigenSolver<Mat3<double>> kb(knee_.rate_scatter);
  const Eigen::SelfAdjointEigenSolver<Mat3<double>> kc(knee_scatter_c_);
  const double trace = knee_.rate_scatter.trace();
  r.knee_hinge_fraction = trace > 0.0 ? kb.eigenvalues()(2) / trace : 0.0;
  r.knee_hinge = r.knee_hinge_fraction >= kHingeFraction;
  r.hip = evaluate_joint(hip_, false, false, Vec3<double>::Zero(), Vec3<double>::Zero());
  r.knee = evaluate_joint(knee_, true, r.knee_hinge, kb.eigenvectors().col(2), kc.eigenvectors().col(2));
  return r;
}

}  // namespace legcal::session
