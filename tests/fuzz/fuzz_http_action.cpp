// Input: the first byte picks the dashboard's write action (calibrate, push, cancel, or an unknown one), the rest is
// the POST body (host/daemon http_action_line, exactly what legcald's HTTP side runs before the control server). A
// body that is taken must give a control line the socket's parser accepts, for the action's own command and device,
// with only the keys the action allows (never follow: the HTTP side must not block on an operation).
#include <cstddef>
#include <cstdint>
#include <string>

#include "legcal/daemon/request.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) {
    return 0;
  }
  static const char* const kActions[] = {"calibrate", "push", "cancel", "record"};
  const std::string action = kActions[data[0] % 4];
  const std::string body(reinterpret_cast<const char*>(data) + 1, size - 1);
  const auto line = legcal::daemon::http_action_line(action, "cafe0001", body);
  if (!line) {
    if (line.error().code.empty() || line.error().message.empty()) {
      __builtin_trap();  // every rejection says why
    }
    return 0;
  }
  if (action == "record") {
    __builtin_trap();  // not an action of the dashboard
  }
  const auto req = legcal::daemon::parse_request(*line);
  if (!req || req->cmd != action || req->args.value("device", std::string()) != "cafe0001") {
    __builtin_trap();
  }
  for (auto it = req->args.begin(); it != req->args.end(); ++it) {
    const bool allowed =
        it.key() == "device" || (action == "calibrate" && (it.key() == "window_s" || it.key() == "push"));
    if (!allowed) {
      __builtin_trap();
    }
  }
  return 0;
}
