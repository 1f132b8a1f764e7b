#include "legcal/io/rec_file.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "legcal/io/hex.hpp"
#include "legcal/proto/frame.hpp"
#include "legcal/proto/messages.hpp"
#include "legcal/version.hpp"

namespace legcal::io {
namespace {

Unexpected<std::string> fail(std::string message) {
  return make_unexpected(std::move(message));
}

void set(std::string* error, std::string message) {
  if (error != nullptr) {
    *error = std::move(message);
  }
}

}  // namespace

Expected<RecFile, std::string> parse_rec(Span<const std::uint8_t> bytes) {
  const auto header = proto::parse_recording_header(bytes);
  if (!header) {
    return fail(std::string("recording header: ") + proto::to_string(header.error()));
  }
  RecFile rec;
  rec.header = *header;
  const Span<const std::uint8_t> body = bytes.subspan(header->size, bytes.size() - header->size);
  rec.scan = proto::scan_records(body, [&](const proto::RecordView& r) {
    rec.frames.push_back(StoredFrame{r.host_rx_us, std::vector<std::uint8_t>(r.frame.begin(), r.frame.end())});
  });
  return rec;
}

Expected<RecFile, std::string> read_rec_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return fail("cannot open '" + path + "'");
  }
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    return fail("read error on '" + path + "'");
  }
  auto rec = parse_rec(Span<const std::uint8_t>(bytes.data(), bytes.size()));
  if (!rec) {
    return fail("'" + path + "': " + rec.error());
  }
  return rec;
}

RecWriter::~RecWriter() {
  if (file_ != nullptr) {
    std::fclose(file_);
  }
}

bool RecWriter::open(const std::string& path, const proto::RecordingHeader& header, std::string* error) {
  if (file_ != nullptr) {
    set(error, "recording already open");
    return false;
  }
  std::array<std::uint8_t, proto::kMaxRecHeaderSize> buf{};
  const auto n = proto::encode_recording_header(header, Span<std::uint8_t>(buf));
  if (!n) {
    set(error, std::string("cannot encode header: ") + proto::to_string(n.error()));
    return false;
  }
  file_ = std::fopen(path.c_str(), "wbx");  // x: never overwrite a recording
  if (file_ == nullptr) {
    set(error, "cannot create '" + path + "' (does it exist already?)");
    return false;
  }
  if (std::fwrite(buf.data(), 1, *n, file_) != *n || std::fflush(file_) != 0) {
    set(error, "write to '" + path + "' failed");
    return false;
  }
  return true;
}

bool RecWriter::append(std::uint64_t host_rx_us, Span<const std::uint8_t> frame, std::string* error) {
  if (file_ == nullptr) {
    set(error, "recording not open");
    return false;
  }
  std::array<std::uint8_t, proto::kMaxRecordSize> buf{};
  const auto n = proto::encode_record(host_rx_us, frame, Span<std::uint8_t>(buf));
  if (!n) {
    set(error, std::string("cannot encode record: ") + proto::to_string(n.error()));
    return false;
  }
  if (std::fwrite(buf.data(), 1, *n, file_) != *n || std::fflush(file_) != 0) {
    set(error, "write failed");
    return false;
  }
  return true;
}

bool RecWriter::close(std::string* error) {
  if (file_ == nullptr) {
    return true;
  }
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (rc != 0) {
    set(error, "close failed");
    return false;
  }
  return true;
}

