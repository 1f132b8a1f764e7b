// Shared by the fuzz targets: decode a packet as the message its id names, touching every field, so that the
// payload decoders are fuzzed through whichever link decoder found the packet.
#pragma once

#include <cstddef>
#include <cstdint>

#include "legcal/proto/frame.hpp"
#include "legcal/proto/messages.hpp"

namespace legcal::fuzz {

template <typename M>
std::size_t decode_and_reencode(const proto::PacketView& p) {
  const auto m = proto::decode<M>(p);
  if (!m) {
    return 0;
  }
  std::uint8_t buf[proto::kMaxPayloadSize];
  const auto n = proto::encode_payload(*m, legcal::Span<std::uint8_t>(buf, sizeof buf));
  if (!n) {
    __builtin_trap();  // anything that decodes must encode again into the largest payload
  }
  return *n;
}

template <typename M>
bool decodes(const proto::PacketView& p) {
  return proto::decode<M>(p).has_value();
}

/// Whether a packet is one of the protocol's messages and its payload decodes as that message.
inline bool decodes_as_its_message(const proto::PacketView& p) {
  using namespace legcal::proto;
  switch (p.id) {
    case MsgId::kDeviceInfo: return decodes<DeviceInfo>(p);
    case MsgId::kSampleFrame: return decodes<SampleFrame>(p);
    case MsgId::kLeverArms: return decodes<LeverArms>(p);
    case MsgId::kEvent: return decodes<Event>(p);
    case MsgId::kLog: return decodes<Log>(p);
    case MsgId::kStartStream: return decodes<StartStream>(p);
    case MsgId::kStopStream: return decodes<StopStream>(p);
    case MsgId::kSetLeverArms: return decodes<SetLeverArms>(p);
    case MsgId::kGetLeverArms: return decodes<GetLeverArms>(p);
    case MsgId::kRecalibrate: return decodes<Recalibrate>(p);
    case MsgId::kSetConfig: return decodes<SetConfig>(p);
    case MsgId::kTimeSync: return decodes<TimeSync>(p);
    case MsgId::kReset: return decodes<Reset>(p);
    case MsgId::kGetDeviceInfo: return decodes<GetDeviceInfo>(p);
    case MsgId::kAck: return decodes<Ack>(p);
    case MsgId::kNack: return decodes<Nack>(p);
  }
  return false;
}

inline std::size_t decode_any(const proto::PacketView& p) {
  using namespace legcal::proto;
  switch (p.id) {
    case MsgId::kDeviceInfo: return decode_and_reencode<DeviceInfo>(p);
    case MsgId::kSampleFrame: return decode_and_reencode<SampleFrame>(p);
    case MsgId::kLeverArms: return decode_and_reencode<LeverArms>(p);
    case MsgId::kEvent: return decode_and_reencode<Event>(p);
    case MsgId::kLog: return decode_and_reencode<Log>(p);
    case MsgId::kStartStream: return decode_and_reencode<StartStream>(p);
    case MsgId::kStopStream: return decode_and_reencode<StopStream>(p);
    case MsgId::kSetLeverArms: return decode_and_reencode<SetLeverArms>(p);
    case MsgId::kGetLeverArms: return decode_and_reencode<GetLeverArms>(p);
    case MsgId::kRecalibrate: return decode_and_reencode<Recalibrate>(p);
    case MsgId::kSetConfig: return decode_and_reencode<SetConfig>(p);
    case MsgId::kTimeSync: return decode_and_reencode<TimeSync>(p);
    case MsgId::kReset: return decode_and_reencode<Reset>(p);
    case MsgId::kGetDeviceInfo: return decode_and_reencode<GetDeviceInfo>(p);
    case MsgId::kAck: return decode_and_reencode<Ack>(p);
    case MsgId::kNack: return decode_and_reencode<Nack>(p);
  }
  return 0;
}

}  // namespace legcal::fuzz
