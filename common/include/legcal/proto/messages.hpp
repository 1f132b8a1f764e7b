// The hub <-> host messages: ids, fields with units, fixed-point scales, and their payload encodings.
//
// Versioning: every frame carries the message's version. A new version only appends fields, so a decoder reads
// the fields it knows from any version >= 1 and ignores bytes after them (a newer hub still talks to an older
// host); a change that cannot be expressed by appending takes a new message id. Version 0 is never valid.
// All multi-byte fields are little-endian; floats are IEEE-754 binary32.
//
// Message table (payload sizes are version 1; "->" hub to host, "<-" host to hub):
//   id    name           dir  bytes  answer
//   0x01  DeviceInfo     ->     30   (to GetDeviceInfo, and once when streaming starts)
//   0x02  SampleFrame    ->    106
//   0x03  LeverArms      ->    150   (to GetLeverArms, then Ack)
//   0x04  Event          ->     16
//   0x05  Log            ->  10-106
//   0x10  StartStream    <-      0   Ack | Nack
//   0x11  StopStream     <-      0   Ack | Nack
//   0x12  SetLeverArms   <-    150   Ack | Nack (the record is stored as sent, CRC included)
//   0x13  GetLeverArms   <-      0   LeverArms, then Ack | Nack
//   0x14  Recalibrate    <-      4   Ack | Nack (Ack when the window starts; the result comes as LeverArms)
//   0x15  SetConfig      <-      6   Ack | Nack
//   0x16  TimeSync       <-      8   Ack (its hub_time_us is the hub clock when the command was handled)
//   0x17  Reset          <-      1   Ack before resetting | Nack
//   0x18  GetDeviceInfo  <-      0   DeviceInfo, then Ack
//   0x20  Ack            ->     10
//   0x21  Nack           ->      5
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "legcal/proto/crc.hpp"
#include "legcal/proto/error.hpp"
#include "legcal/proto/wire.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::proto {

/// Version of the protocol as a whole (framing, id plan, message set); DeviceInfo reports it.
inline constexpr std::uint8_t kProtocolVersion = 1;
/// Largest payload any frame can carry (its length field is one byte).
inline constexpr std::size_t kMaxPayloadSize = 255;
inline constexpr std::size_t kImuCount = 3;  ///< A = pelvis, B = thigh, C = shank, always in this order

enum class MsgId : std::uint8_t {
  kDeviceInfo = 0x01,
  kSampleFrame = 0x02,
  kLeverArms = 0x03,
  kEvent = 0x04,
  kLog = 0x05,
  kStartStream = 0x10,
  kStopStream = 0x11,
  kSetLeverArms = 0x12,
  kGetLeverArms = 0x13,
  kRecalibrate = 0x14,
  kSetConfig = 0x15,
  kTimeSync = 0x16,
  kReset = 0x17,
  kGetDeviceInfo = 0x18,
  kAck = 0x20,
  kNack = 0x21,
};

[[nodiscard]] constexpr bool is_known(MsgId id) noexcept {
  switch (id) {
    case MsgId::kDeviceInfo:
    case MsgId::kSampleFrame:
    case MsgId::kLeverArms:
    case MsgId::kEvent:
    case MsgId::kLog:
    case MsgId::kStartStream:
    case MsgId::kStopStream:
    case MsgId::kSetLeverArms:
    case MsgId::kGetLeverArms:
    case MsgId::kRecalibrate:
    case MsgId::kSetConfig:
    case MsgId::kTimeSync:
    case MsgId::kReset:
    case MsgId::kGetDeviceInfo:
    case MsgId::kAck:
    case MsgId::kNack: return true;
  }
  return false;
}
/// Commands go host -> hub and are answered by Ack or Nack.
[[nodiscard]] constexpr bool is_command(MsgId id) noexcept {
  const auto v = static_cast<std::uint8_t>(id);
  return v >= 0x10 && v <= 0x18;
}

