#include "legcal/io/file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <unistd.h>

namespace legcal::io {
namespace {

bool fail(std::string* error, const std::string& what, const std::string& tmp) {
  if (error != nullptr) {
    *error = what + ": " + std::strerror(errno);
  }
  if (!tmp.empty()) {
    ::unlink(tmp.c_str());
  }
  return false;
}

}  // namespace

bool write_text_file_atomic(const std::string& path, const std::string& text, std::string* error) {
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return fail(error, "cannot create '" + tmp + "'", "");
  }
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) {
      continue;
    }
    if (n <= 0) {
      ::close(fd);
      return fail(error, "write to '" + tmp + "' failed", tmp);
    }
    done += static_cast<std::size_t>(n);
  }
  // The data must be on disk before the rename makes it visible, or a crash can leave an empty file in place of
  // the old one.
  if (::fsync(fd) != 0) {
    ::close(fd);
    return fail(error, "fsync of '" + tmp + "' failed", tmp);
  }
  if (::close(fd) != 0) {
    return fail(error, "close of '" + tmp + "' failed", tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    return fail(error, "cannot rename '" + tmp + "' to '" + path + "'", tmp);
  }
  // And the rename itself is durable only once the directory is synced.
  const std::size_t slash = path.find_last_of('/');
  const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
  return true;
}

}  // namespace legcal::io
