// The `http` configuration value; no HTTP library here, so the config parser and its fuzz target need none.
#include "legcal/daemon/http_listen.hpp"

#include <cstdlib>

#include <arpa/inet.h>

namespace legcal::daemon {

Expected<std::optional<HttpListen>, std::string> parse_http_listen(const std::string& spec) {
  if (spec.empty() || spec == "off") {
    return std::optional<HttpListen>();
  }
  HttpListen l;
  std::string port;
  if (spec[0] == '[') {
    const auto close = spec.find(']');
    if (close == std::string::npos || close + 1 >= spec.size() || spec[close + 1] != ':') {
      return make_unexpected(std::string("expected [IPV6]:PORT, got '") + spec + "'");
    }
    l.host = spec.substr(1, close - 1);
    port = spec.substr(close + 2);
    in6_addr a6{};
    if (inet_pton(AF_INET6, l.host.c_str(), &a6) != 1) {
      return make_unexpected("'" + l.host + "' is not an IPv6 address");
    }
  } else {
    const auto colon = spec.rfind(':');
    if (colon != std::string::npos) {
      if (colon > 0) {
        l.host = spec.substr(0, colon);
      }
      port = spec.substr(colon + 1);
    } else {
      port = spec;
    }
    in_addr a4{};
    if (inet_pton(AF_INET, l.host.c_str(), &a4) != 1) {
      return make_unexpected("'" + l.host + "' is not an IPv4 address (IPv6: [ADDR]:PORT)");
    }
  }
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos ||
      std::atoi(port.c_str()) > 65535) {
    return make_unexpected("expected a port 0..65535, got '" + port + "' (the value: off, PORT or ADDR:PORT)");
  }
  l.port = std::atoi(port.c_str());
  return std::optional<HttpListen>(l);
}

std::string to_string(const HttpListen& l) {
  const bool v6 = l.host.find(':') != std::string::npos;
  return (v6 ? "[" + l.host + "]" : l.host) + ":" + std::to_string(l.port);
}

}  // namespace legcal::daemon