// ---------------------------------------------------------------------------------------------------------------
// Fixed point of SampleFrame. Every quantity is an int16 count times a fixed SI step; -32767..32767 is used
// (symmetric), and a value outside the range saturates and sets kImuClipping in that IMU's flags.
//   acc   0.005 m/s^2 per count   range +-163.8 m/s^2 (+-16.7 g; covers the +-16 g setting)
//   gyro  0.001 rad/s per count   range +-32.77 rad/s (+-1877 deg/s; the 2000 deg/s setting clips above it)
//   mag   0.05 uT per count       range +-1638 uT (Earth's field is 25-65 uT)
//   quat  2^-14 per count (Q14)   range +-2 (components of a unit quaternion are within +-1)
inline constexpr float kAccStep_mps2 = 0.005F;
inline constexpr float kGyrStep_rad_s = 0.001F;
inline constexpr float kMagStep_ut = 0.05F;
inline constexpr float kQuatStep = 1.0F / 16384.0F;
inline constexpr std::int16_t kFixedMax = 32767;

// Per-IMU flags of a sample.
inline constexpr std::uint8_t kImuPresent = 1U << 0U;         ///< the chip answered; the fields are a measurement
inline constexpr std::uint8_t kImuClipping = 1U << 1U;        ///< sensor range or wire range exceeded
inline constexpr std::uint8_t kImuFusionValid = 1U << 2U;     ///< quat_wxyz comes from an initialised filter
inline constexpr std::uint8_t kImuAtRest = 1U << 3U;          ///< rest detector on
inline constexpr std::uint8_t kImuMagDisturbance = 1U << 4U;  ///< field norm/dip off the reference
inline constexpr std::uint8_t kImuMagValid = 1U << 5U;        ///< mag_ut is a measurement (chip has one)
// Hub flags of a sample.
inline constexpr std::uint8_t kHubInternalError = 1U << 0U;  ///< a broken invariant was seen (sticky until reset)
inline constexpr std::uint8_t kHubSampleOverrun = 1U << 1U;  ///< samples were dropped on the hub before this one
inline constexpr std::uint8_t kHubTimeSynced = 1U << 2U;     ///< a TimeSync was handled since power-up

struct ImuSample {
  std::array<float, 3> acc_mps2{};                         ///< specific force in the IMU frame (+9.81 up at rest)
  std::array<float, 3> gyr_rad_s{};                        ///< angular rate in the IMU frame
  std::array<float, 3> mag_ut{};                           ///< magnetic field in the IMU frame
  std::array<float, 4> quat_wxyz{1.0F, 0.0F, 0.0F, 0.0F};  ///< R_GS, IMU frame to global (z up)
  std::uint8_t flags = 0;                                  ///< kImu* bits
  std::uint16_t bus_error_count = 0;                       ///< failed chip reads since power-up (wraps)
  std::uint16_t clip_count = 0;                            ///< clipped samples since power-up (wraps)
};

struct SampleFrame {
  std::uint32_t sample_seq = 0;    ///< +1 per sample instant; gaps are samples lost anywhere
  std::uint64_t timestamp_us = 0;  ///< hub clock at the sample instant (not the send time)
  std::uint8_t hub_flags = 0;      ///< kHub* bits
  std::array<ImuSample, kImuCount> imu{};
};

enum class ImuChip : std::uint8_t {
  kNone = 0,
  kBmi270 = 1,
  kIcm42688 = 2,
  kLsm6dso = 3,
  kBmi160 = 4,
  kSimulated = 5,
  kIcm20948 = 6,  ///< TDK ICM-20948 with its AK09916 magnetometer
};
inline constexpr std::uint8_t kCapMag = 1U << 0U;   ///< this IMU has a magnetometer
inline constexpr std::uint8_t kCapQuat = 1U << 1U;  ///< the hub runs a fusion filter for it

struct DeviceInfo {
  std::uint64_t serial = 0;      ///< stable device id (from the MCU's unique id)
  std::uint16_t hw_version = 0;  ///< major << 8 | minor
  std::uint8_t fw_major = 0;
  std::uint8_t fw_minor = 0;
  std::uint16_t fw_patch = 0;
  std::uint8_t protocol_version = kProtocolVersion;
  std::array<ImuChip, kImuCount> imu_chip{};       ///< chip in role A, B, C
  std::array<std::uint8_t, kImuCount> imu_port{};  ///< physical connector of role A, B, C (board numbering)
  std::array<std::uint8_t, kImuCount> imu_caps{};  ///< kCap* bits of role A, B, C
  std::uint16_t sample_rate_hz = 0;
  std::uint8_t acc_range_g = 0;
  std::uint16_t gyr_range_dps = 0;
  std::uint8_t can_node_id = 0;  ///< 0 when the hub is on USB only
};

