// The `http` configuration value of legcald (legcal/daemon/http.hpp serves it): no HTTP library here, so the
// config parser and its fuzz target need none.
#pragma once

#include <optional>
#include <string>

#include "legcal/util/expected.hpp"

namespace legcal::daemon {

struct HttpListen {
  std::string host = "127.0.0.1";
  int port = 0;  ///< 0: any free port (the log names it)
};

/// The `http` value: "" or "off" (no HTTP server); "PORT" or ":PORT" (127.0.0.1:PORT); "IPV4:PORT";
/// "[IPV6]:PORT". Hosts are numeric addresses only; an error says what is wrong.
[[nodiscard]] Expected<std::optional<HttpListen>, std::string> parse_http_listen(const std::string& spec);
/// HOST:PORT ([HOST]:PORT for IPv6), as parse_http_listen reads it back.
[[nodiscard]] std::string to_string(const HttpListen& l);

}  // namespace legcal::daemon
