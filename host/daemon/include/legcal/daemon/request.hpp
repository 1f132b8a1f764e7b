// The control API's request parser (host/daemon/README.md documents the protocol). Kept apart from the server so
// the fuzz target (tests/fuzz/fuzz_control_request.cpp) exercises exactly what the socket runs.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "legcal/util/expected.hpp"

namespace legcal::daemon {

struct Request {
  nlohmann::ordered_json id;  ///< echoed; null when absent
  std::string cmd;
  nlohmann::ordered_json args;  ///< only the command's own keys, each of its type and range
};

struct BadRequest {
  std::string code;  ///< "bad_request" or "unknown_command"
  std::string message;
};

/// One JSON object with no repeated key at any depth (the HTTP side's request bodies use it too). Never throws.
[[nodiscard]] Expected<nlohmann::ordered_json, BadRequest> parse_json_strict(const std::string& text);

/// Strict: one JSON object, no repeated key at any depth, a known cmd, only that command's keys, each of its type,
/// numbers finite and in range. Never throws, whatever the line holds.
[[nodiscard]] Expected<Request, BadRequest> parse_request(const std::string& line);

/// The dashboard's write actions (POST /api/devices/DEVICE/ACTION with an optional JSON body) as a control request
/// line: ACTION is calibrate, push or cancel; the body is empty or one strict JSON object whose keys the action
/// takes (calibrate: window_s and push; the others: none), so no action can follow an operation (the HTTP side
/// never blocks on one). The line is checked by parse_request, so every rule of the socket holds. Never throws.
[[nodiscard]] Expected<std::string, BadRequest> http_action_line(const std::string& action, const std::string& device,
                                                                 const std::string& body);

}  // namespace legcal::daemon