/// The lever-arm record, byte for byte the one the firmware keeps in its NV slots. It has its own version and
/// CRC-32C, so a record read from flash, sent over any link or stored in a file is checked the same way.
inline constexpr std::uint16_t kLeverArmsRecordVersion = 1;
enum class LeverSource : std::uint8_t { kDefault = 0, kHost = 1, kOnHub = 2 };
struct LeverArms {
  std::uint16_t record_version = kLeverArmsRecordVersion;
  std::uint32_t generation = 0;      ///< +1 per write; the newer valid NV slot wins
  std::uint32_t created_unix_s = 0;  ///< 0 when the hub had no time sync
  LeverSource source = LeverSource::kDefault;
  std::uint8_t method = 0;  ///< calib::Method of the solve
  std::uint8_t status = 0;  ///< calib::CalibStatus of the solve
  /// l_mA, l_mB, l_nB, l_nC (m, each in its IMU's frame, joint centre to IMU), x y z each.
  std::array<float, 12> lever_m{};
  /// 1-sigma of each of the 12 numbers (m); NaN where unobservable (the knee's along-axis component).
  std::array<float, 12> std_m{};
  std::array<float, 3> hip_axis_B{};   ///< unit vector, B frame
  std::array<float, 3> knee_axis_B{};  ///< unit vector, B frame
  std::array<float, 3> knee_axis_C{};  ///< unit vector, C frame
};
inline constexpr std::size_t kLeverArmsSize = 150;

struct StartStream {};
struct StopStream {};
struct GetLeverArms {};
struct GetDeviceInfo {};
struct SetLeverArms {
  LeverArms record;
};
struct Recalibrate {
  std::uint32_t window_length_ms = 30000;  ///< motion window the hub collects before solving
};
struct SetConfig {
  std::uint16_t sample_rate_hz = 100;  ///< 50, 100, 200 or 400
  std::uint8_t acc_range_g = 16;       ///< 2, 4, 8 or 16
  std::uint16_t gyr_range_dps = 2000;  ///< 125, 250, 500, 1000 or 2000
  std::uint8_t mag_enabled = 1;        ///< 0 or 1
};
struct TimeSync {
  std::uint64_t host_time_us = 0;  ///< host clock when sent (Unix epoch)
};
enum class ResetKind : std::uint8_t { kReboot = 0, kFactory = 1 };  ///< factory also erases the NV lever arms
struct Reset {
  ResetKind kind = ResetKind::kReboot;
};

struct Ack {
  MsgId command = MsgId::kStartStream;
  std::uint8_t command_seq = 0;   ///< link sequence number of the command's frame
  std::uint64_t hub_time_us = 0;  ///< hub clock when the command was handled (TimeSync uses it)
};
enum class NackReason : std::uint8_t {
  kUnknownCommand = 1,
  kBadPayload = 2,      ///< payload too short or a field outside its set
  kBadRecordCrc = 3,    ///< SetLeverArms record's CRC-32C does not match
  kOutOfRange = 4,      ///< e.g. SetConfig rate not supported, Recalibrate window too short
  kInvalidState = 5,    ///< e.g. Recalibrate while not streaming
  kBusy = 6,            ///< a recalibration is running
  kStorageFailure = 7,  ///< NV write or verify failed
  kUnsupportedVersion = 8,
  kInternalError = 9,
};
struct Nack {
  MsgId command = MsgId::kStartStream;
  std::uint8_t command_seq = 0;
  NackReason reason = NackReason::kUnknownCommand;
  std::uint16_t detail = 0;  ///< reason-specific (e.g. the offending value)
};

