// A fresh directory under /tmp for one test, removed with everything in it when the test ends.
#pragma once

#include <cstdlib>
#include <string>

#include <unistd.h>

namespace legcal::test {

struct TempDir {
  explicit TempDir(const char* prefix = "legcal_test") {
    std::string tmpl = std::string("/tmp/") + prefix + "_XXXXXX";
    path = ::mkdtemp(tmpl.data());
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() { (void)std::system(("rm -rf '" + path + "'").c_str()); }
  std::string path;
};

}  // namespace legcal::test
