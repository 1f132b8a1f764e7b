// Proves that the solver, the preprocessing, the whole calibration pipeline and the protocol codecs of common/
// never touch the heap: every allocation aborts while the guard is armed. Inputs are made (with allocation)
// before arming.
#include <cstdio>
#include <cstdlib>
#include <new>
#include <vector>

#include "legcal/calib/calibrate.hpp"
#include "legcal/calib/preprocess.hpp"
#include "legcal/fusion/fusion.hpp"
#include "legcal/host/calibration.hpp"
#include "legcal/proto/can.hpp"
#include "legcal/proto/hid.hpp"
#include "legcal/proto/record.hpp"
#include "legcal/sim/simulator.hpp"

// GCC says __SANITIZE_ADDRESS__, clang says __has_feature(address_sanitizer).
#if defined(LEGCAL_UNDER_ASAN)
#define LEGCAL_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define LEGCAL_UNDER_ASAN 1
#endif
#endif

namespace {
bool g_armed = false;
[[noreturn]] void heap_used(const char* what) {
  std::fputs(what, stderr);
  std::fputs(" while the no-heap guard was armed\n", stderr);
  std::abort();
}
}  // namespace

#if defined(LEGCAL_UNDER_ASAN)
// Under ASan malloc belongs to the sanitizer runtime; its allocation hook sees every malloc and operator new.
extern "C" {
// Declared by the sanitizer runtime (sanitizer/allocator_interface.h, which GCC does not install).
int __sanitizer_install_malloc_and_free_hooks(void (*malloc_hook)(const volatile void*, std::size_t),
                                              void (*free_hook)(const volatile void*));
static void on_malloc(const volatile void* /*ptr*/, std::size_t /*size*/) {
  if (g_armed) {
    heap_used("malloc/new");
  }
}
static void on_free(const volatile void* /*ptr*/) {}
}
static const int kHooks = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
#else
extern "C" void* __libc_malloc(std::size_t);  // NOLINT(bugprone-reserved-identifier)
extern "C" void* malloc(std::size_t size) {   // NOLINT
  if (g_armed) {
    heap_used("malloc");
  }
  return __libc_malloc(size);
}
void* operator new(std::size_t size) {
  if (g_armed) {
    heap_used("operator new");
  }
  void* p = __libc_malloc(size);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  return p;
}
void* operator new[](std::size_t size) {
  return operator new(size);
}
#endif

// Every codec of common/proto once: frame, HID reports, CAN segmentation and reassembly, recording records.
// Returns the number of failures.
int run_codecs() {
  using namespace legcal;
  using namespace legcal::proto;
  int failures = 0;
  SampleFrame s;
  s.sample_seq = 5;
  s.imu[1].acc_mps2 = {1.0F, 2.0F, 9.81F};
  std::array<std::uint8_t, kMaxFrameSize> frame{};
  const auto n = encode_frame(s, 1, Span<std::uint8_t>(frame));
  failures += n ? 0 : 1;
  if (!n) {
    return failures;
  }
  const Span<const std::uint8_t> f(frame.data(), *n);
  int decoded = 0;
  std::array<std::uint8_t, 4 * kHidReportSize> reports{};
  const auto nr = encode_hid_reports(kHidReportIdIn, f, Span<std::uint8_t>(reports));
  HidReportDecoder hid(kHidReportIdIn);
  for (std::size_t r = 0; nr && r < *nr; ++r) {
    (void)hid.feed_report(Span<const std::uint8_t>(reports.data() + r * kHidReportSize, kHidReportSize),
                          [&](const PacketView& p) { decoded += decode<SampleFrame>(p) ? 1 : 0; });
  }
  CanReassembler<8> can;
  for (const CanFormat fmt : {CanFormat::kClassic, CanFormat::kFd}) {
    auto seg =
        CanSegmenter::make(f.subspan(kSyncSize, f.size() - kSyncSize),
                           make_can_id(CanPriority::kSample, fmt == CanFormat::kFd ? 4 : 3, Direction::kToHost), fmt);
    CanFrame cf;
    while (seg && seg->next(&cf)) {
      can.push(cf, [&](const CanPacket& p) { decoded += decode<SampleFrame>(p.packet) ? 1 : 0; });
    }
  }
  std::array<std::uint8_t, kMaxRecordSize> rec{};
  const auto nrec = encode_record(7, f, Span<std::uint8_t>(rec));
  if (nrec) {
    (void)scan_records(Span<const std::uint8_t>(rec.data(), *nrec),
                       [&](const RecordView& r) { decoded += parse_frame(r.frame) ? 1 : 0; });
  }
  failures += decoded == 4 ? 0 : 1;
  return failures;
}