enum class EventCode : std::uint16_t {
  kImuBusError = 1,    ///< value: consecutive failed reads
  kImuMissing = 2,     ///< chip did not answer at start-up
  kClippingBurst = 3,  ///< value: axis bit mask
  kFusionReset = 4,    ///< the filter re-initialised (e.g. after shaking)
  kMagDisturbance = 5,
  kSampleOverrun = 6,    ///< value: samples dropped
  kNvRecordInvalid = 7,  ///< value: slot index whose CRC failed
  kWatchdogReset = 8,
  kInternalError = 9,  ///< value: invariant id
  kTxOverflow = 10,    ///< value: frames dropped for lack of link bandwidth
  /// An on-hub recalibration finished. value: bits 0-7 calib::CalibStatus, bit 8 set when the result was stored
  /// in NV (only an ok result is), bits 16-23 and 24-31 hip and knee excitation in hundredths (saturating at 255).
  /// The lever arms themselves follow as a LeverArms message.
  kRecalibrationDone = 11,
};
enum class Severity : std::uint8_t { kInfo = 0, kWarning = 1, kError = 2, kFatal = 3 };
inline constexpr std::uint8_t kNoImu = 0xFF;
struct Event {
  std::uint64_t hub_time_us = 0;
  EventCode code = EventCode::kInternalError;
  std::uint8_t imu = kNoImu;  ///< 0, 1, 2 = A, B, C
  Severity severity = Severity::kInfo;
  std::int32_t value = 0;
};

inline constexpr std::size_t kMaxLogText = 96;
struct Log {
  std::uint64_t hub_time_us = 0;
  Severity level = Severity::kInfo;
  std::uint8_t text_len = 0;  ///< bytes of text used (UTF-8, not terminated)
  std::array<char, kMaxLogText> text{};
};

// ---------------------------------------------------------------------------------------------------------------
// Per-message traits and field encodings.

template <typename M>
struct MessageTraits;
#define LEGCAL_PROTO_TRAITS(Type, Id, Version, MinSize) \
  template <>                                           \
  struct MessageTraits<Type> {                          \
    static constexpr MsgId kId = MsgId::Id;             \
    static constexpr std::uint8_t kVersion = Version;   \
    static constexpr std::size_t kMinSize = MinSize;    \
  };
LEGCAL_PROTO_TRAITS(DeviceInfo, kDeviceInfo, 1, 30)
LEGCAL_PROTO_TRAITS(SampleFrame, kSampleFrame, 1, 106)
LEGCAL_PROTO_TRAITS(LeverArms, kLeverArms, 1, kLeverArmsSize)
LEGCAL_PROTO_TRAITS(Event, kEvent, 1, 16)
LEGCAL_PROTO_TRAITS(Log, kLog, 1, 10)
LEGCAL_PROTO_TRAITS(StartStream, kStartStream, 1, 0)
LEGCAL_PROTO_TRAITS(StopStream, kStopStream, 1, 0)
LEGCAL_PROTO_TRAITS(SetLeverArms, kSetLeverArms, 1, kLeverArmsSize)
LEGCAL_PROTO_TRAITS(GetLeverArms, kGetLeverArms, 1, 0)
LEGCAL_PROTO_TRAITS(Recalibrate, kRecalibrate, 1, 4)
LEGCAL_PROTO_TRAITS(SetConfig, kSetConfig, 1, 6)
LEGCAL_PROTO_TRAITS(TimeSync, kTimeSync, 1, 8)
LEGCAL_PROTO_TRAITS(Reset, kReset, 1, 1)
LEGCAL_PROTO_TRAITS(GetDeviceInfo, kGetDeviceInfo, 1, 0)
LEGCAL_PROTO_TRAITS(Ack, kAck, 1, 10)
LEGCAL_PROTO_TRAITS(Nack, kNack, 1, 5)
#undef LEGCAL_PROTO_TRAITS

