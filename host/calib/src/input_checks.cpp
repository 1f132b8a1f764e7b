#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <iterator>
#include <vector>

#include "legcal/host/calibration.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::host {

namespace {

constexpr double kG_mps2 = 9.80665;
constexpr double kRestRate_rad_s = 0.2;  // below this the IMU is taken as near rest for the gravity check
constexpr std::size_t kMinRestSamples = 20;
// Median |acc| below 0.5 g: in g (it reads 1 at rest, a few in vigorous motion) or gravity removed. Above 10 g:
// some other unit (mg, cm/s^2). Not tighter above: over a window without rest, a shank in vigorous movement has a
// median |acc| past 2 g.
constexpr double kMinGravity_mps2 = 0.5 * kG_mps2;
constexpr double kMaxGravity_mps2 = 10.0 * kG_mps2;
constexpr double kMaxPlausibleRate_rad_s = 40.0;  // 2300 dps: beyond the largest consumer MEMS range
constexpr std::size_t kSaturationMinSamples = 3;
constexpr double kFullScaleTolerance = 0.02;
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// Where a sensor clips: the ranges MEMS parts offer, and the wire's own fixed-point limit (proto kFixedMax).
// A smooth movement can peak at the same value a few times (a quantized, periodic simulation does); it only
// counts as saturation at one of these.
bool near_full_scale(double peak, bool acc) {
  static const double kAccRanges_g[] = {2, 4, 6, 8, 12, 16, 24, 32};
  static const double kGyrRanges_dps[] = {125, 250, 500, 1000, 2000, 4000};
  const double wire =
      static_cast<double>(proto::kFixedMax) * static_cast<double>(acc ? proto::kAccStep_mps2 : proto::kGyrStep_rad_s);
  const auto near = [&](double fs) { return std::abs(peak - fs) <= kFullScaleTolerance * fs; };
  if (near(wire)) {
    return true;
  }
  if (acc) {
    return std::any_of(std::begin(kAccRanges_g), std::end(kAccRanges_g), [&](double g) { return near(g * kG_mps2); });
  }
  return std::any_of(std::begin(kGyrRanges_dps), std::end(kGyrRanges_dps),
                     [&](double d) { return near(d * kDegToRad); });
}

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[320];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

double norm3(const std::array<double, 3>& v) {
  return std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

template <std::size_t N>
bool finite(const std::array<double, N>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double percentile(std::vector<double> v, double p) {
  const auto k = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

Expected<void, std::string> check_recording(const io::Recording& rec) {
  const std::size_t n = rec.size();
  if (n == 0) {
    return make_unexpected(std::string("the window is empty"));
  }
  if (rec.rows.size() != n) {
    return make_unexpected(fmt("%zu times but %zu rows", n, rec.rows.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(rec.t_s[i])) {
      return make_unexpected(fmt("sample %zu: time is not finite", i + 1));
    }
    if (i > 0 && rec.t_s[i] < rec.t_s[i - 1]) {
      return make_unexpected(
          fmt("sample %zu: time goes backwards (%.6f s after %.6f s)", i + 1, rec.t_s[i], rec.t_s[i - 1]));
    }
    if (i > 0 && rec.t_s[i] == rec.t_s[i - 1]) {
      return make_unexpected(fmt("sample %zu: time does not advance (%.6f s twice)", i + 1, rec.t_s[i]));
    }
  }
  const double span_s = rec.t_s[n - 1] - rec.t_s[0];
  if (n > kMaxWindowSamples || span_s > kMaxWindow_s) {
    return make_unexpected(
        fmt("the window is %.0f s and %zu samples: longer than the %.0f s / %zu samples a "
            "calibration takes (cut the movement you want out of the recording)",
            span_s, n, kMaxWindow_s, kMaxWindowSamples));
  }
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    if (!rec.has_imu[s]) {
      continue;
    }
    const char imu = io::kImuLetters[s];
    std::vector<double> acc_norm(n);
    std::vector<double> rate_norm(n);
    std::vector<double> rest_acc;
    for (std::size_t i = 0; i < n; ++i) {
      const io::ImuRow& r = rec.rows[i][s];
      const bool quat_ok = !rec.has_quat[s] || finite(r.quat_wxyz);
      const bool mag_ok = !rec.has_mag[s] || finite(r.mag_ut);
      if (!finite(r.acc_mps2) || !finite(r.gyr_rad_s) || !quat_ok || !mag_ok) {
        return make_unexpected(fmt("sample %zu (t %.3f s): IMU %c has a NaN or Inf", i + 1, rec.t_s[i], imu));
      }
      acc_norm[i] = norm3(r.acc_mps2);
      rate_norm[i] = norm3(r.gyr_rad_s);
      if (rate_norm[i] < kRestRate_rad_s) {
        rest_acc.push_back(acc_norm[i]);
      }
    }
    // At rest |acc| is gravity whatever the orientation; in motion its median is still near it.
    const bool at_rest = rest_acc.size() >= kMinRestSamples;
    const double g = median(at_rest ? rest_acc : acc_norm);
    if (g < kMinGravity_mps2 || g > kMaxGravity_mps2) {
      const bool in_g = g > 0.5 && g < kMinGravity_mps2;
      return make_unexpected(fmt("IMU %c: median |acc| %s is %.3g, not gravity (9.81 m/s^2)%s", imu,
                                 at_rest ? "at rest" : "over the window", g,
                                 in_g ? ": the acceleration looks like it is in g; multiply it by 9.80665"
                                      : ": the acceleration is not in m/s^2 or has gravity removed"));
    }
    const double rate95 = percentile(rate_norm, 0.95);
    if (rate95 > kMaxPlausibleRate_rad_s) {
      return make_unexpected(
          fmt("IMU %c: 5 %% of the samples turn faster than %.0f rad/s (%.0f rad/s): the rate "
              "looks like it is in deg/s; multiply it by pi/180",
              imu, kMaxPlausibleRate_rad_s, rate95));
    }
    for (int sensor = 0; sensor < 2; ++sensor) {
      for (std::size_t axis = 0; axis < 3; ++axis) {
        double peak = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
          const io::ImuRow& r = rec.rows[i][s];
          peak = std::max(peak, std::abs(sensor == 0 ? r.acc_mps2[axis] : r.gyr_rad_s[axis]));
        }
        if (!near_full_scale(peak, sensor == 0)) {
          continue;
        }
        std::size_t at_peak = 0;
        std::size_t first = 0;
        for (std::size_t i = 0; i < n; ++i) {
          const io::ImuRow& r = rec.rows[i][s];
          const double v = std::abs(sensor == 0 ? r.acc_mps2[axis] : r.gyr_rad_s[axis]);
          if (v >= peak * (1.0 - 1e-9)) {
            first = at_peak == 0 ? i : first;
            ++at_peak;
          }
        }
        if (at_peak >= kSaturationMinSamples) {
          return make_unexpected(
              fmt("IMU %c %s_%c: saturated, %zu samples at %.4g %s (first at t %.3f s): the "
                  "sensor's range clipped the movement; record again with a larger range",
                  imu, sensor == 0 ? "acc" : "gyr", "xyz"[axis], at_peak, peak, sensor == 0 ? "m/s^2" : "rad/s",
                  rec.t_s[first]));
        }
      }
    }
  }
  return {};
}

}  // namespace legcal::host
