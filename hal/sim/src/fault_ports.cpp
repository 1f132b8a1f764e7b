#include "legcal/hal/sim/fault_ports.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace legcal::hal::sim {
namespace {

/// A number in seconds or a probability: the whole text must be a finite decimal.
bool parse_number(const std::string& text, double* out) {
  if (text.empty()) {
    return false;
  }
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end != text.c_str() + text.size() || !std::isfinite(v)) {
    return false;
  }
  *out = v;
  return true;
}

std::uint64_t seconds_to_us(double s) {
  return static_cast<std::uint64_t>(std::llround(s * 1e6));
}

bool parse_window(const std::string& item, const std::string& value, FaultWindow* w, std::string* error) {
  const std::size_t colon = value.find(':');
  double t = 0.0;
  double d = 0.0;
  if (colon == std::string::npos || !parse_number(value.substr(0, colon), &t) ||
      !parse_number(value.substr(colon + 1), &d)) {
    *error = "'" + item + "': expected T:D, the hub time and the duration in seconds (e.g. " +
             item.substr(0, item.find('=')) + "=5:2)";
    return false;
  }
  if (t < 0.0 || d <= 0.0 || t > 1e9 || d > 1e9) {
    *error = "'" + item + "': the time must be >= 0 and the duration > 0 seconds";
    return false;
  }
  w->start_us = seconds_to_us(t);
  w->duration_us = seconds_to_us(d);
  if (w->duration_us == 0) {
    w->duration_us = 1;
  }
  return true;
}

std::string trimmed(const std::string& s) {
  const std::size_t b = s.find_first_not_of(" \t");
  if (b == std::string::npos) {
    return std::string();
  }
  const std::size_t e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

bool parse_fault_spec(const std::string& spec, FaultConfig* config, std::string* error) {
  std::size_t pos = 0;
  bool any = false;
  while (pos <= spec.size()) {
    const std::size_t comma = spec.find(',', pos);
    const std::string item = trimmed(spec.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos));
    pos = comma == std::string::npos ? spec.size() + 1 : comma + 1;
    if (item.empty()) {
      continue;
    }
    any = true;
    const std::size_t eq = item.find('=');
    const std::string key = trimmed(item.substr(0, eq));
    const std::string value = eq == std::string::npos ? std::string() : trimmed(item.substr(eq + 1));
    if (eq == std::string::npos || value.empty()) {
      *error = "'" + item + "': expected KIND=VALUE";
      return false;
    }
    double* rate = key == "drop"                       ? &config->drop
                   : key == "corrupt"                  ? &config->corrupt
                   : key == "dup" || key == "duplicate" ? &config->duplicate
                   : key == "reorder"                  ? &config->reorder
                                                       : nullptr;
    FaultWindow* window = key == "stall"        ? &config->stall
                          : key == "disconnect" ? &config->disconnect
                          : key == "bus-off"    ? &config->bus_off
                                                : nullptr;
    if (rate != nullptr) {
      double p = 0.0;
      if (!parse_number(value, &p) || p < 0.0 || p > 1.0) {
        *error = "'" + item + "': the rate must be a probability from 0 to 1 (e.g. " + key + "=0.01)";
        return false;
      }
      if (*rate > 0.0) {
        *error = "'" + item + "': " + key + " is given twice";
        return false;
      }
      *rate = p;
    } else if (window != nullptr) {
      if (window->scheduled()) {
        *error = "'" + item + "': " + key + " is given twice (one window per kind)";
        return false;
      }
      if (!parse_window(item, value, window, error)) {
        return false;
      }
    } else if (key == "slow-host") {
      double n = 0.0;
      if (!parse_number(value, &n) || n < 1.0 || n > 1e7 || n != std::floor(n)) {
        *error = "'" + item + "': expected a whole number of reports or frames per second, at least 1";
        return false;
      }
      if (config->slow_host_per_s > 0) {
        *error = "'" + item + "': slow-host is given twice";
        return false;
      }
      config->slow_host_per_s = static_cast<std::uint32_t>(n);
    } else {
      *error = "'" + item +
               "': unknown fault '" + key + "' (drop, corrupt, dup, reorder, stall, disconnect, bus-off, slow-host)";
      return false;
    }
  }
  if (!any) {
    *error = "empty fault spec";
    return false;
  }
  return true;
}

