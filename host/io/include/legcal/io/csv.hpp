// CSV recording reader and writer (format: README, "Recording format").
#pragma once

#include <cstddef>
#include <iosfwd>
#include <string>

#include "legcal/io/recording.hpp"
#include "legcal/util/expected.hpp"

namespace legcal::io {

struct CsvError {
  std::size_t line = 0;  ///< 1-based line of the input where the problem is; 0 when it is not tied to a line
  std::string message;
};

/// Parses a whole CSV recording. Fails (never half-fills) on a malformed row, a non-finite value, time that does
/// not increase, a missing column of a partially present group, or no IMU at all.
[[nodiscard]] Expected<Recording, CsvError> read_csv(std::istream& in);
[[nodiscard]] Expected<Recording, CsvError> read_csv_file(const std::string& path);

/// Writes every column the recording has, with full double precision so that a round trip is exact.
void write_csv(const Recording& rec, std::ostream& out);
/// Writes to PATH.tmp then renames, so a crash never leaves a half-written recording under PATH.
[[nodiscard]] bool write_csv_file(const Recording& rec, const std::string& path, std::string* error);

}  // namespace legcal::io
