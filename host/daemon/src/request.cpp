#include "legcal/daemon/request.hpp"

#include <cmath>
#include <map>
#include <set>
#include <vector>

namespace legcal::daemon {

using nlohmann::ordered_json;

namespace {

// Keys each command accepts, and their types: 's' string, 'n' number, 'b' bool.
const std::map<std::string, std::map<std::string, char>>& schema() {
  static const std::map<std::string, std::map<std::string, char>> m = {
      {"version", {}},
      {"devices", {}},
      {"status", {{"device", 's'}}},
      {"calibrate", {{"device", 's'}, {"window_s", 'n'}, {"push", 'b'}, {"follow", 'b'}, {"attach", 'b'}}},
      {"solve", {{"device", 's'}}},
      {"cancel", {{"device", 's'}}},
      {"push", {{"device", 's'}, {"follow", 'b'}}},
      {"show", {{"device", 's'}}},
      {"record", {{"device", 's'}, {"duration_s", 'n'}}},
  };
  return m;
}

}  // namespace

Expected<nlohmann::ordered_json, BadRequest> parse_json_strict(const std::string& text) {
  bool duplicate = false;
  std::string duplicate_key;
  std::vector<std::set<std::string>> keys;
  const ordered_json::parser_callback_t cb = [&](int /*depth*/, ordered_json::parse_event_t ev, ordered_json& parsed) {
    if (ev == ordered_json::parse_event_t::object_start) {
      keys.emplace_back();
    } else if (ev == ordered_json::parse_event_t::object_end && !keys.empty()) {
      keys.pop_back();
    } else if (ev == ordered_json::parse_event_t::key && !keys.empty()) {
      const std::string k = parsed.get<std::string>();
      if (!keys.back().insert(k).second) {
        duplicate = true;
        duplicate_key = k;
      }
    }
    return true;
  };
  ordered_json j = ordered_json::parse(text, cb, false);
  if (j.is_discarded()) {
    return make_unexpected(BadRequest{"bad_request", "not a JSON object"});
  }
  if (!j.is_object()) {
    return make_unexpected(BadRequest{"bad_request", "a request is a JSON object"});
  }
  if (duplicate) {
    return make_unexpected(BadRequest{"bad_request", "key '" + duplicate_key + "' given twice"});
  }
  return j;
}

Expected<Request, BadRequest> parse_request(const std::string& line) {
  auto parsed = parse_json_strict(line);
  if (!parsed) {
    return make_unexpected(parsed.error());
  }
  ordered_json& j = *parsed;
  Request r;
  if (j.contains("id")) {
    if (!j["id"].is_string() && !j["id"].is_number_integer()) {
      return make_unexpected(BadRequest{"bad_request", "'id' must be a string or an integer"});
    }
    r.id = j["id"];
  }
  if (!j.contains("cmd") || !j["cmd"].is_string()) {
    return make_unexpected(BadRequest{"bad_request", "missing string 'cmd'"});
  }
  r.cmd = j["cmd"].get<std::string>();
  const auto s = schema().find(r.cmd);
  if (s == schema().end()) {
    return make_unexpected(BadRequest{"unknown_command", "unknown cmd '" + r.cmd + "'"});
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() == "cmd" || it.key() == "id") {
      continue;
    }
    const auto k = s->second.find(it.key());
    if (k == s->second.end()) {
      return make_unexpected(BadRequest{"bad_request", "unknown key '" + it.key() + "' for cmd '" + r.cmd + "'"});
    }
    const bool ok = (k->second == 's' && it->is_string()) || (k->second == 'b' && it->is_boolean()) ||
                    (k->second == 'n' && it->is_number() && std::isfinite(it->get<double>()));
    if (!ok) {
      const char* type = k->second == 's' ? "a string" : k->second == 'b' ? "true or false" : "a number";
      return make_unexpected(BadRequest{"bad_request", "'" + it.key() + "' must be " + type});
    }
    r.args[it.key()] = *it;
  }
  if (r.args.contains("window_s")) {
    const double w = r.args["window_s"].get<double>();
    if (w < 2.0 || w > 600.0) {
      return make_unexpected(BadRequest{"bad_request", "'window_s' must be in [2, 600]"});
    }
  }
  if (r.cmd == "record") {
    if (!r.args.contains("duration_s")) {
      return make_unexpected(BadRequest{"bad_request", "record needs 'duration_s'"});
    }
    const double d = r.args["duration_s"].get<double>();
    if (d <= 0.0 || d > 3600.0) {
      return make_unexpected(BadRequest{"bad_request", "'duration_s' must be in (0, 3600]"});
    }
  }
  return r;
}

Expected<std::string, BadRequest> http_action_line(const std::string& action, const std::string& device,
                                                   const std::string& body) {
  if (action != "calibrate" && action != "push" && action != "cancel") {
    return make_unexpected(BadRequest{"unknown_command", "unknown action '" + action + "'"});
  }
  ordered_json r = {{"cmd", action}, {"device", device}};
  if (!body.empty()) {
    auto parsed = parse_json_strict(body);
    if (!parsed) {
      return make_unexpected(parsed.error());
    }
    for (auto it = parsed->begin(); it != parsed->end(); ++it) {
      if (action != "calibrate" || (it.key() != "window_s" && it.key() != "push")) {
        return make_unexpected(BadRequest{"bad_request", "unknown key '" + it.key() + "' for " + action});
      }
      r[it.key()] = *it;
    }
  }
  std::string line = r.dump();
  const auto checked = parse_request(line);
  if (!checked) {
    return make_unexpected(checked.error());
  }
  return line;
}

}  // namespace legcal::daemon