namespace detail {

/// Rounds to the nearest count and saturates; *clipped is set when the value did not fit (or was not finite).
[[nodiscard]] inline std::int16_t to_fixed(float value, float step, bool* clipped) noexcept {
  const float counts = value / step;
  if (!(counts == counts)) {  // NaN: no honest value to send
    *clipped = true;
    return 0;
  }
  if (counts >= static_cast<float>(kFixedMax)) {
    *clipped = *clipped || counts > static_cast<float>(kFixedMax) + 0.5F;
    return kFixedMax;
  }
  if (counts <= -static_cast<float>(kFixedMax)) {
    *clipped = *clipped || counts < -static_cast<float>(kFixedMax) - 0.5F;
    return -kFixedMax;
  }
  const float rounded = counts >= 0.0F ? counts + 0.5F : counts - 0.5F;
  return static_cast<std::int16_t>(static_cast<std::int32_t>(rounded));
}
[[nodiscard]] inline float from_fixed(std::int16_t counts, float step) noexcept {
  return static_cast<float>(counts) * step;
}
[[nodiscard]] inline bool is_finite(float v) noexcept {
  return v == v && v - v == 0.0F;  // NaN fails the first test, +-Inf the second (Inf - Inf is NaN)
}

template <std::size_t N>
void write_f32s(ByteWriter& w, const std::array<float, N>& a) noexcept {
  for (const float v : a) {
    w.f32(v);
  }
}
template <std::size_t N>
void read_f32s(ByteReader& r, std::array<float, N>* a) noexcept {
  for (float& v : *a) {
    v = r.f32();
  }
}
template <std::size_t N>
[[nodiscard]] bool all_finite(const std::array<float, N>& a) noexcept {
  for (const float v : a) {
    if (!is_finite(v)) {
      return false;
    }
  }
  return true;
}

}  // namespace detail

inline void write_fields(ByteWriter& w, const DeviceInfo& m) noexcept {
  w.u64(m.serial);
  w.u16(m.hw_version);
  w.u8(m.fw_major);
  w.u8(m.fw_minor);
  w.u16(m.fw_patch);
  w.u8(m.protocol_version);
  for (const ImuChip c : m.imu_chip) {
    w.u8(static_cast<std::uint8_t>(c));
  }
  for (const std::uint8_t p : m.imu_port) {
    w.u8(p);
  }
  for (const std::uint8_t c : m.imu_caps) {
    w.u8(c);
  }
  w.u16(m.sample_rate_hz);
  w.u8(m.acc_range_g);
  w.u16(m.gyr_range_dps);
  w.u8(m.can_node_id);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, DeviceInfo* m) noexcept {
  m->serial = r.u64();
  m->hw_version = r.u16();
  m->fw_major = r.u8();
  m->fw_minor = r.u8();
  m->fw_patch = r.u16();
  m->protocol_version = r.u8();
  for (ImuChip& c : m->imu_chip) {
    c = static_cast<ImuChip>(r.u8());  // unknown chips are kept: a newer hub may have one
  }
  for (std::uint8_t& p : m->imu_port) {
    p = r.u8();
  }
  for (std::uint8_t& c : m->imu_caps) {
    c = r.u8();
  }
  m->sample_rate_hz = r.u16();
  m->acc_range_g = r.u8();
  m->gyr_range_dps = r.u16();
  m->can_node_id = r.u8();
  return true;
}

inline void write_fields(ByteWriter& w, const SampleFrame& m) noexcept {
  w.u32(m.sample_seq);
  w.u64(m.timestamp_us);
  w.u8(m.hub_flags);
  for (const ImuSample& s : m.imu) {
    bool clipped = false;
    for (const float v : s.acc_mps2) {
      w.i16(detail::to_fixed(v, kAccStep_mps2, &clipped));
    }
    for (const float v : s.gyr_rad_s) {
      w.i16(detail::to_fixed(v, kGyrStep_rad_s, &clipped));
    }
    for (const float v : s.mag_ut) {
      w.i16(detail::to_fixed(v, kMagStep_ut, &clipped));
    }
    for (const float v : s.quat_wxyz) {
      w.i16(detail::to_fixed(v, kQuatStep, &clipped));
    }
    w.u8(clipped ? static_cast<std::uint8_t>(s.flags | kImuClipping) : s.flags);
    w.u16(s.bus_error_count);
    w.u16(s.clip_count);
  }
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, SampleFrame* m) noexcept {
  m->sample_seq = r.u32();
  m->timestamp_us = r.u64();
  m->hub_flags = r.u8();
  for (ImuSample& s : m->imu) {
    for (float& v : s.acc_mps2) {
      v = detail::from_fixed(r.i16(), kAccStep_mps2);
    }
    for (float& v : s.gyr_rad_s) {
      v = detail::from_fixed(r.i16(), kGyrStep_rad_s);
    }
    for (float& v : s.mag_ut) {
      v = detail::from_fixed(r.i16(), kMagStep_ut);
    }
    for (float& v : s.quat_wxyz) {
      v = detail::from_fixed(r.i16(), kQuatStep);
    }
    s.flags = r.u8();
    s.bus_error_count = r.u16();
    s.clip_count = r.u16();
  }
  return true;
}

