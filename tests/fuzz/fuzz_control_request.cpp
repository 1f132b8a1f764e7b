// Input: one line of the control API (host/daemon request parser, exactly what the socket runs). A request that
// parses is written again from what the parser kept and must parse to the same command and arguments: the
// parser keeps nothing it would itself reject.
#include <cstddef>
#include <cstdint>
#include <string>

#include "legcal/daemon/request.hpp"

// libFuzzer's entry point has this name.
// NOLINTNEXTLINE(readability-identifier-naming)
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string line(reinterpret_cast<const char*>(data), size);
  const auto req = legcal::daemon::parse_request(line);
  if (!req) {
    if (req.error().code.empty() || req.error().message.empty()) {
      __builtin_trap();  // every rejection says why
    }
    return 0;
  }
  nlohmann::ordered_json again = req->args.is_null() ? nlohmann::ordered_json::object() : req->args;
  again["cmd"] = req->cmd;
  if (!req->id.is_null()) {
    again["id"] = req->id;
  }
  const auto back = legcal::daemon::parse_request(again.dump());
  if (!back || back->cmd != req->cmd || back->args != req->args || back->id != req->id) {
    __builtin_trap();
  }
  return 0;
}
