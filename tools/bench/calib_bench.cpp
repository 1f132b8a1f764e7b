// legcal_calib_bench: the cost of one calibration of a 30 s window at 100 Hz on one core, uncertainty (the
// block-score sandwich) and the gate included: `legcal calibrate --input` from the parsed recording to the verdict.
// The window is the realistic condition's walking at 1.2 m/s with 9D orientations (legcal eval's simulator).
//
//   build/release/bin/legcal_calib_bench --benchmark_min_time=2
#include <benchmark/benchmark.h>

#include "legcal/host/calibration.hpp"
#include "legcal/sim/presets.hpp"
#include "legcal/sim/simulator.hpp"

namespace {

using namespace legcal;

const sim::SimOutput& window_30s() {
  static const sim::SimOutput out = [] {
    sim::SimConfig c;
    c.motion = sim::Motion::kWalk;
    c.speed_mps = 1.2;
    c.seed = 2024;
    c.duration_s = 30.0;
    c.rate_hz = 100.0;
    sim::apply_realistic(&c);
    sim::apply_orientation_source(sim::OrientationSource::k9d, c.duration_s, &c.noise);
    return sim::simulate(c);
  }();
  return out;
}

void BM_Pipeline(benchmark::State& state, calib::Method method) {
  const sim::SimOutput& w = window_30s();
  host::PipelineOptions<double> o;
  o.calib.method = method;
  for (auto _ : state) {
    auto r = host::run_pipeline<double>(w.rec, o);
    benchmark::DoNotOptimize(r);
  }
  state.counters["frames"] = static_cast<double>(w.rec.size());
}

}  // namespace

BENCHMARK_CAPTURE(BM_Pipeline, auto_30s_100Hz, calib::Method::kAuto)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Pipeline, coupled_30s_100Hz, calib::Method::kCoupled)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Pipeline, relative_30s_100Hz, calib::Method::kRelative)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
