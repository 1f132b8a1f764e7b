// Protocol throughput (messages per second, one core) and the link budget arithmetic of hid.hpp and can.hpp.
// The bus-load table is printed first, from the same constexpr bit counts the unit tests check by hand.
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <vector>

#include <benchmark/benchmark.h>

#include "legcal/proto/can.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/hid.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/version.hpp"

namespace {

using namespace legcal;
using namespace legcal::proto;

SampleFrame make_sample(std::uint32_t i) {
  SampleFrame s;
  s.sample_seq = i;
  s.timestamp_us = 5000ULL * i;
  for (std::size_t k = 0; k < kImuCount; ++k) {
    const float x = 0.001F * static_cast<float>(i + k);
    s.imu[k].acc_mps2 = {x, -x, 9.81F};
    s.imu[k].gyr_rad_s = {0.5F * x, 1.0F, -x};
    s.imu[k].mag_ut = {20.0F, -5.0F, 40.0F + x};
    s.imu[k].quat_wxyz = {0.9F, 0.1F, -0.3F, 0.3F};
    s.imu[k].flags = kImuPresent | kImuFusionValid;
  }
  return s;
}

void bm_encode_sample_frame(benchmark::State& state) {
  std::array<std::uint8_t, kMaxFrameSize> buf{};
  const SampleFrame s = make_sample(1);
  std::uint8_t seq = 0;
  for (auto _ : state) {
    auto n = encode_frame(s, seq++, Span<std::uint8_t>(buf));
    benchmark::DoNotOptimize(n);
    benchmark::DoNotOptimize(buf.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(bm_encode_sample_frame);

void bm_decode_sample_frame(benchmark::State& state) {
  std::array<std::uint8_t, kMaxFrameSize> buf{};
  const std::size_t n = *encode_frame(make_sample(1), 0, Span<std::uint8_t>(buf));
  for (auto _ : state) {
    const auto p = parse_frame(Span<const std::uint8_t>(buf.data(), n));
    auto s = decode<SampleFrame>(*p);
    benchmark::DoNotOptimize(s);
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(bm_decode_sample_frame);

// Whole receive path on USB-HID: two reports into the stream decoder, then the SampleFrame decode.
void bm_hid_receive_sample_frame(benchmark::State& state) {
  constexpr std::size_t kFrames = 256;
  std::vector<std::uint8_t> reports;
  for (std::uint32_t i = 0; i < kFrames; ++i) {
    std::array<std::uint8_t, kMaxFrameSize> f{};
    const std::size_t n = *encode_frame(make_sample(i), static_cast<std::uint8_t>(i), Span<std::uint8_t>(f));
    std::array<std::uint8_t, 2 * kHidReportSize> r{};
    (void)encode_hid_reports(kHidReportIdIn, Span<const std::uint8_t>(f.data(), n), Span<std::uint8_t>(r));
    reports.insert(reports.end(), r.begin(), r.end());
  }
  HidReportDecoder dec(kHidReportIdIn);
  std::size_t got = 0;
  for (auto _ : state) {
    for (std::size_t r = 0; r < reports.size(); r += kHidReportSize) {
      (void)dec.feed_report(Span<const std::uint8_t>(reports.data() + r, kHidReportSize), [&](const PacketView& p) {
        const auto s = decode<SampleFrame>(p);
        got += s ? 1U : 0U;
      });
    }
  }
  benchmark::DoNotOptimize(got);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(kFrames));
}
BENCHMARK(bm_hid_receive_sample_frame);

void bm_can_send_sample_frame(benchmark::State& state) {
  const auto fmt = static_cast<CanFormat>(state.range(0));
  const SampleFrame s = make_sample(1);
  std::array<std::uint8_t, kMaxPacketSize> pkt{};
  CanFrame f;
  std::uint8_t seq = 0;
  for (auto _ : state) {
    const std::size_t n = *encode_packet(s, seq++, Span<std::uint8_t>(pkt));
    auto seg = CanSegmenter::make(Span<const std::uint8_t>(pkt.data(), n),
                                  make_can_id(CanPriority::kSample, 1, Direction::kToHost), fmt);
    while (seg->next(&f)) {
      benchmark::DoNotOptimize(f.data.data());
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(bm_can_send_sample_frame)->Arg(0)->Arg(1)->ArgName("fd");

// Reassembly of three hubs' interleaved trains, then the SampleFrame decode.
void bm_can_receive_sample_frame(benchmark::State& state) {
  const auto fmt = static_cast<CanFormat>(state.range(0));
  constexpr std::uint32_t kPerNode = 64;
  std::vector<CanFrame> bus;
  for (std::uint32_t i = 0; i < kPerNode; ++i) {
    std::vector<std::vector<CanFrame>> trains;
    for (std::uint8_t node = 1; node <= 3; ++node) {
      std::array<std::uint8_t, kMaxPacketSize> pkt{};
      const std::size_t n = *encode_packet(make_sample(i), static_cast<std::uint8_t>(i), Span<std::uint8_t>(pkt));
      auto seg = CanSegmenter::make(Span<const std::uint8_t>(pkt.data(), n),
                                    make_can_id(CanPriority::kSample, node, Direction::kToHost), fmt);
      std::vector<CanFrame> t;
      CanFrame f;
      while (seg->next(&f)) {
        t.push_back(f);
      }
      trains.push_back(t);
    }
    for (std::size_t k = 0; k < trains[0].size(); ++k) {
      for (const auto& t : trains) {
        bus.push_back(t[k]);
      }
    }
  }
  CanReassembler<8> re;
  std::size_t got = 0;
  for (auto _ : state) {
    for (const CanFrame& f : bus) {
      re.push(f, [&](const CanPacket& p) {
        const auto s = decode<SampleFrame>(p.packet);
        got += s ? 1U : 0U;
      });
    }
  }
  benchmark::DoNotOptimize(got);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 3 * kPerNode);
}
BENCHMARK(bm_can_receive_sample_frame)->Arg(0)->Arg(1)->ArgName("fd");

void print_link_budget() {
  std::array<std::uint8_t, kMaxFrameSize> f{};
  const std::size_t frame = *encode_frame(make_sample(0), 0, Span<std::uint8_t>(f));
  const std::size_t packet = frame - kSyncSize;
  const std::size_t reports = hid_reports_for(frame);
  std::printf("SampleFrame: %zu-byte frame (HID), %zu-byte packet (CAN)\n", frame, packet);
  std::printf("USB-HID full speed, 1000 reports/s per endpoint: %zu reports per SampleFrame\n", reports);
  const int rates[] = {100, 200, 400};
  for (const int hz : rates) {
    std::printf("  %3d Hz: %4zu reports/s = %5.1f kB/s, %5.1f %% of the IN endpoint\n", hz,
                reports * static_cast<std::size_t>(hz),
                static_cast<double>(reports * 64U * static_cast<unsigned>(hz)) / 1000.0,
                static_cast<double>(reports * static_cast<std::size_t>(hz)) / 10.0);
  }
  const std::size_t classic_frames = can_frames_for(packet, CanFormat::kClassic);
  const std::size_t classic_last = 1 + packet - (classic_frames - 1) * (kCanClassicMax - 1);
  double bits_plain = 0.0;
  double bits_worst = 0.0;
  for (std::size_t i = 0; i < classic_frames; ++i) {
    const std::size_t len = i + 1 == classic_frames ? classic_last : kCanClassicMax;
    bits_plain += classic_frame_bits(len, false);
    bits_worst += classic_frame_bits(len, true);
  }
  std::printf("Classic CAN, 1 Mbit/s: %zu frames per SampleFrame, %.0f bits (%.0f worst-case stuffed)\n",
              classic_frames, bits_plain, bits_worst);
  for (const int hz : rates) {
    std::printf("  %3d Hz: bus load %5.1f %% (worst case %5.1f %%)\n", hz, bits_plain * hz / 1e6 * 100.0,
                bits_worst * hz / 1e6 * 100.0);
  }
  const std::size_t fd_frames = can_frames_for(packet, CanFormat::kFd);
  const std::size_t fd_last = fd_length_for(1 + packet - (fd_frames - 1) * (kCanFdMax - 1));
  std::printf("CAN FD, 1 Mbit/s arbitration: %zu frames per SampleFrame (last %zu bytes), worst-case stuffing\n",
              fd_frames, fd_last);
  for (const double data_mbps : {2.0, 5.0, 8.0}) {
    double us = 0.0;
    for (std::size_t i = 0; i < fd_frames; ++i) {
      const FdBits b = fd_frame_bits(i + 1 == fd_frames ? fd_last : kCanFdMax);
      us += b.nominal / 1.0 + b.data / data_mbps;
    }
    std::printf("  data %.0f Mbit/s: %6.1f us per SampleFrame;", data_mbps, us);
    for (const int hz : rates) {
      std::printf("  %3d Hz %5.1f %%", hz, us * hz / 1e6 * 100.0);
    }
    std::printf("\n");
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 2 && std::strcmp(argv[1], "--version") == 0) {  // besides Google Benchmark's own flags
    std::printf("legcal_proto_bench %s\n", legcal::version::kString);
    return 0;
  }
  print_link_budget();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) {
    return 1;
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
