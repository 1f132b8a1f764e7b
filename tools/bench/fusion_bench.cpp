// legcal_fusion_bench: cost of the hub's orientation filter per update (float, 9D and 6D) and of the host window
// smoother plus the calibration solve on a 30 s window at 100 Hz (simulated walking, consumer MEMS, 9D).
#include <vector>

#include <benchmark/benchmark.h>

#include "legcal/fusion/fusion.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/host/smoother.hpp"
#include "legcal/sim/presets.hpp"
#include "legcal/sim/simulator.hpp"

namespace {

using namespace legcal;

const sim::SimOutput& window() {
  static const sim::SimOutput out = [] {
    sim::SimConfig c;
    c.motion = sim::Motion::kWalk;
    c.seed = 5;
    c.duration_s = 30.0;
    c.rate_hz = 100.0;
    sim::apply_realistic(&c);
    return sim::simulate(c);
  }();
  return out;
}

void filter_update(benchmark::State& state, bool nine_d) {
  const io::Recording& rec = window().rec;
  std::vector<Vec3<float>> gyr, acc, mag;
  for (const auto& row : rec.rows) {
    const io::ImuRow& r = row[2];  // the shank: the fastest motion
    gyr.emplace_back(Vec3<double>(r.gyr_rad_s[0], r.gyr_rad_s[1], r.gyr_rad_s[2]).cast<float>());
    acc.emplace_back(Vec3<double>(r.acc_mps2[0], r.acc_mps2[1], r.acc_mps2[2]).cast<float>());
    mag.emplace_back(Vec3<double>(r.mag_ut[0], r.mag_ut[1], r.mag_ut[2]).cast<float>());
  }
  auto f = *fusion::OrientationFilter<float>::make(fusion::Params<float>{}, 0.01F);
  std::size_t i = 0;
  for (auto _ : state) {
    const auto r = nine_d ? f.update(gyr[i], acc[i], mag[i]) : f.update(gyr[i], acc[i]);
    benchmark::DoNotOptimize(r);
    Quat<float> q = nine_d ? f.quat_9d() : f.quat_6d();
    benchmark::DoNotOptimize(q);
    i = i + 1 == gyr.size() ? 0 : i + 1;
  }
}

void BM_FilterUpdate9D(benchmark::State& state) {
  filter_update(state, true);
}
void BM_FilterUpdate6D(benchmark::State& state) {
  filter_update(state, false);
}
BENCHMARK(BM_FilterUpdate9D);
BENCHMARK(BM_FilterUpdate6D);

void BM_Smooth30sWindow(benchmark::State& state) {
  const fusion::Params<double> p = host::params_double(fusion::Params<float>{});
  for (auto _ : state) {
    io::Recording rec = window().rec;
    auto r = host::smooth_recording(&rec, p);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Smooth30sWindow)->Unit(benchmark::kMillisecond);

void BM_SmoothAndSolve30sWindow(benchmark::State& state) {
  host::PipelineOptions<double> o;
  o.orientation = host::OrientationSource::kSmoothed;
  for (auto _ : state) {
    auto r = host::run_pipeline<double>(window().rec, o);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_SmoothAndSolve30sWindow)->Unit(benchmark::kMillisecond);

void BM_Solve30sWindowRecordingOrientations(benchmark::State& state) {
  host::PipelineOptions<double> o;
  o.orientation = host::OrientationSource::kRecording;
  for (auto _ : state) {
    auto r = host::run_pipeline<double>(window().rec, o);
    benchmark::DoNotOptimize(r);
  }
}
BENCHMARK(BM_Solve30sWindowRecordingOrientations)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
