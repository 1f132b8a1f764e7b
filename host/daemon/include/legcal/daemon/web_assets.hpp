// The dashboard's files (host/daemon/web), embedded into legcald at build time (host/daemon/cmake/embed_web.cmake).
#pragma once

#include <cstddef>
#include <vector>

namespace legcal::daemon {

struct WebAsset {
  const char* path;  ///< "/index.html", "/app.js", ...
  const char* content_type;
  const unsigned char* data;
  std::size_t size;
};

[[nodiscard]] const std::vector<WebAsset>& web_assets();

}  // namespace legcal::daemon