Expected<Recording, std::string> rec_to_csv(const RecFile& rec, ExportStats* stats) {
  ExportStats st;
  const proto::DeviceInfo& dev = rec.header.device;
  Recording out;
  for (std::size_t s = 0; s < kImuCount; ++s) {
    out.has_imu[s] = dev.imu_chip[s] != proto::ImuChip::kNone;
    out.has_mag[s] = out.has_imu[s] && (dev.imu_caps[s] & proto::kCapMag) != 0;
    out.has_quat[s] = out.has_imu[s] && (dev.imu_caps[s] & proto::kCapQuat) != 0;
  }
  if (!out.has_imu[0] && !out.has_imu[1] && !out.has_imu[2]) {
    return fail("the recording's DeviceInfo names no IMU");
  }
  std::vector<proto::SampleFrame> samples;
  std::vector<std::string> logs;
  for (const StoredFrame& f : rec.frames) {
    const auto p = proto::parse_frame(Span<const std::uint8_t>(f.frame.data(), f.frame.size()));
    if (!p) {
      ++st.bad_frames;
      continue;
    }
    if (p->id == proto::MsgId::kLog) {
      const auto log = proto::decode<proto::Log>(*p);
      if (log) {
        logs.emplace_back(log->text.data(), log->text_len);
        ++st.log_messages;
      } else {
        ++st.bad_frames;
      }
      continue;
    }
    if (p->id != proto::MsgId::kSampleFrame) {
      ++st.other_messages;
      continue;
    }
    const auto s = proto::decode<proto::SampleFrame>(*p);
    if (!s) {
      ++st.bad_frames;
      continue;
    }
    samples.push_back(*s);
  }
  // Frames may have arrived reordered; the hub's sample time orders them.
  std::stable_sort(samples.begin(), samples.end(), [](const proto::SampleFrame& a, const proto::SampleFrame& b) {
    return a.timestamp_us < b.timestamp_us;
  });
  const proto::SampleFrame* prev = nullptr;
  for (const proto::SampleFrame& s : samples) {
    if (prev != nullptr && s.timestamp_us <= prev->timestamp_us) {
      ++st.dropped_samples;
      continue;
    }
    if (prev != nullptr && s.sample_seq - prev->sample_seq > 1U && s.sample_seq - prev->sample_seq < 0x80000000U) {
      st.lost_samples += s.sample_seq - prev->sample_seq - 1U;
    }
    prev = &s;
    out.t_s.push_back(static_cast<double>(s.timestamp_us) * 1e-6);
    std::array<ImuRow, kImuCount> row{};
    for (std::size_t k = 0; k < kImuCount; ++k) {
      if (!out.has_imu[k]) {
        continue;
      }
      const proto::ImuSample& m = s.imu[k];
      if ((m.flags & proto::kImuPresent) == 0) {
        ++st.absent_imu_samples;
      }
      for (std::size_t a = 0; a < 3; ++a) {
        row[k].acc_mps2[a] = static_cast<double>(m.acc_mps2[a]);
        row[k].gyr_rad_s[a] = static_cast<double>(m.gyr_rad_s[a]);
        row[k].mag_ut[a] = static_cast<double>(m.mag_ut[a]);
      }
      if (out.has_quat[k]) {
        // Renormalise: Q14 rounding leaves the norm off 1 by up to ~1e-4.
        double n2 = 0.0;
        for (const float q : m.quat_wxyz) {
          n2 += static_cast<double>(q) * static_cast<double>(q);
        }
        const double inv = n2 > 0.0 ? 1.0 / std::sqrt(n2) : 0.0;
        for (std::size_t q = 0; q < 4; ++q) {
          row[k].quat_wxyz[q] = n2 > 0.0 ? static_cast<double>(m.quat_wxyz[q]) * inv : (q == 0 ? 1.0 : 0.0);
        }
      }
    }
    out.rows.push_back(row);
  }
  st.samples = out.size();
  if (out.t_s.empty()) {
    return fail("the recording has no SampleFrame");
  }
  char buf[160];
  std::snprintf(buf, sizeof buf, "legcal export: device serial %s, firmware %u.%u.%u, protocol %u, %u Hz",
                serial_text(dev.serial).c_str(), dev.fw_major, dev.fw_minor, dev.fw_patch, dev.protocol_version,
                dev.sample_rate_hz);
  out.comments.emplace_back(buf);
  std::snprintf(buf, sizeof buf, "recording start_unix_us %llu; samples %zu, lost %zu, truncated tail %zu bytes",
                static_cast<unsigned long long>(rec.header.start_unix_us), st.samples, st.lost_samples,
                rec.scan.truncated_tail_bytes);
  out.comments.emplace_back(buf);
  // Log texts (a CSV's own comments after `legcal import`) follow, so provenance survives a round trip.
  out.comments.insert(out.comments.end(), logs.begin(), logs.end());
  if (stats != nullptr) {
    *stats = st;
  }
  return out;
}

