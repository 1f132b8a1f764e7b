// USB-HID mapping: vendor usage page 0xFF00, one input and one output report of 64 bytes each on the wire.
//
//   report: report_id u8 | count u8 (1..62) | data (62 bytes, the first count of them used, rest 0)
//
// Byte 0 is the report id on the wire and in hidapi's buffers alike (hid_write takes it as the first byte and
// hid_read returns it first, for devices with numbered reports), so a report is 64 bytes in every API. The
// descriptor declares 63 data bytes, not 64: with its id a report then fills exactly one 64-byte full-speed
// packet, where a 65-byte report would take two transactions and halve the report rate.
// Reports carry the frame byte stream (frame.hpp): a frame longer than 62 bytes continues in the next report, and
// a frame always starts a new report, so a report lost on the host (hidapi's input queue overflowing) costs the
// frames it touched and the StreamDecoder resynchronises at the next one.
//
// Bandwidth (full-speed interrupt endpoint, bInterval 1 ms: 1000 reports/s = 64 kB/s each way). A SampleFrame is a
// 114-byte frame (8 framing + 106 payload) = 2 reports:
//   3 IMUs at 100 Hz:  200 reports/s, 12.8 kB/s = 20 % of the IN endpoint
//   3 IMUs at 200 Hz:  400 reports/s, 25.6 kB/s = 40 %
//   3 IMUs at 400 Hz:  800 reports/s, 51.2 kB/s = 80 % (events, logs and acks share the other 200 reports/s)
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "legcal/proto/error.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::proto {

inline constexpr std::uint16_t kHidUsagePage = 0xFF00;
inline constexpr std::uint8_t kHidReportIdIn = 0x01;   ///< hub -> host
inline constexpr std::uint8_t kHidReportIdOut = 0x02;  ///< host -> hub
inline constexpr std::size_t kHidReportSize = 64;      ///< including the report id
inline constexpr std::size_t kHidDataPerReport = kHidReportSize - 2;

/// The report descriptor the firmware returns for GET_DESCRIPTOR(Report). Items per HID 1.11 section 6.2.2.
/// The hub's USB ids (pid.codes VID, "LC" PID): the gadget and uhid ports present them, legcald and the udev rule
/// (host/daemon/dist) look for them.
inline constexpr std::uint16_t kUsbVendorId = 0x1209;
inline constexpr std::uint16_t kUsbProductId = 0x4C43;

inline constexpr std::array<std::uint8_t, 34> kHidReportDescriptor = {
    0x06, 0x00, 0xFF,  // Usage Page (Vendor Defined 0xFF00)
    0x09, 0x01,        // Usage (0x01): legcal hub
    0xA1, 0x01,        // Collection (Application)
    0x15, 0x00,        //   Logical Minimum (0)
    0x26, 0xFF, 0x00,  //   Logical Maximum (255)
    0x75, 0x08,        //   Report Size (8 bits)
    0x85, 0x01,        //   Report ID (1)
    0x09, 0x02,        //   Usage (0x02): hub -> host stream
    0x95, 0x3F,        //   Report Count (63)
    0x81, 0x02,        //   Input (Data, Variable, Absolute)
    0x85, 0x02,        //   Report ID (2)
    0x09, 0x03,        //   Usage (0x03): host -> hub stream
    0x95, 0x3F,        //   Report Count (63)
    0x91, 0x02,        //   Output (Data, Variable, Absolute)
    0xC0,              // End Collection
};

[[nodiscard]] constexpr std::size_t hid_reports_for(std::size_t frame_size) noexcept {
  return (frame_size + kHidDataPerReport - 1) / kHidDataPerReport;
}

/// Splits one frame into reports written back to back into out; returns how many reports.
[[nodiscard]] inline Expected<std::size_t, Error> encode_hid_reports(std::uint8_t report_id,
                                                                     Span<const std::uint8_t> frame,
                                                                     Span<std::uint8_t> out) noexcept {
  const std::size_t reports = hid_reports_for(frame.size());
  if (frame.empty() || frame.size() > kMaxFrameSize) {
    return make_unexpected(Error::kBadLength);
  }
  if (out.size() < reports * kHidReportSize) {
    return make_unexpected(Error::kBufferTooSmall);
  }
  std::size_t pos = 0;
  for (std::size_t r = 0; r < reports; ++r) {
    std::uint8_t* rep = out.data() + r * kHidReportSize;
    const std::size_t left = frame.size() - pos;
    const std::size_t count = left < kHidDataPerReport ? left : kHidDataPerReport;
    rep[0] = report_id;
    rep[1] = static_cast<std::uint8_t>(count);
    for (std::size_t i = 0; i < kHidDataPerReport; ++i) {
      rep[2 + i] = i < count ? frame[pos + i] : std::uint8_t{0};
    }
    pos += count;
  }
  return reports;
}

struct HidStats {
  std::uint32_t reports = 0;      ///< reports accepted
  std::uint32_t bad_reports = 0;  ///< wrong report id, short report, or impossible count (dropped whole)
};

/// Host side (report id 1) or hub side (report id 2) decoder of reports into packets.
class HidReportDecoder {
 public:
  explicit HidReportDecoder(std::uint8_t report_id) noexcept : report_id_(report_id) {}

  /// One report as hidapi returns it (byte 0 = report id). on_packet(const PacketView&) for each frame completed.
  template <typename F>
  Expected<void, Error> feed_report(Span<const std::uint8_t> report, F&& on_packet) noexcept {
    if (report.size() < 2 || report[0] != report_id_) {
      ++hid_.bad_reports;
      return make_unexpected(report.size() < 2 ? Error::kTruncated : Error::kBadMagic);
    }
    const std::size_t count = report[1];
    if (count == 0 || count > kHidDataPerReport || 2 + count > report.size()) {
      ++hid_.bad_reports;
      return make_unexpected(Error::kBadLength);
    }
    ++hid_.reports;
    stream_.feed(report.subspan(2, count), on_packet);
    return {};
  }
  [[nodiscard]] const HidStats& hid_stats() const noexcept { return hid_; }
  [[nodiscard]] const StreamStats& stream_stats() const noexcept { return stream_.stats(); }

 private:
  StreamDecoder stream_{};
  HidStats hid_{};
  std::uint8_t report_id_;
};

}  // namespace legcal::proto
