#include "legcal/datasets/broad.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>

#include <matio.h>

namespace legcal::datasets {

namespace {

struct MatCloser {
  void operator()(mat_t* m) const { Mat_Close(m); }
};
struct VarFreer {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using MatFile = std::unique_ptr<mat_t, MatCloser>;
using MatVar = std::unique_ptr<matvar_t, VarFreer>;

/// Reads a real 2-D variable as rows x cols doubles (row-major); MAT stores column-major.
Expected<std::vector<double>, std::string> read_matrix(mat_t* mat, const char* name, std::size_t cols,
                                                       std::size_t* rows) {
  const MatVar var(Mat_VarRead(mat, name));
  if (!var) {
    return make_unexpected(std::string("no variable '") + name + "'");
  }
  if (var->rank != 2 || var->isComplex != 0 || var->dims[1] != cols) {
    return make_unexpected(std::string("variable '") + name + "' is not a real N x " + std::to_string(cols) +
                           " matrix");
  }
  const std::size_t n = var->dims[0];
  std::vector<double> out(n * cols);
  auto get = [&](std::size_t k) -> double {
    switch (var->class_type) {
      case MAT_C_DOUBLE: return static_cast<const double*>(var->data)[k];
      case MAT_C_SINGLE: return static_cast<double>(static_cast<const float*>(var->data)[k]);
      case MAT_C_UINT8: return static_cast<double>(static_cast<const std::uint8_t*>(var->data)[k]);
      case MAT_C_INT8: return static_cast<double>(static_cast<const std::int8_t*>(var->data)[k]);
      case MAT_C_INT32: return static_cast<double>(static_cast<const std::int32_t*>(var->data)[k]);
      default: return std::numeric_limits<double>::quiet_NaN();
    }
  };
  if (var->class_type != MAT_C_DOUBLE && var->class_type != MAT_C_SINGLE && var->class_type != MAT_C_UINT8 &&
      var->class_type != MAT_C_INT8 && var->class_type != MAT_C_INT32) {
    return make_unexpected(std::string("variable '") + name + "' has an unsupported numeric class");
  }
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < cols; ++c) {
      out[r * cols + c] = get(c * n + r);
    }
  }
  *rows = n;
  return out;
}

template <std::size_t N>
std::vector<std::array<double, N>> to_rows(const std::vector<double>& flat) {
  std::vector<std::array<double, N>> out(flat.size() / N);
  for (std::size_t i = 0; i < out.size(); ++i) {
    for (std::size_t c = 0; c < N; ++c) {
      out[i][c] = flat[i * N + c];
    }
  }
  return out;
}

}  // namespace

Expected<BroadTrial, std::string> read_broad_trial(const std::string& path) {
  const MatFile mat(Mat_Open(path.c_str(), MAT_ACC_RDONLY));
  if (!mat) {
    return make_unexpected("cannot open MAT file '" + path + "'");
  }
  BroadTrial t;
  t.name = std::filesystem::path(path).stem().string();
  std::size_t n_gyr = 0;
  std::size_t n_acc = 0;
  std::size_t n_mag = 0;
  std::size_t n_q = 0;
  std::size_t n_mov = 0;
  std::size_t n_rate = 0;
  const auto gyr = read_matrix(mat.get(), "imu_gyr", 3, &n_gyr);
  const auto acc = read_matrix(mat.get(), "imu_acc", 3, &n_acc);
  const auto mag = read_matrix(mat.get(), "imu_mag", 3, &n_mag);
  const auto q = read_matrix(mat.get(), "opt_quat", 4, &n_q);
  const auto mov = read_matrix(mat.get(), "movement", 1, &n_mov);
  const auto rate = read_matrix(mat.get(), "sampling_rate", 1, &n_rate);
  for (const auto* r : {&gyr, &acc, &mag, &q, &mov, &rate}) {
    if (!*r) {
      return make_unexpected(path + ": " + r->error());
    }
  }
  if (n_acc != n_gyr || n_mag != n_gyr || n_q != n_gyr || n_mov != n_gyr || n_rate != 1 || n_gyr < 2) {
    return make_unexpected(path + ": variables have inconsistent lengths");
  }
  t.rate_hz = (*rate)[0];
  if (!(t.rate_hz > 0.0)) {
    return make_unexpected(path + ": sampling_rate is not positive");
  }
  t.gyr_rad_s = to_rows<3>(*gyr);
  t.acc_mps2 = to_rows<3>(*acc);
  t.mag_ut = to_rows<3>(*mag);
  t.opt_quat_wxyz = to_rows<4>(*q);
  t.movement.resize(n_mov);
  for (std::size_t i = 0; i < n_mov; ++i) {
    t.movement[i] = (*mov)[i] > 0.5;
  }
  return t;
}

