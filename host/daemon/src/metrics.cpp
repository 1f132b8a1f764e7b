#include "legcal/daemon/metrics.hpp"

#include <cstdio>
#include <sstream>

#include "legcal/session/session.hpp"
#include "legcal/version.hpp"

namespace legcal::daemon {

namespace {

using nlohmann::ordered_json;

// A label value with Prometheus' escapes (backslash, double quote, newline).
std::string label(const std::string& v) {
  std::string out;
  for (const char ch : v) {
    if (ch == '\\' || ch == '"') {
      out += '\\';
      out += ch;
    } else if (ch == '\n') {
      out += "\\n";
    } else {
      out += ch;
    }
  }
  return out;
}

std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

std::uint64_t counter(const ordered_json& j, const char* key) {
  return j.contains(key) && j[key].is_number_unsigned() ? j[key].get<std::uint64_t>() : 0;
}

void family(std::ostringstream& o, const char* name, const char* type, const char* help) {
  o << "# HELP " << name << ' ' << help << "\n# TYPE " << name << ' ' << type << '\n';
}

}  // namespace

void Metrics::fold_locked(const std::string& serial, const ordered_json& history) {
  if (!history.is_array()) {
    return;
  }
  for (const auto& e : history) {
    if (!e.is_object() || !e.contains("op") || !e.contains("outcome") || !e["outcome"].is_string()) {
      continue;
    }
    const double finished = e.value("finished_unix_s", 0.0);
    if (finished < since_unix_s_ || e.value("kind", std::string()) != "calibration") {
      continue;
    }
    if (!seen_.insert(serial + "/" + e["op"].dump()).second) {
      continue;
    }
    ++outcomes_[e["outcome"].get<std::string>()];
    if (e.contains("latency_ms") && e["latency_ms"].is_object()) {
      const double ms = e["latency_ms"].value("verified", -1.0);
      if (ms >= 0.0) {
        const double s = ms * 1e-3;
        for (std::size_t i = 0; i < kLatencyBuckets_s.size(); ++i) {
          if (s <= kLatencyBuckets_s[i]) {
            ++latency_buckets_[i];
            break;
          }
        }
        ++latency_count_;
        latency_sum_s_ += s;
      }
    }
  }
}

std::string Metrics::render(const std::vector<std::shared_ptr<session::Session>>& sessions) {
  std::vector<DeviceSnapshot> devices;
  devices.reserve(sessions.size());
  for (const auto& s : sessions) {
    devices.push_back({s->status(), s->show()});
  }
  return render(devices);
}

std::string Metrics::render(const std::vector<DeviceSnapshot>& devices) {
  const std::lock_guard<std::mutex> lock(mu_);
  std::size_t connected = 0;
  for (const auto& d : devices) {
    connected += d.status.value("connected", false) ? 1U : 0U;
    fold_locked(d.status.value("serial", std::string()),
                d.show.contains("history") ? d.show["history"] : ordered_json());
  }
  std::ostringstream o;
  family(o, "legcal_build_info", "gauge", "legcald's version (the value is always 1).");
  o << "legcal_build_info{version=\"" << label(legcal::version::kString) << "\"} 1\n";
  family(o, "legcal_devices_connected", "gauge", "Hubs connected now.");
  o << "legcal_devices_connected " << connected << '\n';
  family(o, "legcal_devices_known", "gauge", "Hubs seen since legcald started, connected or not.");
  o << "legcal_devices_known " << devices.size() << '\n';

  struct PerDevice {
    const char* name;
    const char* type;
    const char* help;
    const char* key;  // in status.ingest; nullptr: connected
  };
  static const PerDevice kPerDevice[] = {
      {"legcal_device_connected", "gauge", "Whether the hub is connected (1) or not (0).", nullptr},
      {"legcal_samples_received_total", "counter", "Samples received from the hub since legcald started.", "samples"},
      {"legcal_samples_lost_total", "counter", "Samples the hub sent that never arrived (gaps in its sample sequence).",
       "lost"},
      {"legcal_samples_interpolated_total", "counter", "Lost samples filled in by interpolation.", "interpolated"},
      {"legcal_samples_late_total", "counter", "Samples dropped as duplicates or late.", "late"},
  };
  for (const auto& m : kPerDevice) {
    family(o, m.name, m.type, m.help);
    for (const auto& d : devices) {
      const std::string serial = label(d.status.value("serial", std::string()));
      const std::uint64_t v = m.key == nullptr ? (d.status.value("connected", false) ? 1U : 0U)
                                               : counter(d.status.value("ingest", ordered_json::object()), m.key);
      o << m.name << "{device=\"" << serial << "\"} " << v << '\n';
    }
  }

  family(o, "legcal_calibrations_total", "counter",
         "Calibrations finished since legcald started, by outcome (verified, not_ok, low_excitation, nack, ...).");
  for (const auto& [outcome, n] : outcomes_) {
    o << "legcal_calibrations_total{outcome=\"" << label(outcome) << "\"} " << n << '\n';
  }
  family(o, "legcal_push_latency_seconds", "histogram",
         "From a calibration window complete to its lever arms verified on the hub by read-back.");
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < kLatencyBuckets_s.size(); ++i) {
    cumulative += latency_buckets_[i];
    o << "legcal_push_latency_seconds_bucket{le=\"" << number(kLatencyBuckets_s[i]) << "\"} " << cumulative << '\n';
  }
  o << "legcal_push_latency_seconds_bucket{le=\"+Inf\"} " << latency_count_ << '\n';
  o << "legcal_push_latency_seconds_sum " << number(latency_sum_s_) << '\n';
  o << "legcal_push_latency_seconds_count " << latency_count_ << '\n';
  return o.str();
}

}  // namespace legcal::daemon
