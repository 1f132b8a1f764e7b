#include "legcal/session/drift_monitor.hpp"

#include <array>
#include <cmath>

namespace legcal::session {

using nlohmann::ordered_json;

const char* to_string(DriftPolicy p) noexcept {
  switch (p) {
    case DriftPolicy::kOff: return "off";
    case DriftPolicy::kNotify: return "notify";
    case DriftPolicy::kRecalibrate: return "recalibrate";
  }
  return "?";
}

bool parse_drift_policy(const std::string& text, DriftPolicy* out) {
  if (text == "off") {
    *out = DriftPolicy::kOff;
  } else if (text == "notify") {
    *out = DriftPolicy::kNotify;
  } else if (text == "recalibrate") {
    *out = DriftPolicy::kRecalibrate;
  } else {
    return false;
  }
  return true;
}

void DriftMonitor::arm(const proto::LeverArms& record, double rate_hz) {
  record_ = record;
  rate_hz_ = rate_hz > 0.0 ? rate_hz : 100.0;
  rearm();
}

void DriftMonitor::rearm() {
  if (policy_ == DriftPolicy::kOff || !record_) {
    watch_.disarm();
    return;
  }
  LeverArms<double> l;
  for (int k = 0; k < 3; ++k) {
    const auto u = static_cast<std::size_t>(k);
    l.l_ma_m(k) = record_->lever_m[u];
    l.l_mb_m(k) = record_->lever_m[3 + u];
    l.l_nb_m(k) = record_->lever_m[6 + u];
    l.l_nc_m(k) = record_->lever_m[9 + u];
  }
  watch_.arm(l, 1.0 / rate_hz_, params_);
  ++arms_;
}

void DriftMonitor::disarm() {
  watch_.disarm();
  record_.reset();
}

std::optional<ordered_json> DriftMonitor::on_sample(const proto::SampleFrame& s, std::uint32_t missing, double unix_s) {
  if (!watch_.armed()) {
    return std::nullopt;
  }
  if (missing > 0) {
    watch_.gap();
  }
  std::array<Vec3<double>, kImuCount> acc;
  std::array<Vec3<double>, kImuCount> gyr;
  for (std::size_t i = 0; i < kImuCount; ++i) {
    const proto::ImuSample& m = s.imu[i];
    if ((m.flags & proto::kImuPresent) == 0 || (m.flags & proto::kImuClipping) != 0) {
      watch_.gap();  // a sample the residuals cannot use: the next ones start the difference again
      return std::nullopt;
    }
    acc[i] = Vec3<double>(m.acc_mps2[0], m.acc_mps2[1], m.acc_mps2[2]);
    gyr[i] = Vec3<double>(m.gyr_rad_s[0], m.gyr_rad_s[1], m.gyr_rad_s[2]);
  }
  const drift::DriftState before = watch_.status().state;
  const drift::DriftStatus<double>& st = watch_.push(acc, gyr);
  if (st.state != drift::DriftState::kSlipped || before == drift::DriftState::kSlipped) {
    return std::nullopt;
  }
  const char* names[] = {"A", "B", "C"};
  const Vec3<double>& d = st.moved_by_m;
  last_report_ = {{"imu", names[st.moved_imu]},
                  {"displacement_mm", {1e3 * d.x(), 1e3 * d.y(), 1e3 * d.z()}},
                  {"distance_mm", 1e3 * d.norm()},
                  {"watched_s", st.moved_at_s},
                  {"unix_s", unix_s},
                  {"policy", to_string(policy_)}};
  return last_report_;
}

ordered_json DriftMonitor::to_json() const {
  const drift::DriftStatus<double>& st = watch_.status();
  ordered_json j;
  j["policy"] = to_string(policy_);
  j["state"] = drift::to_string(st.state);
  j["watched_s"] = st.watched_s;
  j["threshold_mm"] = 1e3 * params_.threshold_m;
  ordered_json imus = ordered_json::object();
  const char* names[] = {"A", "B", "C"};
  for (std::size_t i = 0; i < kImuCount && watch_.armed(); ++i) {
    const Vec3<double>& d = st.displacement_m[i];
    imus[names[i]] = {{"displacement_mm", 1e3 * d.norm()},
                      {"sigma_mm", 1e3 * st.displacement_sigma_m[i]},
                      {"baseline_mm", 1e3 * st.baseline_m[i].norm()}};
  }
  j["imu"] = imus;
  j["residual_rms_mps2"] = {{"hip", st.residual_rms_mps2[0]}, {"knee", st.residual_rms_mps2[1]}};
  j["report"] = last_report_.is_null() ? ordered_json(nullptr) : last_report_;
  return j;
}

}  // namespace legcal::session