int main() {
  using namespace legcal;
  sim::SimConfig c;
  c.duration_s = 20.0;
  c.noise = sim::consumer_mems(100.0);
  const sim::SimOutput out = sim::simulate(c);
  const auto window = host::to_frames<float>(out.rec);
  if (!window) {
    std::fprintf(stderr, "setup failed: %s\n", window.error().c_str());
    return 2;
  }
  std::vector<KinFrame<float>> pre(window->frames.size());
  const Span<const KinFrame<float>> in(window->frames.data(), window->frames.size());
  const Span<KinFrame<float>> out_span(pre.data(), pre.size());
  calib::CalibOptions<float> auto_opt;
  calib::CalibOptions<float> coupled_opt;
  coupled_opt.method = calib::Method::kCoupled;
  calib::CalibOptions<float> seel_opt;
  seel_opt.method = calib::Method::kSeelCorrected;
  calib::PreprocessOptions<float> pp;
  calib::PreprocessOptions<float> pp_decimate;
  pp_decimate.output_rate_hz = 10.0F;

  g_armed = true;
  const auto n = calib::preprocess<float>(in, window->rate_hz, pp, out_span);
  int failures = 0;
  if (n) {
    const Span<const KinFrame<float>> frames(pre.data(), *n);
    const auto a = calib::calibrate<float>(frames, window->rate_hz, true, auto_opt);
    const auto b = calib::calibrate<float>(frames, window->rate_hz, true, coupled_opt);
    const auto s = calib::calibrate<float>(frames, window->rate_hz, true, seel_opt);
    failures += a.ok() ? 0 : 1;
    failures += b.status == calib::CalibStatus::kOk ? 0 : 1;
    failures += s.lever.stacked().allFinite() ? 0 : 1;
  } else {
    failures += 1;
  }
  const auto n10 = calib::preprocess<float>(in, window->rate_hz, pp_decimate, out_span);
  failures += n10 ? 0 : 1;
  // Orientation filter: construction, a 9D and a 6D update loop over every IMU's samples, snapshot and replay.
  for (std::size_t s = 0; s < kImuCount; ++s) {
    auto filter = fusion::OrientationFilter<float>::make(fusion::Params<float>{}, 1.0F / window->rate_hz);
    if (!filter) {
      ++failures;
      continue;
    }
    for (std::size_t i = 0; i < window->frames.size(); ++i) {
      const ImuKin<float>& k = window->frames[i].imu[s];
      const Vec3<float> mag = k.q_gs.conjugate() * Vec3<float>(0.0F, 20.0F, -44.0F);
      failures += filter->update(k.gyr_rad_s, k.acc_mps2, mag) ? 0 : 1;
    }
    const fusion::State<float> snapshot = filter->state();
    for (std::size_t i = 0; i < window->frames.size(); ++i) {
      const ImuKin<float>& k = window->frames[i].imu[s];
      failures += filter->update(k.gyr_rad_s, k.acc_mps2) ? 0 : 1;
    }
    filter->set_state(snapshot);
    failures += filter->quat_9d().coeffs().allFinite() && filter->valid() ? 0 : 1;
  }
  failures += run_codecs();
  g_armed = false;

  std::printf(
      "no-heap run: preprocess + calibrate (auto, coupled, seel-corrected) + decimation + fusion (9D, 6D) + proto "
      "codecs: %s\n",
      failures == 0 ? "ok" : "FAILED");
#if defined(LEGCAL_UNDER_ASAN)
  (void)kHooks;
#endif
  return failures == 0 ? 0 : 1;
}