std::string describe(const FaultConfig& c) {
  std::string s;
  auto add = [&s](const std::string& part) { s += (s.empty() ? "" : ", ") + part; };
  if (c.drop > 0.0) add("drop " + fmt(c.drop));
  if (c.corrupt > 0.0) add("corrupt " + fmt(c.corrupt));
  if (c.duplicate > 0.0) add("dup " + fmt(c.duplicate));
  if (c.reorder > 0.0) add("reorder " + fmt(c.reorder));
  auto window = [&](const char* name, const FaultWindow& w) {
    if (w.scheduled()) {
      add(std::string(name) + " at " + fmt(static_cast<double>(w.start_us) * 1e-6) + " s for " +
          fmt(static_cast<double>(w.duration_us) * 1e-6) + " s");
    }
  };
  window("stall", c.stall);
  window("disconnect", c.disconnect);
  window("bus-off", c.bus_off);
  if (c.slow_host_per_s > 0) add("slow host " + std::to_string(c.slow_host_per_s) + "/s");
  add("seed " + std::to_string(c.seed));
  return s;
}

std::string format_counters(const FaultCounters& c) {
  return "sends " + std::to_string(c.sends) + " dropped " + std::to_string(c.dropped) + " corrupted " +
         std::to_string(c.corrupted) + " duplicated " + std::to_string(c.duplicated) + " reordered " +
         std::to_string(c.reordered) + " slow_host_busy " + std::to_string(c.slow_host_busy) + " disconnects " +
         std::to_string(c.disconnects) + " disconnected_sends " + std::to_string(c.disconnected_sends) +
         " disconnected_receives " + std::to_string(c.disconnected_receives) + " bus_offs " +
         std::to_string(c.bus_offs) + " bus_off_sends " + std::to_string(c.bus_off_sends) + " stalls " +
         std::to_string(c.stalls);
}

// ---- engine ------------------------------------------------------------------------------------------------------

bool FaultEngine::unplugged() noexcept {
  const bool in = config_.disconnect.contains(clock_.now_us());
  if (in && !in_disconnect_) {
    ++counters_.disconnects;
  }
  in_disconnect_ = in;
  return in;
}

bool FaultEngine::bus_off() noexcept {
  const bool in = config_.bus_off.contains(clock_.now_us());
  if (in && !in_bus_off_) {
    ++counters_.bus_offs;
  }
  in_bus_off_ = in;
  return in;
}

bool FaultEngine::take_budget() noexcept {
  if (config_.slow_host_per_s == 0) {
    return true;
  }
  constexpr std::uint64_t kUnit = 1000000;  // one report, in millionths
  const std::uint64_t cap = std::uint64_t{kSlowHostBurst} * kUnit;
  const std::uint64_t now = clock_.now_us();
  if (!credit_started_) {
    credit_started_ = true;
    credit_ = cap;
  } else if (now > credit_at_us_) {
    const std::uint64_t add = (now - credit_at_us_) * config_.slow_host_per_s;  // us * 1/s = millionths
    credit_ = add >= cap - credit_ ? cap : credit_ + add;
  }
  credit_at_us_ = now;
  if (credit_ < kUnit) {
    ++counters_.slow_host_busy;
    throttled_ = true;
    throttled_at_us_ = now;
    return false;
  }
  credit_ -= kUnit;
  throttled_ = false;
  return true;
}

bool FaultEngine::throttled() const noexcept {
  return throttled_ && clock_.now_us() == throttled_at_us_;
}

FaultEngine::Plan FaultEngine::draw() noexcept {
  Plan p;
  p.drop = rng_.uniform() < config_.drop;
  p.corrupt = rng_.uniform() < config_.corrupt;
  p.duplicate = rng_.uniform() < config_.duplicate;
  p.reorder = rng_.uniform() < config_.reorder;
  p.pick = static_cast<std::uint32_t>(rng_.next() >> 32U);
  return p;
}

// ---- HID ---------------------------------------------------------------------------------------------------------

bool FaultyHidEndpoint::connected() const noexcept {
  return !engine_.config().disconnect.contains(engine_.now_us()) && inner_.connected();
}

void FaultyHidEndpoint::flush_held() noexcept {
  if (held_size_ > 0 && inner_.send_report(Span<const std::uint8_t>(held_.data(), held_size_))) {
    held_size_ = 0;
  }
}