/// Bytes of the record before its CRC; the CRC-32C covers exactly these.
inline constexpr std::size_t kLeverArmsCrcOffset = kLeverArmsSize - 4;
inline void write_fields(ByteWriter& w, const LeverArms& m) noexcept;
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t version, LeverArms* m) noexcept;

inline void write_fields(ByteWriter& w, const Event& m) noexcept {
  w.u64(m.hub_time_us);
  w.u16(static_cast<std::uint16_t>(m.code));
  w.u8(m.imu);
  w.u8(static_cast<std::uint8_t>(m.severity));
  w.i32(m.value);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, Event* m) noexcept {
  m->hub_time_us = r.u64();
  m->code = static_cast<EventCode>(r.u16());  // unknown codes are kept and shown as numbers
  m->imu = r.u8();
  const std::uint8_t sev = r.u8();
  m->severity = static_cast<Severity>(sev);
  m->value = r.i32();
  return (m->imu < kImuCount || m->imu == kNoImu) && sev <= static_cast<std::uint8_t>(Severity::kFatal);
}

inline void write_fields(ByteWriter& w, const Log& m) noexcept {
  w.u64(m.hub_time_us);
  w.u8(static_cast<std::uint8_t>(m.level));
  const std::uint8_t n = m.text_len <= kMaxLogText ? m.text_len : static_cast<std::uint8_t>(kMaxLogText);
  w.u8(n);
  for (std::size_t i = 0; i < n; ++i) {
    w.u8(static_cast<std::uint8_t>(m.text[i]));
  }
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, Log* m) noexcept {
  m->hub_time_us = r.u64();
  const std::uint8_t level = r.u8();
  m->level = static_cast<Severity>(level);
  m->text_len = r.u8();
  if (m->text_len > kMaxLogText || level > static_cast<std::uint8_t>(Severity::kFatal)) {
    return false;
  }
  for (std::size_t i = 0; i < m->text_len; ++i) {
    m->text[i] = static_cast<char>(r.u8());
  }
  return true;
}

inline void write_fields(ByteWriter& /*w*/, const StartStream& /*m*/) noexcept {}
inline void write_fields(ByteWriter& /*w*/, const StopStream& /*m*/) noexcept {}
inline void write_fields(ByteWriter& /*w*/, const GetLeverArms& /*m*/) noexcept {}
inline void write_fields(ByteWriter& /*w*/, const GetDeviceInfo& /*m*/) noexcept {}
[[nodiscard]] inline bool read_fields(ByteReader& /*r*/, std::uint8_t /*v*/, StartStream* /*m*/) noexcept {
  return true;
}
[[nodiscard]] inline bool read_fields(ByteReader& /*r*/, std::uint8_t /*v*/, StopStream* /*m*/) noexcept {
  return true;
}
[[nodiscard]] inline bool read_fields(ByteReader& /*r*/, std::uint8_t /*v*/, GetLeverArms* /*m*/) noexcept {
  return true;
}
[[nodiscard]] inline bool read_fields(ByteReader& /*r*/, std::uint8_t /*v*/, GetDeviceInfo* /*m*/) noexcept {
  return true;
}

inline void write_fields(ByteWriter& w, const SetLeverArms& m) noexcept {
  write_fields(w, m.record);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t version, SetLeverArms* m) noexcept {
  return read_fields(r, version, &m->record);
}

inline void write_fields(ByteWriter& w, const Recalibrate& m) noexcept {
  w.u32(m.window_length_ms);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, Recalibrate* m) noexcept {
  m->window_length_ms = r.u32();
  return true;
}

