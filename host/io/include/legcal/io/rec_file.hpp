// Recording files (format: legcal/proto/record.hpp) on the host: an append-only writer, a reader that tolerates a
// truncated tail, and the conversions to and from the CSV recording (`legcal export` / `legcal import`).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "legcal/io/recording.hpp"
#include "legcal/proto/record.hpp"
#include "legcal/util/expected.hpp"
#include "legcal/util/span.hpp"

namespace legcal::io {

struct StoredFrame {
  std::uint64_t host_rx_us = 0;     ///< host monotonic time since RecordingHeader::start_unix_us
  std::vector<std::uint8_t> frame;  ///< one wire frame (sync .. CRC-16) as received
};

struct RecFile {
  proto::RecordingHeader header;
  std::vector<StoredFrame> frames;
  proto::ScanStats scan;  ///< corrupt stretches skipped, truncated tail
};

/// Parses a whole recording held in memory. Fails only when the header is unusable; damaged records are
/// skipped and counted in scan, a truncated tail is reported in scan.truncated_tail_bytes.
[[nodiscard]] Expected<RecFile, std::string> parse_rec(Span<const std::uint8_t> bytes);
[[nodiscard]] Expected<RecFile, std::string> read_rec_file(const std::string& path);

/// Writes a recording as it happens: the header once, then one record per frame, each flushed to the OS at
/// once, so a crash loses at most the record being written (the reader reports it as a truncated tail).
class RecWriter {
 public:
  RecWriter() = default;
  RecWriter(const RecWriter&) = delete;
  RecWriter& operator=(const RecWriter&) = delete;
  ~RecWriter();

  /// Creates path (fails if it exists: a recording is never overwritten) and writes the header.
  [[nodiscard]] bool open(const std::string& path, const proto::RecordingHeader& header, std::string* error);
  [[nodiscard]] bool append(std::uint64_t host_rx_us, Span<const std::uint8_t> frame, std::string* error);
  [[nodiscard]] bool close(std::string* error);

 private:
  std::FILE* file_ = nullptr;
};

struct ExportStats {
  std::size_t samples = 0;             ///< rows written
  std::size_t lost_samples = 0;        ///< sample_seq gaps
  std::size_t dropped_samples = 0;     ///< repeated or non-increasing sample times (dropped)
  std::size_t absent_imu_samples = 0;  ///< samples where an IMU of the device reported no data (written as 0)
  std::size_t log_messages = 0;        ///< Log messages (their texts become comments)
  std::size_t other_messages = 0;      ///< frames that are neither SampleFrames nor Logs
  std::size_t bad_frames = 0;          ///< records whose frame does not parse (CRC-16 or unknown version)
};

/// The SampleFrames of a recording as a CSV recording: t = hub sample time in seconds, groups from DeviceInfo
/// (an IMU with chip kNone is left out, mag and quat columns follow its capability bits); Log texts become
/// comments after two lines describing the device and the recording.
[[nodiscard]] Expected<Recording, std::string> rec_to_csv(const RecFile& rec, ExportStats* stats);

struct ImportStats {
  std::size_t samples = 0;
  std::size_t clipped_samples = 0;  ///< IMU samples with a value outside the wire range (saturated)
  double time_shift_s = 0.0;        ///< added to t so the first sample is not before 0 (hub time is unsigned)
};

/// A CSV recording as the recording a hub would have produced (what the replay fake plays): DeviceInfo from the
/// columns present and the median sample step, the CSV's comments as Log messages, then one SampleFrame per row,
/// host receive time = sample time. Values are
/// quantised to the wire's fixed point (messages.hpp). Fails if path exists; written to path.tmp, then renamed.
[[nodiscard]] bool csv_to_rec_file(const Recording& csv, const std::string& path, std::uint64_t start_unix_us,
                                   ImportStats* stats, std::string* error);

}  // namespace legcal::io
