// Writing output files so that a crash or a full disk never leaves a truncated one behind.
#pragma once

#include <string>

namespace legcal::io {

/// Writes text to path.tmp, fsyncs it, renames it over path and fsyncs the directory. False with a message in *error
/// (if given) on failure; the temporary file is removed and path is left as it was.
[[nodiscard]] bool write_text_file_atomic(const std::string& path, const std::string& text, std::string* error);

}  // namespace legcal::io
