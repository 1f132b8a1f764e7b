#include "legcal/session/history.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <sys/stat.h>

#include "legcal/calib/calibrate.hpp"
#include "legcal/io/file.hpp"
#include "legcal/io/hex.hpp"
#include "legcal/session/record.hpp"
#include "legcal/session/status_json.hpp"

namespace legcal::session {

using nlohmann::ordered_json;

std::string HistoryStore::path_for(std::uint64_t serial) const {
  return dir_ + "/" + io::serial_text(serial) + ".json";
}

ordered_json HistoryStore::load(std::uint64_t serial, std::string* warning) const {
  const std::string path = path_for(serial);
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return ordered_json::object();
  }
  std::stringstream ss;
  ss << in.rdbuf();
  ordered_json doc = ordered_json::parse(ss.str(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("history") || !doc["history"].is_array()) {
    const std::string aside = path + ".corrupt";
    std::rename(path.c_str(), aside.c_str());
    if (warning != nullptr) {
      *warning = "state file '" + path + "' does not parse; moved to '" + aside + "'";
    }
    return ordered_json::object();
  }
  return doc;
}

bool HistoryStore::save(std::uint64_t serial, const ordered_json& doc, std::string* error) const {
  ::mkdir(dir_.c_str(), 0750);
  return io::write_text_file_atomic(path_for(serial), doc.dump(2) + "\n", error);
}

// ---------------------------------------------------------------------------------------------------------------

History::History(std::uint64_t serial, const HistoryStore* store, std::size_t limit)
    : serial_(serial), store_(store), limit_(limit) {
  if (store_ != nullptr) {
    doc_ = store_->load(serial_, &load_warning_);
  }
  if (!doc_.is_object() || doc_.empty()) {
    doc_ = ordered_json::object();
    doc_["serial"] = io::serial_text(serial_);
    doc_["history"] = ordered_json::array();
  }
}

std::uint64_t History::next_op_id() const {
  std::uint64_t next = 1;
  for (const auto& h : doc_["history"]) {
    if (h.contains("op") && h["op"].is_number_unsigned()) {
      next = std::max(next, h["op"].get<std::uint64_t>() + 1);
    }
  }
  return next;
}

std::optional<proto::LeverArms> History::current_record() const {
  if (!doc_.contains("current") || !doc_["current"].contains("record_hex") ||
      !doc_["current"]["record_hex"].is_string()) {
    return std::nullopt;
  }
  return record_from_hex(doc_["current"]["record_hex"].get<std::string>());
}

void History::set_current(const proto::LeverArms& r) {
  doc_["current"] = record_to_json(r);
}

void History::set_device(const proto::DeviceInfo& d) {
  doc_["device"] = device_info_to_json(d);
}

std::uint32_t History::last_generation() const {
  if (doc_.contains("last_generation") && doc_["last_generation"].is_number_unsigned()) {
    return doc_["last_generation"].get<std::uint32_t>();
  }
  return 0;
}

void History::set_last_generation(std::uint32_t generation) {
  doc_["last_generation"] = generation;
}

void History::append(ordered_json entry) {
  doc_["history"].push_back(std::move(entry));
  while (doc_["history"].size() > limit_) {
    doc_["history"].erase(doc_["history"].begin());
  }
}

void History::append_drift_report(ordered_json report) {
  doc_["drift_reports"].push_back(std::move(report));
  while (doc_["drift_reports"].size() > limit_) {
    doc_["drift_reports"].erase(doc_["drift_reports"].begin());
  }
}

std::optional<ordered_json> History::find(std::uint64_t op) const {
  for (const auto& h : doc_["history"]) {
    if (h.contains("op") && h["op"] == op) {
      return h;
    }
  }
  return std::nullopt;
}

std::optional<proto::LeverArms> History::latest_ok_record() const {
  const auto& h = doc_["history"];
  for (auto it = h.rbegin(); it != h.rend(); ++it) {
    if (!it->contains("record") || !it->contains("result") || !(*it)["record"].contains("record_hex") ||
        !(*it)["record"]["record_hex"].is_string()) {
      continue;
    }
    const auto rec = record_from_hex((*it)["record"]["record_hex"].get<std::string>());
    if (rec && rec->status == static_cast<std::uint8_t>(calib::CalibStatus::kOk)) {
      return rec;
    }
  }
  return std::nullopt;
}

bool History::save(std::string* error) const {
  return store_ == nullptr || store_->save(serial_, doc_, error);
}

}  // namespace legcal::session
