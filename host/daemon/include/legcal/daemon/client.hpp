// Client side of legcald's control socket (host/daemon/README.md): what `legcal devices|status|calibrate|push|
// show|record` use.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "legcal/util/expected.hpp"

namespace legcal::daemon {

/// $XDG_RUNTIME_DIR/legcal when set, else /run/legcal (the daemon's defaults derive from it too).
[[nodiscard]] std::string default_runtime_dir();
/// $LEGCAL_SOCKET, else default_runtime_dir()/legcald.sock, else (when that does not exist and the system
/// service's does) /run/legcal/legcald.sock.
[[nodiscard]] std::string default_socket_path();

class Client {
 public:
  Client() = default;
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  Client(Client&& o) noexcept : fd_(o.fd_), buf_(std::move(o.buf_)) { o.fd_ = -1; }
  Client& operator=(Client&& o) noexcept;
  ~Client();

  [[nodiscard]] static Expected<Client, std::string> connect(const std::string& path);
  [[nodiscard]] Expected<void, std::string> send(const nlohmann::ordered_json& request);
  /// The next response line; an error on timeout (timeout_ms < 0 waits forever) or when the daemon closed.
  [[nodiscard]] Expected<nlohmann::ordered_json, std::string> read(int timeout_ms);

 private:
  int fd_ = -1;
  std::string buf_;
};

}  // namespace legcal::daemon