Result<void> FaultyHidEndpoint::send_report(Span<const std::uint8_t> report) noexcept {
  if (report.empty() || report.size() > held_.size()) {
    return make_unexpected(Error::kInvalidArgument);
  }
  FaultCounters& c = engine_.counters();
  ++c.sends;
  if (engine_.unplugged()) {
    ++c.disconnected_sends;
    held_size_ = 0;  // what was held back went with the cable
    return make_unexpected(Error::kDisconnected);
  }
  if (!engine_.take_budget()) {
    return make_unexpected(Error::kBusy);
  }
  const FaultEngine::Plan p = engine_.draw();
  if (p.drop) {
    ++c.dropped;
    return {};
  }
  std::array<std::uint8_t, 64> bytes{};
  std::copy(report.begin(), report.end(), bytes.begin());
  if (p.corrupt && report.size() > 1) {
    const std::size_t byte = 1 + (p.pick >> 3U) % (report.size() - 1);  // the report id stays
    bytes[byte] = static_cast<std::uint8_t>(bytes[byte] ^ (1U << (p.pick & 7U)));
    ++c.corrupted;
  }
  const Span<const std::uint8_t> out(bytes.data(), report.size());
  if (p.reorder && held_size_ == 0) {
    std::copy(out.begin(), out.end(), held_.begin());
    held_size_ = out.size();
    held_at_us_ = engine_.now_us();
    ++c.reordered;
    return {};
  }
  const auto sent = inner_.send_report(out);
  if (!sent) {
    return sent;
  }
  if (p.duplicate && inner_.send_report(out)) {
    ++c.duplicated;
  }
  flush_held();
  return {};
}

Result<std::size_t> FaultyHidEndpoint::receive_report(Span<std::uint8_t> out) noexcept {
  if (held_size_ > 0 && engine_.now_us() - held_at_us_ >= FaultEngine::kReorderFlushUs) {
    flush_held();
  }
  if (engine_.unplugged()) {
    for (int i = 0; i < 64; ++i) {  // the host's reports never reach an unplugged device
      const auto n = inner_.receive_report(out);
      if (!n || *n == 0) {
        break;
      }
      ++engine_.counters().disconnected_receives;
    }
    return std::size_t{0};
  }
  return inner_.receive_report(out);
}

// ---- CAN ---------------------------------------------------------------------------------------------------------

void FaultyCanPort::flush_held() noexcept {
  if (holding_ && inner_.send(held_)) {
    holding_ = false;
  }
}

Result<void> FaultyCanPort::send(const proto::CanFrame& frame) noexcept {
  FaultCounters& c = engine_.counters();
  ++c.sends;
  if (engine_.unplugged()) {
    ++c.disconnected_sends;
    holding_ = false;
    return make_unexpected(Error::kDisconnected);
  }
  if (engine_.bus_off()) {
    ++c.bus_off_sends;
    holding_ = false;  // a bus-off controller aborts its pending transmissions
    return make_unexpected(Error::kDisconnected);
  }
  if (!engine_.take_budget()) {
    return make_unexpected(Error::kBusy);
  }
  const FaultEngine::Plan p = engine_.draw();
  if (p.drop) {
    ++c.dropped;
    return {};
  }
  proto::CanFrame f = frame;
  if (p.corrupt && f.len > 0) {
    const std::size_t byte = (p.pick >> 3U) % f.len;
    f.data[byte] = static_cast<std::uint8_t>(f.data[byte] ^ (1U << (p.pick & 7U)));
    ++c.corrupted;
  }
  if (p.reorder && !holding_) {
    held_ = f;
    holding_ = true;
    held_at_us_ = engine_.now_us();
    ++c.reordered;
    return {};
  }
  const auto sent = inner_.send(f);
  if (!sent) {
    return sent;
  }
  if (p.duplicate && inner_.send(f)) {
    ++c.duplicated;
  }
  flush_held();
  return {};
}

Result<bool> FaultyCanPort::receive(proto::CanFrame* out) noexcept {
  if (holding_ && engine_.now_us() - held_at_us_ >= FaultEngine::kReorderFlushUs) {
    flush_held();
  }
  if (engine_.unplugged()) {
    for (int i = 0; i < 64; ++i) {
      const auto got = inner_.receive(out);
      if (!got || !*got) {
        break;
      }
      ++engine_.counters().disconnected_receives;
    }
    return false;
  }
  return inner_.receive(out);
}

}  // namespace legcal::hal::sim
