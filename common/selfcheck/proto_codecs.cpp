// Instantiates every template of common/proto, so the Cortex-M4F build (32-bit size_t, -Wconversion,
// -Wdouble-promotion, -Werror) checks their bodies and not only their declarations.
#include "legcal/proto/can.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/hid.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/proto/record.hpp"

namespace legcal::proto::selfcheck {

template <typename M>
std::size_t round_trip(const M& m, Span<std::uint8_t> buf) {
  const auto n = encode_frame(m, 1, buf);
  if (!n) {
    return 0;
  }
  const auto p = parse_frame(Span<const std::uint8_t>(buf.data(), *n));
  return p && decode<M>(*p) ? *n : 0;
}

std::size_t proto_codecs(Span<std::uint8_t> buf) {
  std::size_t total = 0;
  total += round_trip(DeviceInfo{}, buf);
  total += round_trip(SampleFrame{}, buf);
  total += round_trip(LeverArms{}, buf);
  total += round_trip(Event{}, buf);
  total += round_trip(Log{}, buf);
  total += round_trip(StartStream{}, buf);
  total += round_trip(StopStream{}, buf);
  total += round_trip(SetLeverArms{}, buf);
  total += round_trip(GetLeverArms{}, buf);
  total += round_trip(GetDeviceInfo{}, buf);
  total += round_trip(Recalibrate{}, buf);
  total += round_trip(SetConfig{}, buf);
  total += round_trip(TimeSync{}, buf);
  total += round_trip(Reset{}, buf);
  total += round_trip(Ack{}, buf);
  total += round_trip(Nack{}, buf);
  (void)encode_packet(Ack{}, 2, buf);

  StreamDecoder stream;
  stream.feed(Span<const std::uint8_t>(buf.data(), buf.size()), [&](const PacketView& p) { total += p.size; });
  HidReportDecoder hid(kHidReportIdOut);
  (void)hid.feed_report(Span<const std::uint8_t>(buf.data(), buf.size()),
                        [&](const PacketView& p) { total += p.size; });
  std::array<std::uint8_t, 5 * kHidReportSize> reports{};
  (void)encode_hid_reports(kHidReportIdIn, Span<const std::uint8_t>(buf.data(), buf.size()),
                           Span<std::uint8_t>(reports));

  CanReassembler<8> can;
  auto seg = CanSegmenter::make(Span<const std::uint8_t>(buf.data(), buf.size()),
                                make_can_id(CanPriority::kSample, 1, Direction::kToHost), CanFormat::kFd);
  CanFrame f;
  while (seg && seg->next(&f)) {
    can.push(f, [&](const CanPacket& p) { total += p.packet.size; });
  }
  total += classic_frame_bits(8, true) + fd_frame_bits(64).data;

  RecordingHeader h;
  (void)encode_recording_header(h, buf);
  (void)parse_recording_header(Span<const std::uint8_t>(buf.data(), buf.size()));
  std::array<std::uint8_t, kMaxRecordSize> rec{};
  (void)encode_record(1, Span<const std::uint8_t>(buf.data(), 10), Span<std::uint8_t>(rec));
  const ScanStats st =
      scan_records(Span<const std::uint8_t>(rec.data(), rec.size()), [&](const RecordView& r) { total += r.size; });
  SeqTracker<std::uint32_t> seq32;
  (void)seq32.push(5);
  return total + st.records;
}

}  // namespace legcal::proto::selfcheck
