// From raw samples to model inputs: angular acceleration from the gyro, optional matched smoothing of gyro and
// accelerometer, optional decimation behind an anti-alias low-pass. Batch form, zero phase (centred kernels);
// edge samples without a full kernel are dropped. Writes into a caller-provided buffer: nothing is allocated.
#pragma once

#include <cstdint>

#include "legcal/kinematics/differentiator.hpp"
#include "legcal/util/span.hpp"

namespace legcal::calib {

enum class Differentiator : std::uint8_t {
  kFivePoint,      ///< the paper's third-order difference: exact on smooth data, amplifies gyro noise
  kSavitzkyGolay,  ///< local polynomial fit: low noise, tiny bias on the slow motion of a calibration
};

template <typename S>
struct PreprocessOptions {
  Differentiator differentiator = Differentiator::kSavitzkyGolay;
  S sg_window_s = S(0.15);  ///< Savitzky-Golay window; 0.15 s at order 3 passes calibration motion (< 3 Hz)
  int sg_order = 3;
  /// Pass gyro and accelerometer through the Savitzky-Golay smoother too, so that w, alpha and a in the model
  /// describe the same (filtered) motion.
  bool smooth_signals = true;
  S output_rate_hz = S(0);  ///< 0 keeps the input rate; otherwise the input rate divided by an integer
};

enum class PreprocessError : std::uint8_t { kBadRate, kBadFilter, kTooFewSamples, kOutputTooSmall };

[[nodiscard]] constexpr const char* to_string(PreprocessError e) noexcept {
  switch (e) {
    case PreprocessError::kBadRate: return "output rate must divide the input rate";
    case PreprocessError::kBadFilter: return "filter window or order out of range";
    case PreprocessError::kTooFewSamples: return "too few samples for the filter windows";
    case PreprocessError::kOutputTooSmall: return "output buffer too small";
  }
  return "unknown";
}

/// Upper bound of output frames for an input length (use it to size the output buffer).
[[nodiscard]] constexpr std::size_t preprocess_max_output(std::size_t input_count) noexcept {
  return input_count;
}

/// The longest Savitzky-Golay half-width preprocess() takes: 0.5 s at 400 Hz is 100 samples a side.
inline constexpr int kMaxSgHalfWidth = 128;

/// Output frame j of preprocess() is centred on input sample margin + j * factor.
struct PreprocessLayout {
  int margin = 0;
  int factor = 1;
};

/// The layout preprocess() will use, or the error it will return for these options (before looking at data).
template <typename S>
[[nodiscard]] Expected<PreprocessLayout, PreprocessError> preprocess_layout(S rate_hz,
                                                                            const PreprocessOptions<S>& opt) noexcept {
  if (!(rate_hz > S(0))) {
    return make_unexpected(PreprocessError::kBadRate);
  }
  const S h_s = S(1) / rate_hz;
  PreprocessLayout l;
  if (opt.output_rate_hz > S(0)) {
    const S ratio = rate_hz / opt.output_rate_hz;
    l.factor = static_cast<int>(ratio + S(0.5));
    if (l.factor < 1 || std::abs(ratio - S(l.factor)) > S(1e-3) * ratio) {
      return make_unexpected(PreprocessError::kBadRate);
    }
  }
  int diff_half = 2;
  if (opt.differentiator == Differentiator::kSavitzkyGolay) {
    using Sg = kinematics::SavitzkyGolay<S, kMaxSgHalfWidth>;
    const int m = Sg::half_width_for(opt.sg_window_s, h_s);
    if (m > kMaxSgHalfWidth || opt.sg_order < 1 || opt.sg_order >= 2 * m + 1) {
      return make_unexpected(PreprocessError::kBadFilter);
    }
    diff_half = m;
  }
  int fir_half = 0;
  if (l.factor > 1) {
    fir_half = 10 * l.factor < 128 ? 10 * l.factor : 128;
  }
  l.margin = diff_half + fir_half;
  return l;
}

/// Returns the number of frames written to out. in[i].alpha_rad_s2 is ignored.
template <typename S>
[[nodiscard]] Expected<std::size_t, PreprocessError> preprocess(Span<const KinFrame<S>> in, S rate_hz,
                                                                const PreprocessOptions<S>& opt,
                                                                Span<KinFrame<S>> out) noexcept {
  if (!(rate_hz > S(0))) {
    return make_unexpected(PreprocessError::kBadRate);
  }
  const S h_s = S(1) / rate_hz;
  int factor = 1;
  if (opt.output_rate_hz > S(0)) {
    const S ratio = rate_hz / opt.output_rate_hz;
    factor = static_cast<int>(ratio + S(0.5));
    if (factor < 1 || std::abs(ratio - S(factor)) > S(1e-3) * ratio) {
      return make_unexpected(PreprocessError::kBadRate);
    }
  }
  using Sg = kinematics::SavitzkyGolay<S, kMaxSgHalfWidth>;
  const bool use_sg = opt.differentiator == Differentiator::kSavitzkyGolay;
  const auto sg = Sg::make(use_sg ? Sg::half_width_for(opt.sg_window_s, h_s) : 2, opt.sg_order, h_s);
  if (use_sg && !sg) {
    return make_unexpected(PreprocessError::kBadFilter);
  }
  const int diff_half = use_sg ? sg->half_width() : 2;

  // Anti-alias: -6 dB at 80 % of the new Nyquist frequency; 10 taps per decimation step on each side give a
  // Blackman transition about a quarter of the new rate wide, so what folds back lands above the motion band.
  using Fir = kinematics::LowPassFir<S, 128>;
  Expected<Fir, kinematics::FilterError> fir = make_unexpected(kinematics::FilterError::kBadStep);
  int fir_half = 0;
  if (factor > 1) {
    fir = Fir::make(S(0.4) * rate_hz / S(factor), rate_hz, 10 * factor < 128 ? 10 * factor : 128);
    if (!fir) {
      return make_unexpected(PreprocessError::kBadFilter);
    }
    fir_half = fir->half_taps();
  }
  const std::ptrdiff_t margin = diff_half + fir_half;
  const auto n = static_cast<std::ptrdiff_t>(in.size());
  if (n < 2 * margin + 1) {
    return make_unexpected(PreprocessError::kTooFewSamples);
  }

  // Per-sample filtered values at full rate, computed on demand (no intermediate buffers).
  auto filtered = [&](std::ptrdiff_t c, std::size_t imu, Vec3<S>* acc, Vec3<S>* gyr, Vec3<S>* alpha) {
    auto get_gyr = [&](std::ptrdiff_t i) -> const Vec3<S>& {
      return in[static_cast<std::size_t>(i)].imu[imu].gyr_rad_s;
    };
    auto get_acc = [&](std::ptrdiff_t i) -> const Vec3<S>& {
      return in[static_cast<std::size_t>(i)].imu[imu].acc_mps2;
    };
    if (use_sg) {
      sg->apply(get_gyr, c, opt.smooth_signals ? gyr : nullptr, alpha);
      if (opt.smooth_signals) {
        sg->apply(get_acc, c, acc, static_cast<Vec3<S>*>(nullptr));
      } else {
        *gyr = get_gyr(c);
        *acc = get_acc(c);
      }
    } else {
      *alpha = kinematics::five_point_derivative(get_gyr(c - 2), get_gyr(c - 1), get_gyr(c + 1), get_gyr(c + 2), h_s);
      *gyr = get_gyr(c);
      *acc = get_acc(c);
    }
  };

  std::size_t written = 0;
  for (std::ptrdiff_t c = margin; c < n - margin; c += factor) {
    if (written >= out.size()) {
      return make_unexpected(PreprocessError::kOutputTooSmall);
    }
    KinFrame<S>& o = out[written];
    for (std::size_t s = 0; s < kImuCount; ++s) {
      ImuKin<S>& dst = o.imu[s];
      if (factor == 1) {
        filtered(c, s, &dst.acc_mps2, &dst.gyr_rad_s, &dst.alpha_rad_s2);
      } else {
        Vec3<S> acc_sum = Vec3<S>::Zero();
        Vec3<S> gyr_sum = Vec3<S>::Zero();
        Vec3<S> alpha_sum = Vec3<S>::Zero();
        for (int k = -fir_half; k <= fir_half; ++k) {
          Vec3<S> a;
          Vec3<S> g;
          Vec3<S> al;
          filtered(c + k, s, &a, &g, &al);
          const S w = fir->weight(k);
          acc_sum += w * a;
          gyr_sum += w * g;
          alpha_sum += w * al;
        }
        dst.acc_mps2 = acc_sum;
        dst.gyr_rad_s = gyr_sum;
        dst.alpha_rad_s2 = alpha_sum;
      }
      dst.q_gs = in[static_cast<std::size_t>(c)].imu[s].q_gs;
    }
    ++written;
  }
  return written;
}

}  // namespace legcal::calib
