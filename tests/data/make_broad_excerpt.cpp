// Writes tests/data/broad_01_28s_48s.bin: trial 01 of BROAD (Laidig et al., Data 2021, CC BY 4.0), seconds 28-48,
// quantised to int16. Layout (little endian): "LCBX", uint32 version 1, uint32 samples, float32 rate_hz, then per
// sample 14 int16: gyr xyz (1e-3 rad/s), acc xyz (1e-3 m/s^2), mag xyz (1e-2 uT), opt_quat wxyz (1/30000,
// -32768 where the optical reference is NaN), movement (0/1). See README.md beside this file for the command.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "legcal/datasets/broad.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_broad_excerpt BROAD/01_undisturbed_slow_rotation_A.mat OUT.bin\n");
    return 2;
  }
  const auto t = legcal::datasets::read_broad_trial(argv[1]);
  if (!t) {
    std::fprintf(stderr, "%s\n", t.error().c_str());
    return 1;
  }
  const auto first = static_cast<std::size_t>(std::lround(28.0 * t->rate_hz));
  const auto last = static_cast<std::size_t>(std::lround(48.0 * t->rate_hz));
  std::vector<std::int16_t> data;
  auto q = [&](double v, double scale) {
    const long r = std::lround(v * scale);
    data.push_back(static_cast<std::int16_t>(r < -32767 ? -32767 : (r > 32767 ? 32767 : r)));
  };
  for (std::size_t i = first; i < last; ++i) {
    for (const double v : t->gyr_rad_s[i]) q(v, 1e3);
    for (const double v : t->acc_mps2[i]) q(v, 1e3);
    for (const double v : t->mag_ut[i]) q(v, 1e2);
    for (const double v : t->opt_quat_wxyz[i]) {
      if (std::isfinite(v)) {
        q(v, 3e4);
      } else {
        data.push_back(INT16_MIN);
      }
    }
    data.push_back(t->movement[i] ? 1 : 0);
  }
  std::FILE* f = std::fopen(argv[2], "wb");
  if (f == nullptr) {
    return 1;
  }
  const std::uint32_t version = 1;
  const auto n = static_cast<std::uint32_t>(last - first);
  const auto rate = static_cast<float>(t->rate_hz);
  std::fwrite("LCBX", 1, 4, f);
  std::fwrite(&version, 4, 1, f);
  std::fwrite(&n, 4, 1, f);
  std::fwrite(&rate, 4, 1, f);
  std::fwrite(data.data(), sizeof(std::int16_t), data.size(), f);
  return std::fclose(f) == 0 ? 0 : 1;
}
