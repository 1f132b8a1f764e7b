// Input: a legcald config file (host/daemon parse_config). A file that parses is printed in the file's own syntax
// (what `legcald --check-config` shows) and must parse again to the same effective configuration; a file that
// does not must say which line or key is wrong.
#include <cstddef>
#include <cstdint>
#include <string>

#include "legcal/daemon/config.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using legcal::daemon::DaemonConfig;
  const std::string text(reinterpret_cast<const char*>(data), size);
  DaemonConfig base;  // not default_config(): the fuzzer must not depend on the environment
  base.control_socket = "/run/legcal/legcald.sock";
  base.state_dir = "/var/lib/legcal";
  base.sim_dir = "/run/legcal/sim";
  const auto c = legcal::daemon::parse_config(text, base);
  if (!c) {
    if (c.error().message.empty() || (c.error().line == 0 && c.error().key.empty())) {
      __builtin_trap();
    }
    return 0;
  }
  const std::string printed = legcal::daemon::config_to_text(*c);
  const auto back = legcal::daemon::parse_config(printed, base);
  if (!back || legcal::daemon::config_to_text(*back) != printed) {
    __builtin_trap();
  }
  return 0;
}