Expected<std::vector<std::string>, std::string> list_broad_trials(const std::string& dir) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) {
    return make_unexpected("BROAD folder '" + dir +
                           "' does not exist (give --broad DIR: the folder with BROAD's .mat trials)");
  }
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && e.path().extension() == ".mat") {
      files.push_back(e.path().string());
    }
  }
  if (files.empty()) {
    return make_unexpected("BROAD folder '" + dir + "' holds no .mat trials");
  }
  std::sort(files.begin(), files.end());
  return files;
}

OrientationErrors broad_errors(const std::vector<std::array<double, 4>>& q_est_wxyz,
                               const std::vector<std::array<double, 4>>& q_ref_wxyz,
                               const std::vector<bool>& movement) {
  double sum_total = 0.0;
  double sum_heading = 0.0;
  double sum_incl = 0.0;
  std::size_t n = 0;
  const std::size_t count = std::min({q_est_wxyz.size(), q_ref_wxyz.size(), movement.size()});
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  for (std::size_t i = 0; i < count; ++i) {
    const auto& r = q_ref_wxyz[i];
    if (!movement[i] || !std::isfinite(r[0]) || !std::isfinite(r[1]) || !std::isfinite(r[2]) || !std::isfinite(r[3])) {
      continue;
    }
    const auto& a = q_est_wxyz[i];
    const Eigen::Quaterniond qe(a[0], a[1], a[2], a[3]);
    const Eigen::Quaterniond qr(r[0], r[1], r[2], r[3]);
    const Eigen::Quaterniond e = qe.normalized() * qr.normalized().conjugate();
    const double w = std::abs(e.w());
    const double z = std::abs(e.z());
    const double total = 2.0 * std::acos(std::min(w, 1.0));
    const double heading = 2.0 * std::atan2(z, w);
    const double incl = 2.0 * std::acos(std::min(std::sqrt(w * w + z * z), 1.0));
    sum_total += total * total;
    sum_heading += heading * heading;
    sum_incl += incl * incl;
    ++n;
  }
  OrientationErrors out;
  out.samples = n;
  if (n > 0) {
    const double dn = static_cast<double>(n);
    out.total_deg = kDeg * std::sqrt(sum_total / dn);
    out.heading_deg = kDeg * std::sqrt(sum_heading / dn);
    out.inclination_deg = kDeg * std::sqrt(sum_incl / dn);
  }
  return out;
}

std::vector<std::array<double, 4>> run_filter(const BroadTrial& trial, const fusion::Params<float>& params,
                                              host::FusionMode mode) {
  std::vector<std::array<double, 4>> out(trial.size(), {1.0, 0.0, 0.0, 0.0});
  auto made = fusion::OrientationFilter<float>::make(params, static_cast<float>(1.0 / trial.rate_hz));
  if (!made) {
    return out;
  }
  fusion::OrientationFilter<float>& f = *made;
  auto v3 = [](const std::array<double, 3>& a) {
    return Vec3<float>(static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2]));
  };
  for (std::size_t i = 0; i < trial.size(); ++i) {
    const auto r = mode == host::FusionMode::k9d
                       ? f.update(v3(trial.gyr_rad_s[i]), v3(trial.acc_mps2[i]), v3(trial.mag_ut[i]))
                       : f.update(v3(trial.gyr_rad_s[i]), v3(trial.acc_mps2[i]));
    static_cast<void>(r);  // a skipped (non-finite) sample keeps the previous orientation, which is the output
    const Quat<float> q = mode == host::FusionMode::k9d ? f.quat_9d() : f.quat_6d();
    out[i] = {static_cast<double>(q.w()), static_cast<double>(q.x()), static_cast<double>(q.y()),
              static_cast<double>(q.z())};
  }
  return out;
}

}  // namespace legcal::datasets