inline void write_fields(ByteWriter& w, const SetConfig& m) noexcept {
  w.u16(m.sample_rate_hz);
  w.u8(m.acc_range_g);
  w.u16(m.gyr_range_dps);
  w.u8(m.mag_enabled);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, SetConfig* m) noexcept {
  m->sample_rate_hz = r.u16();
  m->acc_range_g = r.u8();
  m->gyr_range_dps = r.u16();
  m->mag_enabled = r.u8();
  return m->mag_enabled <= 1;
}
/// Whether the hub supports a configuration (the hub answers Nack kOutOfRange otherwise).
[[nodiscard]] constexpr bool is_supported(const SetConfig& c) noexcept {
  const bool rate =
      c.sample_rate_hz == 50 || c.sample_rate_hz == 100 || c.sample_rate_hz == 200 || c.sample_rate_hz == 400;
  const bool acc = c.acc_range_g == 2 || c.acc_range_g == 4 || c.acc_range_g == 8 || c.acc_range_g == 16;
  const bool gyr = c.gyr_range_dps == 125 || c.gyr_range_dps == 250 || c.gyr_range_dps == 500 ||
                   c.gyr_range_dps == 1000 || c.gyr_range_dps == 2000;
  return rate && acc && gyr && c.mag_enabled <= 1;
}

inline void write_fields(ByteWriter& w, const TimeSync& m) noexcept {
  w.u64(m.host_time_us);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, TimeSync* m) noexcept {
  m->host_time_us = r.u64();
  return true;
}

inline void write_fields(ByteWriter& w, const Reset& m) noexcept {
  w.u8(static_cast<std::uint8_t>(m.kind));
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, Reset* m) noexcept {
  const std::uint8_t k = r.u8();
  m->kind = static_cast<ResetKind>(k);
  return k <= static_cast<std::uint8_t>(ResetKind::kFactory);
}

inline void write_fields(ByteWriter& w, const Ack& m) noexcept {
  w.u8(static_cast<std::uint8_t>(m.command));
  w.u8(m.command_seq);
  w.u64(m.hub_time_us);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, Ack* m) noexcept {
  m->command = static_cast<MsgId>(r.u8());
  m->command_seq = r.u8();
  m->hub_time_us = r.u64();
  return true;  // an Ack may name a command this host does not know (a newer hub)
}

inline void write_fields(ByteWriter& w, const Nack& m) noexcept {
  w.u8(static_cast<std::uint8_t>(m.command));
  w.u8(m.command_seq);
  w.u8(static_cast<std::uint8_t>(m.reason));
  w.u16(m.detail);
}
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, Nack* m) noexcept {
  m->command = static_cast<MsgId>(r.u8());
  m->command_seq = r.u8();
  const std::uint8_t reason = r.u8();
  m->reason = static_cast<NackReason>(reason);
  m->detail = r.u16();
  return reason >= 1;
}

// LeverArms: the CRC-32C is computed over the bytes written so far, so it is written through a scratch buffer.
inline void write_lever_arms_body(ByteWriter& w, const LeverArms& m) noexcept {
  w.u16(m.record_version);
  w.u32(m.generation);
  w.u32(m.created_unix_s);
  w.u8(static_cast<std::uint8_t>(m.source));
  w.u8(m.method);
  w.u8(m.status);
  w.u8(0);  // reserved
  detail::write_f32s(w, m.lever_m);
  detail::write_f32s(w, m.std_m);
  detail::write_f32s(w, m.hip_axis_B);
  detail::write_f32s(w, m.knee_axis_B);
  detail::write_f32s(w, m.knee_axis_C);
}

inline void write_fields(ByteWriter& w, const LeverArms& m) noexcept {
  std::array<std::uint8_t, kLeverArmsCrcOffset> body{};
  ByteWriter bw{Span<std::uint8_t>(body)};
  write_lever_arms_body(bw, m);
  w.bytes(Span<const std::uint8_t>(body.data(), body.size()));
  w.u32(crc32c(Span<const std::uint8_t>(body.data(), body.size())));
}

