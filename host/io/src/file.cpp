#include "legcal/io/file.hpp"

#include <cstdio>
#include <fstream>

namespace legcal::io {

bool write_text_file_atomic(const std::string& path, const std::string& text, std::string* error) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) {
      if (error != nullptr) {
        *error = "cannot create '" + tmp + "'";
      }
      return false;
    }
    out << text;
    out.flush();
    if (!out) {
      if (error != nullptr) {
        *error = "write to '" + tmp + "' failed";
      }
      std::remove(tmp.c_str());
      return false;
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    if (error != nullptr) {
      *error = "cannot rename '" + tmp + "' to '" + path + "'";
    }
    std::remove(tmp.c_str());
    return false;
  }
  return true;
}

}  // namespace legcal::io
