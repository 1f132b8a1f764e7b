#include "legcal/firmware/app/hub.hpp"

#include <cmath>
#include <limits>

#include "legcal/calib/lever_record.hpp"
#include "legcal/version.hpp"

namespace legcal::firmware::app {
namespace {

constexpr std::uint8_t kAllSlotsMask = 0x03;

[[nodiscard]] bool valid_rate(std::uint16_t hz) noexcept {
  return hz == 50 || hz == 100 || hz == 200 || hz == 400;
}
[[nodiscard]] bool valid_acc_range(std::uint8_t g) noexcept {
  return g == 2 || g == 4 || g == 8 || g == 16;
}
[[nodiscard]] bool valid_gyr_range(std::uint16_t dps) noexcept {
  return dps == 125 || dps == 250 || dps == 500 || dps == 1000 || dps == 2000;
}

[[nodiscard]] std::uint8_t hundredths(float v) noexcept {
  const float h = v * 100.0F + 0.5F;
  if (!(h > 0.0F)) {
    return 0;
  }
  return h >= 255.0F ? std::uint8_t{255} : static_cast<std::uint8_t>(h);
}

[[nodiscard]] Vec3<float> vec(const std::array<float, 3>& a) noexcept {
  return Vec3<float>(a[0], a[1], a[2]);
}

}  // namespace

Hub::Hub(hal::Clock& clock, const std::array<sensing::Imu*, kImuCount>& imus, link::Link& link,
         storage::LeverArmStore& store, Recalibrator& recal, const BoardInfo& board) noexcept
    : clock_(clock), link_(link), store_(store), recal_(recal), board_(board) {
  for (std::size_t i = 0; i < kImuCount; ++i) {
    imu_[i].imu = imus[i];
  }
}

template <typename M>
bool Hub::send(const M& m) noexcept {
  const auto sent = send_message(link_, m);
  if (!sent && sent.error() == link::LinkError::kEncode) {
    // Every message fits a packet by construction: failing to encode one is a broken invariant.
    internal_error_ = true;
    ++stats_.internal_errors;
  }
  return sent.has_value();
}

void Hub::start() noexcept {
  fusion_params_ = fusion::Params<float>{};
  if (!board_.mag_fitted) {
    config_.mag_enabled = 0;
  }
  apply_config(config_);
  const auto loaded = store_.load();
  if (loaded) {
    lever_ = *loaded;
  } else {
    lever_ = proto::LeverArms{};  // source kDefault: zero lever arms, which the host reads as "not calibrated"
  }
  const std::uint8_t invalid = store_.invalid_slots() & kAllSlotsMask;
  for (std::uint8_t slot = 0; slot < 2; ++slot) {
    if ((invalid & (1U << slot)) != 0U) {
      event(proto::EventCode::kNvRecordInvalid, proto::kNoImu, proto::Severity::kWarning, slot);
    }
  }
  next_sample_us_ = clock_.now_us() + period_us();
}

void Hub::start_imu(std::size_t i) noexcept {
  ImuSlot& s = imu_[i];
  s.present = false;
  s.have_last = false;
  s.retry_at_us = clock_.now_us() + kImuRetryPeriodUs;
  if (s.imu == nullptr) {
    return;
  }
  sensing::ImuConfig c;
  c.odr_hz = config_.sample_rate_hz;
  c.acc_range_g = config_.acc_range_g;
  c.gyr_range_dps = config_.gyr_range_dps;
  c.mag_enabled = config_.mag_enabled != 0;
  const auto started = s.imu->start(c);
  if (!started) {
    ++stats_.imu_errors[i];
    event(proto::EventCode::kImuMissing, static_cast<std::uint8_t>(i), proto::Severity::kError,
          static_cast<std::int32_t>(started.error()));
    return;
  }
  s.present = true;
  s.consecutive_errors = 0;
  s.filter = fusion::OrientationFilter<float>::make(fusion_params_, 1.0F / static_cast<float>(config_.sample_rate_hz));
  if (!s.filter) {
    internal_error_ = true;
    ++stats_.internal_errors;
  }
}

void Hub::apply_config(const proto::SetConfig& c) noexcept {
  config_ = c;
  recal_.cancel();
  for (std::size_t i = 0; i < kImuCount; ++i) {
    start_imu(i);
  }
  next_sample_us_ = clock_.now_us() + period_us();
}

proto::DeviceInfo Hub::device_info() const noexcept {
  proto::DeviceInfo d;
  d.serial = board_.serial;
  d.hw_version = board_.hw_version;
  d.fw_major = legcal::version::kMajor;
  d.fw_minor = legcal::version::kMinor;
  d.fw_patch = legcal::version::kPatch;
  for (std::size_t i = 0; i < kImuCount; ++i) {
    const ImuSlot& s = imu_[i];
    d.imu_chip[i] = (s.present && s.imu != nullptr) ? s.imu->chip() : proto::ImuChip::kNone;
    d.imu_port[i] = board_.imu_port[i];
    d.imu_caps[i] = (s.present && s.imu != nullptr) ? static_cast<std::uint8_t>(s.imu->caps() | proto::kCapQuat) : 0;
  }
  d.sample_rate_hz = config_.sample_rate_hz;
  d.acc_range_g = config_.acc_range_g;
  d.gyr_range_dps = config_.gyr_range_dps;
  d.can_node_id = link_.can_node_id();
  return d;
}

void Hub::tick() noexcept {
  link_.poll(*this);
  if (reset_requested_) {
    return;  // an acked Reset is the last thing this instance says: the board rebuilds it before the next tick
  }
  const std::uint64_t now = clock_.now_us();
  if (now >= next_sample_us_) {
    const std::uint64_t late = now - next_sample_us_;
    const std::uint64_t missed = late / period_us();
    if (missed > 0) {
      // The instants are kept on the grid; the ones skipped show as a sample_seq gap on the host.
      stats_.overruns += static_cast<std::uint32_t>(missed);
      sample_seq_ += static_cast<std::uint32_t>(missed);
      next_sample_us_ += missed * period_us();
      missed_instants_ = static_cast<std::uint32_t>(missed);
      pending_hub_flags_ |= proto::kHubSampleOverrun;
      event(proto::EventCode::kSampleOverrun, proto::kNoImu, proto::Severity::kWarning,
            static_cast<std::int32_t>(missed));
    }
    sample();
    next_sample_us_ += period_us();
  }
  finish_recalibration();
}

void Hub::sample() noexcept {
  const std::uint64_t t_us = next_sample_us_;
  proto::SampleFrame frame;
  frame.sample_seq = sample_seq_++;
  frame.timestamp_us = t_us;
  KinFrame<float> kin;
  bool all_present = true;
  for (std::size_t i = 0; i < kImuCount; ++i) {
    ImuSlot& s = imu_[i];
    proto::ImuSample& out = frame.imu[i];
    if (!s.present) {
      all_present = false;
      if (clock_.now_us() >= s.retry_at_us) {
        start_imu(i);
      }
      continue;
    }
    const auto r = s.imu->read();
    sensing::ImuReading reading;
    if (r) {
      reading = *r;
      s.last = reading;
      s.have_last = true;
      s.consecutive_errors = 0;
    } else if (r.error() == sensing::ImuError::kNoData && s.have_last) {
      // The chip's clock runs a little slower than the hub's this instant: keep the grid, reuse its last sample.
      ++stats_.stale_reads;
      reading = s.last;
    } else {
      ++s.bus_errors;
      ++stats_.imu_errors[i];
      ++s.consecutive_errors;
      out.bus_error_count = s.bus_errors;
      out.clip_count = s.clips;
      all_present = false;
      if (s.consecutive_errors == kErrorEventAfter) {
        event(proto::EventCode::kImuBusError, static_cast<std::uint8_t>(i), proto::Severity::kError,
              static_cast<std::int32_t>(r.error()));
      }
      if (r.error() == sensing::ImuError::kStuckData || s.consecutive_errors >= 10 * kErrorEventAfter) {
        start_imu(i);  // a chip whose data path stopped is reset; one that keeps failing is restarted
      }
      continue;
    }
    out.acc_mps2 = reading.acc_mps2;
    out.gyr_rad_s = reading.gyr_rad_s;
    out.mag_ut = reading.mag_valid ? reading.mag_ut : std::array<float, 3>{};
    std::uint8_t flags = proto::kImuPresent;
    if (reading.saturated_axes != 0) {
      flags |= proto::kImuClipping;
      ++s.clips;
    }
    if (reading.mag_valid) {
      flags |= proto::kImuMagValid;
    }
    if (s.filter) {
      // The filters integrate at a fixed period: instants the loop missed would otherwise vanish from the
      // orientation (a 0.5 s stall turned the streamed quaternions by whatever the body did meanwhile, for good in
      // 6D heading). A short gap is bridged with this sample held through it; after a long one the filter starts
      // again and says so through the fusion-valid flag.
      if (missed_instants_ > kFusionCatchUpInstants) {
        s.filter->reset();
      } else {
        for (std::uint32_t k = 0; k < missed_instants_; ++k) {
          (void)(reading.mag_valid
                     ? s.filter->update(vec(reading.gyr_rad_s), vec(reading.acc_mps2), vec(reading.mag_ut))
                     : s.filter->update(vec(reading.gyr_rad_s), vec(reading.acc_mps2)));
        }
      }
      const auto u = reading.mag_valid
                         ? s.filter->update(vec(reading.gyr_rad_s), vec(reading.acc_mps2), vec(reading.mag_ut))
                         : s.filter->update(vec(reading.gyr_rad_s), vec(reading.acc_mps2));
      (void)u;  // a non-finite sample is skipped by the filter; the clipping flag already tells
      const Quat<float> q = s.filter->heading_valid() ? s.filter->quat_9d() : s.filter->quat_6d();
      out.quat_wxyz = {q.w(), q.x(), q.y(), q.z()};
      if (s.filter->valid()) {
        flags |= proto::kImuFusionValid;
      }
      if (s.filter->rest()) {
        flags |= proto::kImuAtRest;
      }
      if (s.filter->mag_disturbed()) {
        flags |= proto::kImuMagDisturbance;
      }
      kin.imu[i].q_gs = q;
    }
    out.flags = flags;
    out.bus_error_count = s.bus_errors;
    out.clip_count = s.clips;
    kin.imu[i].acc_mps2 = vec(reading.acc_mps2);
    kin.imu[i].gyr_rad_s = vec(reading.gyr_rad_s);
  }
  missed_instants_ = 0;
  ++stats_.samples;
  frame.hub_flags = pending_hub_flags_;
  pending_hub_flags_ = 0;
  if (internal_error_) {
    frame.hub_flags |= proto::kHubInternalError;
  }
  if (time_synced_) {
    frame.hub_flags |= proto::kHubTimeSynced;
  }
  if (all_present) {
    recal_.push(kin);
  }
  if (streaming_) {
    const auto sent = send_message(link_, frame);
    if (!sent) {
      ++stats_.frames_not_sent;
    }
  }
}

std::uint32_t Hub::unix_time_s() const noexcept {
  if (!time_synced_) {
    return 0;
  }
  const std::uint64_t host_now_us = sync_host_us_ + (clock_.now_us() - sync_hub_us_);
  return static_cast<std::uint32_t>(host_now_us / 1000000U);
}

void Hub::finish_recalibration() noexcept {
  calib::CalibResult<float> r;
  if (!recal_.take_result(&r)) {
    return;
  }
  ++stats_.recalibrations;
  const proto::LeverArms rec = calib::lever_record(r, proto::LeverSource::kOnHub, lever_.generation + 1, unix_time_s());
  bool stored = false;
  // The solver's ok does not bound the result physically; the same bounds a pushed record must meet apply.
  if (r.ok() && r.lever.stacked().allFinite() && proto::first_out_of_bounds(rec) == 0) {
    stored = static_cast<bool>(store_.store(rec));
    if (stored) {
      lever_ = rec;
    } else {
      log(proto::Severity::kError, "recalibration ok but the NV store failed; previous lever arms kept");
    }
  }
  auto value = static_cast<std::uint32_t>(rec.status);
  value |= stored ? (1U << 8U) : 0U;
  value |= static_cast<std::uint32_t>(hundredths(r.excitation_hip)) << 16U;
  value |= static_cast<std::uint32_t>(hundredths(r.excitation_knee)) << 24U;
  event(proto::EventCode::kRecalibrationDone, proto::kNoImu,
        r.ok() ? proto::Severity::kInfo : proto::Severity::kWarning, static_cast<std::int32_t>(value));
  send(rec);
}

void Hub::ack(const proto::PacketView& p) noexcept {
  proto::Ack a;
  a.command = p.id;
  a.command_seq = p.seq;
  a.hub_time_us = clock_.now_us();
  send(a);
}

void Hub::nack(const proto::PacketView& p, proto::NackReason reason, std::uint16_t detail) noexcept {
  ++stats_.nacks;
  proto::Nack n;
  n.command = p.id;
  n.command_seq = p.seq;
  n.reason = reason;
  n.detail = detail;
  send(n);
}

void Hub::event(proto::EventCode code, std::uint8_t imu, proto::Severity severity, std::int32_t value) noexcept {
  proto::Event e;
  e.hub_time_us = clock_.now_us();
  e.code = code;
  e.imu = imu;
  e.severity = severity;
  e.value = value;
  send(e);
}

void Hub::log(proto::Severity level, const char* text) noexcept {
  proto::Log l;
  l.hub_time_us = clock_.now_us();
  l.level = level;
  std::size_t n = 0;
  while (n < proto::kMaxLogText && text[n] != '\0') {
    l.text[n] = text[n];
    ++n;
  }
  l.text_len = static_cast<std::uint8_t>(n);
  send(l);
}

void Hub::on_packet(const proto::PacketView& p) noexcept {
  using proto::MsgId;
  using proto::NackReason;
  if (!proto::is_command(p.id)) {
    // Hub-to-host messages echoed back, or ids this firmware does not know.
    nack(p, NackReason::kUnknownCommand, static_cast<std::uint16_t>(p.id));
    return;
  }
  ++stats_.commands;
  auto bad = [&](proto::Error e) {
    nack(p, e == proto::Error::kUnsupportedVersion ? NackReason::kUnsupportedVersion : NackReason::kBadPayload);
  };
  switch (p.id) {
    case MsgId::kStartStream: {
      streaming_ = true;
      send(device_info());
      ack(p);
      return;
    }
    case MsgId::kStopStream: {
      streaming_ = false;
      ack(p);
      return;
    }
    // The answer of these two is the message before the Ack. When the link has no room for it, an Ack alone would
    // tell the host "here it was" about a record that never left: Nack busy, and the host asks again.
    case MsgId::kGetDeviceInfo: {
      if (send(device_info())) {
        ack(p);
      } else {
        nack(p, NackReason::kBusy);
      }
      return;
    }
    case MsgId::kGetLeverArms: {
      if (send(lever_)) {
        ack(p);
      } else {
        nack(p, NackReason::kBusy);
      }
      return;
    }
    case MsgId::kSetLeverArms: {
      const auto m = proto::decode<proto::SetLeverArms>(p);
      if (!m) {
        // A record whose fields are fine but whose CRC is not gets its own reason: the host can tell a
        // corrupted transfer from a record it built wrong.
        const bool crc_fail = p.payload.size() >= proto::kLeverArmsSize &&
                              proto::crc32c(p.payload.subspan(0, proto::kLeverArmsCrcOffset)) !=
                                  (static_cast<std::uint32_t>(p.payload[proto::kLeverArmsCrcOffset]) |
                                   static_cast<std::uint32_t>(p.payload[proto::kLeverArmsCrcOffset + 1]) << 8U |
                                   static_cast<std::uint32_t>(p.payload[proto::kLeverArmsCrcOffset + 2]) << 16U |
                                   static_cast<std::uint32_t>(p.payload[proto::kLeverArmsCrcOffset + 3]) << 24U);
        if (crc_fail) {
          nack(p, NackReason::kBadRecordCrc);
        } else {
          bad(m.error());
        }
        return;
      }
      if (const std::uint16_t bad_vector = proto::first_out_of_bounds(m->record); bad_vector != 0) {
        nack(p, NackReason::kOutOfRange, bad_vector);  // the stored record stays as it was
        return;
      }
      if (recal_.busy()) {
        nack(p, NackReason::kBusy);
        return;
      }
      const auto stored = store_.store(m->record);
      if (!stored) {
        nack(p, NackReason::kStorageFailure, static_cast<std::uint16_t>(stored.error()));
        return;
      }
      lever_ = m->record;
      ack(p);
      return;
    }
    case MsgId::kRecalibrate: {
      const auto m = proto::decode<proto::Recalibrate>(p);
      if (!m) {
        bad(m.error());
        return;
      }
      for (const ImuSlot& s : imu_) {
        if (!s.present) {
          nack(p, NackReason::kInvalidState);
          return;
        }
      }
      const auto started = recal_.start(m->window_length_ms, config_.sample_rate_hz);
      if (!started) {
        switch (started.error()) {
          case RecalError::kBusy: nack(p, NackReason::kBusy); return;
          case RecalError::kWindowTooShort:
            nack(p, NackReason::kOutOfRange, static_cast<std::uint16_t>(kRecalMinWindowMs / 100U));
            return;
          case RecalError::kWindowTooLong:
          case RecalError::kBadRate:
            // detail: the longest window this rate allows, in tenths of a second.
            nack(p, NackReason::kOutOfRange,
                 static_cast<std::uint16_t>(Recalibrator::max_window_ms(config_.sample_rate_hz) / 100U));
            return;
        }
      }
      ack(p);
      return;
    }
    case MsgId::kSetConfig: {
      const auto m = proto::decode<proto::SetConfig>(p);
      if (!m) {
        bad(m.error());
        return;
      }
      if (!valid_rate(m->sample_rate_hz)) {
        nack(p, NackReason::kOutOfRange, m->sample_rate_hz);
        return;
      }
      if (!valid_acc_range(m->acc_range_g)) {
        nack(p, NackReason::kOutOfRange, m->acc_range_g);
        return;
      }
      if (!valid_gyr_range(m->gyr_range_dps)) {
        nack(p, NackReason::kOutOfRange, m->gyr_range_dps);
        return;
      }
      if (m->mag_enabled > 1) {
        nack(p, NackReason::kBadPayload, m->mag_enabled);
        return;
      }
      if (m->mag_enabled != 0 && !board_.mag_fitted) {
        nack(p, NackReason::kOutOfRange, m->mag_enabled);
        return;
      }
      if (recal_.busy()) {
        nack(p, NackReason::kBusy);
        return;
      }
      const proto::SetConfig previous = config_;
      apply_config(*m);
      for (const ImuSlot& s : imu_) {
        if (s.imu != nullptr && !s.present) {
          // A chip that cannot do the new setting (e.g. a range it lacks) keeps the hub on the old one.
          apply_config(previous);
          nack(p, NackReason::kOutOfRange);
          return;
        }
      }
      ack(p);
      return;
    }
    case MsgId::kTimeSync: {
      const auto m = proto::decode<proto::TimeSync>(p);
      if (!m) {
        bad(m.error());
        return;
      }
      sync_host_us_ = m->host_time_us;
      sync_hub_us_ = clock_.now_us();
      time_synced_ = true;
      ack(p);
      return;
    }
    case MsgId::kReset: {
      const auto m = proto::decode<proto::Reset>(p);
      if (!m || (m->kind != proto::ResetKind::kReboot && m->kind != proto::ResetKind::kFactory)) {
        nack(p, NackReason::kBadPayload);
        return;
      }
      if (m->kind == proto::ResetKind::kFactory) {
        if (!store_.erase_all()) {
          nack(p, NackReason::kStorageFailure);
          return;
        }
        lever_ = proto::LeverArms{};
      }
      ack(p);
      reset_requested_ = true;
      return;
    }
    default: nack(p, NackReason::kUnknownCommand, static_cast<std::uint16_t>(p.id)); return;
  }
}

}  // namespace legcal::firmware::app