/// Checks a stored or received record: version, CRC-32C, finite lever arms and axes, std finite >= 0 or NaN.
[[nodiscard]] inline bool read_fields(ByteReader& r, std::uint8_t /*version*/, LeverArms* m) noexcept {
  std::array<std::uint8_t, kLeverArmsCrcOffset> body{};
  for (std::uint8_t& b : body) {
    b = r.u8();
  }
  const std::uint32_t crc = r.u32();
  if (!r.ok() || crc != crc32c(Span<const std::uint8_t>(body.data(), body.size()))) {
    return false;
  }
  ByteReader br{Span<const std::uint8_t>(body.data(), body.size())};
  m->record_version = br.u16();
  m->generation = br.u32();
  m->created_unix_s = br.u32();
  const std::uint8_t source = br.u8();
  m->source = static_cast<LeverSource>(source);
  m->method = br.u8();
  m->status = br.u8();
  (void)br.u8();
  detail::read_f32s(br, &m->lever_m);
  detail::read_f32s(br, &m->std_m);
  detail::read_f32s(br, &m->hip_axis_B);
  detail::read_f32s(br, &m->knee_axis_B);
  detail::read_f32s(br, &m->knee_axis_C);
  bool std_ok = true;
  for (const float s : m->std_m) {
    std_ok = std_ok && (s != s || (detail::is_finite(s) && s >= 0.0F));
  }
  return m->record_version >= 1 && source <= static_cast<std::uint8_t>(LeverSource::kOnHub) &&
         detail::all_finite(m->lever_m) && detail::all_finite(m->hip_axis_B) && detail::all_finite(m->knee_axis_B) &&
         detail::all_finite(m->knee_axis_C) && std_ok;
}

/// Physical bounds a lever-arm record must meet before a hub stores it or a host pushes it. A joint centre more
/// than 0.6 m from the IMU on its own segment is not a leg: such a record is a solver or user error, and storing it
/// would corrupt every joint position computed afterwards. An axis is either absent (all zero: pushed by hand) or a
/// unit vector; anything else was built wrong.
inline constexpr float kMaxLeverArmNorm_m = 0.6F;
inline constexpr float kAxisUnitTolerance = 0.01F;
/// 0 when the record is within bounds; else which vector is not: 1..4 the lever arms l_mA, l_mB, l_nB, l_nC;
/// 5..7 hip_axis_B, knee_axis_B, knee_axis_C. The hub sends it as the detail of its kOutOfRange Nack.
[[nodiscard]] inline std::uint16_t first_out_of_bounds(const LeverArms& r) noexcept {
  constexpr float kMax2 = kMaxLeverArmNorm_m * kMaxLeverArmNorm_m;
  for (std::size_t k = 0; k < 4; ++k) {
    const float x = r.lever_m[3 * k];
    const float y = r.lever_m[3 * k + 1];
    const float z = r.lever_m[3 * k + 2];
    const float n2 = x * x + y * y + z * z;
    if (!(n2 <= kMax2)) {  // also NaN
      return static_cast<std::uint16_t>(k + 1);
    }
  }
  const std::array<const std::array<float, 3>*, 3> axes = {&r.hip_axis_B, &r.knee_axis_B, &r.knee_axis_C};
  for (std::size_t k = 0; k < axes.size(); ++k) {
    const std::array<float, 3>& a = *axes[k];
    const float n2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2];
    const bool absent = n2 == 0.0F;
    const bool unit = n2 >= (1.0F - kAxisUnitTolerance) * (1.0F - kAxisUnitTolerance) &&
                      n2 <= (1.0F + kAxisUnitTolerance) * (1.0F + kAxisUnitTolerance);
    if (!absent && !unit) {
      return static_cast<std::uint16_t>(k + 5);
    }
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------------------------

/// Encodes a message's payload (no frame around it); returns the bytes written.
template <typename M>
[[nodiscard]] Expected<std::size_t, Error> encode_payload(const M& m, Span<std::uint8_t> out) noexcept {
  ByteWriter w(out);
  write_fields(w, m);
  if (!w.ok()) {
    return make_unexpected(Error::kBufferTooSmall);
  }
  return w.size();
}

/// Decodes a payload of the given version. Bytes after the fields this version of the code knows are ignored
/// (they are fields appended by a newer version).
template <typename M>
[[nodiscard]] Expected<M, Error> decode_payload(std::uint8_t version, Span<const std::uint8_t> payload) noexcept {
  if (version == 0) {
    return make_unexpected(Error::kUnsupportedVersion);
  }
  if (payload.size() < MessageTraits<M>::kMinSize || payload.size() > kMaxPayloadSize) {
    return make_unexpected(Error::kBadLength);
  }
  ByteReader r(payload);
  M m{};
  const bool valid = read_fields(r, version, &m);
  if (!r.ok()) {
    return make_unexpected(Error::kTruncated);
  }
  if (!valid) {
    return make_unexpected(Error::kBadValue);
  }
  return m;
}

}  // namespace legcal::proto