bool csv_to_rec_file(const Recording& csv, const std::string& path, std::uint64_t start_unix_us, ImportStats* stats,
                     std::string* error) {
  ImportStats st;
  if (csv.size() == 0) {
    set(error, "the CSV recording has no rows");
    return false;
  }
  st.time_shift_s = csv.t_s.front() < 0.0 ? -csv.t_s.front() : 0.0;
  std::vector<std::uint64_t> t_us(csv.size());
  for (std::size_t i = 0; i < csv.size(); ++i) {
    const double us = std::round((csv.t_s[i] + st.time_shift_s) * 1e6);
    if (!(us >= 0.0) || us > 1.8e19) {
      set(error, "row " + std::to_string(i + 1) + ": time out of range");
      return false;
    }
    t_us[i] = static_cast<std::uint64_t>(us);
    if (i > 0 && t_us[i] <= t_us[i - 1]) {
      set(error, "rows " + std::to_string(i) + " and " + std::to_string(i + 1) +
                     " have the same time to the microsecond (the wire's resolution)");
      return false;
    }
  }
  proto::RecordingHeader header;
  header.start_unix_us = start_unix_us;
  proto::DeviceInfo& dev = header.device;
  // An imported recording names legcal, the program that wrote it, as its device firmware.
  dev.fw_major = legcal::version::kMajor;
  dev.fw_minor = legcal::version::kMinor;
  dev.fw_patch = legcal::version::kPatch;
  for (std::size_t s = 0; s < kImuCount; ++s) {
    dev.imu_chip[s] = csv.has_imu[s] ? proto::ImuChip::kSimulated : proto::ImuChip::kNone;
    dev.imu_port[s] = static_cast<std::uint8_t>(s);
    dev.imu_caps[s] =
        static_cast<std::uint8_t>((csv.has_mag[s] ? proto::kCapMag : 0U) | (csv.has_quat[s] ? proto::kCapQuat : 0U));
  }
  if (csv.size() > 1) {
    std::vector<double> dt;
    for (std::size_t i = 1; i < csv.size(); ++i) {
      dt.push_back(csv.t_s[i] - csv.t_s[i - 1]);
    }
    std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
    const double rate = std::round(1.0 / dt[dt.size() / 2]);
    dev.sample_rate_hz = static_cast<std::uint16_t>(std::min(rate, 65535.0));
  }
  dev.acc_range_g = 16;
  dev.gyr_range_dps = 2000;

  if (std::FILE* existing = std::fopen(path.c_str(), "rb")) {
    std::fclose(existing);
    set(error, "'" + path + "' exists already (a recording is never overwritten)");
    return false;
  }
  const std::string tmp = path + ".tmp";
  std::remove(tmp.c_str());
  {
    RecWriter w;
    if (!w.open(tmp, header, error)) {
      return false;
    }
    std::array<std::uint8_t, proto::kMaxFrameSize> frame{};
    std::uint8_t link_seq = 0;
    // The CSV's comments travel as Log messages before the samples (cut to the Log's 96 bytes each).
    for (const std::string& c : csv.comments) {
      proto::Log log;
      log.hub_time_us = t_us[0];
      log.text_len = static_cast<std::uint8_t>(std::min(c.size(), proto::kMaxLogText));
      std::copy(c.begin(), c.begin() + log.text_len, log.text.begin());
      const auto n = proto::encode_frame(log, link_seq++, Span<std::uint8_t>(frame));
      if (!n || !w.append(0, Span<const std::uint8_t>(frame.data(), *n), error)) {
        set(error, "cannot write a comment as a Log message");
        std::remove(tmp.c_str());
        return false;
      }
    }
    for (std::size_t i = 0; i < csv.size(); ++i) {
      proto::SampleFrame s;
      s.sample_seq = static_cast<std::uint32_t>(i);
      s.timestamp_us = t_us[i];
      for (std::size_t k = 0; k < kImuCount; ++k) {
        if (!csv.has_imu[k]) {
          s.imu[k].flags = 0;
          continue;
        }
        const ImuRow& r = csv.rows[i][k];
        proto::ImuSample& m = s.imu[k];
        for (std::size_t a = 0; a < 3; ++a) {
          m.acc_mps2[a] = static_cast<float>(r.acc_mps2[a]);
          m.gyr_rad_s[a] = static_cast<float>(r.gyr_rad_s[a]);
          m.mag_ut[a] = csv.has_mag[k] ? static_cast<float>(r.mag_ut[a]) : 0.0F;
        }
        for (std::size_t q = 0; q < 4; ++q) {
          m.quat_wxyz[q] = static_cast<float>(r.quat_wxyz[q]);
        }
        m.flags = static_cast<std::uint8_t>(proto::kImuPresent | (csv.has_mag[k] ? proto::kImuMagValid : 0U) |
                                            (csv.has_quat[k] ? proto::kImuFusionValid : 0U));
      }
      const auto n = proto::encode_frame(s, link_seq++, Span<std::uint8_t>(frame));
      if (!n) {
        set(error, std::string("cannot encode sample: ") + proto::to_string(n.error()));
        std::remove(tmp.c_str());
        return false;
      }
      // The encoder saturates out-of-range values and flags them; read the flags back to report it.
      const auto back =
          proto::decode<proto::SampleFrame>(*proto::parse_frame(Span<const std::uint8_t>(frame.data(), *n)));
      for (std::size_t k = 0; k < kImuCount; ++k) {
        st.clipped_samples += (back->imu[k].flags & proto::kImuClipping) != 0 ? 1U : 0U;
      }
      if (!w.append(t_us[i] - t_us[0], Span<const std::uint8_t>(frame.data(), *n), error)) {
        std::remove(tmp.c_str());
        return false;
      }
    }
    if (!w.close(error)) {
      std::remove(tmp.c_str());
      return false;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    set(error, "cannot rename '" + tmp + "' to '" + path + "'");
    std::remove(tmp.c_str());
    return false;
  }
  st.samples = csv.size();
  if (stats != nullptr) {
    *stats = st;
  }
  return true;
}

}  // namespace legcal::io
